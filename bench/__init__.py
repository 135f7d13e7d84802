"""cpmp's benchmarks: run each from the repository root as ``python -m bench.<name>`` (bench/README.md).

bench/common.py holds what they share: running cpmp stages, the machine record,
medians, and the CSV/JSON/Markdown/PNG writers.
"""
