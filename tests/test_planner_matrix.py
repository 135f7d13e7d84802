"""Every emitted flavour against the PDDL tools that install from PyPI and run offline (issue 14).

For each flavour cpmp's merge writes (STRIPS, ADL) and each tool: the tool
parses the files and sees as many actions as cpmp wrote; the planners among
them solve the task, and their plan is validated by cpmp's own simulator and
by Fast Downward's translator. A tool that cannot read a flavour today is
marked xfail with its own error (docs/planners.md has the table); if it
starts reading it, the test runs the full checks and passes.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PHONE_KB, run_cpmp
from cpmp_cli.planning.plan import _validator, run_plan
from cpmp_cli.pddl.reader import read_task

FLAVOURS = ("strips", "adl")
# What each tool reads today (the rest it refuses: an xfail with its own message).
READS = {
    "pddl": {"strips", "adl"},
    "tarski": {"strips"},
    "pyperplan": {"strips"},
    "unified-planning": {"strips"},
    "fast-downward": {"strips", "adl"},
}


@pytest.fixture(scope="module")
def emitted(phone_run, tmp_path_factory) -> dict[str, tuple[Path, Path]]:
    """The phone's call_all task in each flavour, written by `cpmp merge`."""
    files = {}
    for flavour in FLAVOURS:
        out = tmp_path_factory.mktemp(f"matrix-{flavour}")
        run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all",
                 "--flavour", flavour, "--out", out)
        files[flavour] = (out / "domain.pddl", out / "problem.pddl")
    return files


def _action_count_pddl(domain: Path, problem: Path) -> int:
    import pddl

    parsed = pddl.parse_domain(domain)
    pddl.parse_problem(problem)
    return len(parsed.actions)


def _action_count_tarski(domain: Path, problem: Path) -> int:
    from tarski.io import PDDLReader

    reader = PDDLReader(raise_on_error=True)
    reader.parse_domain(str(domain))
    return len(reader.parse_instance(str(problem)).actions)


def _action_count_pyperplan(domain: Path, problem: Path) -> int:
    from pyperplan import grounding
    from pyperplan.pddl.parser import Parser

    parser = Parser(str(domain), str(problem))
    return len(grounding.ground(parser.parse_problem(parser.parse_domain())).operators)


def _action_count_up(domain: Path, problem: Path) -> int:
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None
    return len(PDDLReader().parse_problem(str(domain), str(problem)).actions)


def _action_count_fd(domain: Path, problem: Path) -> int:
    return sum(1 for line in _translated(domain, problem).splitlines() if line == "begin_operator")


def _translated(domain: Path, problem: Path) -> str:
    from cpmp_cli.planning.plan import _fd_driver
    from cpmp_cli.pddl.sas import TRANSLATE_OPTIONS

    sas = domain.with_name("matrix.sas")
    subprocess.run([sys.executable, str(_fd_driver()), "--sas-file", str(sas), "--translate", str(domain), str(problem),
                    "--translate-options", *TRANSLATE_OPTIONS], check=True, capture_output=True, cwd=domain.parent)
    text = sas.read_text()
    sas.unlink()
    return text


PARSERS = {
    "pddl": _action_count_pddl,
    "tarski": _action_count_tarski,
    "pyperplan": _action_count_pyperplan,
    "unified-planning": _action_count_up,
    "fast-downward": _action_count_fd,
}


def _run_or_xfail(tool: str, flavour: str, work):
    """``work()``; a tool that does not read this flavour today may fail (xfail with its error)."""
    if flavour in READS[tool]:
        return work()
    try:
        return work()
    except Exception as exc:  # noqa: BLE001 - each tool has its own exception types
        pytest.xfail(f"{tool} does not read the {flavour} flavour: {type(exc).__name__}: {str(exc)[:200]}")


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("tool", sorted(PARSERS))
def test_tool_parses_the_flavour_and_sees_every_action(tool, flavour, emitted):
    domain, problem = emitted[flavour]
    count = _run_or_xfail(tool, flavour, lambda: PARSERS[tool](domain, problem))
    assert count == len(read_task(domain, problem).actions)


def _solve_pyperplan(domain: Path, problem: Path) -> tuple[str, ...]:
    from pyperplan.planner import HEURISTICS, SEARCHES, search_plan

    plan = search_plan(str(domain), str(problem), SEARCHES["gbf"], HEURISTICS["hff"])
    assert plan is not None, "pyperplan found no plan"
    return tuple(op.name.strip("()").strip() for op in plan)


def _solve_up_fast_downward(domain: Path, problem: Path) -> tuple[str, ...]:
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    get_environment().credits_stream = None
    task = PDDLReader().parse_problem(str(domain), str(problem))
    with OneshotPlanner(name="fast-downward") as planner:
        result = planner.solve(task)
    assert result.status.name.startswith("SOLVED"), result.status
    return tuple(" ".join([a.action.name, *map(str, a.actual_parameters)]) for a in result.plan.actions)


def _solve_cpmp_fd(domain: Path, problem: Path) -> tuple[str, ...]:
    return run_plan(domain, problem, domain.parent / "fd-out").steps


PLANNERS = {
    "pyperplan": ("pyperplan", _solve_pyperplan),
    "unified-planning + up-fast-downward": ("unified-planning", _solve_up_fast_downward),
    "cpmp plan (fast-downward)": ("fast-downward", _solve_cpmp_fd),
}


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_planner_solves_the_flavour_and_the_plan_validates(planner, flavour, emitted):
    domain, problem = emitted[flavour]
    reader, solve = PLANNERS[planner]
    steps = _run_or_xfail(reader, flavour, lambda: solve(domain, problem))
    assert steps, "the phone's call_all task needs steps"
    for validator in ("cpmp", "fd"):
        assert _validator(domain, problem, validator)(steps) is None, validator
    assert _validator(domain, problem, "cpmp")(steps[:-1]) is not None  # the validators do check


def test_the_benches_validate_a_strips_plan_with_unified_planning_not_a_fallback(emitted, tmp_path):
    """bench/flavour_matrix and bench/pddlgym_domains fall back to other validators only where
    unified-planning cannot read the files: a STRIPS task it reads must be validated by it (a moved
    import once sent every cell to the fallback without a word)."""
    from bench import flavour_matrix, pddlgym_domains
    from cpmp_cli.artifacts.plan_file import read_plan

    domain, problem = emitted["strips"]
    run_plan(domain, problem, tmp_path)
    steps = list(read_plan(tmp_path / "plan.txt"))
    assert flavour_matrix.validate(domain, problem, steps) == (True, "unified-planning")
    assert pddlgym_domains._up_valid(domain, problem, steps) is True
    assert pddlgym_domains._up_valid(domain, problem, steps[:-1]) is False
