"""The glasshouse of the paper's Figures 1, 2 and 6: modes, reachability, invariants, the naive encoding.

One small real run (7000 tree states in each of the 8 door modes, seed 1) feeds
every test. R1-R3 are the scene's reachability claims, checked on what
extraction found, never stated by hand.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from conftest import GLASSHOUSE_BUDGET, GLASSHOUSE_KB, GLASSHOUSE_SCENE, run_cpmp
from cpmp_cli.artifacts.graph import EDGE_SWITCH, read_tree
from cpmp_cli.pddl.task import simulate
from cpmp_cli.pddl.reader import read_task
from cpmp_cli.artifacts.plan_file import read_plan
from cpmp_cli.motion.scene import Simulator, load_scene

SCENE, KB, BUDGET = GLASSHOUSE_SCENE, GLASSHOUSE_KB, GLASSHOUSE_BUDGET  # the `glasshouse` fixture's (conftest.py)


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def _touching(kb_m: dict, obj: str) -> list[dict]:
    return [r for r in kb_m["regions"] if f"touching({obj})" in r["labels"]]


def _open(region: dict, *doors: str) -> bool:
    return all(region["state"][d] == "open" for d in doors)


def test_every_door_mode_is_explored_and_exploration_saturates(glasshouse):
    report = _json(glasshouse / "explore.json")
    assert len(report["modes"]) == 8
    assert report["saturated"] is True and report["stopped_by"] == "saturation"
    initial = next(m for m in report["modes"] if m["name"] == "initial")
    assert initial["reachable"] == ["door1", "door3"]  # Figure 6: only the doors of the main room


def test_r1_the_light_needs_door1_open(glasshouse):
    kb_m = _json(glasshouse / "kb_m.json")
    light = _touching(kb_m, "light_button")
    assert light, "the light button was never touched"
    assert all(_open(r, "door1") for r in light), "the arm cannot reach the light through door3 and door2"


def test_r2_the_shower_through_door3_or_through_door1_and_door2(glasshouse):
    kb_m = _json(glasshouse / "kb_m.json")
    shower = _touching(kb_m, "shower_button")
    assert any(_open(r, "door3") for r in shower)
    assert any(_open(r, "door1", "door2") and r["state"]["door3"] == "closed" for r in shower)
    assert all(_open(r, "door3") or _open(r, "door1", "door2") for r in shower)


def test_r3_door2_handle_from_the_bean_room_once_door1_is_open(glasshouse):
    kb_m = _json(glasshouse / "kb_m.json")
    handle = _touching(kb_m, "door2")
    assert any(r["state"] == {"door1": "open", "door2": "closed", "door3": "closed"} for r in handle)
    assert all(_open(r, "door1") or _open(r, "door3", "door2") for r in handle)


def _rooms():
    spec = importlib.util.spec_from_file_location("glasshouse_layout", SCENE / "generate.py")
    layout = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(layout)
    beyond = layout.EAST_X + layout.T
    return (
        lambda p: p[0] > beyond and p[1] < layout.SPLIT_Y,  # bean room
        lambda p: p[0] > beyond and p[1] > layout.SPLIT_Y + layout.T,  # small room
    )


def test_a_closed_door_blocks_the_arm(glasshouse):
    """No vertex has the fingertip in a room whose every way in is closed in its mode."""
    tree, _ = read_tree(glasshouse / "tree.npz")
    sim = Simulator(load_scene(SCENE))
    in_bean, in_small = _rooms()
    doors = {name: i for i, name in enumerate(tree.articulated)}
    for mode, states in enumerate(tree.mode_states):
        is_open = {d: states[i] == "open" for d, i in doors.items()}
        tips = sim.end_effectors(tree.vertices[tree.modes == mode])
        if not (is_open["door1"] or (is_open["door3"] and is_open["door2"])):
            assert not any(in_bean(p) for p in tips), f"mode {states}: the arm entered the bean room"
        if not (is_open["door3"] or (is_open["door1"] and is_open["door2"])):
            assert not any(in_small(p) for p in tips), f"mode {states}: the arm entered the small room"


def test_door_operations_are_named_for_what_they_do(glasshouse):
    domain = (glasshouse / "water_and_light" / "domain.pddl").read_text()
    for verb in ("open", "close"):
        for door in ("door1", "door2", "door3"):
            assert f"(:action {verb}_{door}" in domain


def test_the_plan_replays_with_the_doors_moving_and_the_goal_reached(glasshouse):
    task = glasshouse / "water_and_light"
    replay = _json(task / "replay.json")
    path = _json(task / "path.json")
    assert replay["ok"] is True and replay["collisions"] == 0 and replay["goal_reached"] is True
    switch_steps = [s["step"] for s in path["steps"] if any(e.startswith(("open(", "closed(")) for e in s["events"])]
    assert switch_steps, "caring for the beans needs a door opened"
    assert [o["step"] for o in replay["operated"]] == switch_steps
    for operation in replay["operated"]:
        assert operation["joint_from"] != operation["joint_to"] and operation["samples"] > 2
    tree, _ = read_tree(glasshouse / "tree.npz")
    assert np.sum(tree.edge_kind == EDGE_SWITCH) >= 6


def test_the_shower_is_never_on_while_door3_is_open(glasshouse):
    task_dir = glasshouse / "water_and_light"
    task = read_task(task_dir / "domain.pddl", task_dir / "problem.pddl")
    run = simulate(task, read_plan(task_dir / "plan.txt"))
    assert run.ok
    for state in run.states:
        assert not ("shower_on" in state and "door3_open" in state)
    assert _json(task_dir / "replay.json")["invariants_broken"] == []


def test_the_naive_hierarchical_plan_has_no_downward_refinement(glasshouse, tmp_path):
    """The paper's argument: from KB_O alone the light looks reachable, and it is not."""
    run_cpmp("merge", glasshouse / "kb_m.json", "--kb", KB, "--task", "water_and_light", "--out", tmp_path, "--naive")
    run_cpmp("plan", tmp_path / "domain.pddl")
    plan = read_plan(tmp_path / "plan.txt")
    assert all(step.startswith("push_") for step in plan), "naively the robot just pushes both buttons"
    done = run_cpmp("decode", tmp_path / "plan.txt", "--scene", SCENE, "--kb-m", glasshouse / "kb_m.json", check=False)
    assert done.returncode == 6
    assert f"step 1 ({plan[0]}) has no motion" in done.stderr
    assert "no downward refinement" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "replay.json").exists()


def test_the_adl_flavour_inlines_the_derived_goal_and_fast_downward_solves_it(glasshouse, tmp_path):
    from cpmp_cli.planning.plan import _validator

    run_cpmp("merge", glasshouse / "kb_m.json", "--kb", KB, "--task", "water_and_light", "--out", tmp_path,
             "--flavour", "adl")
    domain = (tmp_path / "domain.pddl").read_text()
    # beans_cared is only the goal: inlined, so only negative preconditions are left
    assert "(:requirements :strips :negative-preconditions)" in domain and "beans_cared" not in domain
    assert "(:goal (and (light_on) (shower_on)))" in (tmp_path / "problem.pddl").read_text()
    run_cpmp("plan", tmp_path / "domain.pddl")
    plan = read_plan(tmp_path / "plan.txt")
    failure_of = _validator(tmp_path / "domain.pddl", tmp_path / "problem.pddl")
    assert failure_of(plan) is None
    assert failure_of(plan[:-1]) is not None  # the validator really checks
    run_cpmp("decode", tmp_path / "plan.txt", "--scene", SCENE, "--kb-m", glasshouse / "kb_m.json")
    assert _json(tmp_path / "replay.json")["ok"] is True


def test_pruning_the_glasshouse_keeps_every_plan(glasshouse, tmp_path):
    """--prune drops the actions no reachable state can use (the exact search: a few hundred
    states); the optimal plan on the pruned files is as long as on the full ones and replays."""
    done = run_cpmp("merge", glasshouse / "kb_m.json", "--kb", KB, "--task", "water_and_light", "--out", tmp_path,
                    "--prune")
    record = _json(tmp_path / "merge.json")
    full = _json(glasshouse / "water_and_light" / "merge.json")
    assert record["pruned"]["method"] == "exact" and record["counts"]["pruned_actions"] > 0
    assert record["counts"]["actions"] + record["counts"]["pruned_actions"] == full["counts"]["actions"]
    assert set(record["pruned"]["actions"]) <= set(full["actions"]) and "pruned" in done.stderr
    full_dir = glasshouse / "water_and_light"
    run_cpmp("plan", full_dir / "domain.pddl", "--out", tmp_path / "full", "--fd-alias", "seq-opt-lmcut")
    run_cpmp("plan", tmp_path / "domain.pddl", "--fd-alias", "seq-opt-lmcut")
    assert len(read_plan(tmp_path / "plan.txt")) == len(read_plan(tmp_path / "full" / "plan.txt"))  # both optimal
    run_cpmp("decode", tmp_path / "plan.txt", "--scene", SCENE, "--kb-m", glasshouse / "kb_m.json")
    assert _json(tmp_path / "replay.json")["ok"] is True
