"""Files between the stages: atomic writes, hashes and headers, tree.npz, the YAML input reader."""
