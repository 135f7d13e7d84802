"""Soak test: stages interrupted at random moments, then rerun; what is left behind, counted.

Each trial copies a finished phone run (every stage's files, so each stage has
previous outputs to lose), starts one stage on it through the ``cpmp``
console script (explore with 1 or 2 workers, extract, merge, partition,
decode), sends one signal at a random moment (SIGINT to the process group as
Ctrl-C does, SIGTERM or SIGKILL to the stage's pid as ``kill`` or
``subprocess.run(timeout=...)`` does), waits for it, then reruns the same
stage to completion. It counts, per trial:

- leftover processes: processes carrying the trial's marker in their
  environment (every child inherits it) still alive 5 s after the stage exited;
- leftover temporary files (``.*.tmp``) in the stage's folder after the rerun;
- mixed or corrupt sets, right after the interruption (as the next reader sees
  the folder: cpmp readers finish a cut commit first) and after the rerun:
  every artifact of the stage must read (``read_json``/``read_npz``) and its
  files must belong together (checked from their contents, not the manifest:
  explore.json's counts against tree.npz's arrays, kb_m.json's tree hash and
  kb_m.pddl's header, merge.json's output hashes against the PDDL files,
  partition.json's domain hash, path.json's steps against replay.json's);
- bad exit codes: an interrupted stage must exit 130 (SIGINT) or 143 (SIGTERM), be
  killed (SIGKILL) or have finished (0); the rerun must exit 0; stderr of an
  interrupted stage must be at most one line without a traceback.

The goal is 0 in every count. ``--code DIR`` runs the same schedule on another
checkout's ``cpmp_cli`` (the baseline: the code before issue 15).

    nice -n 10 .venv/bin/python -m bench.soak                 # 200 trials
    nice -n 10 .venv/bin/python -m bench.soak --quick         # 24 trials
    nice -n 10 .venv/bin/python -m bench.soak --trials 40 --code /path/to/old/checkout --name soak_baseline

Writes bench/results/<name>.{csv,json,md,png}. Nothing here asserts.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import tempfile
import time
import uuid
from collections import Counter
from pathlib import Path

from bench.common import (
    PHONE_KB, PHONE_SCENE, RESULTS, ROOT, cpmp_command, pyplot, save_figure, write_csv, write_json,
    write_text
)

DEFAULT_OUT = RESULTS
SCENE = PHONE_SCENE
KB = PHONE_KB
TASKS = ("call_all", "call_b", "unlock_only")
STAGES = ("explore1", "explore2", "extract", "merge", "partition", "decode")
SIGNALS = (("SIGINT", "group"), ("SIGTERM", "pid"), ("SIGKILL", "pid"))
# What an interrupted stage may exit with: 0 (done before the signal), 130 (cpmp's own line), or killed by
# the signal itself: SIGKILL always; SIGTERM when it comes before cpmp set its handler (Python's start-up,
# the imports) or, like SIGINT, after the stage returned (the interpreter's exit restores the default
# handlers): nothing of the stage runs then. A SIGINT during the imports is Python's own traceback: noisy.
ALLOWED_EXITS = {"SIGINT": (0, 130, -2), "SIGTERM": (0, 143, -15), "SIGKILL": (0, -9)}
COUNTS = ("leftover_processes", "leftover_temp_files", "mixed_after_interrupt", "mixed_after_rerun", "bad_exit")


# --------------------------------------------------------------------------- running cpmp


def cpmp(env: dict, *args, check: bool = True, **popen) -> subprocess.CompletedProcess:
    done = subprocess.run([*cpmp_command(), *map(str, args)], env=env, capture_output=True, text=True, cwd=ROOT, **popen)
    if check and done.returncode != 0:
        raise SystemExit(f"cpmp {' '.join(map(str, args))} exited {done.returncode}: {done.stderr}")
    return done


def base_run(folder: Path, env: dict, budget: int) -> dict[str, float]:
    """One finished phone run in ``folder``; the seconds each stage took (to pick moments within)."""
    seconds = {}
    for stage, args in stage_commands(folder, budget, seed=1, task="call_all").items():
        started = time.perf_counter()
        cpmp(env, *args)
        seconds[stage] = time.perf_counter() - started
        if stage == "merge":
            cpmp(env, "plan", folder / "call_all" / "domain.pddl")
    return seconds


def stage_commands(folder: Path, budget: int, seed: int, task: str) -> dict[str, list]:
    task_dir = folder / "call_all"
    explore = ["explore", SCENE, "--out", folder, "--budget", budget, "--seed", seed]
    return {
        "explore1": [*explore, "--workers", 1],
        "explore2": [*explore, "--workers", 2],
        "extract": ["extract", folder / "tree.npz"],
        "merge": ["merge", folder / "kb_m.json", "--kb", KB, "--task", task, "--out", task_dir],
        "partition": ["partition", task_dir / "domain.pddl"],
        "decode": ["decode", task_dir / "plan.txt", "--scene", SCENE, "--kb-m", folder / "kb_m.json"],
    }


def marked_pids(marker: str) -> list[int]:
    needle = f"CPMP_SOAK_MARKER={marker}".encode()
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/environ", "rb") as handle:
                    if needle not in handle.read().split(b"\0"):
                        continue
                with open(f"/proc/{entry}/stat") as handle:
                    if handle.read().rsplit(")", 1)[1].split()[0] != "Z":
                        found.append(int(entry))
            except OSError:
                continue
    return found


# --------------------------------------------------------------------------- is the set whole?


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def set_problems(stage: str, folder: Path) -> list[str]:
    """What is wrong with the stage's files in ``folder`` (empty: a whole, readable set), read as cpmp reads."""
    from cpmp_cli.artifacts import files
    from cpmp_cli.errors import CpmpError
    from cpmp_cli.artifacts.graph import read_tree

    task = folder / "call_all"
    try:
        if stage.startswith("explore"):
            tree, _ = read_tree(folder / "tree.npz")
            report = files.read_json(folder / "explore.json", "explore")
            if report["vertices"] != len(tree.vertices) or report["edges"] != len(tree.edges):
                return ["explore.json counts another tree than tree.npz"]
        elif stage == "extract":
            kb_m = files.read_json(folder / "kb_m.json", "kb_m")
            header = (folder / "kb_m.pddl").read_text().splitlines()[0]
            if kb_m["inputs"]["tree.npz"] != sha256(folder / "tree.npz"):
                return ["kb_m.json was made from another tree.npz"]
            if f"{len(kb_m['regions'])} regions, {len(kb_m['actions'])} actions" not in header:
                return ["kb_m.pddl is of another kb_m.json"]
        elif stage == "merge":
            merge = files.read_json(task / "merge.json", "merge")
            for name in ("domain.pddl", "problem.pddl"):
                if merge["outputs"][name] != sha256(task / name):
                    return [f"{name} is of another merge than merge.json"]
        elif stage == "partition":
            record = files.read_json(task / "partition.json", "partition")
            if record["inputs"]["domain.pddl"] != sha256(task / "domain.pddl"):
                return ["partition.json was made from another domain.pddl"]
            if not (task / "partition.dot").read_text().startswith(("graph", "digraph", "strict")):
                return ["partition.dot is damaged"]
        elif stage == "decode":
            path = files.read_json(task / "path.json", "path")
            replay = files.read_json(task / "replay.json", "replay")
            if replay["inputs"] != path["inputs"] or replay["steps"] != len(path["steps"]):
                return ["replay.json replays another path.json"]
    except (CpmpError, OSError, KeyError, ValueError, IndexError) as exc:
        return [f"{type(exc).__name__}: {exc}"]
    return []


def temp_files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*.tmp"))


# --------------------------------------------------------------------------- one trial


def trial(number: int, base: Path, work: Path, env: dict, seconds: dict, budget: int, rng: random.Random) -> dict:
    stage = rng.choice(STAGES)
    signal_name, target = rng.choice(SIGNALS)
    moment = rng.uniform(0.0, seconds[stage.rstrip("12") if stage.startswith("explore") else stage])
    seed, task = rng.randint(2, 10**6), rng.choice(TASKS)
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(base, work)
    marker = uuid.uuid4().hex
    trial_env = {**env, "CPMP_SOAK_MARKER": marker}
    args = stage_commands(work, budget, seed, task)[stage]
    err_path = work.parent / "stderr"
    with open(err_path, "w") as err:
        # a new session: the signal to the group reaches the stage and its children only, with the default handlers
        process = subprocess.Popen([*cpmp_command(), *map(str, args)], env=trial_env, cwd=ROOT, stdout=subprocess.DEVNULL,
                                   stderr=err, start_new_session=True)
        time.sleep(moment)
        number_ = getattr(signal, signal_name)
        try:
            os.killpg(process.pid, number_) if target == "group" else process.send_signal(number_)
        except ProcessLookupError:
            pass
        try:
            code = process.wait(timeout=300)
        except subprocess.TimeoutExpired:
            process.kill()
            code = process.wait()
    deadline = time.monotonic() + 5.0
    while marked_pids(marker) and time.monotonic() < deadline:
        time.sleep(0.1)
    leftovers = marked_pids(marker)
    for pid in leftovers:  # so that one trial's orphan does not spoil the next
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    stderr = err_path.read_text()
    folder = work / "call_all" if stage in ("merge", "partition", "decode") else work
    mixed_now = set_problems(stage, work)
    lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith(("explore:", "cpmp: waiting"))]
    noisy = "Traceback" in stderr or "leaked" in stderr or (code != 0 and len(lines) > 1)
    rerun_started = time.perf_counter()
    rerun = cpmp(trial_env, *args, check=False)
    if rerun.returncode == 0:  # the moments of later trials follow the machine's load, not the start's
        seconds["explore" if stage.startswith("explore") else stage] = time.perf_counter() - rerun_started
    return {
        "trial": number, "stage": stage, "signal": signal_name, "to": target, "moment_s": round(moment, 3),
        "exit_code": code, "rerun_exit_code": rerun.returncode,
        "leftover_processes": len(leftovers),
        "leftover_temp_files": len(temp_files(folder)),
        "mixed_after_interrupt": int(bool(mixed_now)),
        "mixed_after_rerun": int(bool(set_problems(stage, work))),
        "noisy": int(noisy),
        "bad_exit": 0,
        "detail": "; ".join(mixed_now + ([stderr.strip()[-300:]] if noisy or code not in (0, 130, 143) else [])),
    }


def judge(row: dict) -> dict:
    """``bad_exit``: the stage exited otherwise than allowed (``ALLOWED_EXITS``), was noisy, or its rerun failed."""
    noisy = row.get("noisy", int("Traceback" in row["detail"] or "leaked" in row["detail"]))
    bad = row["exit_code"] not in ALLOWED_EXITS[row["signal"]] or row["rerun_exit_code"] != 0 or noisy
    return {**row, "noisy": int(noisy), "bad_exit": int(bad)}


# --------------------------------------------------------------------------- outputs


def write_outputs(rows: list[dict], summary: dict, out: Path, name: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / f"{name}.csv", rows)
    write_json(out / f"{name}.json", {"summary": summary, "trials": rows})
    lines = [
        f"# Soak: {summary['trials']} interrupted stages, each rerun ({summary['code']})", "",
        f"Budget {summary['budget']} states (phone scene), {summary['seconds']:.0f} s in all, schedule seed "
        f"{summary['seed']}; {summary['trials']} of {summary['trials_planned']} planned trials ran.", "",
        "| count | total | goal |", "|---|---|---|",
        *[f"| {key.replace('_', ' ')} | {summary['totals'][key]} | 0 |" for key in COUNTS], "",
        "| stage | signal | trials | exit codes of the interrupted stage |", "|---|---|---|---|",
    ]
    for (stage, sig), group in sorted(_groups(rows).items()):
        codes = Counter(r["exit_code"] for r in group)
        lines.append(f"| {stage} | {sig} | {len(group)} | " + ", ".join(f"{c}: {n}" for c, n in sorted(codes.items())) + " |")
    failures = [r for r in rows if any(r[k] for k in COUNTS)]
    if failures:
        lines += ["", "Trials with a non-zero count:", ""]
        lines += [f"- {r['trial']}: {r['stage']} {r['signal']} at {r['moment_s']} s: {r['detail'][:300]}" for r in failures[:40]]
    write_text(out / f"{name}.md", "\n".join(lines) + "\n")
    _plot(rows, out / f"{name}.png", summary)


def _groups(rows: list[dict]) -> dict:
    groups: dict = {}
    for row in rows:
        groups.setdefault((row["stage"], row["signal"]), []).append(row)
    return groups


def _plot(rows: list[dict], target: Path, summary: dict) -> None:
    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    left.bar([k.replace("_", "\n") for k in COUNTS], [summary["totals"][k] for k in COUNTS], color="tab:red")
    left.set_title(f"left behind in {summary['trials']} trials (goal: 0)")
    left.set_ylabel("trials / files / processes")
    left.set_ylim(0, max(1, *[summary["totals"][k] for k in COUNTS]) * 1.2)
    for stage_index, stage in enumerate(STAGES):
        for signal_index, (sig, _) in enumerate(SIGNALS):
            picked = [r for r in rows if r["stage"] == stage and r["signal"] == sig]
            outcome = Counter("finished" if r["exit_code"] == 0 else "stopped" for r in picked)
            x = stage_index + 0.27 * (signal_index - 1)
            right.bar(x, outcome["stopped"], width=0.25, color=f"C{signal_index}", label=sig if stage_index == 0 else None)
            right.bar(x, outcome["finished"], width=0.25, bottom=outcome["stopped"], color=f"C{signal_index}", alpha=0.35)
    right.set_xticks(range(len(STAGES)), STAGES)
    right.set_title("trials per stage and signal (pale: finished before the signal)")
    right.legend()
    fig.suptitle(f"cpmp soak ({summary['code']})")
    fig.tight_layout()
    save_figure(fig, target, dpi=110)


# --------------------------------------------------------------------------- main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--quick", action="store_true", help="24 trials (a few minutes)")
    parser.add_argument("--budget", type=int, default=3000, help="explore's --budget (states per mode)")
    parser.add_argument("--seed", type=int, default=15, help="seed of the schedule (stage, signal, moment)")
    parser.add_argument("--code", type=Path, default=ROOT, help="checkout whose cpmp_cli runs (default: this one)")
    parser.add_argument("--minutes", type=float, default=None,
                        help="start no trial after this many minutes (the summary says how many ran)")
    parser.add_argument("--name", default="soak")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--from-json", type=Path, default=None,
                        help="no trials: judge the trials of an earlier run's JSON again and rewrite its outputs")
    args = parser.parse_args()
    if args.from_json is not None:
        earlier = json.loads(args.from_json.read_text())
        rows = [judge(row) for row in earlier["trials"]]
        summary = {**earlier["summary"], "totals": {key: sum(r[key] for r in rows) for key in COUNTS}}
        write_outputs(rows, summary, args.out, args.name)
        print(json.dumps(summary["totals"]))
        return
    trials = 24 if args.quick else args.trials
    env = {**os.environ, "PYTHONPATH": str(args.code.resolve())}  # the checks read with this checkout's readers
    rng = random.Random(args.seed)
    started = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="cpmp-soak-") as tmp:
        base = Path(tmp) / "base"
        seconds = base_run(base, env, args.budget)
        seconds["explore"] = seconds.pop("explore1")
        seconds.pop("explore2")
        for number in range(trials):
            if args.minutes is not None and time.perf_counter() - started > 60 * args.minutes:
                print(f"--minutes {args.minutes:g} reached after {number} of {trials} trials", flush=True)
                break
            row = judge(trial(number, base, Path(tmp) / "work" / "run", env, seconds, args.budget, rng))
            rows.append(row)
            flags = [k for k in COUNTS if row[k]]
            print(f"{number:4d} {row['stage']:9s} {row['signal']:7s} {row['moment_s']:6.2f}s exit {row['exit_code']:4d}"
                  + (f"  {' '.join(flags)}: {row['detail'][:160]}" if flags else ""), flush=True)
    summary = {
        "trials": len(rows), "trials_planned": trials, "budget": args.budget, "seed": args.seed,
        "code": "this checkout" if args.code.resolve() == ROOT else f"code of {args.code}",
        "seconds": time.perf_counter() - started, "stage_seconds": {k: round(v, 2) for k, v in seconds.items()},
        "totals": {key: sum(r[key] for r in rows) for key in COUNTS},
    }
    write_outputs(rows, summary, args.out, args.name)
    print(json.dumps(summary["totals"]))


if __name__ == "__main__":
    main()
