"""The ``plan`` stage: solve domain.pddl + problem.pddl and write plan.txt.

Pipeline: parse the task with unified-planning (bad PDDL fails before any
planner time is spent), run the chosen planner as a subprocess in a temporary
directory under a wall-clock limit, parse its plan, validate the plan against
the task, and only then write ``plan.txt`` atomically in the IPC plan format::

    (pick-key)
    (go-r1-r2)
    ; cost = 2 (unit cost)

Planners are looked up in :data:`PLANNERS`; its keys are the CLI's
``--planner`` choices.
"""

from __future__ import annotations

import functools
import importlib.resources
import json
import logging
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from cpmp_cli.artifacts import sha256_file, write_text_atomic
from cpmp_cli.errors import InputError, LimitReachedError, ToolFailedError, UnsolvableError

if TYPE_CHECKING:  # unified-planning takes ~1 s to import; load it only when validating
    from unified_planning.model import Problem

log = logging.getLogger(__name__)

PLAN_FILE_NAME = "plan.txt"

# PDDL's <name>: a letter, then letters, digits, '-' and '_' (compared lowercased).
_NAME = re.compile(r"[a-z][a-z0-9_-]*")
_ACTION_LINE = re.compile(r"\((?P<body>[^();]*)\)\s*(?:;.*)?")
_UNIT_COST_LINE = re.compile(r";\s*cost\s*=\s*(?P<cost>\d+)\s*\(unit cost\)\s*")
_EXPECTED_LINE = "expected '(action arg ...)', a ';' comment or an empty line"


@dataclass(frozen=True)
class PlanResult:
    """What ``run_plan`` produced: the validated steps and how long the planner ran."""

    steps: tuple[str, ...]  # e.g. ("go a b", "press"), lowercase, single-spaced, no parentheses
    planner: str  # a key of PLANNERS
    seconds: float  # wall time of the planner subprocess


@dataclass(frozen=True)
class PlanJob:
    """Everything a planner runner needs; ``workdir`` is a fresh temporary directory."""

    domain: Path  # absolute
    problem: Path  # absolute
    workdir: Path
    time_limit: float  # seconds of wall time
    command: str | None = None  # template for the external planner
    fd_alias: str = "lama-first"
    partition: Path | None = None  # the factored planner's partition.json (None: computed)
    depth: int | None = None  # the factored planner's depth bound (None: its default)


# A runner solves the job and returns the plan file it left inside job.workdir.
Runner = Callable[[PlanJob], Path]


# --------------------------------------------------------------------------- plan files


def parse_plan_text(text: str, source: str) -> tuple[str, ...]:
    """Steps of an IPC / Fast Downward ``sas_plan`` plan; ``source`` names it in errors.

    Accepts ``(act arg ...)`` lines in any case, ``;`` comments (whole-line or
    trailing) and blank lines. A ``; cost = N (unit cost)`` line must agree with
    the number of steps, which catches a truncated file.
    """
    steps: list[str] = []
    unit_cost: tuple[int, int] | None = None  # (line number, cost)
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip().lower()
        if not line:
            continue
        if line.startswith(";"):
            match = _UNIT_COST_LINE.fullmatch(line)
            if match:
                unit_cost = (number, int(match["cost"]))
            continue
        steps.append(_parse_action_line(line, f"{source}, line {number}"))
    if unit_cost is not None and unit_cost[1] != len(steps):
        raise InputError(
            f"{source}, line {unit_cost[0]}",
            f"the cost line says {unit_cost[1]} unit-cost steps but the plan has {len(steps)}"
            " (is the file truncated?)",
        )
    return tuple(steps)


def _parse_action_line(line: str, where: str) -> str:
    match = _ACTION_LINE.fullmatch(line)
    tokens = match["body"].split() if match else []
    if not tokens:
        raise InputError(where, f"{_EXPECTED_LINE}, found {line[:60]!r}")
    for token in tokens:
        if not _NAME.fullmatch(token):
            raise InputError(
                where, f"{token!r} is not a PDDL name (a letter, then letters, digits, '-', '_')"
            )
    return " ".join(tokens)


def read_plan(path: Path) -> tuple[str, ...]:
    """Steps of a plan file such as plan.txt; an empty plan (goal holds initially) is allowed."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such file (expected an IPC plan, as written by `cpmp plan`)")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text (expected an IPC plan)") from None
    return parse_plan_text(text, str(path))


def format_plan(steps: tuple[str, ...]) -> str:
    """IPC plan text, as Fast Downward writes it (unit costs: our domains are plain STRIPS)."""
    lines = [f"({step})" for step in steps]
    lines.append(f"; cost = {len(steps)} (unit cost)")
    return "\n".join(lines) + "\n"


_PROVENANCE = re.compile(r";\s*cpmp: planned for domain\.pddl sha256=(?P<domain>[0-9a-f]{64}) problem\.pddl sha256=(?P<problem>[0-9a-f]{64})")


def provenance_line(domain: Path, problem: Path) -> str:
    """A comment that ties plan.txt to the files it solves (planners ignore comments)."""
    return f"; cpmp: planned for domain.pddl sha256={sha256_file(domain)} problem.pddl sha256={sha256_file(problem)}\n"


def read_provenance(path: Path) -> dict[str, str] | None:
    """The hashes :func:`provenance_line` wrote into a plan file, or None (another tool's plan)."""
    for line in Path(path).read_text(encoding="utf-8", errors="replace").splitlines():
        match = _PROVENANCE.fullmatch(line.strip())
        if match:
            return {"domain.pddl": match["domain"], "problem.pddl": match["problem"]}
    return None


# --------------------------------------------------------------------------- validation


def load_task(domain: Path, problem: Path) -> "Problem":
    """Parse the two PDDL files with unified-planning; InputError names the bad file."""
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None  # UP prints a banner on stdout otherwise
    for path in (domain, problem):
        if not Path(path).is_file():
            raise InputError(path, "no such file (expected a PDDL file)")
    # PDDLReader's errors do not say which file they are in: parse the domain
    # alone first, so an error in the second parse belongs to the problem.
    _parse_pddl(domain, lambda: PDDLReader().parse_problem(str(domain)))
    return _parse_pddl(problem, lambda: PDDLReader().parse_problem(str(domain), str(problem)))


def _parse_pddl(path: Path, parse: Callable[[], "Problem"]) -> "Problem":
    try:
        return parse()
    # PDDLReader raises SyntaxError, pyparsing's ParseException, UP's own
    # exceptions, KeyError...: any of them means this file is not PDDL UP reads.
    except Exception as exc:  # noqa: BLE001
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(path, f"cannot parse as PDDL: {detail}") from None


def plan_failure(task: "Problem", steps: tuple[str, ...]) -> str | None:
    """Why ``steps`` do not solve ``task`` (first failing step or unmet goals), or None."""
    from unified_planning.plans import SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    instances = []
    for number, step in enumerate(steps, start=1):
        instance = _action_instance(task, step)
        if isinstance(instance, str):
            return f"step {number} ({step}): {instance}"
        instances.append(instance)
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(task, SequentialPlan(instances))
    if result.status.name == "VALID":
        return None
    return _describe_invalid(result, instances, steps)


def _action_instance(task: "Problem", step: str):
    """The UP ActionInstance for ``step``, or a string saying why there is none."""
    from unified_planning.exceptions import UPException
    from unified_planning.plans import ActionInstance

    name, *args = step.split()
    if not task.has_action(name):
        return f"the domain has no action {name!r}"
    action = task.action(name)
    if len(args) != len(action.parameters):
        return f"action {name!r} takes {len(action.parameters)} arguments, the plan gives {len(args)}"
    unknown = [arg for arg in args if not task.has_object(arg)]
    if unknown:
        return f"unknown object {unknown[0]!r}"
    try:
        return ActionInstance(action, [task.object(arg) for arg in args])
    except UPException as exc:  # an object of the wrong type
        return str(exc)


def _describe_invalid(result, instances: list, steps: tuple[str, ...]) -> str:
    messages = " ".join(m.message for m in (result.log_messages or []))
    reason = result.reason.name if result.reason is not None else result.status.name
    if reason == "INAPPLICABLE_ACTION":
        number = next(i for i, inst in enumerate(instances, 1) if inst is result.inapplicable_action)
        pre = re.search(r"Preconditions (\[.*\]) of", messages)
        why = f"preconditions {pre[1]} do not hold" if pre else messages
        return f"step {number} ({steps[number - 1]}) is not applicable: {why}"
    if reason == "UNSATISFIED_GOALS":
        goals = re.search(r"Goals (\[.*\]) are not", messages)
        return f"after all {len(steps)} steps the goals {goals[1] if goals else ''} do not hold"
    return f"{reason.lower()}: {messages}"


def validate_plan(domain: Path, problem: Path, steps: tuple[str, ...]) -> None:
    """Raise ToolFailedError naming the first failing step unless ``steps`` solve the task.

    Bad PDDL raises InputError naming the file.
    """
    failure = plan_failure(load_task(Path(domain), Path(problem)), tuple(steps))
    if failure is not None:
        raise ToolFailedError(f"the plan does not solve {problem}: {failure}")


# --------------------------------------------------------------------------- subprocesses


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


def _run_limited(argv: list[str], cwd: Path, time_limit: float, label: str) -> _Finished:
    """Run ``argv`` in its own session; past ``time_limit`` s kill its whole process group.

    Output goes to files, not pipes: a grandchild holding a pipe open could
    otherwise block us after the planner itself has exited.
    """
    out_path, err_path = cwd / ".cpmp-stdout", cwd / ".cpmp-stderr"
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        try:
            proc = subprocess.Popen(
                argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                start_new_session=True,
            )
        except OSError as exc:
            raise ToolFailedError(f"{label}: cannot run {argv[0]!r}: {exc.strerror or exc}") from None
        try:
            finished = _wait_unreaped(proc.pid, time_limit)
        finally:
            # The leader is a zombie now (or still running), so its group id
            # cannot have been reused: this reaches every straggler it left.
            _kill_group(proc.pid)
            proc.wait()
    if not finished:
        raise LimitReachedError(f"{label} did not finish within {time_limit:g} s (--time-limit)")
    read = lambda p: p.read_text(encoding="utf-8", errors="replace")  # noqa: E731
    return _Finished(proc.returncode, read(out_path), read(err_path))


def _wait_unreaped(pid: int, time_limit: float) -> bool:
    """Wait until ``pid`` exits without reaping it (WNOWAIT); False on timeout."""
    deadline = time.monotonic() + time_limit
    delay = 0.001
    while os.waitid(os.P_PID, pid, os.WEXITED | os.WNOWAIT | os.WNOHANG) is None:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        time.sleep(min(delay, remaining))
        delay = min(delay * 2, 0.02)
    return True


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass  # every member has already exited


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


def _fd_driver() -> Path:
    driver = importlib.resources.files("up_fast_downward") / "downward" / "fast-downward.py"
    if not driver.is_file():
        raise ToolFailedError(
            f"Fast Downward's driver is missing ({driver}); reinstall up-fast-downward"
        )
    return Path(str(driver))  # a regular installed package: the resource is a real file


@functools.lru_cache(maxsize=1)
def fd_aliases() -> tuple[str, ...]:
    """The aliases Fast Downward's driver knows (``--show-aliases``)."""
    done = subprocess.run([sys.executable, str(_fd_driver()), "--show-aliases"], capture_output=True, text=True, timeout=60)
    return tuple(sorted(line.strip() for line in done.stdout.splitlines() if line.strip()))


def run_fast_downward(job: PlanJob) -> Path:
    """Solve with Fast Downward's driver script; returns the plan file in job.workdir."""
    label = "Fast Downward"
    plan = job.workdir / "sas_plan"
    argv = [
        sys.executable, str(_fd_driver()), "--alias", job.fd_alias,
        # FD's own (CPU-time) limit: portfolio aliases refuse to run without one.
        "--overall-time-limit", f"{max(1, math.ceil(job.time_limit))}s",
        "--plan-file", str(plan), str(job.domain), str(job.problem),
    ]
    finished = _run_limited(argv, job.workdir, job.time_limit, label)
    code = finished.returncode
    if code in _FD_UNSOLVABLE:
        raise UnsolvableError(
            f"{job.problem}: Fast Downward proved the task unsolvable"
            f" (exit code {code}, {_FD_UNSOLVABLE[code]})"
        )
    if code in _FD_LIMITS:
        raise LimitReachedError(_fd_limit_message(job, code))
    if code not in _FD_PLAN_FOUND:
        _check_exit(finished, label)
    return _fd_plan_file(plan, finished)


def _fd_limit_message(job: PlanJob, code: int) -> str:
    meaning = _FD_LIMITS[code]
    hint = f" within {job.time_limit:g} s (--time-limit)" if "time" in meaning else ""
    if code == 12:
        hint = f"; alias {job.fd_alias!r} is incomplete, try another --fd-alias"
    return f"Fast Downward found no plan for {job.problem}{hint} (exit code {code}, {meaning})"


def _fd_plan_file(plan: Path, finished: _Finished) -> Path:
    """The plan FD wrote: ``plan``, or for anytime aliases the last (best) ``plan.N``."""
    if plan.is_file():
        return plan
    numbered = [p for p in plan.parent.glob(plan.name + ".*") if p.suffix[1:].isdigit()]
    if numbered:
        return max(numbered, key=lambda p: int(p.suffix[1:]))
    raise ToolFailedError(
        f"Fast Downward exited with code {finished.returncode} but wrote no plan:"
        f" {finished.last_line()}"
    )


# --------------------------------------------------------------------------- external planners

PLACEHOLDERS = ("{domain}", "{problem}", "{plan}")


def external_argv(command: str, domain: Path, problem: Path, plan: Path) -> list[str]:
    """Split the template like a shell would (no shell runs) and fill in absolute paths.

    Placeholders are filled per word after splitting, so paths with spaces stay one argument.
    """
    try:
        words = shlex.split(command)
    except ValueError as exc:
        raise InputError("--command", f"cannot split the command template: {exc}") from None
    if not words:
        raise InputError("--command", "the command template is empty")
    if not any("{plan}" in word for word in words):
        raise InputError("--command", "the template must contain {plan}, where the planner writes its plan")
    values = {"{domain}": domain, "{problem}": problem, "{plan}": plan}
    for key, value in values.items():
        words = [word.replace(key, str(value.absolute())) for word in words]
    return words


def run_external(job: PlanJob) -> Path:
    """Run the user's planner command template; it must write its plan at ``{plan}``."""
    if not job.command:
        raise InputError(
            "--command", "the external planner needs a command template with " + " ".join(PLACEHOLDERS)
        )
    plan = job.workdir / "plan.out"
    argv = external_argv(job.command, job.domain, job.problem, plan)
    label = f"external planner {Path(argv[0]).name!r}"
    finished = _run_limited(argv, job.workdir, job.time_limit, label)
    _check_exit(finished, label)
    if not plan.is_file():
        raise ToolFailedError(f"{label} exited with code 0 but wrote no plan at {{plan}}")
    return plan


# --------------------------------------------------------------------------- the factored planner

_FACTORED_OUTCOMES = {"unsolvable": UnsolvableError, "depth": LimitReachedError}


def run_factored(job: PlanJob) -> Path:
    """Algorithm 4 (cpmp_cli/factored.py) in a child process, under the same wall-clock limit."""
    label = "the factored planner"
    plan, status = job.workdir / "plan.out", job.workdir / "status.json"
    argv = [
        sys.executable, "-m", "cpmp_cli.factored", str(job.domain), str(job.problem),
        "--plan", str(plan), "--status", str(status),
    ]
    if job.partition is not None:
        argv += ["--partition", str(Path(job.partition).absolute())]
    if job.depth is not None:
        argv += ["--depth", str(job.depth)]
    finished = _run_limited(argv, job.workdir, job.time_limit, label)
    try:
        record = json.loads(status.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        _check_exit(finished, label)
        raise ToolFailedError(f"{label} exited with code 0 but wrote no status: {finished.last_line()}") from None
    kind = record.get("status")
    if kind == "input":
        raise InputError(record.get("where", str(job.domain)), record.get("detail", record.get("message", "")))
    if kind in _FACTORED_OUTCOMES:
        raise _FACTORED_OUTCOMES[kind](record.get("message", kind))
    if kind != "solved" or not plan.is_file():
        _check_exit(finished, label)
        raise ToolFailedError(f"{label} failed: {record.get('message', finished.last_line())}")
    return plan


PLANNERS: dict[str, Runner] = {
    "fd": run_fast_downward,
    "external": run_external,
    "factored": run_factored,
}


# --------------------------------------------------------------------------- the stage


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
) -> PlanResult:
    """Solve the task, validate the plan and write ``out_dir/plan.txt``.

    Raises InputError (bad PDDL or options), UnsolvableError (proven unsolvable),
    LimitReachedError (time or memory limit), ToolFailedError (the planner
    crashed or returned a plan that does not validate). plan.txt is written only
    for a validated plan, so a failure leaves any previous plan.txt intact.
    """
    runner = _runner(planner)
    if not time_limit > 0 or math.isinf(time_limit):
        raise InputError("--time-limit", f"expected a positive number of seconds, got {time_limit}")
    domain, problem = Path(domain).absolute(), Path(problem).absolute()
    failure_of = _validator(domain, problem)
    job = PlanJob(domain, problem, Path(), time_limit, command, fd_alias, partition, depth)
    with tempfile.TemporaryDirectory(prefix="cpmp-plan-") as tmp:
        start = time.perf_counter()
        plan_file = runner(replace(job, workdir=Path(tmp)))
        seconds = time.perf_counter() - start
        steps = _read_planner_plan(plan_file, planner)
    failure = failure_of(steps)
    if failure is not None:
        raise ToolFailedError(f"planner {planner!r} returned a plan that does not solve {problem}: {failure}")
    # The provenance comment goes last: plan.txt's first lines stay the IPC plan planners write.
    write_text_atomic(Path(out_dir) / PLAN_FILE_NAME, format_plan(steps) + provenance_line(domain, problem))
    log.info("planner %s: %d steps in %.2f s, validated", planner, len(steps), seconds)
    return PlanResult(steps, planner, seconds)


def _check_domain_names(domain: Path, problem: Path) -> None:
    """A problem must name the domain it is given with (planners disagree on what else to do)."""
    read = lambda p: Path(p).read_text(encoding="utf-8", errors="replace")  # noqa: E731
    declared = re.search(r"\(\s*domain\s+([^\s()]+)\s*\)", read(domain), re.IGNORECASE)
    named = re.search(r"\(\s*:domain\s+([^\s()]+)\s*\)", read(problem), re.IGNORECASE)
    if declared and named and declared[1].lower() != named[1].lower():
        raise InputError(problem, f"(:domain {named[1]}) but {domain} defines domain {declared[1]}")


def _validator(domain: Path, problem: Path) -> Callable[[tuple[str, ...]], str | None]:
    """Why a plan fails (or None), by unified-planning's validator where its reader can.

    unified-planning's PDDL reader has no ``:derived``, so the ADL flavour is
    checked by cpmp's own reader and step-by-step simulation of the same files.
    """
    for path in (domain, problem):
        if not Path(path).is_file():
            raise InputError(path, "no such file (expected a PDDL file)")
    _check_domain_names(domain, problem)
    if ":derived-predicates" in Path(domain).read_text(encoding="utf-8", errors="replace"):
        from cpmp_cli.pddl import simulate
        from cpmp_cli.pddl_read import read_task

        strips = read_task(domain, problem)

        def simulated_failure(steps: tuple[str, ...]) -> str | None:
            run = simulate(strips, steps)
            if run.failed_step is not None:
                return f"step {run.failed_step + 1} ({steps[run.failed_step]}): {run.failure}"
            return None if run.goal_reached else f"after all {len(steps)} steps the goal does not hold"

        return simulated_failure
    task = load_task(domain, problem)
    return lambda steps: plan_failure(task, steps)


def _runner(planner: str) -> Runner:
    try:
        return PLANNERS[planner]
    except KeyError:
        raise InputError(
            "--planner", f"unknown planner {planner!r}; choose one of {sorted(PLANNERS)}"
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
