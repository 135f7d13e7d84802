"""Tests of the plan stage: planners, limits, plan parsing and validation."""

from __future__ import annotations

import importlib.resources
import os
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

from cpmp_cli import plan as plan_mod
from cpmp_cli.errors import InputError, LimitReachedError, ToolFailedError, UnsolvableError
from cpmp_cli.plan import PLANNERS, parse_plan_text, read_plan, run_plan, validate_plan

FIXTURES = Path(__file__).parent / "fixtures" / "pddl"
CORRIDOR_PLAN = ("pick-key", "go-r1-r2", "unlock", "go-r2-r3", "press")


def task(name: str) -> tuple[Path, Path]:
    return FIXTURES / name / "domain.pddl", FIXTURES / name / "problem.pddl"


@pytest.fixture(autouse=True)
def private_tempdir(tmp_path, monkeypatch):
    """Route tempfile into tmp_path so each test can check that nothing is left behind."""
    root = tmp_path / "tempdir"
    root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(root))
    yield root
    assert list(root.iterdir()) == [], "the plan stage left temporary files behind"


def script(tmp_path: Path, name: str, body: str) -> str:
    """Write a Python script and return a command template prefix that runs it."""
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return f"{sys.executable} {path}"


# ----------------------------------------------------------- an independent STRIPS simulator


def sexp(text: str) -> list:
    tokens = " ".join(line.split(";")[0] for line in text.lower().splitlines())
    tokens = tokens.replace("(", " ( ").replace(")", " ) ").split()
    stack: list[list] = [[]]
    for token in tokens:
        if token == "(":
            stack.append([])
        elif token == ")":
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(token)
    return stack[0][0]


def atoms(formula: list) -> tuple[set[str], set[str]]:
    """(positive, negated) 0-ary atoms of an `and` of literals."""
    items = formula[1:] if formula and formula[0] == "and" else [formula]
    pos = {item[0] for item in items if item[0] != "not"}
    neg = {item[1][0] for item in items if item[0] == "not"}
    return pos, neg


def simulate(domain: Path, problem: Path, steps: tuple[str, ...]) -> bool:
    """Replay a plan on a 0-ary STRIPS task; True when every step applies and the goal holds."""
    actions = {}
    for item in sexp(domain.read_text()):
        if isinstance(item, list) and item[0] == ":action":
            fields = dict(zip(item[2::2], item[3::2]))
            actions[item[1]] = (atoms(fields[":precondition"])[0], atoms(fields[":effect"]))
    prob = {item[0]: item for item in sexp(problem.read_text()) if isinstance(item, list)}
    state = {a[0] for a in prob[":init"][1:]}
    for step in steps:
        pre, (add, delete) = actions[step]
        if not pre <= state:
            return False
        state = (state - delete) | add
    return atoms(prob[":goal"][1])[0] <= state


# ----------------------------------------------------------- planners


def pyperplan_options(tmp_path: Path) -> dict:
    """pyperplan as an external planner: it has no plan-file option and writes <problem>.soln beside
    the problem it is given, which cpmp makes a copy in the planner's temporary folder."""
    return {"command": f"{sys.executable} -m pyperplan -s astar {{domain}} {{problem}}", "plan_file": "{problem}.soln"}


PLANNER_OPTIONS = {
    "fd": lambda tmp_path: {},
    "external": pyperplan_options,
    "factored": lambda tmp_path: {},  # partition computed on the fly (min-fill)
}


def test_every_registered_planner_has_a_test():
    assert set(PLANNER_OPTIONS) == set(PLANNERS)


@pytest.mark.parametrize("planner", sorted(PLANNERS))
def test_planner_solves_corridor_and_plan_replays(planner, tmp_path):
    domain, problem = task("corridor")
    result = run_plan(domain, problem, tmp_path / "out", planner=planner, **PLANNER_OPTIONS[planner](tmp_path))
    written = tmp_path / "out" / "plan.txt"
    assert result.planner == planner and result.seconds > 0
    assert read_plan(written) == result.steps
    if planner != "factored":  # fd and pyperplan find the optimum here; factored plans need only be valid
        assert result.steps == CORRIDOR_PLAN
    assert written.read_text().splitlines()[-2] == "; cost = 5 (unit cost)"
    validate_plan(domain, problem, result.steps)
    assert simulate(domain, problem, result.steps)
    assert sorted(os.listdir(tmp_path / "out")) == ["plan.txt"]


def test_simulator_rejects_a_wrong_plan():
    assert not simulate(*task("corridor"), CORRIDOR_PLAN[1:])


def test_goal_already_holding_gives_an_empty_plan(tmp_path):
    result = run_plan(*task("goal-holds"), tmp_path)
    assert result.steps == ()
    lines = (tmp_path / "plan.txt").read_text().splitlines()
    assert lines[0] == "; cost = 0 (unit cost)" and lines[1].startswith("; cpmp: planned for domain.pddl sha256=")
    assert read_plan(tmp_path / "plan.txt") == ()


@pytest.mark.parametrize("name", ["unreachable", "deadlock"])
def test_unsolvable_task_raises_unsolvable(name, tmp_path):
    with pytest.raises(UnsolvableError, match=r"problem\.pddl.*unsolvable"):
        run_plan(*task(name), tmp_path)
    assert not (tmp_path / "plan.txt").exists()


def test_fd_exit_code_tables_match_installed_returncodes():
    source = importlib.resources.files("up_fast_downward") / "downward" / "driver" / "returncodes.py"
    codes: dict = {}
    exec(source.read_text(), codes)
    name = lambda label: label.upper().replace("-", "_")  # noqa: E731
    for table in (plan_mod._FD_UNSOLVABLE, plan_mod._FD_LIMITS):
        for code, label in table.items():
            assert codes[name(label)] == code
    assert {codes["SUCCESS"], codes["SEARCH_PLAN_FOUND_AND_OUT_OF_MEMORY_AND_TIME"]} <= plan_mod._FD_PLAN_FOUND


def test_fd_timeout_raises_limit_reached(tmp_path):
    with pytest.raises(LimitReachedError, match=r"Fast Downward did not finish within 0\.02 s \(--time-limit\)"):
        run_plan(*task("corridor"), tmp_path, time_limit=0.02)


def test_fd_unknown_alias_is_a_tool_failure_with_its_message(tmp_path):
    with pytest.raises(ToolFailedError, match="unknown alias: 'no-such-alias'"):
        run_plan(*task("corridor"), tmp_path, fd_alias="no-such-alias")


# ----------------------------------------------------------- external planners


def test_external_wrong_plan_fails_and_keeps_previous_plan(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "plan.txt").write_text("previous\n")
    wrong = script(tmp_path, "wrong.py", "import sys; open(sys.argv[1], 'w').write('(pick-key)\\n(press)\\n')")
    with pytest.raises(ToolFailedError, match=r"step 2 \(press\) is not applicable: preconditions \[at-r3\]"):
        run_plan(*task("corridor"), out, planner="external", command=f"{wrong} {{plan}}")
    assert (out / "plan.txt").read_text() == "previous\n"
    assert os.listdir(out) == ["plan.txt"]


def test_external_incomplete_plan_names_unmet_goal(tmp_path):
    short = script(tmp_path, "short.py", "import sys; open(sys.argv[1], 'w').write('(pick-key)\\n')")
    with pytest.raises(ToolFailedError, match=r"after all 1 steps the goal does not hold \(unmet: pressed\)"):
        run_plan(*task("corridor"), tmp_path, planner="external", command=f"{short} {{plan}}")


def test_external_exit_zero_without_plan_fails(tmp_path):
    # pyperplan does exactly this on an unsolvable task: exit 0, no .soln.
    with pytest.raises(ToolFailedError, match="wrote no plan"):
        run_plan(*task("unreachable"), tmp_path, planner="external", **pyperplan_options(tmp_path))


def test_external_nonzero_exit_reports_last_stderr_line(tmp_path):
    crash = script(tmp_path, "crash.py", "import sys; print('noise'); sys.exit('planner exploded')")
    with pytest.raises(ToolFailedError, match="exited with code 1: planner exploded"):
        run_plan(*task("corridor"), tmp_path, planner="external", command=f"{crash} {{plan}}")


def test_external_garbage_plan_is_a_tool_failure(tmp_path):
    garbage = script(tmp_path, "garbage.py", "import sys; open(sys.argv[1], 'w').write('solution found\\n')")
    with pytest.raises(ToolFailedError, match="line 1: expected"):
        run_plan(*task("corridor"), tmp_path, planner="external", command=f"{garbage} {{plan}}")


def test_external_template_needs_plan_placeholder(tmp_path):
    with pytest.raises(InputError, match=r"--command.*\{plan\}"):
        run_plan(*task("corridor"), tmp_path, planner="external", command="planner {domain} {problem}")
    with pytest.raises(InputError, match="--command"):
        run_plan(*task("corridor"), tmp_path, planner="external")


def test_paths_with_spaces_stay_one_argument(tmp_path):
    spaced = tmp_path / "with space"
    spaced.mkdir()
    for name in ("domain.pddl", "problem.pddl"):
        (spaced / name).write_text((FIXTURES / "corridor" / name).read_text())
    result = run_plan(spaced / "domain.pddl", spaced / "problem.pddl", tmp_path,
                      planner="external", **pyperplan_options(tmp_path))
    assert result.steps == CORRIDOR_PLAN


def alive(pid: int) -> bool:
    """True while ``pid`` runs; a zombie waiting for its (re)parent to reap it counts as gone."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat").read_text()
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_timeout_kills_planner_and_its_children(tmp_path):
    pids = tmp_path / "pids"
    sleeper = script(
        tmp_path,
        "sleeper.py",
        f"""
        import os, subprocess, sys, time
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        with open({str(pids)!r}, "w") as f:
            f.write(f"{{os.getpid()}} {{child.pid}}")
        time.sleep(60)
        """,
    )
    start = time.monotonic()
    with pytest.raises(LimitReachedError, match=r"did not finish within 1\.5 s \(--time-limit\)"):
        run_plan(*task("corridor"), tmp_path, planner="external", command=f"{sleeper} {{plan}}", time_limit=1.5)
    assert time.monotonic() - start < 10
    planner_pid, child_pid = map(int, pids.read_text().split())
    deadline = time.monotonic() + 5  # SIGKILL delivery is asynchronous
    while (alive(planner_pid) or alive(child_pid)) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not alive(planner_pid) and not alive(child_pid)
    assert not (tmp_path / "plan.txt").exists()


# ----------------------------------------------------------- plan files


def test_parser_accepts_ipc_and_fd_formats():
    text = "; a comment\n(PICK-KEY )\n\n  (go a   B) ; trailing\n(press)\n; cost = 3 (unit cost)\n"
    assert parse_plan_text(text, "p") == ("pick-key", "go a b", "press")
    assert parse_plan_text("", "p") == ()


@pytest.mark.parametrize(
    "garbage",
    ["hello world", "(unclosed", "()", "(a (b))", "(a.b)", "pick-key", "(a) (b)", "[a]", "0: (a) [x]", "t: (a)"],
)
def test_parser_rejects_garbage_naming_file_and_line(garbage, tmp_path):
    path = tmp_path / "plan.txt"
    path.write_text(f"(pick-key)\n; fine\n{garbage}\n")
    with pytest.raises(InputError) as info:
        read_plan(path)
    assert info.value.where == f"{path}, line 3"
    assert str(path) in str(info.value) and "line 3" in str(info.value)


def test_parser_detects_truncated_plan_by_its_cost_line(tmp_path):
    path = tmp_path / "plan.txt"
    path.write_text("(pick-key)\n; cost = 5 (unit cost)\n")
    with pytest.raises(InputError, match="line 2: the cost line says 5"):
        read_plan(path)


def test_read_plan_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_plan(tmp_path / "plan.txt")


# ----------------------------------------------------------- validation


def test_validate_plan_names_first_failing_step():
    validate_plan(*task("corridor"), CORRIDOR_PLAN)
    with pytest.raises(ToolFailedError, match=r"step 3 \(go-r2-r3\) is not applicable"):
        validate_plan(*task("corridor"), ("pick-key", "go-r1-r2", "go-r2-r3"))
    with pytest.raises(ToolFailedError, match=r"step 1 \(fly\): the domain has no action 'fly'"):
        validate_plan(*task("corridor"), ("fly",))
    with pytest.raises(ToolFailedError, match="takes 0 arguments, the plan gives 1"):
        validate_plan(*task("corridor"), ("press r3",))


def test_unparsable_pddl_is_an_input_error_naming_the_file(tmp_path):
    domain, problem = task("corridor")
    bad_problem = tmp_path / "problem.pddl"
    bad_problem.write_text("(define (problem p) (:domain corridor) (:init (at-r9)) (:goal (pressed)))")
    with pytest.raises(InputError) as info:
        run_plan(domain, bad_problem, tmp_path)
    assert info.value.where == f"{bad_problem}, line 1"  # cpmp's reader names the line too
    bad_domain = tmp_path / "domain.pddl"
    bad_domain.write_text("(define (domain")
    with pytest.raises(InputError) as info:
        validate_plan(bad_domain, problem, ())
    assert info.value.where.startswith(f"{bad_domain}, line ")


def test_unknown_planner_names_the_choices(tmp_path):
    with pytest.raises(InputError, match=r"--planner.*\['external', 'factored', 'fd'\]"):
        run_plan(*task("corridor"), tmp_path, planner="nope")
