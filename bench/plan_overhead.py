"""How much wall time `cpmp plan` adds to Fast Downward's own run, and whether --time-limit holds.

For each instance, alternating runs of

- ``fd``: Fast Downward's driver alone (``fast-downward.py --alias lama-first``)
  on the same two files, in a fresh temporary folder: the baseline;
- ``cpmp``: the ``cpmp plan`` console script (FD, alias lama-first, plan
  read, validated by cpmp's simulator, plan.txt written),

each timed by wall clock with the peak resident memory of its largest process
(``wait4``'s ru_maxrss). Medians over ``--repeats`` runs, the difference and
the ratio ``cpmp / fd``; the goal is ``cpmp <= fd + 0.5 s``.

Instances: the phone's call_all and the glasshouse's water_and_light (built
with the cpmp stages into a temporary folder, small budgets), and generated
merged domains of about 1000, 5000 and 16000 actions (the phone's kb_m.json
plus a grid of label-free regions, merged by ``cpmp merge``: see
:func:`build_generated`). Then the time limit: ``cpmp plan --time-limit
L`` on the largest domain with L below what it needs; the row records the
wall time and exit code (5 expected, wall close to L).

    .venv/bin/python -m bench.plan_overhead                  # everything, 5 repeats
    .venv/bin/python -m bench.plan_overhead --repeats 3 --actions 1000 5000

Writes bench/results/plan_overhead.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Optional

from bench.common import (
    RESULTS, ROOT, cpmp_command, git_revision, pyplot, run_cpmp, save_figure, say, write_csv,
    write_json, write_text
)
from cpmp_cli.planning.plan import fast_downward_command

DEFAULT_OUT = RESULTS
GOAL_SECONDS = 0.5  # cpmp plan may add at most this much to FD's own wall time
SCENES = {  # scene, kb, task, explore budget
    "phone": ("scenes/phone", "kb/phone.yaml", "call_all", 8000),
    "glasshouse": ("scenes/glasshouse", "kb/glasshouse.yaml", "water_and_light", 7000),
}


# --------------------------------------------------------------------------- instances


def build_scene(name: str, work: Path) -> tuple[Path, Path]:
    """explore -> extract -> merge (STRIPS) with the cpmp stages; the merged domain and problem."""
    scene, kb, task, budget = SCENES[name]
    out = work / name
    for args in (
        ["explore", str(ROOT / scene), "--out", str(out), "--budget", str(budget), "--seed", "1"],
        ["extract", str(out / "tree.npz")],
        ["merge", str(out / "kb_m.json"), "--kb", str(ROOT / kb), "--task", task, "--out", str(out / task)],
    ):
        run_cpmp(*args)
    return out / task / "domain.pddl", out / task / "problem.pddl"


def build_generated(actions: int, work: Path, phone_kb_m: Path) -> tuple[Path, Path]:
    """A merged domain of about ``actions`` actions, written by ``cpmp merge`` itself.

    The phone's kb_m.json (from the phone run above) plus a k x k grid of
    label-free regions joined to its ``free`` region, with a motion each way
    between grid neighbours: the shape of a long exploration, many regions and
    the same buttons. Merged with kb/phone.yaml for call_all, so every action
    carries merge's encoding and FD's search stays easy (the keypads family of
    bench/scaling_domains.py needs minutes of FD's invariant synthesis at this
    size: bench/results/scaling.md)."""
    record = json.loads(phone_kb_m.read_text(encoding="utf-8"))
    side = max(2, round((1 + math.sqrt(1 + actions)) / 2))  # 4 k (k - 1) grid motions
    cell = lambda i, j: f"grid_{i}_{j}"  # noqa: E731
    region = {key: value for key, value in next(r for r in record["regions"] if r["name"] == "free").items()}
    motions = []
    for i in range(side):
        for j in range(side):
            record["regions"].append({**region, "name": cell(i, j), "labels": []})
            for di, dj in ((0, 1), (1, 0)):
                if i + di < side and j + dj < side:
                    a, b = cell(i, j), cell(i + di, j + dj)
                    motions += [(a, b), (b, a)]
    motions += [("free", cell(0, 0)), (cell(0, 0), "free")]
    for a, b in motions:
        record["actions"].append({"name": f"go_{a}_to_{b}", "from": a, "to": b, "events": [], "edges": [], "sets": {}})
    folder = work / f"generated-{actions}"
    folder.mkdir(parents=True)
    (folder / "kb_m.json").write_text(json.dumps(record, indent=1, sort_keys=True), encoding="utf-8")
    run_cpmp("merge", folder / "kb_m.json", "--kb", ROOT / "kb" / "phone.yaml", "--task", "call_all", "--out", folder)
    return folder / "domain.pddl", folder / "problem.pddl"


def count_actions(domain: Path) -> int:
    return domain.read_text(encoding="utf-8").count("(:action ")


# --------------------------------------------------------------------------- runs


def timed(argv: list[str], cwd: Path, env: Optional[dict] = None) -> tuple[float, int, float]:
    """(wall seconds, exit code, peak RSS in MB of the largest process of the run)."""
    start = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    return seconds, proc.returncode, usage.ru_maxrss / 1024


def fd_argv(domain: Path, problem: Path, time_limit: float) -> list[str]:
    """Fast Downward's driver alone, as cpmp plan starts it (alias lama-first, its CPU limit), plan in the cwd."""
    return fast_downward_command(domain, problem, "sas_plan", "lama-first", time_limit)


def run_once(kind: str, domain: Path, problem: Path, time_limit: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="plan-overhead-") as tmp:
        if kind == "fd":
            seconds, code, mb = timed(fd_argv(domain, problem, time_limit), Path(tmp))
        else:
            argv = [*cpmp_command(), "plan", str(domain), str(problem), "--out", tmp, "--time-limit", f"{time_limit:g}"]
            seconds, code, mb = timed(argv, Path(tmp))
    return {"runner": kind, "seconds": seconds, "exit_code": code, "peak_mb": mb}


def measure(name: str, domain: Path, problem: Path, repeats: int, time_limit: float) -> list[dict]:
    rows = []
    for repeat in range(repeats):
        order = ("fd", "cpmp") if repeat % 2 == 0 else ("cpmp", "fd")  # alternate: drift hits both alike
        for kind in order:
            row = {"instance": name, "actions": count_actions(domain), "repeat": repeat, "time_limit": time_limit,
                   **run_once(kind, domain, problem, time_limit)}
            say(f"  {name} {kind} #{repeat}: {row['seconds']:.2f} s, exit {row['exit_code']}, {row['peak_mb']:.0f} MB")
            rows.append(row)
    return rows


def measure_limit(name: str, domain: Path, problem: Path, limit: float) -> dict:
    """One cpmp plan run with a limit below what the instance needs."""
    row = run_once("cpmp", domain, problem, limit)
    say(f"  limit {limit:g} s on {name}: {row['seconds']:.2f} s, exit {row['exit_code']}")
    return {"instance": name, "actions": count_actions(domain), "repeat": 0, "time_limit": limit, **row, "runner": "cpmp-limit"}


# --------------------------------------------------------------------------- summary


def summarise(rows: list[dict]) -> list[dict]:
    summary = []
    for name in dict.fromkeys(row["instance"] for row in rows if row["runner"] in ("fd", "cpmp")):
        of = lambda kind, key: [r[key] for r in rows if r["instance"] == name and r["runner"] == kind]  # noqa: E731
        fd, cpmp = statistics.median(of("fd", "seconds")), statistics.median(of("cpmp", "seconds"))
        summary.append({
            "instance": name, "actions": of("cpmp", "actions")[0], "runs": len(of("cpmp", "seconds")),
            "fd_seconds": fd, "cpmp_seconds": cpmp, "difference_seconds": cpmp - fd, "ratio": cpmp / fd if fd else None,
            "fd_peak_mb": statistics.median(of("fd", "peak_mb")), "cpmp_peak_mb": statistics.median(of("cpmp", "peak_mb")),
            "exit_codes": sorted(set(of("cpmp", "exit_code")) | set(of("fd", "exit_code"))),
            "goal_met": cpmp <= fd + GOAL_SECONDS,
        })
    return summary


def markdown(summary: list[dict], limits: list[dict], settings: dict) -> str:
    lines = [
        f"`cpmp plan` against Fast Downward alone (alias lama-first), medians of {settings['repeats']} alternating runs"
        f" each; goal: cpmp <= FD + {GOAL_SECONDS} s.",
        "",
        "| instance | actions | FD (s) | cpmp plan (s) | difference (s) | ratio | FD peak (MB) | cpmp peak (MB) | goal met |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for s in summary:
        lines.append(f"| {s['instance']} | {s['actions']} | {s['fd_seconds']:.2f} | {s['cpmp_seconds']:.2f} |"
                     f" {s['difference_seconds']:+.2f} | {s['ratio']:.2f} | {s['fd_peak_mb']:.0f} | {s['cpmp_peak_mb']:.0f} |"
                     f" {'yes' if s['goal_met'] else 'no'} |")
    if limits:
        lines += ["", "`--time-limit` below what the instance needs:", "",
                  "| instance | actions | --time-limit (s) | wall (s) | exit code |", "| --- | ---: | ---: | ---: | ---: |"]
        lines += [f"| {r['instance']} | {r['actions']} | {r['time_limit']:g} | {r['seconds']:.2f} | {r['exit_code']} |" for r in limits]
    lines += ["", f"Machine: {settings['machine']}; revision {settings['revision']}; {settings['date']}.", ""]
    return "\n".join(lines)


def write_plot(path: Path, summary: list[dict]) -> None:
    plt = pyplot()
    names = [f"{s['instance']}\n{s['actions']} actions" for s in summary]
    x = range(len(summary))
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=120)
    ax.bar([i - 0.2 for i in x], [s["fd_seconds"] for s in summary], 0.4, label="Fast Downward alone", color="#4c72b0")
    ax.bar([i + 0.2 for i in x], [s["cpmp_seconds"] for s in summary], 0.4, label="cpmp plan", color="#d9822b")
    ax.scatter(list(x), [s["fd_seconds"] + GOAL_SECONDS for s in summary], marker="_", s=400, color="black",
               label=f"goal: FD + {GOAL_SECONDS} s", zorder=3)
    for i, s in zip(x, summary):
        ax.text(i + 0.2, s["cpmp_seconds"], f"{s['difference_seconds']:+.2f} s", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(list(x), names, fontsize=8)
    ax.set_ylabel("median wall time (s)")
    ax.set_title("cpmp plan vs Fast Downward's own wall time, same files", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


# --------------------------------------------------------------------------- main


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5, help="runs of each of FD and cpmp per instance")
    parser.add_argument("--scenes", nargs="*", default=list(SCENES), choices=list(SCENES))
    parser.add_argument("--actions", nargs="*", type=int, default=[1000, 5000, 16000], help="sizes of generated merged domains")
    parser.add_argument("--time-limit", type=float, default=300.0, help="--time-limit of the measured runs")
    parser.add_argument("--limits", nargs="*", type=float, default=[1.0, 3.0], help="short limits tried on the largest domain")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    return parser.parse_args(argv)


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    settings = {"repeats": args.repeats, "time_limit": args.time_limit, "goal_seconds": GOAL_SECONDS,
                "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
                "revision": git_revision(), "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    rows, limits = [], []
    with tempfile.TemporaryDirectory(prefix="plan-overhead-inputs-") as tmp:
        work = Path(tmp)
        instances = []
        for scene in dict.fromkeys(["phone", *args.scenes] if args.actions else args.scenes):
            say(f"building {scene} with the cpmp stages")
            instances.append((scene, *build_scene(scene, work)))
        phone_kb_m = work / "phone" / "kb_m.json"
        for actions in args.actions:
            instances.append((f"generated-{actions}", *build_generated(actions, work, phone_kb_m)))
        for name, domain, problem in instances:
            say(f"{name}: {count_actions(domain)} actions")
            rows += measure(name, domain, problem, args.repeats, args.time_limit)
        if instances and args.limits:
            name, domain, problem = max(instances, key=lambda item: count_actions(item[1]))
            limits = [measure_limit(name, domain, problem, limit) for limit in args.limits]
    summary = summarise(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / "plan_overhead"
    write_csv(stem.with_suffix(".csv"), rows + limits,
              ["instance", "actions", "runner", "repeat", "time_limit", "seconds", "exit_code", "peak_mb"])
    write_json(stem.with_suffix(".json"), {"settings": settings, "summary": summary, "limits": limits, "runs": rows})
    table = markdown(summary, limits, settings)
    write_text(stem.with_suffix(".md"), table)
    write_plot(stem.with_suffix(".png"), summary)
    print(table)
    say(f"plan_overhead: wrote {stem}.csv, .json, .md and .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
