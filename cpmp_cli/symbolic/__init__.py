"""From motion to symbols: extracting KB_M, the knowledge base, merging them into PDDL."""
