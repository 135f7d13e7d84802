"""Plan files (plan.txt and the plans planners write): read in the IPC formats in use, write one.

Every stage that reads a plan (plan's validation, decode, show, the summary)
reads it here, so they agree on what a plan file is.
"""

from __future__ import annotations

import re
from pathlib import Path

from cpmp_cli.artifacts.files import sha256_file
from cpmp_cli.errors import InputError

PLAN_FILE_NAME = "plan.txt"

# A name in a plan: letters, digits, '-' and '_' (compared lowercased). PDDL's
# grammar wants a letter first, but Fast Downward and the IPC domains of
# pddlgym use objects such as ``0`` and ``1a``, so a digit may come first.
_NAME = re.compile(r"[a-z0-9][a-z0-9_-]*", re.IGNORECASE)
_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)"
# ``(act a b)``, optionally ``t: (act a b) [d]`` (PDDL 2.1 planners such as LPG), and a trailing comment.
_ACTION_LINE = re.compile(
    rf"(?:(?P<time>{_NUMBER})\s*:\s*)?\((?P<body>[^();]*)\)\s*(?:\[\s*(?P<duration>{_NUMBER})\s*\])?\s*(?:;.*)?"
)
_UNIT_COST_LINE = re.compile(r";\s*cost\s*=\s*(?P<cost>\d+)\s*\(unit cost\)\s*", re.IGNORECASE)
_EXPECTED_LINE = "expected '(action arg ...)' or 't: (action arg ...) [d]', a ';' comment or an empty line"



def parse_plan_text(text: str, source: str) -> tuple[str, ...]:
    """Steps of a plan in the IPC formats in use; ``source`` names it in errors.

    Accepts ``(act arg ...)`` lines in any case (Fast Downward's ``sas_plan``,
    pyperplan's ``.soln``), timestamped lines ``0: (act arg) [1]`` or
    ``0.000: (act arg) [1.000]`` (LPG and other PDDL 2.1 planners: steps are
    taken in the order of their times, ties in file order), ``;`` comments
    (whole-line or trailing) and blank lines. A ``; cost = N (unit cost)``
    line must agree with the number of steps, which catches a truncated file.
    Errors quote the line as written.
    """
    steps: list[tuple[float | None, str]] = []
    unit_cost: tuple[int, int] | None = None  # (line number, cost)
    timed_line: int | None = None  # a line with a time, if any
    untimed_line: int | None = None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith(";"):
            match = _UNIT_COST_LINE.fullmatch(line)
            if match:
                unit_cost = (number, int(match["cost"]))
            continue
        when, step = _parse_action_line(line, f"{source}, line {number}")
        if when is None:
            untimed_line = untimed_line or number
        else:
            timed_line = timed_line or number
        if timed_line is not None and untimed_line is not None:
            raise InputError(
                f"{source}, line {max(timed_line, untimed_line)}",
                f"steps with a time ('t: (action ...)', line {timed_line}) and without one (line {untimed_line})"
                " in one plan: expected every step timed or none",
            )
        steps.append((when, step))
    if timed_line is not None:
        steps.sort(key=lambda item: item[0])  # stable: simultaneous steps keep the file's order
    if unit_cost is not None and unit_cost[1] != len(steps):
        raise InputError(
            f"{source}, line {unit_cost[0]}",
            f"the cost line says {unit_cost[1]} unit-cost steps but the plan has {len(steps)}"
            " (is the file truncated?)",
        )
    return tuple(step for _, step in steps)


def _parse_action_line(line: str, where: str) -> tuple[float | None, str]:
    """(time or None, "act arg ...") of one plan line, quoted as written in errors."""
    match = _ACTION_LINE.fullmatch(line)
    tokens = match["body"].split() if match else []
    if not tokens:
        raise InputError(where, f"{_EXPECTED_LINE}, found {line[:60]!r}")
    for token in tokens:
        if not _NAME.fullmatch(token):
            raise InputError(
                where, f"{token!r} is not a PDDL name (letters, digits, '-', '_') in {line[:60]!r}"
            )
    when = float(match["time"]) if match["time"] is not None else None
    return when, " ".join(tokens).lower()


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
