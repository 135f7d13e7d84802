"""Grounded STRIPS/ADL tasks: formulas, the writer, the reader, Fast Downward's SAS output.

FLAVOURS lives here, where the command line lists it without importing the writer.
"""

# --flavour NAME: the PDDL that merge writes (task.domain_text): strips, or adl with :derived and negative preconditions.
FLAVOURS = ("strips", "adl")
