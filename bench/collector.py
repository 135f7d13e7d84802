"""What pausing Python's cyclic garbage collector (cpmp_cli/collector.py) buys the factored planner.

For each instance (the rooms chain and the keypads of bench.scaling_domains at the
given sizes), alternating runs of the factored planner's whole work, each in a fresh
Python process: read the PDDL (cpmp's reader), partition (min-fill), Algorithm 4 at
depth 8. Two modes:

- ``paused``: cpmp as it is (``collector.paused`` around the reader, the partition
  and Algorithm 4);
- ``on``: the baseline, the same code with ``gc.disable`` made a no-op before cpmp is
  imported, so ``collector.paused`` leaves the collector running.

Each run reports its CPU seconds per phase (process time) and its peak resident
memory; the table gives medians over ``--repeats`` and the ratio on / paused. The
plan lengths of both modes must agree (the collector changes no result).

    .venv/bin/python -m bench.collector                        # rooms-chain 256 1024, keypads 256, 5 repeats
    .venv/bin/python -m bench.collector --sizes 128 --repeats 3

Writes bench/results/collector.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

from bench import scaling_domains
from bench.common import (
    RESULTS, ROOT, git_revision, machine, pyplot, save_figure, say, utc_now, write_csv, write_json, write_text
)

MODES = ("paused", "on")
PHASES = ("read", "partition", "plan")
FAMILIES = {"rooms-chain": "tour", "keypads": "call_all"}

# The child: one run in one mode, its CPU seconds per phase, peak RSS and plan length as JSON on stdout.
_CHILD = """
import gc, json, resource, sys, time
from pathlib import Path
if sys.argv[1] == "on":
    gc.disable = lambda: None  # collector.paused then leaves the collector running: the baseline
from cpmp_cli.planning.factored import DEFAULT_DEPTH, factored_plan
from cpmp_cli.planning.partition import build_partition
from cpmp_cli.pddl.reader import read_any_task
times = [time.process_time()]
grounded = read_any_task(Path(sys.argv[2]), Path(sys.argv[3])); times.append(time.process_time())
partition = build_partition(grounded.task, "min-fill"); times.append(time.process_time())
result = factored_plan(grounded.task, partition, DEFAULT_DEPTH, grounded.groups); times.append(time.process_time())
print(json.dumps({"seconds": [b - a for a, b in zip(times, times[1:])], "steps": len(result.steps),
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run_once(mode: str, domain: Path, problem: Path) -> dict:
    done = subprocess.run([sys.executable, "-c", _CHILD, mode, str(domain), str(problem)], cwd=ROOT,
                          capture_output=True, text=True, check=True)
    record = json.loads(done.stdout.strip().splitlines()[-1])
    return {"mode": mode, **dict(zip(PHASES, record["seconds"])), "total": sum(record["seconds"]),
            "steps": record["steps"], "peak_mb": record["peak_mb"]}


def measure(family: str, n: int, repeats: int, folder: Path) -> list[dict]:
    domain, problem, _ = scaling_domains.write_instance(scaling_domains.generate(family, n, FAMILIES[family]), folder)
    runs = []
    for repeat in range(repeats):  # alternating, so that a drift in the machine's speed hits both modes
        for mode in (MODES if repeat % 2 == 0 else MODES[::-1]):
            run = {"family": family, "n": n, "repeat": repeat, **run_once(mode, domain, problem)}
            say(f"{family} N={n} {mode} #{repeat}: {run['total']:.2f} s CPU, {run['peak_mb']:.0f} MB")
            runs.append(run)
    if len({r["steps"] for r in runs}) != 1:
        raise SystemExit(f"{family} N={n}: plan lengths differ between the modes: {sorted({r['steps'] for r in runs})}")
    return runs


def summary(runs: list[dict]) -> list[dict]:
    rows = []
    for key in sorted({(r["family"], r["n"]) for r in runs}):
        row = {"family": key[0], "n": key[1], "steps": next(r["steps"] for r in runs if (r["family"], r["n"]) == key)}
        for mode in MODES:
            mine = [r for r in runs if (r["family"], r["n"], r["mode"]) == (*key, mode)]
            for column in (*PHASES, "total", "peak_mb"):
                row[f"{mode}_{column}"] = round(statistics.median(r[column] for r in mine), 3)
        row["ratio"] = round(row["on_total"] / row["paused_total"], 2)
        rows.append(row)
    return rows


def markdown(rows: list[dict], settings: dict) -> str:
    lines = [
        "The factored planner's CPU seconds (read / partition / Algorithm 4, medians of "
        f"{settings['repeats']} alternating runs each in a fresh process) with the cyclic garbage collector "
        "paused (cpmp) and running (baseline); plan lengths equal in both.", "",
        "| instance | steps | paused: read / partition / plan | paused total | on: read / partition / plan | on total | on / paused | peak MB paused / on |",
        "|---|---:|---|---:|---|---:|---:|---|",
    ]
    for r in rows:
        phases = {m: " / ".join(f"{r[f'{m}_{p}']:.2f}" for p in PHASES) for m in MODES}
        lines.append(f"| {r['family']} {r['n']} | {r['steps']} | {phases['paused']} | {r['paused_total']:.2f} | "
                     f"{phases['on']} | {r['on_total']:.2f} | {r['ratio']:.2f} | {r['paused_peak_mb']:.0f} / {r['on_peak_mb']:.0f} |")
    m = settings["machine"]
    lines += ["", f"Machine: {m['platform']}, {m['cpus']} CPUs, Python {m['python']}; revision {settings['git']}; "
              f"{settings['finished']}."]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    labels = [f"{r['family']} {r['n']}" for r in rows]
    x = range(len(rows))
    ax.bar([i - 0.2 for i in x], [r["paused_total"] for r in rows], 0.4, label="collector paused (cpmp)")
    ax.bar([i + 0.2 for i in x], [r["on_total"] for r in rows], 0.4, label="collector running (baseline)")
    ax.set_xticks(list(x), labels)
    ax.set_ylabel("CPU seconds (median)")
    ax.set_title("factored planner: read + partition + Algorithm 4")
    ax.legend()
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[256, 1024], help="rooms-chain sizes")
    parser.add_argument("--keypads", nargs="*", type=int, default=[256], help="keypads sizes")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--domains", type=Path, default=ROOT / "build" / "collector")
    args = parser.parse_args()
    runs = []
    for family, sizes in (("rooms-chain", args.sizes), ("keypads", args.keypads)):
        for n in sizes:
            folder = args.domains / f"{family}-{n}"
            folder.mkdir(parents=True, exist_ok=True)
            runs += measure(family, n, args.repeats, folder)
    rows = summary(runs)
    settings = {"repeats": args.repeats, "git": git_revision(), "machine": machine(), "finished": utc_now()}
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "collector.csv", rows)
    write_json(args.out / "collector.json", {"settings": settings, "rows": rows, "runs": runs})
    write_text(args.out / "collector.md", markdown(rows, settings))
    plot(rows, args.out / "collector.png")
    say(f"collector: wrote {args.out}/collector.csv, .json, .md and .png")


if __name__ == "__main__":
    main()
