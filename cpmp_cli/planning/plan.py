"""The ``plan`` stage: solve domain.pddl + problem.pddl and write plan.txt.

Phases, all inside one ``--time-limit`` (a phase past it stops with exit 5):

1. read the task for validation: cpmp's own grounded files with
   cpmp_cli/pddl/reader.py (milliseconds), any other PDDL with Fast Downward's
   translator (cpmp_cli/pddl/sas.py); ``--validator up`` uses unified-planning's
   validator instead, in a child process. Bad PDDL fails here, before any
   planner time is spent; unified-planning is never imported by this process.
2. run the chosen planner in a temporary folder, on a leash
   (cpmp_cli/planning/leash.py: it dies with cpmp, even on SIGKILL, and takes its
   process group and the folder with it);
3. read its plan (plain IPC, FD's ``sas_plan``, or timestamped
   ``0.000: (a b) [1.000]`` lines), replay it on the task, and only then write
   ``plan.txt`` atomically in the plain IPC format with a provenance line::

    (pick-key)
    (go-r1-r2)
    ; cost = 2 (unit cost)
    ; cpmp: planned for domain.pddl sha256=... problem.pddl sha256=...

Planners are looked up in :data:`PLANNERS` (the CLI's ``--planner`` choices),
plus ``up:NAME`` for any installed unified-planning OneshotPlanner engine.
docs/planners.md describes them, the validators and the recipes.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import json
import logging
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterator

from cpmp_cli.artifacts.files import work_folder, write_text_atomic
from cpmp_cli.artifacts.plan_file import PLAN_FILE_NAME, format_plan, parse_plan_text, provenance_line
from cpmp_cli.errors import CpmpError, InputError, LimitReachedError, ToolFailedError, UnsolvableError
from cpmp_cli.planning import DEFAULT_DEPTH, VALIDATORS

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class PlanResult:
    """What ``run_plan`` produced: the validated steps and how long the planner ran."""

    steps: tuple[str, ...]  # e.g. ("go a b", "press"), lowercase, single-spaced, no parentheses
    planner: str  # a key of PLANNERS, or up:NAME
    seconds: float  # wall time of the planner subprocess
    validator: str = "cpmp"  # which reader validated the plan: cpmp, fd or up
    optimal: bool = False  # planned with an optimal configuration (--optimal)


@dataclass(frozen=True)
class PlanJob:
    """Everything a planner runner needs; ``workdir`` is a fresh temporary directory."""

    domain: Path  # absolute
    problem: Path  # absolute
    workdir: Path
    time_limit: float  # seconds of wall time left for the planner
    command: str | None = None  # template for the external planner
    fd_alias: str = "lama-first"
    partition: Path | None = None  # the factored planner's partition.json (None: computed)
    depth: int | None = None  # the factored planner's depth bound (None: its default)
    optimal: bool = False  # an optimal configuration (fd: seq-opt-lmcut; up: an optimal engine)
    engine: str | None = None  # up:NAME's NAME
    plan_file: str | None = None  # external: the file the planner writes, if not {plan}
    limit_shown: float | None = None  # the whole --time-limit, for messages (None: time_limit)
    abort: Callable[[], bool] | None = None  # polled while the planner runs: True stops it (_Aborted)

    @property
    def limit_text(self) -> str:
        return f"{self.limit_shown if self.limit_shown is not None else self.time_limit:g} s (--time-limit)"


# A runner solves the job and returns the plan file it left inside job.workdir.
Runner = Callable[[PlanJob], Path]


# --------------------------------------------------------------------------- the time limit


class _DeadlineReached(BaseException):
    """Raised by SIGALRM inside an in-process phase (BaseException: no ``except Exception`` swallows it)."""


@dataclass
class Clock:
    """One wall-clock budget for every phase of ``plan``: reading, planning, validating."""

    limit: float  # seconds
    start: float = 0.0

    def __post_init__(self) -> None:
        self.start = self.start or time.monotonic()

    @property
    def shown(self) -> str:
        return f"{self.limit:g} s (--time-limit)"

    def remaining(self, what: str) -> float:
        """Seconds left; LimitReachedError naming ``what`` if none are."""
        left = self.start + self.limit - time.monotonic()
        if left <= 0:
            raise LimitReachedError(f"{what} did not finish within {self.shown}")
        return left

    @contextmanager
    def phase(self, what: str) -> Iterator[None]:
        """Run in-process work that stops at the deadline (SIGALRM), with LimitReachedError naming it."""
        left = self.remaining(what)
        if threading.current_thread() is not threading.main_thread():
            yield  # signals reach the main thread only: check afterwards
            self.remaining(what)
            return

        def expire(signum, frame):
            raise _DeadlineReached

        previous = signal.signal(signal.SIGALRM, expire)
        signal.setitimer(signal.ITIMER_REAL, left)
        try:
            yield
        except _DeadlineReached:
            raise LimitReachedError(f"{what} did not finish within {self.shown}") from None
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)


def process_start() -> float | None:
    """When this process started, as a time.monotonic() value (Linux /proc), or None.

    The CLI starts --time-limit's clock there, so Python's and the CLI's own
    start-up count against the limit too.
    """
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        started_after_boot = int(fields[19]) / os.sysconf("SC_CLK_TCK")
        return time.monotonic() - (time.clock_gettime(time.CLOCK_BOOTTIME) - started_after_boot)
    except (OSError, ValueError, IndexError, AttributeError):
        return None


# --------------------------------------------------------------------------- validation

FailureOf = Callable[[tuple[str, ...]], "str | None"]  # why a plan fails, or None


def is_grounded_dialect(domain: Path) -> bool:
    """True for the grounded dialect cpmp writes (cpmp_cli/pddl/reader.py reads it): no types, no
    variables outside ``(:predicates ...)``. Anything else is read by Fast Downward's translator."""
    text = "\n".join(line.split(";", 1)[0] for line in _read_text(domain).lower().splitlines())
    if ":types" in text:
        return False
    start = text.find("(:predicates")
    if start >= 0:
        depth, end = 0, start
        for end in range(start, len(text)):
            depth += {"(": 1, ")": -1}.get(text[end], 0)
            if depth == 0:
                break
        text = text[:start] + text[end + 1:]
    return "?" not in text


def _read_text(path: Path) -> str:
    return Path(path).read_text(encoding="utf-8", errors="replace")


def _validator(domain: Path, problem: Path, choice: str = "auto", clock: Clock | None = None) -> FailureOf:
    """Read the task now (bad PDDL raises InputError naming the file) and return its plan checker.

    ``auto``: cpmp's own reader and simulator for cpmp's grounded dialect,
    Fast Downward's translator for any other PDDL; ``cpmp``, ``fd`` and ``up``
    force one (``up``: unified-planning's validator, in a child process).
    """
    clock = clock or Clock(300.0)
    domain, problem = Path(domain).absolute(), Path(problem).absolute()
    for path in (domain, problem):
        if not path.is_file():
            raise InputError(path, "no such file (expected a PDDL file)")
    _check_domain_names(domain, problem)
    if choice == "auto":
        choice = "cpmp" if is_grounded_dialect(domain) else "fd"
    if choice == "cpmp":
        return _cpmp_validator(domain, problem, clock)
    if choice == "fd":
        return _fd_validator(domain, problem, clock)
    if choice == "up":
        checker = functools.partial(_up_failure, domain, problem, clock)
        checker.kind = "up"  # type: ignore[attr-defined]
        return checker
    raise InputError("--validator", f"unknown validator {choice!r}; choose one of {list(VALIDATORS)}")


def _cpmp_validator(domain: Path, problem: Path, clock: Clock) -> FailureOf:
    from cpmp_cli.pddl.reader import read_task

    with clock.phase("reading the PDDL with cpmp's reader"):
        try:
            strips = read_task(domain, problem)
        except InputError as exc:  # the reader names the file and line; say what kind of file was expected
            raise InputError(exc.where, f"cannot read as PDDL (cpmp's grounded dialect): {exc.detail}") from None

    def simulated_failure(steps: tuple[str, ...]) -> str | None:
        with clock.phase("validating the plan"):
            return _strips_failure(strips, steps)

    simulated_failure.kind = "cpmp"  # type: ignore[attr-defined]
    return simulated_failure


def _strips_failure(task, steps: tuple[str, ...]) -> str | None:
    """Replay ``steps`` on a grounded StripsTask (derived predicates evaluated in every state)."""
    from cpmp_cli.pddl.task import _closure, _unmet

    state = frozenset(task.init)
    for number, step in enumerate(steps, start=1):
        action = task.action(step)
        if action is None:
            name, *args = step.split()
            if args and task.action(name) is not None:
                return f"step {number} ({step}): action {name!r} takes 0 arguments, the plan gives {len(args)}"
            return f"step {number} ({step}): the domain has no action {step!r}"
        unmet = _unmet(_closure(task, state), action.pre, action.pre_neg)
        if unmet:
            return f"step {number} ({step}) is not applicable: preconditions [{', '.join(unmet)}] do not hold"
        state = (state - set(action.delete)) | set(action.add)
    unmet = _unmet(_closure(task, state), task.goal, task.goal_neg)
    if unmet:
        return f"after all {len(steps)} steps the goal does not hold (unmet: {', '.join(unmet)})"
    return None


def _fd_validator(domain: Path, problem: Path, clock: Clock) -> FailureOf:
    """Ground with FD's translator (a leashed child, within the clock) and replay on its SAS task."""
    from cpmp_cli.pddl.sas import TRANSLATE_OPTIONS, read_sas, replay_failure

    label = "Fast Downward's translator (validation)"
    with work_folder("plan") as tmp:
        sas = Path(tmp) / "output.sas"
        argv = [sys.executable, str(_fd_driver()), "--sas-file", str(sas), "--translate",
                str(domain), str(problem), "--translate-options", *TRANSLATE_OPTIONS]
        finished = _run_limited(argv, Path(tmp), clock.remaining(label), label, clock.limit)
        if finished.returncode == _FD_TRANSLATE_UNSOLVABLE:
            unsolvable = "Fast Downward's translator proved the task unsolvable"
            return lambda steps: unsolvable
        if finished.returncode != 0 or not sas.is_file():
            raise InputError(f"{domain} + {problem}", f"Fast Downward's translator cannot read them as PDDL"
                             f" (exit code {finished.returncode}): {_translator_complaint(finished)}")
        with clock.phase("reading the translator's SAS task"):
            task = read_sas(sas)

    def replayed_failure(steps: tuple[str, ...]) -> str | None:
        with clock.phase("validating the plan"):
            return replay_failure(task, steps)

    replayed_failure.kind = "fd"  # type: ignore[attr-defined]
    return replayed_failure


def _translator_complaint(finished: "_Finished") -> str:
    """What FD's translator said was wrong ("Error: Could not parse domain file: ...; Reason: Missing ')'").

    Its driver's last line is a timing ("INFO Planner time: 0.12s"), which tells the user nothing:
    the complaint is what is left once the driver's and the parser's progress lines are dropped.
    """
    lines = [line.strip() for line in (finished.stdout + "\n" + finished.stderr).splitlines()]
    said = [line for line in lines if line and not line.startswith(_TRANSLATOR_CHATTER)]
    return "; ".join(said[-3:]) if said else finished.last_line()


_TRANSLATOR_CHATTER = ("INFO", "->", "Parsing", "translate exit code", "Driver aborting", "Normalizing", "Instantiating")


def _up_failure(domain: Path, problem: Path, clock: Clock, steps: tuple[str, ...]) -> str | None:
    """unified-planning's sequential plan validator, in a leashed child process within the clock."""
    label = "unified-planning's validator"
    with work_folder("plan") as tmp:
        plan, status = Path(tmp) / "plan.txt", Path(tmp) / "status.json"
        plan.write_text(format_plan(steps), encoding="utf-8")
        argv = [sys.executable, "-m", "cpmp_cli.planning.up_run", "validate", str(domain), str(problem), str(plan), str(status)]
        finished = _run_limited(argv, Path(tmp), clock.remaining(label), label, clock.limit)
        record = _status_record(status, finished, label)
    if record["status"] == "input":
        raise InputError(record.get("where", str(domain)), record.get("message", ""))
    if record["status"] == "valid":
        return None
    if record["status"] == "invalid":
        return record["message"]
    raise ToolFailedError(f"{label} failed: {record.get('message', finished.last_line())}")


def _status_record(status: Path, finished: "_Finished", label: str) -> dict:
    """The JSON status a cpmp child wrote; ToolFailedError if it wrote none (it crashed)."""
    try:
        return json.loads(status.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        _check_exit(finished, label)
        raise ToolFailedError(f"{label} exited with code 0 but wrote no status: {finished.last_line()}") from None


def validate_plan(domain: Path, problem: Path, steps: tuple[str, ...], validator: str = "auto") -> None:
    """Raise ToolFailedError naming the first failing step unless ``steps`` solve the task.

    Bad PDDL raises InputError naming the file.
    """
    failure = _validator(Path(domain), Path(problem), validator)(tuple(steps))
    if failure is not None:
        raise ToolFailedError(f"the plan does not solve {problem}: {failure}")


# --------------------------------------------------------------------------- subprocesses

LEASH = Path(__file__).with_name("leash.py")
_LEASH_STOP_SECONDS = 5.0  # how long a stopped leash may take to kill its planner before it is killed itself


@dataclass(frozen=True)
class _Finished:
    returncode: int
    stdout: str
    stderr: str

    def last_line(self) -> str:
        """Last non-empty line of stderr, else of stdout: the tool's own error message."""
        for text in (self.stderr, self.stdout):
            lines = [line.strip() for line in text.splitlines() if line.strip()]
            if lines:
                return lines[-1]
        return "(no output)"


class _Aborted(Exception):
    """The planner was stopped because ``abort()`` said so (reading the task failed meanwhile)."""


def _run_limited(argv: list[str], cwd: Path, time_limit: float, label: str,
                 limit_shown: float | None = None, abort: Callable[[], bool] | None = None) -> _Finished:
    """Run ``argv`` on a leash (cpmp_cli/planning/leash.py); past ``time_limit`` s stop it and its whole group.

    The leash ties the planner to this process: if cpmp dies, even by SIGKILL,
    the planner's process group is killed and ``cwd`` removed. Output goes to
    files, not pipes: a grandchild holding a pipe open could otherwise block
    us after the planner itself has exited. ``limit_shown`` is the limit the
    message names (the whole --time-limit, when ``time_limit`` is what is left of it);
    ``abort``, polled while waiting, stops the planner early (raises _Aborted).
    """
    _check_program(argv[0], label)
    out_path, err_path = cwd / ".cpmp-stdout", cwd / ".cpmp-stderr"
    leash = [sys.executable, "-S", str(LEASH), str(os.getpid()), str(cwd), "--", *argv]
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        try:
            proc = subprocess.Popen(
                leash, cwd=cwd, stdin=subprocess.DEVNULL, stdout=out, stderr=err, start_new_session=True,
            )
        except OSError as exc:
            raise ToolFailedError(f"{label}: cannot start {sys.executable!r}: {exc.strerror or exc}") from None
        finished = False
        try:
            finished = _wait_unreaped(proc.pid, time_limit, abort)
        finally:
            _stop_leash(proc, finished)
    if finished is None:
        raise _Aborted(label)
    if not finished:
        shown = limit_shown if limit_shown is not None else time_limit
        raise LimitReachedError(f"{label} did not finish within {shown:g} s (--time-limit)")
    read = lambda p: p.read_text(encoding="utf-8", errors="replace")  # noqa: E731
    return _Finished(proc.returncode, read(out_path), read(err_path))


def _check_program(program: str, label: str) -> None:
    """A missing program is the user's template's fault: say so before starting anything."""
    found = shutil.which(program) if os.sep not in program else (program if os.access(program, os.X_OK) else None)
    if found is None:
        raise ToolFailedError(f"{label}: cannot run {program!r}: no such executable program")


def _stop_leash(proc: subprocess.Popen, finished: bool) -> None:
    """Reap a leash that exited; ask a running one (SIGTERM) to kill its planner's group, then reap it."""
    if not finished:
        try:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=_LEASH_STOP_SECONDS)
        except subprocess.TimeoutExpired:
            proc.kill()  # its planner dies too: its parent-death signal is SIGKILL
    proc.wait()


def _wait_unreaped(pid: int, time_limit: float, abort: Callable[[], bool] | None = None) -> bool | None:
    """Wait until ``pid`` exits without reaping it (WNOWAIT); False on timeout, None if ``abort()``."""
    deadline = time.monotonic() + time_limit
    delay = 0.001
    while os.waitid(os.P_PID, pid, os.WEXITED | os.WNOWAIT | os.WNOHANG) is None:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        if abort is not None and abort():
            return None
        time.sleep(min(delay, remaining))
        delay = min(delay * 2, 0.02)
    return True


def _check_exit(finished: _Finished, label: str) -> None:
    if finished.returncode < 0:
        name = signal.Signals(-finished.returncode).name
        raise ToolFailedError(f"{label} was killed by {name}: {finished.last_line()}")
    if finished.returncode != 0:
        raise ToolFailedError(
            f"{label} exited with code {finished.returncode}: {finished.last_line()}"
        )


# --------------------------------------------------------------------------- Fast Downward

# Exit codes from up_fast_downward/downward/driver/returncodes.py (FD 26.6).
# 1-3 mean a plan was found before a limit hit: the plan is used.
_FD_PLAN_FOUND = {0, 1, 2, 3}
_FD_TRANSLATE_UNSOLVABLE = 10
_FD_UNSOLVABLE = {10: "translate-unsolvable", 11: "search-unsolvable"}
_FD_LIMITS = {
    12: "search-unsolved-incomplete",
    13: "search-unsolvable-within-bound",
    20: "translate-out-of-memory",
    21: "translate-out-of-time",
    22: "search-out-of-memory",
    23: "search-out-of-time",
    24: "search-out-of-memory-and-time",
}
_FD_SEARCH_UNSUPPORTED = 34
FD_OPTIMAL_ALIAS = "seq-opt-lmcut"  # A* with LM-cut: optimal on unit-cost STRIPS, no axioms


@functools.lru_cache(maxsize=1)
def _fd_driver() -> Path:
    """Fast Downward's driver script inside the up-fast-downward package.

    Found with ``find_spec``, which does not run the package: its
    ``__init__`` imports unified-planning (3-4 s on this machine).
    """
    spec = importlib.util.find_spec("up_fast_downward")
    folders = list(spec.submodule_search_locations or []) if spec is not None else []
    driver = Path(folders[0]) / "downward" / "fast-downward.py" if folders else None
    if driver is None or not driver.is_file():
        raise ToolFailedError(
            f"Fast Downward's driver is missing ({driver or 'no up_fast_downward package'}); reinstall up-fast-downward"
        )
    return driver


@functools.lru_cache(maxsize=1)
def fd_aliases() -> tuple[str, ...]:
    """The aliases Fast Downward's driver knows (``--show-aliases``)."""
    done = subprocess.run([sys.executable, str(_fd_driver()), "--show-aliases"], capture_output=True, text=True, timeout=60)
    return tuple(sorted(line.strip() for line in done.stdout.splitlines() if line.strip()))


@dataclass(frozen=True)
class FastDownwardRun(_Finished):
    """One run of Fast Downward's driver: its exit code, its output, and the plan it left (None: none)."""

    plan: Path | None = None


def fast_downward_command(domain: Path, problem: Path, plan: Path | str, alias: str | None = "lama-first",
                          time_limit: float | None = None, options: tuple[str, ...] = ()) -> list[str]:
    """The command line of Fast Downward's driver as ``cpmp plan`` runs it (public: bench/ times it alone).

    ``alias`` None leaves the search to ``options`` (e.g. ``("--search", "astar(lmcut())")``);
    ``options`` come after the two files (translator or search options). ``time_limit`` becomes
    FD's own CPU-time limit, whole seconds rounded up: portfolio aliases refuse to run without one.
    """
    argv = [sys.executable, str(_fd_driver())]
    if alias is not None:
        argv += ["--alias", alias]
    if time_limit is not None:
        argv += ["--overall-time-limit", f"{max(1, math.ceil(time_limit))}s"]
    return [*argv, "--plan-file", str(plan), str(domain), str(problem), *options]


def call_fast_downward(domain: Path, problem: Path, workdir: Path, alias: str | None = "lama-first",
                       time_limit: float = 300.0, options: tuple[str, ...] = (), label: str = "Fast Downward",
                       limit_shown: float | None = None, abort: Callable[[], bool] | None = None) -> FastDownwardRun:
    """Run Fast Downward's driver once in ``workdir`` as ``cpmp plan`` does, without judging its exit code.

    The driver runs on a leash (:func:`run_on_leash`) under ``time_limit`` wall seconds
    (LimitReachedError past it) and with FD's own CPU limit (:func:`fast_downward_command`).
    The plan is ``workdir/sas_plan``, or for anytime aliases the last ``sas_plan.N``.
    Public for bench/, which reads FD's exit codes and log itself; :func:`run_fast_downward`
    is the planner of ``cpmp plan`` built on it.
    """
    plan = workdir / "sas_plan"
    argv = fast_downward_command(domain, problem, plan, alias, time_limit, options)
    finished = _run_limited(argv, workdir, time_limit, label, limit_shown, abort)
    return FastDownwardRun(finished.returncode, finished.stdout, finished.stderr, _fd_plan_found(plan))


def run_on_leash(argv: list[str], workdir: Path, time_limit: float, label: str) -> _Finished:
    """Run any planner command in ``workdir`` as ``cpmp plan`` runs its planners (public: bench/ times them).

    On a leash (cpmp_cli/planning/leash.py: killed with this process, its group and ``workdir``
    with it), stopped past ``time_limit`` wall seconds (LimitReachedError naming ``label``).
    Returns ``returncode``, ``stdout``, ``stderr`` and ``last_line()``.
    """
    return _run_limited(argv, workdir, time_limit, label)


def run_fast_downward(job: PlanJob) -> Path:
    """Solve with Fast Downward's driver script; returns the plan file in job.workdir."""
    label = "Fast Downward"
    alias = FD_OPTIMAL_ALIAS if job.optimal else job.fd_alias
    finished = call_fast_downward(job.domain, job.problem, job.workdir, alias, job.time_limit, label=label,
                                  limit_shown=job.limit_shown, abort=job.abort)
    code = finished.returncode
    if code in _FD_UNSOLVABLE:
        raise UnsolvableError(
            f"{job.problem}: Fast Downward proved the task unsolvable"
            f" (exit code {code}, {_FD_UNSOLVABLE[code]})"
        )
    if code in _FD_LIMITS:
        raise LimitReachedError(_fd_limit_message(job, code))
    if code in (-signal.SIGXCPU, 256 - signal.SIGXCPU):  # a component killed by FD's own CPU limit, as the driver reports it
        raise LimitReachedError(f"Fast Downward found no plan for {job.problem} within {job.limit_text}"
                                f" (its CPU-time limit, {math.ceil(job.time_limit)} s, killed it with SIGXCPU)")
    if code == _FD_SEARCH_UNSUPPORTED:
        raise InputError("--optimal" if job.optimal else "--fd-alias", _fd_unsupported_message(alias, job, finished))
    if code not in _FD_PLAN_FOUND:
        _check_exit(finished, label)
    if finished.plan is None:
        raise ToolFailedError(
            f"Fast Downward exited with code {finished.returncode} but wrote no plan:"
            f" {finished.last_line()}"
        )
    return finished.plan


def _fd_unsupported_message(alias: str, job: PlanJob, finished: _Finished) -> str:
    """FD's reason (its search says "This configuration does not support axioms!" before its last line)."""
    lines = [line.strip() for line in (finished.stdout + "\n" + finished.stderr).splitlines()]
    reason = next((line for line in lines if "not support" in line.lower()), finished.last_line())
    hint = ""
    if "axiom" in reason.lower():
        hint = (" (FD makes axioms of :derived predicates and of quantified or disjunctive conditions;"
                " cpmp's STRIPS flavour has none: merge with --flavour strips)")
    return f"Fast Downward's {alias!r} cannot solve {job.domain}: {reason}{hint}"


def _fd_limit_message(job: PlanJob, code: int) -> str:
    meaning = _FD_LIMITS[code]
    hint = f" within {job.limit_text}" if "time" in meaning else ""
    if code == 12:
        hint = f"; alias {job.fd_alias!r} is incomplete, try another --fd-alias"
    return f"Fast Downward found no plan for {job.problem}{hint} (exit code {code}, {meaning})"


def _fd_plan_found(plan: Path) -> Path | None:
    """The plan FD wrote: ``plan``, or for anytime aliases the last (best) ``plan.N``; None if neither."""
    if plan.is_file():
        return plan
    numbered = [p for p in plan.parent.glob(plan.name + ".*") if p.suffix[1:].isdigit()]
    if numbered:
        return max(numbered, key=lambda p: int(p.suffix[1:]))
    return None


# --------------------------------------------------------------------------- external planners

PLACEHOLDERS = ("{domain}", "{problem}", "{plan}")


def external_argv(command: str, domain: Path, problem: Path, plan: Path, plan_named: bool = False) -> list[str]:
    """Split the template like a shell would (no shell runs) and fill in absolute paths.

    Placeholders are filled per word after splitting, so paths with spaces stay
    one argument. ``{plan}`` is required unless the plan file is named
    otherwise (``plan_named``: ``--plan-file``).
    """
    try:
        words = shlex.split(command)
    except ValueError as exc:
        raise InputError("--command", f"cannot split the command template: {exc}") from None
    if not words:
        raise InputError("--command", "the command template is empty")
    if not plan_named and not any("{plan}" in word for word in words):
        raise InputError("--command", "the template must contain {plan}, where the planner writes its plan"
                         " (or name the file it writes with --plan-file)")
    values = {"{domain}": domain, "{problem}": problem, "{plan}": plan}
    for key, value in values.items():
        words = [word.replace(key, str(value.absolute())) for word in words]
    return words


def _external_plan_path(job: PlanJob, domain: Path, problem: Path) -> Path:
    """Where the external planner leaves its plan: ``{plan}``, or ``--plan-file`` inside its folder."""
    if job.plan_file is None:
        return job.workdir / "plan.out"
    name = job.plan_file.replace("{problem}", problem.name).replace("{domain}", domain.name)
    path = (job.workdir / name).resolve()
    if job.workdir.resolve() not in path.parents:
        raise InputError("--plan-file", f"{job.plan_file!r} is outside the planner's working folder;"
                         " expected a name relative to it, such as '{problem}.soln' or 'sas_plan'")
    return path


def run_external(job: PlanJob) -> Path:
    """Run the user's planner command template in the temporary folder, on copies of the two files.

    The copies live in that folder, so a planner that writes beside its input
    (pyperplan's ``problem.pddl.soln``) leaves nothing in the artifact folder.
    """
    if not job.command:
        raise InputError(
            "--command", "the external planner needs a command template with " + " ".join(PLACEHOLDERS)
        )
    domain, problem = job.workdir / "domain.pddl", job.workdir / "problem.pddl"
    plan = _external_plan_path(job, domain, problem)
    argv = external_argv(job.command, domain, problem, job.workdir / "plan.out", job.plan_file is not None)
    shutil.copyfile(job.domain, domain)
    shutil.copyfile(job.problem, problem)
    label = f"external planner {Path(argv[0]).name!r}"
    finished = _run_limited(argv, job.workdir, job.time_limit, label, job.limit_shown, job.abort)
    _check_exit(finished, label)
    if not plan.is_file():
        where = "{plan}" if job.plan_file is None else f"--plan-file {job.plan_file!r}"
        raise ToolFailedError(f"{label} exited with code 0 but wrote no plan at {where}")
    return plan


# --------------------------------------------------------------------------- the factored planner

def run_factored(job: PlanJob) -> Path:
    """Algorithm 4 (cpmp_cli/planning/factored.py) in a fresh child process, under the same wall-clock limit.

    The child runs only Python (no grandchildren to kill), so the spawned process of
    ``processes`` does, with its deadline and the same abort as the other planners;
    its errors (bad PDDL, unsolvable, the depth bound) come back as themselves.
    """
    from cpmp_cli.planning.factored import solve_files
    from cpmp_cli.processes import WaitStopped, run_in_fresh_process

    label, plan = "the factored planner", job.workdir / "plan.out"
    partition = Path(job.partition).absolute() if job.partition is not None else None
    depth = job.depth if job.depth is not None else DEFAULT_DEPTH
    try:
        run_in_fresh_process(label, job.domain, solve_files, job.domain, job.problem, plan, partition,
                             "min-fill", depth, deadline=time.monotonic() + job.time_limit, abort=job.abort)
    except WaitStopped as stopped:
        if stopped.reason == "abort":
            raise _Aborted(label) from None
        raise LimitReachedError(f"{label} did not finish within {job.limit_text}") from None
    return plan


# --------------------------------------------------------------------------- unified-planning engines

UP_PREFIX = "up:"


def run_unified_planning(job: PlanJob) -> Path:
    """A unified-planning OneshotPlanner engine (``--planner up:NAME``) through UP's own API, in a child."""
    label = f"unified-planning engine {job.engine!r}"
    plan, status = job.workdir / "plan.out", job.workdir / "status.json"
    argv = [sys.executable, "-m", "cpmp_cli.planning.up_run", "solve", str(job.engine), str(job.domain), str(job.problem),
            str(plan), str(status), "--timeout", f"{job.time_limit:.3f}"]
    if job.optimal:
        argv.append("--optimal")
    finished = _run_limited(argv, job.workdir, job.time_limit, label, job.limit_shown, job.abort)
    record = _status_record(status, finished, label)
    kind, message = record.get("status"), record.get("message", "")
    if kind == "solved" and plan.is_file():
        return plan
    if kind == "input":
        raise InputError(record.get("where", str(job.domain)), message)
    if kind == "unknown-engine":
        raise InputError("--planner", message)
    if kind == "not-optimal":
        raise InputError("--optimal", message)
    if kind == "unsolvable":
        raise UnsolvableError(f"{job.problem}: {message}")
    if kind in ("timeout", "memout", "incomplete"):
        raise LimitReachedError(f"{message} (within {job.limit_text})" if kind == "timeout" else message)
    raise ToolFailedError(message or f"{label} failed: {finished.last_line()}")


PLANNERS: dict[str, Runner] = {
    "fd": run_fast_downward,
    "external": run_external,
    "factored": run_factored,
}


# --------------------------------------------------------------------------- the stage


class _Cancelled(BaseException):
    """Raised inside the reader thread by :meth:`_Background.cancel`."""


class _Background:
    """``work()`` in a daemon thread (reading the task while the planner runs); its result or error."""

    def __init__(self, work: Callable[[], object]):
        self._done = threading.Event()
        self._value: object = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(work,), daemon=True, name="cpmp-plan-reader")
        self._thread.start()

    def cancel(self) -> None:
        """Stop the work if it still runs (the stage failed meanwhile): an exception raised in its thread.

        Without this, a reader half-way through a 16000-action domain kept the
        CPU busy after the stage had given up, and delayed the CLI's exit by seconds.
        """
        if self._done.is_set() or self._thread.ident is None:
            return
        ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self._thread.ident), ctypes.py_object(_Cancelled))
        self._done.wait(1.0)

    def _run(self, work: Callable[[], object]) -> None:
        try:
            self._value = work()
        except _Cancelled:
            pass  # nobody waits for it; its traceback would keep the half-read task alive
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            self._error = exc
        finally:
            self._done.set()

    def failed(self) -> bool:
        return self._done.is_set() and self._error is not None

    def raise_failure(self, clock: Clock) -> None:
        """The work's error, if it fails within the time left (a bad PDDL file, say); else nothing."""
        left = clock.start + clock.limit - time.monotonic()
        if self._done.wait(max(0.0, left)) and self._error is not None:
            raise self._error

    def result(self, clock: Clock, what: str):
        if not self._done.wait(max(0.0, clock.start + clock.limit - time.monotonic())):
            raise LimitReachedError(f"{what} did not finish within {clock.shown}")
        if self._error is not None:
            raise self._error
        return self._value



def run_plan(
    domain: Path,
    problem: Path,
    out_dir: Path,
    planner: str = "fd",
    command: str | None = None,
    time_limit: float = 300.0,
    fd_alias: str = "lama-first",
    partition: Path | None = None,
    depth: int | None = None,
    optimal: bool = False,
    validator: str = "auto",
    plan_file: str | None = None,
    started: float | None = None,
) -> PlanResult:
    """Solve the task, validate the plan and write ``out_dir/plan.txt``, all within ``time_limit`` s.

    Raises InputError (bad PDDL or options), UnsolvableError (proven unsolvable),
    LimitReachedError (time or memory limit, in any phase), ToolFailedError (the
    planner crashed or returned a plan that does not validate). plan.txt is
    written only for a validated plan, so a failure leaves any previous plan.txt intact.
    ``started`` (a time.monotonic() value) starts the clock earlier: the CLI passes its process's start.
    """
    runner = _runner(planner)
    if not time_limit > 0 or math.isinf(time_limit):
        raise InputError("--time-limit", f"expected a positive number of seconds, got {time_limit}")
    clock = Clock(time_limit, start=started or 0.0)
    domain, problem = Path(domain).absolute(), Path(problem).absolute()
    if optimal:
        _check_optimal(planner, domain)
    for path in (domain, problem):
        if not path.is_file():
            raise InputError(path, "no such file (expected a PDDL file)")
    # The task is read for validation while the planner runs (a second core; FD
    # reads it too): reading a 16000-action domain costs seconds of its own.
    reading = _Background(lambda: _validator(domain, problem, validator, clock))
    engine = planner[len(UP_PREFIX):] if planner.startswith(UP_PREFIX) else None
    job = PlanJob(domain, problem, Path(), time_limit, command, fd_alias, partition, depth,
                  optimal, engine, plan_file, limit_shown=time_limit, abort=reading.failed)
    label = {"fd": "Fast Downward", "factored": "the factored planner", "external": "the external planner"}.get(
        planner, f"unified-planning engine {engine!r}")
    try:
        try:
            with work_folder("plan") as tmp:
                start = time.perf_counter()
                found = runner(replace(job, workdir=Path(tmp), time_limit=clock.remaining(label)))
                seconds = time.perf_counter() - start
                with clock.phase("reading the planner's plan"):
                    steps = _read_planner_plan(found, planner)
        except (CpmpError, _Aborted):
            reading.raise_failure(clock)  # bad PDDL is a better diagnosis than what the planner made of it
            raise
        failure_of = reading.result(clock, "reading the PDDL for validation")
    finally:
        reading.cancel()  # a no-op once it has finished
    failure = failure_of(steps)
    if failure is not None:
        raise ToolFailedError(f"planner {planner!r} returned a plan that does not solve {problem}: {failure}")
    # The provenance comment goes last: plan.txt's first lines stay the IPC plan planners write.
    write_text_atomic(Path(out_dir) / PLAN_FILE_NAME, format_plan(steps) + provenance_line(domain, problem))
    kind = getattr(failure_of, "kind", validator)
    log.info("planner %s: %d steps in %.2f s, validated by %s", planner, len(steps), seconds, kind)
    return PlanResult(steps, planner, seconds, kind, optimal)


def _check_optimal(planner: str, domain: Path) -> None:
    """--optimal needs a planner with an optimal configuration, and (for FD) a task without axioms."""
    if planner in ("external", "factored"):
        raise InputError("--optimal", f"planner {planner!r} has no optimal configuration cpmp can choose;"
                         " use --planner fd or an optimal up:NAME engine (up:fast-downward-opt, up:symk-opt, ...)")
    if planner == "fd" and re.search(r"\(\s*:derived\b", _read_text(domain), re.IGNORECASE):
        raise InputError("--optimal", f"{domain} has derived predicates (:derived, the ADL flavour):"
                         f" Fast Downward's optimal configurations ({FD_OPTIMAL_ALIAS}) do not support axioms;"
                         " merge with --flavour strips for an optimal plan")


def _check_domain_names(domain: Path, problem: Path) -> None:
    """A problem must name the domain it is given with (planners disagree on what else to do)."""
    declared = re.search(r"\(\s*domain\s+([^\s()]+)\s*\)", _read_text(domain), re.IGNORECASE)
    named = re.search(r"\(\s*:domain\s+([^\s()]+)\s*\)", _read_text(problem), re.IGNORECASE)
    if declared and named and declared[1].lower() != named[1].lower():
        raise InputError(problem, f"(:domain {named[1]}) but {domain} defines domain {declared[1]}")


def _runner(planner: str) -> Runner:
    if planner.startswith(UP_PREFIX) and len(planner) > len(UP_PREFIX):
        return run_unified_planning
    try:
        return PLANNERS[planner]
    except KeyError:
        raise InputError(
            "--planner", f"unknown planner {planner!r}; choose one of {sorted(PLANNERS)} or up:NAME"
        ) from None


def _read_planner_plan(path: Path, planner: str) -> tuple[str, ...]:
    """Parse a planner's output plan; garbage there is the tool's fault, not the user's."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ToolFailedError(f"planner {planner!r} wrote a plan that is not UTF-8 text") from None
    try:
        return parse_plan_text(text, f"plan written by planner {planner!r}")
    except InputError as exc:
        raise ToolFailedError(str(exc)) from None
