"""Solving the PDDL: planners and validators, the partition and factored planner, why-not."""
