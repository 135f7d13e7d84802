"""Solving the PDDL: planners and validators, the partition and factored planner, why-not.

The fixed choices and defaults the command line shows for this layer live
here, where reading them imports nothing (``plan``, ``partition`` and
``factored`` import the rest).
"""

# --heuristic NAME: how partition orders the propositions it eliminates (partition.build_partition).
HEURISTICS = ("min-fill", "min-degree")

# --validator NAME: who checks a plan (plan._validator): auto picks cpmp's simulator for cpmp's files.
VALIDATORS = ("auto", "cpmp", "fd", "up")

# --depth N: the factored planner's bound on segments per node and parent (factored.factored_plan).
DEFAULT_DEPTH = 8
