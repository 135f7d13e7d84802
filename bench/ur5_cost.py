#!/usr/bin/env python3
"""The UR5 workcell (scenes/ur5, a mesh arm from cpmp init): explore's cost per validity check against MuJoCo's.

Two parts, both in this process or its children, on the same machine at the same time:

1. **per check** (``bench/explore_cost.py``'s ``measure``, unchanged): the
   initial mode's growth as ``cpmp explore`` runs it, timed; the same growth
   recorded; then a plain ``mj_kinematics`` + ``mj_collision`` loop over exactly
   the states the explorer checked. Ratio explorer / plain loop (goal <= 1.3x),
   uniform and adaptive sampling, medians over ``--repeats``.
2. **whole runs**: ``cpmp explore scenes/ur5`` (both drawer modes) with each
   sampling, read back from explore.json: states per second, the tree state at
   which every object was first touched, and each phase's share of the time
   (region closure among them).

    .venv/bin/python bench/ur5_cost.py
    .venv/bin/python bench/ur5_cost.py --repeats 3 --budget 3000

Writes bench/results/ur5_cost.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))

import explore_cost  # noqa: E402  (its measure(): explorer vs plain loop on the same states)

DEFAULT_OUT = ROOT / "bench" / "results"
SCENE = ROOT / "scenes" / "ur5"


def whole_run(sampling: str, budget: int, repeats: int) -> dict:
    """``cpmp explore`` on every mode, ``repeats`` times (seed 1): medians of its own timings."""
    reports = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "cpmp_cli", "explore", str(SCENE), "--out", tmp, "--budget",
                            str(budget), "--seed", "1", "--sampling", sampling], check=True, cwd=ROOT,
                           stderr=subprocess.DEVNULL)
            reports.append(json.loads((Path(tmp) / "explore.json").read_text()))
    seconds = statistics.median(r["seconds"] for r in reports)
    phases = {k: statistics.median(r["seconds_by_phase"][k] for r in reports) for k in reports[0]["seconds_by_phase"]}
    first = reports[0]["first_touch_state"]
    return {
        "sampling": sampling, "states": reports[0]["states"], "modes": len(reports[0]["modes"]),
        "explore_seconds": round(seconds, 3), "states_per_second": round(reports[0]["states"] / seconds, 1),
        "all_touched_at_state": max(first.values()) if len(first) == len(reports[0]["touched"]) else None,
        "touched": len(reports[0]["touched"]),
        **{f"share_{k}": round(v / sum(phases.values()), 3) for k, v in phases.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    checks = [explore_cost.measure("ur5", SCENE, s, args.budget, args.repeats) for s in ("uniform", "adaptive")]
    runs = [whole_run(s, args.budget, args.repeats) for s in ("uniform", "adaptive")]
    rows = [{**c, **{k: v for k, v in r.items() if k != "sampling"}} for c, r in zip(checks, runs)]
    with open(args.out / "ur5_cost.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (args.out / "ur5_cost.json").write_text(json.dumps({"budget": args.budget, "results": rows}, indent=2) + "\n")
    table = explore_cost._table(checks) + "\n" + _runs_table(runs)
    (args.out / "ur5_cost.md").write_text(table)
    explore_cost._plot(checks, args.out / "ur5_cost.png")
    print(table)


def _runs_table(runs: list[dict]) -> str:
    shares = [k for k in runs[0] if k.startswith("share_")]
    head = ("| sampling | modes | tree states | explore s | states/s | every object touched by state | "
            + " | ".join(f"{k[6:]} share" for k in shares) + " |\n|" + "---|" * (6 + len(shares)) + "\n")
    return head + "".join(
        f"| {r['sampling']} | {r['modes']} | {r['states']} | {r['explore_seconds']} | {r['states_per_second']} | "
        f"{r['all_touched_at_state']} | " + " | ".join(str(r[k]) for k in shares) + " |\n" for r in runs)


if __name__ == "__main__":
    main()
