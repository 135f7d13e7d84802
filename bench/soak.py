"""Soak test: stages interrupted while they run, then rerun; what is left behind, counted.

Each trial copies a finished run (every stage's files, so each stage has
previous outputs to lose), starts one stage on it through the ``cpmp``
console script (explore of the phone with 1 worker, explore of the cupboard,
whose door and movable objects make several modes, with 2; extract, merge with
a random task, plan with Fast Downward, partition, decode of the phone),
sends one signal (SIGINT to the process group as Ctrl-C does, SIGTERM or
SIGKILL to the stage's pid as ``kill`` or ``subprocess.run(timeout=...)``
does), waits for it, then reruns the same stage to completion.

*When* the signal comes: cpmp catches SIGTERM exactly while a stage runs
(``cli._signals_end_the_stage``; the default action before it, during
Python's start-up and the imports, and after it), so the kernel's record of
the caught signals (``SigCgt`` in ``/proc/PID/status``) tells from outside
whether the stage is running. Most trials (``AIMED_SHARE``) wait until it is,
then send the signal a random fraction (``AIMED_FRACTION``) into the stage's
working time as measured in this run: by the first run, then by every rerun
(the shortest of the last three, so the moment stays inside it when the
machine's load changes). The others send it at a moment drawn over the whole
command (start-up and exit included). The phase the signal found is read
from ``SigCgt`` just before it is sent: *start-up*, *stage* (an **effective**
trial: the stage was running), *after* (the stage had returned) or *exited*.
The soak runs until ``--effective`` effective trials or ``--minutes``.

It counts, per trial:

- leftover processes: processes carrying the trial's marker in their
  environment (every child inherits it) still alive 5 s after the stage exited;
- leftover temporary files: ``.*.tmp`` in the stage's folder after the rerun,
  and anything left in the trial's own ``TMPDIR`` (where plan's working folder
  and every other ``tempfile`` goes) after the interruption and the rerun;
- mixed or corrupt sets, right after the interruption (as the next reader sees
  the folder: cpmp readers finish a cut commit first) and after the rerun:
  every artifact of the stage must read (``read_json``/``read_npz``) and its
  files must belong together (checked from their contents, not the manifest:
  explore.json's counts against tree.npz's arrays, kb_m.json's tree hash and
  kb_m.pddl's header, merge.json's output hashes against the PDDL files,
  plan.txt's provenance line against the PDDL files, partition.json's domain
  hash, path.json's steps against replay.json's);
- false claims: a stage that says "nothing written" must have left its
  previous files byte for byte;
- bad exit codes: a stage interrupted while it ran must exit 130 (SIGINT) or 143
  (SIGTERM) or be killed (SIGKILL); outside the stage the signal's default action or
  0 (``ALLOWED_EXITS``); the rerun must exit 0; stderr of an interrupted stage must be
  at most one line without a traceback.

The goal is 0 in every count. ``--code DIR`` runs the same schedule on another
checkout's ``cpmp_cli`` (the baseline: the code before issue 15).

    nice -n 10 .venv/bin/python -m bench.soak                        # until 200 effective trials
    nice -n 10 .venv/bin/python -m bench.soak --quick                # until 24
    nice -n 10 .venv/bin/python -m bench.soak --minutes 60           # or 60 minutes, whichever first
    nice -n 10 .venv/bin/python -m bench.soak --effective 40 --code /path/to/old/checkout --name soak_baseline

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
from collections import Counter, deque
from pathlib import Path

from bench.common import PHONE_KB, PHONE_SCENE, RESULTS, ROOT, cpmp_command, pyplot, save_figure, write_csv, write_json, write_text

DEFAULT_OUT = RESULTS
SCENE = PHONE_SCENE
KB = PHONE_KB
MODES_SCENE = ROOT / "scenes" / "cupboard"  # a door and two movable objects: several modes for 2 workers
MODES_BUDGET = 600
TASKS = ("call_all", "call_b", "unlock_only")
STAGES = ("explore1", "explore2", "extract", "merge", "plan", "partition", "decode")
SIGNALS = (("SIGINT", "group"), ("SIGTERM", "pid"), ("SIGKILL", "pid"))
PHASES = ("start-up", "stage", "after", "exited")
AIMED_SHARE = 0.85  # trials that wait for the stage and signal inside it; the rest anywhere in the command
AIMED_FRACTION = (0.05, 0.95)  # where inside the stage's shortest recent working time (the commit is its end)
# What an interrupted stage may exit with, by the phase the signal found. While the stage runs: cpmp's own
# line, 130 or 143, or killed by SIGKILL. Before it (Python's start-up, the imports) and after it (the
# interpreter's exit restores the default handlers) the signal's default action: killed by it, silently.
# A stage that exited before the signal: 0.
ALLOWED_EXITS = {
    "stage": {"SIGINT": (130,), "SIGTERM": (143,), "SIGKILL": (-9,)},
    "start-up": {"SIGINT": (-2,), "SIGTERM": (-15,), "SIGKILL": (-9,)},
    "after": {"SIGINT": (0, -2), "SIGTERM": (0, -15), "SIGKILL": (0, -9)},
    "exited": {"SIGINT": (0,), "SIGTERM": (0,), "SIGKILL": (0,)},
}
COUNTS = ("leftover_processes", "leftover_temp_files", "mixed_after_interrupt", "mixed_after_rerun",
          "false_claims", "bad_exit")
OUTPUTS = {  # each stage's files, relative to the run folder (explore2's in the cupboard's)
    "explore": ("tree.npz", "explore.json"),
    "extract": ("kb_m.json", "kb_m.pddl"),
    "merge": ("call_all/domain.pddl", "call_all/problem.pddl", "call_all/merge.json"),
    "plan": ("call_all/plan.txt",),
    "partition": ("call_all/partition.json", "call_all/partition.dot"),
    "decode": ("call_all/path.json", "call_all/replay.json"),
}
SIGTERM_CAUGHT = 1 << (signal.SIGTERM - 1)  # its bit in /proc/PID/status's SigCgt


def kind_of(stage: str) -> str:
    """explore1 and explore2 are both explore's files and readers."""
    return "explore" if stage.startswith("explore") else stage


# --------------------------------------------------------------------------- running cpmp, watched from outside


def cpmp(env: dict, *args) -> None:
    done = subprocess.run([*cpmp_command(), *map(str, args)], env=env, capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"cpmp {' '.join(map(str, args))} exited {done.returncode}: {done.stderr}")


def stage_is_running(pid: int) -> bool | None:
    """Whether cpmp's SIGTERM handler is set in ``pid`` (a stage runs), None once the process is gone."""
    try:
        with open(f"/proc/{pid}/status") as handle:
            for line in handle:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) & SIGTERM_CAUGHT)
    except OSError:
        return None
    return None


class Watched:
    """A cpmp command started in a session of its own, its phases seen from outside (``phase``)."""

    def __init__(self, args: list, env: dict, stderr):
        # a new session: the signal to the group reaches the stage and its children only, with the default handlers
        self.process = subprocess.Popen([*cpmp_command(), *map(str, args)], env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                                        stderr=stderr, start_new_session=True)
        self.launched = time.perf_counter()
        self.stage_began: float | None = None
        self.stage_ended: float | None = None

    def phase(self) -> str:
        """start-up, stage, after (the stage returned, the process still exits) or exited; notes the stage's times."""
        now = time.perf_counter()
        running = None if self.process.poll() is not None else stage_is_running(self.process.pid)
        if running:
            self.stage_began = self.stage_began or now
            return "stage"
        if self.stage_began is not None and self.stage_ended is None:
            self.stage_ended = now
        if running is None:
            return "exited"
        return "start-up" if self.stage_began is None else "after"

    def finish(self, timeout: float = 300.0) -> int:
        """Wait for the exit, still noting the phases (a rerun's times measure the stage); the exit code."""
        deadline = time.monotonic() + timeout
        while self.phase() != "exited":
            if time.monotonic() > deadline:
                self.process.kill()
                break
            time.sleep(0.005)
        return self.process.wait()

    def times(self) -> tuple[float, float] | None:
        """(start-up, working) seconds of the stage, when it was seen running."""
        if self.stage_began is None or self.stage_ended is None:
            return None
        return self.stage_began - self.launched, self.stage_ended - self.stage_began


class Durations:
    """Per stage, the start-up and working seconds of its last three complete runs in this soak."""

    def __init__(self):
        self.startup: dict[str, deque] = {}
        self.work: dict[str, deque] = {}

    def note(self, stage: str, times: tuple[float, float] | None) -> None:
        if times is not None:
            self.startup.setdefault(stage, deque(maxlen=3)).append(times[0])
            self.work.setdefault(stage, deque(maxlen=3)).append(times[1])

    def shortest_work(self, stage: str) -> float:
        return min(self.work[stage])

    def longest_command(self, stage: str) -> float:
        return max(self.startup[stage]) + max(self.work[stage])

    def summary(self) -> dict:
        return {stage: {"startup_s": round(min(self.startup[stage]), 3), "work_s": round(min(self.work[stage]), 3)}
                for stage in sorted(self.work)}


def run_measured(args: list, env: dict, stderr_path: Path) -> tuple[int, tuple[float, float] | None]:
    with open(stderr_path, "w") as err:
        watched = Watched(args, env, err)
        code = watched.finish()
    return code, watched.times()


def base_run(folder: Path, env: dict, budget: int, durations: Durations) -> None:
    """A finished phone run in ``folder`` (and a cupboard exploration in ``folder/modes``), every stage timed."""
    for stage, args in stage_commands(folder, budget, seed=1, task="call_all").items():
        code, times = run_measured(args, env, folder.parent / "stderr")
        if code != 0:
            raise SystemExit(f"cpmp {' '.join(map(str, args))} exited {code}: {(folder.parent / 'stderr').read_text()}")
        durations.note(stage, times)


def stage_commands(folder: Path, budget: int, seed: int, task: str) -> dict[str, list]:
    """Each stage's command line on ``folder``, in pipeline order. Explore's growth runs to the budget (``--window``)."""
    task_dir = folder / "call_all"
    return {
        "explore1": ["explore", SCENE, "--out", folder, "--budget", budget, "--window", budget, "--seed", seed,
                     "--workers", 1],
        "explore2": ["explore", MODES_SCENE, "--out", folder / "modes", "--budget", MODES_BUDGET, "--seed", seed,
                     "--workers", 2],
        "extract": ["extract", folder / "tree.npz"],
        "merge": ["merge", folder / "kb_m.json", "--kb", KB, "--task", task, "--out", task_dir],
        "plan": ["plan", task_dir / "domain.pddl"],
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


def stage_folder(stage: str, run: Path) -> Path:
    return run / "modes" if stage == "explore2" else run


def set_problems(stage: str, run: Path) -> list[str]:
    """What is wrong with the stage's files in ``run`` (empty: a whole, readable set), read as cpmp reads."""
    from cpmp_cli.artifacts import files
    from cpmp_cli.artifacts.graph import read_tree
    from cpmp_cli.artifacts.plan_file import read_plan, read_provenance
    from cpmp_cli.errors import CpmpError

    folder, task = stage_folder(stage, run), run / "call_all"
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
        elif stage == "plan":
            read_plan(task / "plan.txt")
            if read_provenance(task / "plan.txt") != {n: sha256(task / n) for n in ("domain.pddl", "problem.pddl")}:
                return ["plan.txt was planned for other PDDL files"]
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


def output_hashes(stage: str, run: Path) -> dict[str, str | None]:
    folder = stage_folder(stage, run)
    return {name: sha256(folder / name) if (folder / name).is_file() else None for name in OUTPUTS[kind_of(stage)]}


def claim_problems(stage: str, run: Path, before: dict, stderr: str) -> list[str]:
    """A stage that says it wrote nothing must have left its previous files as they were."""
    if "nothing written" not in stderr:
        return []
    changed = [name for name, digest in output_hashes(stage, run).items() if digest != before[name]]
    return [f"said 'nothing written' but changed {', '.join(changed)}"] if changed else []


def temp_files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*.tmp"))


# --------------------------------------------------------------------------- one trial


def draw(rng: random.Random) -> dict:
    """One trial's schedule, every number drawn whatever the branch (the same seed, the same schedule)."""
    stage = rng.choice(STAGES)
    signal_name, target = rng.choice(SIGNALS)
    return {"stage": stage, "signal": signal_name, "to": target, "aimed": rng.random() < AIMED_SHARE,
            "fraction": rng.uniform(*AIMED_FRACTION), "anywhere": rng.uniform(0.0, 1.2),
            "seed": rng.randint(2, 10**6), "task": rng.choice(TASKS)}


def signal_when_due(watched: Watched, plan: dict, durations: Durations) -> tuple[str, float]:
    """Wait for the trial's moment and send its signal; the phase it found and its moment (s after the launch)."""
    stage = plan["stage"]
    due = None if plan["aimed"] else watched.launched + plan["anywhere"] * durations.longest_command(stage)
    give_up = time.monotonic() + 300.0
    while True:
        phase = watched.phase()
        if phase == "exited" or (plan["aimed"] and phase == "after") or time.monotonic() > give_up:
            break  # too late for an aimed moment: sent anyway, counted by its phase
        if due is None and phase == "stage":
            due = watched.stage_began + plan["fraction"] * durations.shortest_work(stage)
        if due is not None and time.perf_counter() >= due:
            break
        time.sleep(0.002)
    phase = watched.phase()  # read again just before the signal: what it finds
    moment = time.perf_counter() - watched.launched
    number = getattr(signal, plan["signal"])
    try:
        os.killpg(watched.process.pid, number) if plan["to"] == "group" else watched.process.send_signal(number)
    except ProcessLookupError:
        pass
    return phase, moment


def trial(number: int, base: Path, work: Path, env: dict, durations: Durations, budget: int, rng: random.Random) -> dict:
    plan = draw(rng)
    stage = plan["stage"]
    run, tmpdir = work / "run", work / "tmp"
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(base, run)
    tmpdir.mkdir()
    before = output_hashes(stage, run)
    marker = uuid.uuid4().hex
    trial_env = {**env, "CPMP_SOAK_MARKER": marker, "TMPDIR": str(tmpdir)}
    args = stage_commands(run, budget, plan["seed"], plan["task"])[stage]
    err_path = work / "stderr"
    with open(err_path, "w") as err:
        watched = Watched(args, trial_env, err)
        phase, moment = signal_when_due(watched, plan, durations)
        code = watched.finish()
    leftovers = wait_for_leftovers(marker)
    stderr = err_path.read_text()
    mixed_now = set_problems(stage, run)
    false_claim = claim_problems(stage, run, before, stderr)
    left_in_tmp = sorted(p.name for p in tmpdir.iterdir())
    lines = [line for line in stderr.splitlines()
             if line.strip() and not line.startswith((f"{kind_of(stage)}:", "cpmp: waiting"))]
    noisy = "Traceback" in stderr or "leaked" in stderr or (code != 0 and len(lines) > 1)
    rerun_code, rerun_times = run_measured(args, trial_env, work / "rerun-stderr")
    if rerun_code == 0:  # the moments of later trials follow the machine's load, not the start's
        durations.note(stage, rerun_times)
    left_in_tmp += sorted(p.name for p in tmpdir.iterdir() if p.name not in left_in_tmp)
    temps = temp_files(stage_folder(stage, run)) + [f"$TMPDIR/{name}" for name in left_in_tmp]
    rerun_err = (work / "rerun-stderr").read_text() if rerun_code != 0 else ""
    return {
        "trial": number, "stage": stage, "signal": plan["signal"], "to": plan["to"],
        "aimed": int(plan["aimed"]), "phase": phase, "effective": int(phase == "stage"), "moment_s": round(moment, 3),
        "exit_code": code, "rerun_exit_code": rerun_code,
        "leftover_processes": len(leftovers),
        "leftover_temp_files": len(temps),
        "mixed_after_interrupt": int(bool(mixed_now)),
        "mixed_after_rerun": int(bool(set_problems(stage, run))),
        "false_claims": int(bool(false_claim)),
        "noisy": int(noisy),
        "bad_exit": 0,
        "detail": "; ".join(mixed_now + false_claim + temps[:5]
                            + ([stderr.strip()[-300:] or "(nothing on stderr)"] if noisy or code not in (0, 130, 143)
                               or (phase == "stage" and code not in ALLOWED_EXITS["stage"][plan["signal"]]) else [])
                            + ([f"rerun: {rerun_err.strip()[-300:]}"] if rerun_err else [])),
    }


def wait_for_leftovers(marker: str) -> list[int]:
    """The trial's processes still alive 5 s after the stage exited; killed, so no orphan spoils the next trial."""
    deadline = time.monotonic() + 5.0
    while marked_pids(marker) and time.monotonic() < deadline:
        time.sleep(0.1)
    leftovers = marked_pids(marker)
    for pid in leftovers:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return leftovers


def judge(row: dict) -> dict:
    """``bad_exit``: the stage exited otherwise than its phase allows (``ALLOWED_EXITS``), was noisy, or its rerun failed."""
    allowed = ALLOWED_EXITS[row["phase"]][row["signal"]]
    bad = row["exit_code"] not in allowed or row["rerun_exit_code"] != 0 or row["noisy"]
    return {**row, "bad_exit": int(bool(bad))}


# --------------------------------------------------------------------------- outputs


def write_outputs(rows: list[dict], summary: dict, out: Path, name: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / f"{name}.csv", rows)
    write_json(out / f"{name}.json", {"summary": summary, "trials": rows})
    phases = Counter(r["phase"] for r in rows)
    lines = [
        f"# Soak: {summary['effective']} stages interrupted while running, {summary['trials']} trials, each rerun"
        f" ({summary['code']})", "",
        f"Phone scene (explore budget {summary['budget']}, growth to the budget), cupboard for explore with 2 workers "
        f"(budget {MODES_BUDGET}); {summary['seconds']:.0f} s in all, schedule seed {summary['seed']}; stopped: "
        f"{summary['stopped_by']}. Phase the signal found: "
        + ", ".join(f"{p} {phases[p]}" for p in PHASES) + ".", "",
        "Stage working seconds (shortest of the last three runs, at the end): "
        + ", ".join(f"{s} {d['work_s']}" for s, d in summary["stage_seconds"].items()) + ".", "",
        "| count | total | goal |", "|---|---|---|",
        *[f"| {key.replace('_', ' ')} | {summary['totals'][key]} | 0 |" for key in COUNTS], "",
        "| stage | signal | trials | effective | start-up | after / exited | exit codes, effective | exit codes, others |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (stage, sig), group in sorted(_groups(rows).items()):
        hit = [r for r in group if r["effective"]]
        early = sum(r["phase"] == "start-up" for r in group)
        lines.append(f"| {stage} | {sig} | {len(group)} | {len(hit)} | {early} | {len(group) - len(hit) - early} | "
                     f"{_codes(hit)} | {_codes([r for r in group if not r['effective']])} |")
    failures = [r for r in rows if any(r[k] for k in COUNTS)]
    if failures:
        lines += ["", "Trials with a non-zero count:", ""]
        lines += [f"- {r['trial']}: {r['stage']} {r['signal']} ({r['phase']}) at {r['moment_s']} s, exit {r['exit_code']}: "
                  f"{r['detail'][:300]}" for r in failures[:40]]
    write_text(out / f"{name}.md", "\n".join(lines) + "\n")
    _plot(rows, out / f"{name}.png", summary)


def _codes(rows: list[dict]) -> str:
    return ", ".join(f"{c}: {n}" for c, n in sorted(Counter(r["exit_code"] for r in rows).items())) or "-"


def _groups(rows: list[dict]) -> dict:
    groups: dict = {}
    for row in rows:
        groups.setdefault((row["stage"], row["signal"]), []).append(row)
    return groups


def _plot(rows: list[dict], target: Path, summary: dict) -> None:
    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.5))
    left.bar([k.replace("_", "\n") for k in COUNTS], [summary["totals"][k] for k in COUNTS], color="tab:red")
    left.set_title(f"left behind in {summary['trials']} trials (goal: 0)")
    left.set_ylabel("trials / files / processes")
    left.set_ylim(0, max(1, *[summary["totals"][k] for k in COUNTS]) * 1.2)
    for stage_index, stage in enumerate(STAGES):
        for signal_index, (sig, _) in enumerate(SIGNALS):
            picked = [r for r in rows if r["stage"] == stage and r["signal"] == sig]
            hit = sum(r["effective"] for r in picked)
            x = stage_index + 0.27 * (signal_index - 1)
            right.bar(x, hit, width=0.25, color=f"C{signal_index}", label=sig if stage_index == 0 else None)
            right.bar(x, len(picked) - hit, width=0.25, bottom=hit, color=f"C{signal_index}", alpha=0.3)
    right.set_xticks(range(len(STAGES)), STAGES)
    right.set_title("trials per stage and signal (solid: the stage was running; pale: before or after it)")
    right.legend()
    fig.suptitle(f"cpmp soak ({summary['code']}): {summary['effective']} effective trials")
    fig.tight_layout()
    save_figure(fig, target, dpi=110)


# --------------------------------------------------------------------------- main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--effective", type=int, default=200, help="stop after this many trials that hit a running stage")
    parser.add_argument("--quick", action="store_true", help="--effective 24 (a few minutes)")
    parser.add_argument("--max-trials", type=int, default=1000, help="stop after this many trials in all")
    parser.add_argument("--budget", type=int, default=5000, help="explore's --budget on the phone (states, grown to the end)")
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
    wanted = 24 if args.quick else args.effective
    env = {**os.environ, "PYTHONPATH": str(args.code.resolve())}  # the checks read with this checkout's readers
    rng = random.Random(args.seed)
    started = time.perf_counter()
    rows, stopped_by, durations = [], "effective trials", Durations()
    with tempfile.TemporaryDirectory(prefix="cpmp-soak-") as tmp:
        base = Path(tmp) / "base"
        base_run(base, env, args.budget, durations)
        print("stage seconds:", json.dumps(durations.summary()), flush=True)
        while sum(r["effective"] for r in rows) < wanted:
            if len(rows) >= args.max_trials:
                stopped_by = f"--max-trials {args.max_trials}"
                break
            if args.minutes is not None and time.perf_counter() - started > 60 * args.minutes:
                stopped_by = f"--minutes {args.minutes:g}"
                break
            row = judge(trial(len(rows), base, Path(tmp) / "work", env, durations, args.budget, rng))
            rows.append(row)
            flags = [k for k in COUNTS if row[k]]
            print(f"{row['trial']:4d} {row['stage']:9s} {row['signal']:7s} {row['phase']:8s} {row['moment_s']:6.2f}s "
                  f"exit {row['exit_code']:4d}" + (f"  {' '.join(flags)}: {row['detail'][:200]}" if flags else ""),
                  flush=True)
    summary = {
        "trials": len(rows), "effective": sum(r["effective"] for r in rows), "effective_wanted": wanted,
        "stopped_by": stopped_by, "budget": args.budget, "seed": args.seed,
        "code": "this checkout" if args.code.resolve() == ROOT else f"code of {args.code}",
        "seconds": time.perf_counter() - started, "stage_seconds": durations.summary(),
        "totals": {key: sum(r[key] for r in rows) for key in COUNTS},
    }
    write_outputs(rows, summary, args.out, args.name)
    print(json.dumps(summary["totals"]))


if __name__ == "__main__":
    main()
