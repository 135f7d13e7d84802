"""Peak memory of ``cpmp explore`` growing large trees on the 9-joint phone arm.

Runs ``cpmp explore`` (uniform RRT, one mode) with the saturation window set to
the budget, so the tree grows to exactly ``--budget`` states, for each budget in
``--sizes``, and polls the resident memory of the whole process tree (the CLI,
the explorer's own process, any workers) every 0.1 s from /proc. The baseline
beside each run is the same command with a 2-state budget: what the processes
take before any tree exists (Python, MuJoCo, OMPL, numpy, scipy).

    .venv/bin/python -m bench.tree_memory                       # 10k, 100k, 1M states
    .venv/bin/python -m bench.tree_memory --sizes 20000 200000

Writes bench/results/tree_memory.{csv,json,md,png}. Nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

from bench.common import RESULTS, cpmp_command, generate_phone, pyplot, save_figure, write_csv, write_json, write_text

DEFAULT_OUT = RESULTS


def _tree_rss_bytes(root_pid: int) -> int:
    """Resident bytes of ``root_pid`` and every descendant (Linux /proc)."""
    total, stack = 0, [root_pid]
    while stack:
        pid = stack.pop()
        try:
            with open(f"/proc/{pid}/status") as handle:
                for line in handle:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) * 1024
                        break
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/children") as handle:
                    stack += [int(c) for c in handle.read().split()]
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
    return total


def run(scene: Path, budget: int, out: Path) -> dict:
    """Peak resident memory of one exploration, its seconds and its exit code."""
    command = [*cpmp_command(), "explore", str(scene), "--out", str(out), "--budget", str(budget),
               "--window", str(budget), "--seed", "1"]
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0
    while process.poll() is None:
        peak = max(peak, _tree_rss_bytes(process.pid))
        time.sleep(0.1)
    seconds = time.perf_counter() - started
    report = json.loads((out / "explore.json").read_text()) if process.returncode == 0 else {}
    return {"budget": budget, "tree_states": report.get("states"), "vertices": report.get("vertices"),
            "exit_code": process.returncode, "seconds": round(seconds, 1), "peak_rss_mb": round(peak / 2**20, 1),
            "stderr_tail": process.stderr.read().decode()[-300:] if process.returncode else ""}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--joints", type=int, default=9)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        scene = generate_phone(args.joints, Path(tmp) / "scene")
        baseline = run(scene, 2, Path(tmp) / "baseline")
        rows = []
        for size in args.sizes:
            row = run(scene, size, Path(tmp) / f"b{size}")
            row["baseline_rss_mb"] = baseline["peak_rss_mb"]
            row["mb_above_baseline"] = round(row["peak_rss_mb"] - baseline["peak_rss_mb"], 1)
            rows.append(row)
            print(row, flush=True)
    write_csv(args.out / "tree_memory.csv", rows)
    write_json(args.out / "tree_memory.json", {"joints": args.joints, "rows": rows})
    table = ("| tree states | vertices after certification | peak RSS, all processes (MB) | before any tree (MB) | "
             "explore seconds |\n|---|---|---|---|---|\n" + "".join(
                 f"| {r['tree_states']} | {r['vertices']} | {r['peak_rss_mb']} | {r['baseline_rss_mb']} | {r['seconds']} |\n"
                 for r in rows))
    write_text(args.out / "tree_memory.md", table)
    _plot(rows, args.out / "tree_memory.png")
    print(table)


def _plot(rows: list[dict], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r["budget"] for r in rows], [r["peak_rss_mb"] for r in rows], "o-", label="explore, peak RSS")
    ax.plot([r["budget"] for r in rows], [r["baseline_rss_mb"] for r in rows], "k--", label="before any tree")
    ax.axhline(500, color="r", lw=0.8, label="500 MB")
    ax.set_xscale("log")
    ax.set_xlabel("tree states (9-joint phone arm)")
    ax.set_ylabel("MB")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


if __name__ == "__main__":
    main()
