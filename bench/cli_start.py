#!/usr/bin/env python3
"""What starting the ``cpmp`` command line costs: importing ``cpmp_cli.cli``, this tree against a baseline.

Every ``cpmp`` run, ``cpmp --help`` and ``cpmp show`` included, first imports
``cpmp_cli.cli``, which builds the options from the stages' registries. This
script exports ``cpmp_cli/`` of a git revision (``--baseline``, default
``main``) into a temporary folder, then alternates, ``--repeats`` times, a fresh ``python -X importtime -c "import
cpmp_cli.cli"`` with the baseline's package and with this checkout's on
``PYTHONPATH``. It records the import's cumulative microseconds (Python's own
count, interpreter start-up excluded) and the heavy libraries each import pulled
in (numpy, networkx, matplotlib, MuJoCo, OMPL, unified-planning: none may be).
The machine is shared: the numbers are medians of the alternated runs, and the
ratio is the median of the per-round ratios.

    .venv/bin/python bench/cli_start.py
    .venv/bin/python bench/cli_start.py --baseline 7625180 --repeats 40

Writes bench/results/cli_start.{csv,json,png}. Nothing here asserts.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "bench" / "results"
HEAVY = ("numpy", "networkx", "matplotlib", "mujoco", "ompl", "unified_planning")
PROBE = (
    "import sys, cpmp_cli.cli; "
    f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
)


def import_cost(package_root: Path) -> tuple[int, str]:
    """Cumulative microseconds of ``import cpmp_cli.cli`` with ``package_root`` first on the path, and the heavy modules."""
    env = {**os.environ, "PYTHONPATH": str(package_root)}
    done = subprocess.run([sys.executable, "-X", "importtime", "-c", PROBE], env=env, capture_output=True, text=True,
                          check=True, cwd=package_root)
    line = next(l for l in done.stderr.splitlines() if l.rstrip().endswith("| cpmp_cli.cli"))
    return int(line.split("|")[1]), done.stdout.strip()


def export(revision: str, into: Path) -> Path:
    """``cpmp_cli/`` of ``revision`` written under ``into`` (compiled once, as an installed tree would be)."""
    archive = subprocess.run(["git", "archive", revision, "cpmp_cli"], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(into / "cpmp_cli")], check=True)
    return into


def plot(rows: list[dict], target: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = ["baseline", "this tree"]
    data = [[r["import_ms"] for r in rows if r["tree"] == k] for k in kinds]
    figure, axes = plt.subplots(figsize=(5, 3.2), dpi=100)
    axes.boxplot(data, tick_labels=kinds)
    axes.set_ylabel("import cpmp_cli.cli, ms")
    axes.set_title("cpmp start-up (alternated runs)")
    figure.tight_layout()
    figure.savefig(target)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline", default="main", help="git revision whose cpmp_cli/ is the baseline")
    parser.add_argument("--repeats", type=int, default=25)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "cpmp_cli")], check=True)
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        baseline = export(args.baseline, Path(tmp))
        for repeat in range(args.repeats):
            for tree, root in (("baseline", baseline), ("this tree", ROOT)):
                micros, heavy = import_cost(root)
                rows.append({"repeat": repeat, "tree": tree, "import_ms": round(micros / 1000, 2), "heavy": heavy})
    medians = {k: statistics.median(r["import_ms"] for r in rows if r["tree"] == k) for k in ("baseline", "this tree")}
    ratios = [b["import_ms"] / a["import_ms"] for a, b in zip(rows[::2], rows[1::2])]
    git = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    summary = {
        "settings": {"baseline": args.baseline, "repeats": args.repeats, "git": git, "python": sys.version.split()[0]},
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "median_ms": medians,
        "median_ratio_this_to_baseline": round(statistics.median(ratios), 3),
        "heavy_modules": {k: sorted({r["heavy"] for r in rows if r["tree"] == k}) for k in ("baseline", "this tree")},
        "rows": rows,
    }
    with open(args.out / "cli_start.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=["repeat", "tree", "import_ms", "heavy"])
        writer.writeheader()
        writer.writerows(rows)
    (args.out / "cli_start.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    plot(rows, args.out / "cli_start.png")
    print(f"import cpmp_cli.cli: baseline {medians['baseline']:.1f} ms, this tree {medians['this tree']:.1f} ms "
          f"(median ratio {summary['median_ratio_this_to_baseline']}); heavy modules: {summary['heavy_modules']}")


if __name__ == "__main__":
    main()
