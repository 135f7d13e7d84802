"""End to end on the phone scene: the plan replays to the goal, other planners agree."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import PHONE_KB, PHONE_SCENE, run_cpmp, run_phone_pipeline
from cpmp_cli.planning.plan import validate_plan
from cpmp_cli.artifacts.plan_file import format_plan


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def test_call_all_replays_to_the_goal_without_collision(phone_run):
    replay = _json(phone_run / "call_all" / "replay.json")
    assert replay["ok"] is True
    assert replay["collisions"] == 0
    assert replay["events"] == replay["expected_events"]
    assert replay["goal_reached"] is True
    assert {"called_a", "called_b", "called_c"} <= set(replay["final_state"])
    # every call needs a push of the call button, each with its own touching event
    assert replay["events"].count("touching(call)") >= 3
    assert replay["states_checked"] > len(replay["events"])


def test_path_starts_at_home_and_steps_chain(phone_run):
    path = _json(phone_run / "call_all" / "path.json")
    steps = path["steps"]
    assert steps[0]["vertices"][0] == 0
    for before, after in zip(steps, steps[1:]):
        assert before["vertices"][-1] == after["vertices"][0]
        assert before["configurations"][-1] == after["configurations"][0]


def test_pyperplan_solves_the_emitted_pddl_and_its_plan_replays(phone_run, tmp_path):
    task_dir = phone_run / "call_all"
    for name in ("domain.pddl", "problem.pddl", "merge.json"):
        shutil.copy(task_dir / name, tmp_path / name)
    done = subprocess.run(
        [sys.executable, "-m", "pyperplan", "-s", "gbf", "-H", "hff", "domain.pddl", "problem.pddl"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    steps = tuple(
        line.strip().strip("()") for line in (tmp_path / "problem.pddl.soln").read_text().splitlines() if line.strip()
    )
    assert steps, "pyperplan found no plan"
    validate_plan(tmp_path / "domain.pddl", tmp_path / "problem.pddl", steps)
    (tmp_path / "plan.txt").write_text(format_plan(steps))
    run_cpmp(
        "decode", tmp_path / "plan.txt", "--scene", PHONE_SCENE,
        "--kb-m", phone_run / "kb_m.json", "--out", tmp_path,
    )
    assert _json(tmp_path / "replay.json")["ok"] is True


def test_one_exploration_serves_another_task(phone_run, tmp_path):
    task_dir = tmp_path / "call_b"
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_b", "--out", task_dir)
    run_cpmp("plan", task_dir / "domain.pddl")
    run_cpmp("decode", task_dir / "plan.txt", "--scene", PHONE_SCENE, "--kb-m", phone_run / "kb_m.json")
    replay = _json(task_dir / "replay.json")
    assert replay["ok"] is True
    assert "called_b" in replay["final_state"]
    assert "called_a" not in replay["final_state"]


def test_same_seed_gives_identical_artifacts(phone_run, tmp_path):
    again = tmp_path / "again"
    run_phone_pipeline(again)
    for name in ("tree.npz", "kb_m.json", "kb_m.pddl", "call_all/domain.pddl", "call_all/problem.pddl",
                 "call_all/merge.json", "call_all/plan.txt", "call_all/path.json", "call_all/replay.json"):
        assert (again / name).read_bytes() == (phone_run / name).read_bytes(), name
    # explore.json is a report: its wall times differ, everything else must not
    reports = [_json(folder / "explore.json") for folder in (again, phone_run)]
    for report in reports:
        report.pop("seconds")
        report.pop("seconds_by_phase")
    assert reports[0] == reports[1]


def test_another_seed_gives_another_tree(phone_run, tmp_path):
    run_cpmp("explore", PHONE_SCENE, "--out", tmp_path, "--budget", 500, "--seed", 2)
    run_cpmp("explore", PHONE_SCENE, "--out", tmp_path / "s1", "--budget", 500, "--seed", 1)
    assert (tmp_path / "tree.npz").read_bytes() != (tmp_path / "s1" / "tree.npz").read_bytes()


def test_demo_summary_reads_every_artifact(phone_run):
    from cpmp_cli.pictures.summary import summary_lines

    lines = summary_lines(phone_run, phone_run / "call_all")
    states = json.loads((phone_run / "explore.json").read_text())["states"]
    assert lines[0].startswith(f"scene phone: {states} tree states in 1 mode(s)")
    assert "ok: true" in lines[3] and "goal reached: true" in lines[3]
