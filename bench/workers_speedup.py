"""``cpmp explore --workers N`` against one worker on the glasshouse: wall time and identical bytes.

Runs the glasshouse exploration (8 door modes) with 1 worker and with each N
of ``--workers``, alternating, ``--repeats`` times, each in a fresh temporary
folder through the ``cpmp`` console script; records wall seconds, the speed-up
(median of the per-repeat ratios), and whether ``tree.npz`` is byte-identical to
the one-worker run's (it must be). Run it on an otherwise idle machine: the
speed-up of 2 workers on 2 cores is only measurable when both are free (the
load average at the start and end is recorded).

    .venv/bin/python -m bench.workers_speedup
    .venv/bin/python -m bench.workers_speedup --budget 10000 --repeats 3 --workers 2

Writes bench/results/workers_speedup.{csv,json,md,png}. Nothing here asserts.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from bench.common import GLASSHOUSE_SCENE, RESULTS, ROOT, cpmp_command, pyplot, save_figure, write_csv, write_json, write_text

DEFAULT_OUT = RESULTS


def explore(scene: Path, out: Path, budget: int, workers: int, seed: int) -> tuple[float, bytes]:
    command = [*cpmp_command(), "explore", str(scene), "--out", str(out), "--budget", str(budget),
               "--seed", str(seed), "--workers", str(workers)]
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - started, (out / "tree.npz").read_bytes()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", type=Path, default=GLASSHOUSE_SCENE)
    parser.add_argument("--budget", type=int, default=10000, help="tree states per mode (the Makefile's glasshouse budget)")
    parser.add_argument("--workers", type=int, nargs="+", default=[2])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            one, reference = explore(args.scene, Path(tmp) / f"r{repeat}w1", args.budget, 1, args.seed)
            rows.append({"repeat": repeat, "workers": 1, "seconds": round(one, 2), "speedup": 1.0, "identical": True})
            for workers in args.workers:
                many, data = explore(args.scene, Path(tmp) / f"r{repeat}w{workers}", args.budget, workers, args.seed)
                rows.append({"repeat": repeat, "workers": workers, "seconds": round(many, 2),
                             "speedup": round(one / many, 3), "identical": data == reference})
                print(rows[-2], rows[-1], flush=True)
    summary = {
        workers: {
            "seconds_median": round(statistics.median(r["seconds"] for r in rows if r["workers"] == workers), 2),
            "speedup_median": round(statistics.median(r["speedup"] for r in rows if r["workers"] == workers), 3),
            "identical_all": all(r["identical"] for r in rows if r["workers"] == workers),
        }
        for workers in [1, *args.workers]
    }
    record = {"scene": str(args.scene.relative_to(ROOT)), "budget": args.budget, "seed": args.seed,
              "cpus": os.cpu_count(), "load_before": load_before, "load_after": os.getloadavg(),
              "summary": summary, "rows": rows}
    write_json(args.out / "workers_speedup.json", record)
    write_csv(args.out / "workers_speedup.csv", rows)
    table = "| workers | explore wall s (median) | speed-up (median) | tree.npz identical to 1 worker |\n|---|---|---|---|\n"
    table += "".join(f"| {w} | {s['seconds_median']} | {s['speedup_median']} | {'yes' if s['identical_all'] else 'NO'} |\n"
                     for w, s in summary.items())
    write_text(args.out / "workers_speedup.md", table)
    _plot(rows, args.out / "workers_speedup.png")
    print(table)
    print(f"load average before {load_before}, after {os.getloadavg()}")


def _plot(rows: list[dict], path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    workers = sorted({r["workers"] for r in rows})
    ax.boxplot([[r["seconds"] for r in rows if r["workers"] == w] for w in workers], tick_labels=[str(w) for w in workers])
    ax.set_xlabel("--workers")
    ax.set_ylabel("glasshouse explore, wall s")
    ax.set_title("Modes explored side by side (same bytes)")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


if __name__ == "__main__":
    main()
