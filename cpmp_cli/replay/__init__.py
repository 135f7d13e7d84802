"""From a plan back to motion: decoding into a joint path, simplification, trajectories."""
