"""The UR5 workcell (scenes/ur5, a mesh arm from cpmp init): explore's cost per validity check against MuJoCo's.

Two parts, both in this process or its children, on the same machine at the same time:

1. **per check** (``bench.explore_cost``'s ``measure``, unchanged): the
   initial mode's growth as ``cpmp explore`` runs it, timed; the same growth
   recorded; then a plain ``mj_kinematics`` + ``mj_collision`` loop over exactly
   the states the explorer checked. Ratio explorer / plain loop (goal <= 1.3x),
   uniform and adaptive sampling, medians over ``--repeats``.
2. **whole runs**: ``cpmp explore scenes/ur5`` (both drawer modes) with each
   sampling, read back from explore.json: states per second, the tree state at
   which every object was first touched, and each phase's share of the time
   (region closure among them).

    .venv/bin/python -m bench.ur5_cost
    .venv/bin/python -m bench.ur5_cost --repeats 3 --budget 3000

Writes bench/results/ur5_cost.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from bench import explore_cost  # its measure(): explorer vs plain loop on the same states
from bench.common import RESULTS, ROOT, git_revision, machine, run_cpmp, utc_now, write_csv, write_json, write_text

DEFAULT_OUT = RESULTS
SCENE = ROOT / "scenes" / "ur5"


def whole_run(sampling: str, budget: int, repeats: int) -> dict:
    """``cpmp explore`` on every mode, ``repeats`` times (seed 1): medians of its own timings."""
    reports = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            run_cpmp("explore", SCENE, "--out", tmp, "--budget", budget, "--seed", 1, "--sampling", sampling)
            reports.append(json.loads((Path(tmp) / "explore.json").read_text()))
    seconds = statistics.median(r["seconds"] for r in reports)
    phases = {k: statistics.median(r["seconds_by_phase"][k] for r in reports) for k in reports[0]["seconds_by_phase"]}
    # explore.json's first_touch: per object, the mode that touched it first and after how many of its states
    first = {name: record["states"] for name, record in reports[0]["first_touch"].items()}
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
    load_before = explore_cost.load_average()
    checks = [explore_cost.measure("ur5", SCENE, s, args.budget, args.repeats) for s in ("uniform", "adaptive")]
    runs = [whole_run(s, args.budget, args.repeats) for s in ("uniform", "adaptive")]
    rows = [{**c, **{k: v for k, v in r.items() if k != "sampling"}} for c, r in zip(checks, runs)]
    run = {"revision": git_revision(), "date": utc_now(), "machine": machine(),
           "load_average_1min": {"before": load_before, "after": explore_cost.load_average()}}
    write_csv(args.out / "ur5_cost.csv", rows)
    write_json(args.out / "ur5_cost.json", {"budget": args.budget, "repeats": args.repeats, **run, "results": rows})
    footnote = explore_cost.run_line(run, args.budget, args.repeats, ", phase shares explore.json's own (wall) timings")
    table = explore_cost.check_table(checks) + "\n" + _runs_table(runs) + "\n" + footnote
    write_text(args.out / "ur5_cost.md", table)
    explore_cost.check_plot(checks, args.out / "ur5_cost.png")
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
