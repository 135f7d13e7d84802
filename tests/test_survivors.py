"""Tests for behaviour that seven hand-made mutants of the core showed no test checked (issue 15).

Each test names the mutant it kills: a small realistic bug that the whole suite
let through before. They run in-process and need no pipeline run, so `make
mutation` can afford them for every mutant.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cpmp_cli.replay import decode
from cpmp_cli.planning import factored as fp
from cpmp_cli.motion import ik
from cpmp_cli.errors import InputError
from cpmp_cli.symbolic.kb import load_kb, load_tasks
from cpmp_cli.symbolic.merge import compile_merge
from cpmp_cli.symbolic.kb_m import KbM, Move, load_kb_m
from cpmp_cli.motion.segments import interpolate
from cpmp_cli.planning.partition import build_partition
from cpmp_cli.pddl.reader import read_task
from cpmp_cli.motion.scene import Simulator, load_scene
from cpmp_cli.replay.smooth import Walk, certify

ROOT = Path(__file__).resolve().parents[1]
PHONE_SCENE = ROOT / "scenes" / "phone"
GLASSHOUSE_KB = ROOT / "kb" / "glasshouse.yaml"
STEP = 0.02


# --------------------------------------------------------------------------- a real motion into a zone


@pytest.fixture(scope="module")
def phone_sim() -> Simulator:
    return Simulator(load_scene(PHONE_SCENE))


def into_zone(sim: Simulator, name: str) -> np.ndarray:
    """Sample points of a collision-free straight motion from home that enters ``name``'s zone once and stays."""
    bit = sim.spec.object_names.index(name)
    home = np.array(sim.spec.home)
    rng = np.random.default_rng(0)
    for _ in range(20):
        goal, _ = ik.zone_goal(sim, bit, rng, 50)
        if goal is None:
            continue
        points = interpolate(home, goal, STEP)
        masks = sim.label_masks(points)
        if not any(sim.collides(p) for p in points) and np.count_nonzero(np.diff(masks)) == 1 \
                and masks[-1] == 1 << bit:
            return points
    raise AssertionError(f"no straight collision-free motion from home into {name}'s zone")


def path_record(sim: Simulator, steps: list[tuple[np.ndarray, list[str]]]) -> dict:
    """A path.json-like record: one step per (sample points, the events the step promises), 1 s per sample."""
    samples, t = [], 0.0
    for number, (points, _) in enumerate(steps, start=1):
        for q in points if number == 1 else points[1:]:
            samples.append({"mode": 0, "objects": [], "q": [float(v) for v in q], "step": number, "t": t})
            t += 1.0  # 0.02 rad/s: far inside every velocity and acceleration limit
    return {
        "joints": list(sim.spec.joints), "articulated": [], "mode_states": [[]], "step_length": STEP,
        "steps": [{"step": n, "events": list(events)} for n, (_, events) in enumerate(steps, start=1)],
        "trajectory": {"samples": samples},
    }


def tiny_kb(tmp_path: Path, invariant: str | None) -> tuple:
    """A KB where touching key1 pushes it and rings an alarm; optionally the invariant that no alarm rings."""
    axioms = f"axioms:\n  invariants:\n    - {invariant}\n" if invariant else ""
    kb_path = tmp_path / "tiny.yaml"
    kb_path.write_text(
        "name: tiny\npropositions:\n  pushed: key1 was pushed\n  alarm: the alarm rings\n"
        "rules:\n  - name: push_key1\n    on: touching(key1)\n    eff: [pushed, alarm]\n" + axioms
    )
    tasks_path = tmp_path / "tiny.tasks.yaml"
    tasks_path.write_text("push:\n  init: []\n  goal: pushed\n")
    kb = load_kb(kb_path)
    return kb, load_tasks(tasks_path, kb)["push"]


# --------------------------------------------------------------------------- replay: events and invariants


def test_replay_compares_events_step_by_step_with_their_count(phone_sim, tmp_path):
    """Mutant killed: events_match compares the sets of all events (order, step and count ignored)."""
    kb, task = tiny_kb(tmp_path, None)
    there = into_zone(phone_sim, "key1")
    back = there[::-1]
    good = decode.replay(path_record(phone_sim, [(there, ["touching(key1)"]), (back, ["released(key1)"])]),
                         phone_sim, kb, task)
    assert good["ok"] and good["events_match"], good
    # the same events promised by the wrong steps: the same set, the same order overall
    swapped = path_record(phone_sim, [(there, ["released(key1)"]), (back, ["touching(key1)"])])
    assert not decode.replay(swapped, phone_sim, kb, task)["events_match"]
    # one event promised twice
    twice = path_record(phone_sim, [(there, ["touching(key1)", "touching(key1)"]), (back, ["released(key1)"])])
    result = decode.replay(twice, phone_sim, kb, task)
    assert not result["events_match"] and not result["ok"]
    # within a step, the order is free (two zones crossed at one sample report in bit order)
    assert decode.seen_in_steps([{"events": ["b", "a"]}], {"steps": [{"events": ["a", "b"]}]})


def test_replay_reports_a_broken_invariant(phone_sim, tmp_path):
    """Mutant killed: replay ignores invariants broken along the path."""
    there = into_zone(phone_sim, "key1")
    steps = [(there, ["touching(key1)"])]
    kb, task = tiny_kb(tmp_path, None)
    fine = decode.replay(path_record(phone_sim, steps), phone_sim, kb, task)
    assert fine["ok"] and not fine["invariants_broken"], fine  # the path itself is sound
    kb, task = tiny_kb(tmp_path, "not alarm")
    result = decode.replay(path_record(phone_sim, steps), phone_sim, kb, task)
    assert result["collisions"] == 0 and result["events_match"] and result["goal_reached"]
    assert result["invariants_broken"] == [{"step": 1, "invariant": "not alarm"}]
    assert not result["ok"]


# --------------------------------------------------------------------------- smoothing's certificate


def test_certify_refuses_a_collision_free_walk_that_enters_a_zone(phone_sim):
    """Mutant killed: certify checks collisions only, not the walk's label."""
    there = into_zone(phone_sim, "key1")
    outside = there[: int(np.argmax(phone_sim.label_masks(there) != 0))]  # the points before the zone
    walk = Walk(waypoints=outside[[0, -1]], vertices=(0, 1), mode=(), label=0)
    assert certify(phone_sim, outside[[0, -1]], walk, STEP)
    shortcut = np.array([there[0], there[-1], there[0]])  # a shortcut through the zone and back
    assert not any(phone_sim.collides(q) for a, b in zip(shortcut, shortcut[1:]) for q in interpolate(a, b, STEP))
    assert not certify(phone_sim, shortcut, walk, STEP)


# --------------------------------------------------------------------------- merge


def test_a_rule_on_an_event_no_move_causes_is_dropped(tmp_path):
    """Mutant killed: a KB_O rule on an event KB_M never produces is kept instead of dropped."""
    kb_path = tmp_path / "kb.yaml"
    kb_path.write_text(
        "name: lever\npropositions:\n  pushed: a was pushed\n  let_go: a was let go\nrules:\n"
        "  - name: push\n    on: touching(a)\n    eff: pushed\n"
        "  - name: release\n    on: released(a)\n    eff: let_go\n"
    )
    tasks_path = tmp_path / "kb.tasks.yaml"
    tasks_path.write_text("push:\n  init: []\n  goal: pushed\n")
    kb_m_path = tmp_path / "kb_m.json"
    kb_m_path.write_text(json.dumps({
        "format": "cpmp.kb_m", "version": 1, "inputs": {"tree.npz": "0" * 64}, "scene": "lever",
        "objects": ["a"], "touched": ["a"], "unreachable": [], "home_region": "free",
        "regions": [{"name": "free", "labels": [], "mode": "default", "vertices": 50, "representative": 0},
                    {"name": "touch_a", "labels": ["touching(a)"], "mode": "default", "vertices": 5,
                     "representative": 1}],
        # the robot reaches a's zone but never leaves it: nothing causes released(a)
        "actions": [{"name": "go_free_to_touch_a", "from": "free", "to": "touch_a", "events": ["touching(a)"],
                     "edges": [[1, True]]}],
    }))
    kb = load_kb(kb_path)
    compiled = compile_merge(load_kb_m(kb_m_path), kb, load_tasks(tasks_path, kb)["push"], str(tasks_path))
    reports = {r.name: r for r in compiled.rules}
    assert reports["push"].status == "kept"
    assert reports["release"].status == "dropped"
    assert reports["release"].reason.startswith("no action in kb_m.json causes released(a)")
    assert not any("release" in g.rules for g in compiled.actions)


def glasshouse_kb_m() -> KbM:
    """door3 and the shower of the glasshouse: the robot pushes the shower button, and opens or closes door3."""
    moves = (
        Move("go_free_to_touch_shower_button", "free", "touch_shower_button", ("touching(shower_button)",)),
        Move("go_touch_shower_button_to_free", "touch_shower_button", "free", ("released(shower_button)",)),
        Move("go_free_to_door3_handle", "free", "door3_handle", ("touching(door3)",)),
        Move("go_door3_handle_to_free", "door3_handle", "free", ("released(door3)",)),
        Move("open_door3", "door3_handle", "door3_handle_open", (), (("door3", "open"),)),
        Move("close_door3", "door3_handle_open", "door3_handle", (), (("door3", "closed"),)),
        Move("go_door3_handle_open_to_free_open", "door3_handle_open", "free_open", ("released(door3)",)),
        Move("go_free_open_to_door3_handle_open", "free_open", "door3_handle_open", ("touching(door3)",)),
    )
    return KbM(
        "kb_m.json", "glasshouse", ("door3", "light_button", "shower_button"), frozenset(), "free",
        ("door3_handle", "door3_handle_open", "free", "free_open", "touch_shower_button"),
        tuple(sorted(moves, key=lambda m: m.name)), (("door3", ("closed", "open")),), (("door3", "closed"),),
    )


def test_opening_door3_needs_the_shower_off_in_the_compiled_preconditions():
    """Mutant killed: invariants are not regressed through mode switches that trigger no rule.

    open_door3 makes door3_open true and fires no rule; the invariant
    ``not shower_on or not door3_open`` then requires the shower off before it.
    """
    kb = load_kb(GLASSHOUSE_KB)
    task = load_tasks(GLASSHOUSE_KB.with_name("glasshouse.tasks.yaml"), kb)["water_and_light"]
    compiled = compile_merge(glasshouse_kb_m(), kb, task, "glasshouse.tasks.yaml")
    opening = [g for g in compiled.actions if g.kb_m_action == "open_door3"]
    assert opening and all(("shower_on", False) in g.pre for g in opening)
    strips = {a.name: a for a in compiled.strips.actions}
    assert all("not_shower_on" in strips[g.name].pre for g in opening)
    # closing it needs nothing of the shower: the invariant holds after it whatever the shower does
    closing = [g for g in compiled.actions if g.kb_m_action == "close_door3"]
    assert closing and all(name != "shower_on" for g in closing for name, _ in g.pre)


# --------------------------------------------------------------------------- the factored planner


def test_factored_plan_refuses_a_plan_that_fails_on_the_whole_task(monkeypatch):
    """Mutant killed: factored_plan's final simulation on the whole task disabled."""
    task = read_task(ROOT / "tests" / "fixtures" / "factored" / "relay" / "domain.pddl",
                     ROOT / "tests" / "fixtures" / "factored" / "relay" / "problem.pddl")
    partition = build_partition(task, "min-fill")
    steps = fp.factored_plan(task, partition).steps
    assert fp._replay(task, steps) == ""
    # a search that loses its last step: the messages between nodes looked fine, the whole task says no
    solve = fp.RootSolver.solve
    monkeypatch.setattr(fp.RootSolver, "solve", lambda self, init: solve(self, init)[:-1])
    with pytest.raises(AssertionError, match="does not solve the task: the goal does not hold"):
        fp.factored_plan(task, partition)
    monkeypatch.setattr(fp.RootSolver, "solve", lambda self, init: list(reversed(solve(self, init))))
    with pytest.raises(AssertionError, match=r"does not solve the task: step 1 \(switch-off\) is not applicable"):
        fp.factored_plan(task, partition)


# --------------------------------------------------------------------------- decode's provenance check


def plan_inputs(tmp_path: Path, domain_hash: str, problem_hash: str, provenance: bool = True):
    plan = tmp_path / "plan.txt"
    line = f"; cpmp: planned for domain.pddl sha256={domain_hash} problem.pddl sha256={problem_hash}\n"
    plan.write_text("(go)\n; cost = 1 (unit cost)\n" + (line if provenance else ""))
    return decode.DecodeInputs(plan=plan, merge=tmp_path / "merge.json", kb_m=tmp_path / "kb_m.json",
                               tree=tmp_path / "tree.npz", scene=PHONE_SCENE)


def test_decode_refuses_a_plan_for_another_problem(tmp_path):
    """Mutant killed: decode's provenance check compares the domain's hash only."""
    made = SimpleNamespace(outputs={"domain.pddl": "d" * 64, "problem.pddl": "b" * 64})  # the merge record's part it reads
    assert decode._check_plan_provenance(plan_inputs(tmp_path, "d" * 64, "b" * 64), made) is None
    with pytest.raises(InputError, match="another problem.pddl than the one"):
        decode._check_plan_provenance(plan_inputs(tmp_path, "d" * 64, "c" * 64), made)
    with pytest.raises(InputError, match="another domain.pddl than the one"):
        decode._check_plan_provenance(plan_inputs(tmp_path, "e" * 64, "b" * 64), made)
    # a plan without the line is decoded, with a warning naming the plan and merge.json
    warning = decode._check_plan_provenance(plan_inputs(tmp_path, "d" * 64, "b" * 64, provenance=False), made)
    assert str(tmp_path / "plan.txt") in warning and "merge.json" in warning


# --------------------------------------------------------------------------- more, found by mutmut (docs/mutation.md)


def test_a_task_must_start_the_doors_as_the_scene_does():
    kb = load_kb(GLASSHOUSE_KB)
    tasks = GLASSHOUSE_KB.with_name("glasshouse.tasks.yaml")
    task = load_tasks(tasks, kb)["water_and_light"]
    opened = type(task)(task.name, task.description, ("door3_open",), task.goal)
    with pytest.raises(InputError) as info:
        compile_merge(glasshouse_kb_m(), kb, opened, str(tasks))
    assert info.value.where == f"{tasks}: water_and_light.init"
    assert "'door3_open' is false where exploration started (free)" in str(info.value)


def test_an_edge_gives_the_same_points_walked_either_way():
    """Between two graph vertices the points are the ones explore certified, bit for bit, in both directions."""
    from cpmp_cli.replay.smooth import motion_points

    rng = np.random.default_rng(5)
    for _ in range(20):
        a, b = rng.uniform(-2, 2, 5), rng.uniform(-2, 2, 5)
        forward, backward = motion_points(a, b, 3, 8, STEP), motion_points(b, a, 8, 3, STEP)
        assert np.array_equal(forward, backward[::-1])


def test_a_group_is_at_least_one_true_only_if_no_action_can_empty_it():
    """factored's analysis: {p, not_p} keeps a true member unless an action deletes p without adding not_p."""
    from cpmp_cli.pddl.task import StripsAction

    group = frozenset({"p", "not_p"})
    swap = StripsAction("swap", ("p",), ("not_p",), ("p",))
    drop = StripsAction("drop", ("p",), (), ("p",))
    redundant = StripsAction("redundant", ("not_p",), (), ("p",))  # deletes p only while not_p holds
    assert fp._at_least_one(group, [swap], {"p"})
    assert fp._at_least_one(group, [redundant], {"p"})
    assert not fp._at_least_one(group, [drop], {"p"})
    assert not fp._at_least_one(group, [swap], set())


def test_factored_plan_reports_its_time_and_separators():
    task = read_task(ROOT / "tests" / "fixtures" / "factored" / "relay" / "domain.pddl",
                     ROOT / "tests" / "fixtures" / "factored" / "relay" / "problem.pddl")
    partition = build_partition(task, "min-fill")
    result = fp.factored_plan(task, partition)
    assert isinstance(result.seconds, float) and result.seconds > 0
    assert result.nodes
    for stats in result.nodes:  # the separator as a bit width over the node's own atoms
        assert isinstance(stats.separator, int) and 0 <= stats.separator <= stats.bag


def test_plan_names_the_signal_that_killed_an_external_planner(tmp_path):
    from cpmp_cli.errors import ToolFailedError
    from cpmp_cli.planning.plan import run_plan

    folder = ROOT / "tests" / "fixtures" / "factored" / "relay"
    suicide = f"{sys.executable} -c 'import os, signal; os.kill(os.getpid(), signal.SIGKILL)' {{domain}} {{problem}} {{plan}}"
    with pytest.raises(ToolFailedError, match="was killed by SIGKILL"):
        run_plan(folder / "domain.pddl", folder / "problem.pddl", tmp_path, planner="external", command=suicide,
                 time_limit=60)


def test_plan_passes_on_the_factored_planner_s_input_error(tmp_path):
    """The factored planner runs in a child; its InputError comes back with the item and the words."""
    from cpmp_cli.planning.plan import run_plan

    folder = ROOT / "tests" / "fixtures" / "factored" / "derived"
    with pytest.raises(InputError) as info:
        run_plan(folder / "domain.pddl", folder / "problem.pddl", tmp_path, planner="factored", time_limit=60)
    assert info.value.where == "--planner factored"
    assert "derived predicates are not supported" in str(info.value)


def test_replay_counts_every_gap_and_an_empty_path_lasts_nothing(phone_sim, tmp_path):
    kb, task = tiny_kb(tmp_path, None)
    there = into_zone(phone_sim, "key1")
    holes = np.delete(there, [10, 11, 40, 41], axis=0)  # two jumps of three steps
    result = decode.replay(path_record(phone_sim, [(holes, ["touching(key1)"])]), phone_sim, kb, task)
    assert result["gaps"] == 2 and result["first_gap"]["sample"] == 10 and not result["ok"]
    empty = {**path_record(phone_sim, []), "trajectory": {"samples": []}}
    result = decode.replay(empty, phone_sim, kb, task)
    assert result["duration"] == 0.0 and result["states_checked"] == 0


def test_replay_records_a_door_operated_from_closed_to_open():
    spec = load_scene(ROOT / "scenes" / "glasshouse")
    sim = Simulator(spec)
    kb = load_kb(GLASSHOUSE_KB)
    task = load_tasks(GLASSHOUSE_KB.with_name("glasshouse.tasks.yaml"), kb)["water_and_light"]
    doors = [o.name for o in spec.articulated]
    swing = np.linspace(0.0, -1.5, 76)  # door1's closed -> open, 0.02 rad apart
    samples = [{"mode": 0, "objects": [float(v) if d == "door1" else 0.0 for d in doors], "q": list(spec.home),
                "step": 1, "t": float(k)} for k, v in enumerate(swing)]
    path = {"joints": list(spec.joints), "articulated": doors, "mode_states": [["closed"] * len(doors)],
            "step_length": STEP, "steps": [{"step": 1, "events": ["open(door1)"]}], "trajectory": {"samples": samples}}
    result = decode.replay(path, sim, kb, task)
    (operated,) = result["operated"]
    assert {k: operated[k] for k in ("step", "object", "from", "to", "samples")} == {
        "step": 1, "object": "door1", "from": "closed", "to": "open", "samples": 76}
    assert result["rules_fired"][0]["events"] == ["open(door1)"]


def test_binarize_chains_helpers_named_base_plus_1_plus_2():
    """A node with four children keeps one and hands the rest to helpers <base>+1, <base>+2 (its docstring)."""
    root = fp.TreeNode("n0", {"a", "b", "c", "d"}, [])
    for k, atom in enumerate("abcd", start=1):
        root.children.append(fp.TreeNode(f"n{k}", {atom}, [], [], root))
    fp._binarize(root, "n0", 1)
    nodes, todo = [], [root]
    while todo:
        node = todo.pop()
        assert len(node.children) <= 2 and all(child.parent is node for child in node.children)
        nodes.append(node.id)
        todo += node.children
    assert sorted(n for n in nodes if "+" in n) == ["n0+1", "n0+2"]
    assert sorted(n for n in nodes if "+" not in n) == ["n0", "n1", "n2", "n3", "n4"]
