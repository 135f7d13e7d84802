"""bench/common.py (what every benchmark shares) and plan's public Fast Downward runner, which bench/ uses."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import ROOT, load_bench
from cpmp_cli.errors import LimitReachedError
from cpmp_cli.pddl.reader import read_task
from cpmp_cli.pddl.task import simulate
from cpmp_cli.planning.plan import call_fast_downward, fast_downward_command, run_on_leash

FIXTURES = ROOT / "tests" / "fixtures" / "pddl"


@pytest.fixture(scope="module")
def common():
    return load_bench("common")


# --------------------------------------------------------------------------- the chain of stages


def test_a_failed_stage_skips_the_stages_that_need_it_and_only_those(common, tmp_path):
    commands = {
        "explore": ["explore", tmp_path / "no-such-scene", "--out", tmp_path / "out"],  # exit 3: no scene
        "extract": ["--help"],  # needs explore: skipped
        "help": ["--help"],  # needs nothing: runs
        "after": ["--version"],  # needs extract, which was skipped: skipped after explore
    }
    stages = common.run_chain(commands, tmp_path, needs={"extract": "explore", "after": "extract"})
    assert stages["explore"]["exit_code"] == 3
    assert stages["explore"]["stderr_tail"] and stages["explore"]["message"] == stages["explore"]["stderr_tail"][-1]
    assert (tmp_path / "explore.stderr.txt").read_text().strip()
    assert stages["extract"] == {"seconds": None, "exit_code": None, "skipped_after": "explore"}
    assert stages["help"]["exit_code"] == 0 and "stderr_tail" not in stages["help"]
    assert stages["after"]["skipped_after"] == "explore"


def test_by_default_each_stage_needs_the_one_before_and_an_expected_exit_is_success(common, tmp_path):
    commands = {"first": ["explore", tmp_path / "none"], "second": ["--help"], "third": ["--help"]}
    stages = common.run_chain(commands, tmp_path)
    assert [stages[s]["exit_code"] for s in commands] == [3, None, None]
    assert stages["third"]["skipped_after"] == "first"
    seen = []
    stages = common.run_chain(commands, tmp_path, expected={"first": 3}, progress=lambda s, e, log: seen.append(s))
    assert [stages[s]["exit_code"] for s in commands] == [3, 0, 0]
    assert "stderr_tail" not in stages["first"] and seen == list(commands)


# --------------------------------------------------------------------------- numbers and writers


def test_median_counts_numbers_only(common):
    assert common.median([3, None, 1, True, "x", 2.0]) == 2
    assert common.median([None, False]) is None


def test_stage_seconds_count_only_runs_where_the_stage_ended_as_expected(common):
    runs = [{"stages": {"s": {"seconds": t, "exit_code": code}}} for t, code in ((1.0, 0), (5.0, 3), (3.0, 0), (None, None))]
    block = common.stage_seconds(runs, ["s"])
    assert [block[k]["s"] for k in ("stage_seconds", "stage_seconds_min", "stage_seconds_max", "stage_ok_seeds")] == [
        2.0, 1.0, 3.0, 2]
    assert common.stage_seconds(runs, ["s"], {"s": 3})["stage_seconds"]["s"] == 5.0


def test_csv_empty_cells_for_none_and_missing_and_refuses_unknown_keys(common, tmp_path):
    path = tmp_path / "t.csv"
    common.write_csv(path, [{"a": 1, "b": None}, {"a": 2}], ["a", "b"])
    assert path.read_bytes() == b"a,b\r\n1,\r\n2,\r\n"
    with pytest.raises(ValueError):
        common.write_csv(path, [{"a": 1, "c": 3}], ["a"])
    common.write_csv(path, [{"a": 1, "c": 3}], ["a"], extra="ignore")
    assert list(csv.reader(path.open(newline=""))) == [["a"], ["1"]]


def test_json_is_indented_with_a_final_newline(common, tmp_path):
    path = tmp_path / "t.json"
    common.write_json(path, {"b": 1, "a": [1]}, sort_keys=True)
    assert path.read_text() == '{\n  "a": [\n    1\n  ],\n  "b": 1\n}\n'
    common.write_json(path, {"b": 1, "a": 2}, indent=1)
    assert list(json.loads(path.read_text())) == ["b", "a"]


def test_a_plot_is_a_png(common, tmp_path):
    plt = common.pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    common.save_figure(fig, tmp_path / "p.png", dpi=50)
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.get_fignums()  # freed


# --------------------------------------------------------------------------- the public Fast Downward runner


def test_call_fast_downward_returns_a_plan_that_replays(tmp_path):
    domain, problem = FIXTURES / "corridor" / "domain.pddl", FIXTURES / "corridor" / "problem.pddl"
    run = call_fast_downward(domain, problem, tmp_path, "lama-first", 60)
    assert run.returncode == 0 and run.plan == tmp_path / "sas_plan"
    steps = [line.strip()[1:-1] for line in run.plan.read_text().splitlines() if line.startswith("(")]
    assert steps and simulate(read_task(domain, problem), steps).ok


def test_call_fast_downward_reports_fds_own_exit_code_without_a_plan(tmp_path):
    domain, problem = FIXTURES / "unreachable" / "domain.pddl", FIXTURES / "unreachable" / "problem.pddl"
    run = call_fast_downward(domain, problem, tmp_path, None, 60, ("--search", "astar(lmcut())"))
    assert run.returncode in (10, 11) and run.plan is None  # translate- or search-unsolvable


def test_the_command_is_the_one_cpmp_plan_runs(tmp_path):
    argv = fast_downward_command(tmp_path / "d.pddl", tmp_path / "p.pddl", "sas_plan", "lama-first", 2.5, ("-x",))
    assert argv[2:] == ["--alias", "lama-first", "--overall-time-limit", "3s", "--plan-file", "sas_plan",
                        str(tmp_path / "d.pddl"), str(tmp_path / "p.pddl"), "-x"]
    assert "--alias" not in fast_downward_command("d", "p", "plan", None)


def test_run_on_leash_stops_a_command_past_its_limit(tmp_path):
    with pytest.raises(LimitReachedError, match="sleeper did not finish within 0.3 s"):
        run_on_leash(["sleep", "30"], tmp_path, 0.3, "sleeper")
    done = run_on_leash(["sh", "-c", "echo out; echo err >&2; exit 7"], tmp_path, 10, "shell")
    assert (done.returncode, done.stdout, done.last_line()) == (7, "out\n", "err")
