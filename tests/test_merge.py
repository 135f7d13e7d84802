"""Γ(KB_M, KB_O): the compiled STRIPS task must behave like the KB's physical semantics.

The reference semantics here is written from the raw YAML, independently of
cpmp_cli.symbolic.kb and of the compiler: when a move causes events, every rule
triggered by one of them whose pre holds before the move fires.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from pyperplan.planner import HEURISTICS, SEARCHES, search_plan

from cpmp_cli.pddl import formula as fm
from cpmp_cli.errors import InputError
from cpmp_cli.symbolic.kb import load_kb, load_tasks
from cpmp_cli.symbolic.merge import compile_merge, run_merge
from cpmp_cli.symbolic.kb_m import load_kb_m
from cpmp_cli.pddl.task import UniqueNames
from cpmp_cli.symbolic.naive import naive_kb_m
from cpmp_cli.pddl.task import at_region, simulate

ROOT = Path(__file__).resolve().parents[1]
PHONE = ROOT / "kb" / "phone.yaml"
PHONE_TASKS = ROOT / "kb" / "phone.tasks.yaml"
BUTTONS = ("a", "b", "c", "call", "key1", "key2", "lock", "unlock")


# --------------------------------------------------------------------------- fixtures


def write_kb_m(path: Path, objects, touched=None, scene="phone") -> Path:
    """A kb_m.json in the contract format: a free region and a touch_<o> region per touched object."""
    touched = list(objects if touched is None else touched)
    regions = [{"name": "free", "labels": [], "mode": "default", "vertices": 500, "representative": 0}]
    actions = []
    for i, obj in enumerate(touched, start=1):
        region = f"touch_{obj}"
        regions.append(
            {"name": region, "labels": [f"touching({obj})"], "mode": "default", "vertices": 9, "representative": i}
        )
        actions.append({"name": f"go_free_to_{region}", "from": "free", "to": region,
                        "events": [f"touching({obj})"], "edges": [[i, True]]})
        actions.append({"name": f"go_{region}_to_free", "from": region, "to": "free",
                        "events": [f"released({obj})"], "edges": [[i, False]]})
    data = {
        "format": "cpmp.kb_m", "version": 1, "inputs": {"tree.npz": "0" * 64}, "scene": scene,
        "objects": sorted(objects), "touched": sorted(touched),
        "unreachable": sorted(set(objects) - set(touched)), "home_region": "free",
        "regions": regions, "actions": actions,
    }
    path.write_text(json.dumps(data, indent=2))
    return path


@pytest.fixture
def phone_kb_m(tmp_path) -> Path:
    return write_kb_m(tmp_path / "kb_m.json", BUTTONS)


def pyperplan_plan(out: Path) -> list[str] | None:
    plan = search_plan(str(out / "domain.pddl"), str(out / "problem.pddl"), SEARCHES["gbf"], HEURISTICS["hff"])
    return None if plan is None else [op.name.strip("()") for op in plan]


def merge(tmp_path: Path, kb_m: Path, task: str, kb=PHONE, tasks=PHONE_TASKS, flavour="strips", sub=None):
    out = tmp_path / (sub or f"{task}-{flavour}")
    result = run_merge(kb_m, kb, tasks, task, out, flavour)
    return result, out, json.loads((out / "merge.json").read_text())


# --------------------------------------------------------------------------- reference semantics


@dataclass(frozen=True)
class RefRule:
    name: str
    on: str
    pre: fm.Formula
    eff: tuple[tuple[str, bool], ...]


@dataclass(frozen=True)
class Reference:
    rules: tuple[RefRule, ...]
    invariants: tuple[fm.Formula, ...]
    derived: dict

    def truth(self, f: fm.Formula, state: dict) -> bool:
        """Evaluate with derived propositions looked up by their definitions."""
        if isinstance(f, fm.Var) and f.name in self.derived:
            return self.truth(self.derived[f.name], state)
        if isinstance(f, fm.Var):
            return state[f.name]
        if isinstance(f, fm.Const):
            return f.value
        if isinstance(f, fm.Not):
            return not self.truth(f.arg, state)
        values = [self.truth(a, state) for a in f.args]
        return all(values) if isinstance(f, fm.And) else any(values)

    def step(self, state: dict, events) -> tuple[dict, list[str]]:
        fired = [r for r in self.rules if r.on in events and self.truth(r.pre, state)]
        after = dict(state)
        for rule in fired:
            after.update(dict(rule.eff))
        return after, [r.name for r in fired]

    def keeps_invariants(self, state: dict) -> bool:
        return all(self.truth(inv, state) for inv in self.invariants)


def _literals(eff) -> tuple[tuple[str, bool], ...]:
    items = eff if isinstance(eff, list) else eff.split(" and ")
    return tuple((i.strip()[4:].strip(), False) if i.strip().startswith("not ") else (i.strip(), True) for i in items)


def reference(kb_path: Path) -> Reference:
    # BaseLoader keeps every scalar a string (so the key `on` stays "on").
    raw = yaml.load(kb_path.read_text(), Loader=yaml.BaseLoader)
    rules = tuple(
        RefRule(r["name"], r["on"], fm.parse(r.get("pre", "true"), "ref"), _literals(r["eff"])) for r in raw["rules"]
    )
    axioms = raw.get("axioms", {})
    invariants = tuple(fm.parse(t, "ref") for t in axioms.get("invariants", []))
    derived = {n: fm.parse(t, "ref") for n, t in axioms.get("derived", {}).items()}
    return Reference(rules, invariants, derived)


def replay(kb_path, tasks_path, task, kb_m_path, record, plan) -> dict:
    """Run ``plan`` with the physical semantics; check each step's record and every invariant."""
    ref = reference(kb_path)
    raw_tasks = yaml.load(tasks_path.read_text(), Loader=yaml.BaseLoader)
    kb_m = json.loads(kb_m_path.read_text())
    moves = {a["name"]: a for a in kb_m["actions"]}
    state = {p: p in raw_tasks[task]["init"] for p in record["kb"]["propositions"]}
    region = kb_m["home_region"]
    assert ref.keeps_invariants(state)
    for name in plan:
        info = record["actions"][name]
        if info["kb_m_action"] is None:
            assert name.startswith("reach_goal_")
            continue
        move = moves[info["kb_m_action"]]
        assert move["from"] == region, f"{name} starts in {move['from']}, robot is in {region}"
        state, fired = ref.step(state, move["events"])
        assert sorted(fired) == sorted(info["rules"]), f"{name}: physically fired {fired}"
        assert ref.keeps_invariants(state), f"{name} breaks an invariant: {state}"
        region = move["to"]
    assert ref.truth(fm.parse(raw_tasks[task]["goal"], "ref"), state), f"goal not reached: {state}"
    return state


# --------------------------------------------------------------------------- the phone


def test_outputs_parse_with_unified_planning_and_pyperplan(tmp_path, phone_kb_m):
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None
    result, out, record = merge(tmp_path, phone_kb_m, "call_all")
    problem = PDDLReader().parse_problem(str(out / "domain.pddl"), str(out / "problem.pddl"))
    assert len(problem.actions) == result.actions == len(record["actions"])
    # regions are the constants of the one unary fluent `at`; the KB's propositions are nullary
    regions = {o.name for o in problem.all_objects}
    nullary = [f for f in problem.fluents if f.arity == 0]
    assert [f.name for f in problem.fluents if f.arity] == ["at"]
    assert len(nullary) + len(regions) == result.propositions
    assert "(:requirements :strips)" in (out / "domain.pddl").read_text()
    assert pyperplan_plan(out)


@pytest.mark.parametrize("task", ["call_all", "call_b", "unlock_only", "call_all_derived"])
def test_plans_reach_the_goal_under_the_physical_semantics(tmp_path, phone_kb_m, task):
    _, out, record = merge(tmp_path, phone_kb_m, task)
    plan = pyperplan_plan(out)
    assert plan, f"pyperplan found no plan for {task}"
    final = replay(PHONE, PHONE_TASKS, task, phone_kb_m, record, plan)
    if task.startswith("call_all"):
        # Three calls, each after key1, key2 and unlock: at least 3 * 5 pushes.
        assert sum(name.startswith("go_free_to_") for name in plan) >= 15
        assert final["called_a"] and final["called_b"] and final["called_c"]


def test_plan_validates_with_unified_planning(tmp_path, phone_kb_m):
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import PlanValidator, get_environment

    get_environment().credits_stream = None
    _, out, _ = merge(tmp_path, phone_kb_m, "call_b")
    plan_file = out / "plan.txt"
    plan_file.write_text("".join(f"({name})\n" for name in pyperplan_plan(out)))
    reader = PDDLReader()
    problem = reader.parse_problem(str(out / "domain.pddl"), str(out / "problem.pddl"))
    with PlanValidator(name="sequential_plan_validator") as validator:
        assert validator.validate(problem, reader.parse_plan(problem, str(plan_file))).status.name == "VALID"


def _strips_state(strips, region: str, state: dict) -> frozenset[str]:
    atoms = {at_region(region)} | {p for p, v in state.items() if v}
    return frozenset(atoms | {p for p in strips.propositions if p.startswith("not_") and not state.get(p[4:], True)})


def _check_compiled_matches_physics(kb_path: Path, kb_m_path: Path, tasks_path: Path, task: str):
    """For every move and every state the invariants allow, the applicable compiled actions
    produce exactly the physical successor, and none applies if that successor breaks an invariant."""
    kb = load_kb(kb_path)
    chosen = load_tasks(tasks_path, kb)[task]
    compiled = compile_merge(load_kb_m(kb_m_path), kb, chosen, str(tasks_path))
    ref = reference(kb_path)
    by_move: dict[str, list] = {}
    for g, a in zip(compiled.actions, compiled.strips.actions):
        assert g.name == a.name
        by_move.setdefault(g.kb_m_action, []).append(a)
    moves = json.loads(kb_m_path.read_text())["actions"]
    names = kb.proposition_names
    for values in itertools.product([False, True], repeat=len(names)):
        state = dict(zip(names, values))
        if not ref.keeps_invariants(state):
            continue
        for move in moves:
            before = _strips_state(compiled.strips, move["from"], state)
            after, _ = ref.step(state, move["events"])
            applicable = [a for a in by_move[move["name"]] if set(a.pre) <= before and not set(a.pre_neg) & before]
            if not ref.keeps_invariants(after):
                assert not applicable, f"{move['name']} in {state} breaks an invariant"
                continue
            assert applicable, f"no compiled action for {move['name']} in {state}"
            expected = _strips_state(compiled.strips, move["to"], after)
            for a in applicable:
                assert (before - set(a.delete)) | set(a.add) == expected, f"{a.name} in {state}"


def test_every_compiled_action_matches_the_physical_semantics(phone_kb_m):
    _check_compiled_matches_physics(PHONE, phone_kb_m, PHONE_TASKS, "call_all")


def test_merge_json_layout(tmp_path, phone_kb_m):
    result, out, record = merge(tmp_path, phone_kb_m, "call_b")
    assert record["format"] == "cpmp.merge" and record["version"] == 1
    assert set(record["inputs"]) == {"kb_m.json", "kb", "tasks"}
    assert record["task"] == "call_b" and record["flavour"] == "strips"
    assert record["task_def"] == {"description": "call number B", "init": ["locked"], "goal": "called_b"}
    assert record["kb"] == load_kb(PHONE).to_json()
    domain = (out / "domain.pddl").read_text()
    declared = {line.split()[1] for line in domain.splitlines() if line.strip().startswith("(:action")}
    assert declared == set(record["actions"])
    assert record["actions"]["go_touch_b_to_free"] == {"kb_m_action": "go_touch_b_to_free", "rules": []}
    assert record["actions"]["go_free_to_touch_b__select_b"] == {
        "kb_m_action": "go_free_to_touch_b", "rules": ["select_b"]
    }
    assert all(r["status"] == "kept" and r["actions"] for r in record["rules"])
    assert result.rules_kept == 10 and result.rules_dropped == 0
    assert record["complements"]["not_locked"] == "locked"
    assert "10 rules kept, 0 dropped" in result.summary()


def test_merge_is_deterministic(tmp_path, phone_kb_m):
    _, first, _ = merge(tmp_path, phone_kb_m, "call_all", sub="one")
    _, second, _ = merge(tmp_path, phone_kb_m, "call_all", sub="two")
    for name in ("domain.pddl", "problem.pddl", "merge.json"):
        assert (first / name).read_bytes() == (second / name).read_bytes(), name


# --------------------------------------------------------------------------- dropped rules


def test_unreachable_object_drops_its_rule_and_call_all_becomes_unsolvable(tmp_path):
    kb_m = write_kb_m(tmp_path / "kb_m.json", BUTTONS, touched=[b for b in BUTTONS if b != "b"])
    result, out, record = merge(tmp_path, kb_m, "call_all")
    rules = {r["name"]: r for r in record["rules"]}
    assert rules["select_b"]["status"] == "dropped"
    assert rules["select_b"]["reason"] == "b was never touched during exploration"
    assert rules["select_b"]["actions"] == []
    assert result.dropped == (("select_b", "b was never touched during exploration"),)
    assert rules["call_b"]["status"] == "kept"
    assert pyperplan_plan(out) is None
    # The other numbers can still be called.
    _, out_a, record_a = merge(tmp_path, kb_m, "unlock_only")
    assert replay(PHONE, PHONE_TASKS, "unlock_only", kb_m, record_a, pyperplan_plan(out_a))


def test_object_missing_from_the_scene_is_reported(tmp_path):
    kb_m = write_kb_m(tmp_path / "kb_m.json", [b for b in BUTTONS if b != "c"])
    result, _, record = merge(tmp_path, kb_m, "call_b")
    rules = {r["name"]: r for r in record["rules"]}
    assert rules["select_c"]["reason"] == "object c is not in the scene"
    assert result.rules_dropped == 1


def test_a_rule_on_a_misspelt_object_suggests_the_scene_s(tmp_path):
    kb_m = write_kb_m(tmp_path / "kb_m.json", BUTTONS)
    kb = tmp_path / "phone.yaml"
    kb.write_text(PHONE.read_text().replace("on: touching(key1)", "on: touching(key11)", 1))
    _, _, record = merge(tmp_path, kb_m, "call_b", kb=kb)
    reasons = {r["name"]: r["reason"] for r in record["rules"]}
    assert "object key11 is not in the scene (did you mean 'key1'?)" in reasons.values()


# --------------------------------------------------------------------------- invariants, goals, flavours

SHOWER = """\
name: bathroom
propositions:
  shower_on: water runs from the shower
  door3_open: door3 is open
  light_on: the light is on
rules:
  - {name: shower_start, on: touching(shower_button), pre: not shower_on, eff: shower_on}
  - {name: shower_stop, on: touching(shower_button), pre: shower_on, eff: not shower_on}
  - {name: door_open, on: touching(door3_handle), pre: not door3_open, eff: door3_open}
  - {name: door_close, on: touching(door3_handle), pre: door3_open, eff: not door3_open}
  - {name: light_switch, on: touching(light_button), pre: not light_on, eff: light_on}
axioms:
  invariants:
    - not shower_on or not door3_open
  derived:
    beans_cared: light_on and shower_on
"""

SHOWER_TASKS = """\
shower:
  init: [door3_open]
  goal: shower_on
either:
  init: [door3_open]
  goal: shower_on and not door3_open or light_on and not shower_on
beans:
  init: [door3_open]
  goal: beans_cared
"""

SHOWER_OBJECTS = ("door3_handle", "light_button", "shower_button")


@pytest.fixture
def bathroom(tmp_path):
    kb = tmp_path / "bathroom.yaml"
    kb.write_text(SHOWER)
    tasks = tmp_path / "bathroom.tasks.yaml"
    tasks.write_text(SHOWER_TASKS)
    return kb, tasks, write_kb_m(tmp_path / "bath_kb_m.json", SHOWER_OBJECTS, scene="bathroom")


def test_invariant_is_never_broken_by_a_plan(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    _, out, record = merge(tmp_path, kb_m, "shower", kb=kb, tasks=tasks)
    plan = pyperplan_plan(out)
    replay(kb, tasks, "shower", kb_m, record, plan)
    # The shortest physical plan would start the shower with door3 open; the compiled
    # invariant forces the door to be closed first.
    assert plan.index("go_free_to_touch_door3_handle__door_close") < plan.index(
        "go_free_to_touch_shower_button__shower_start"
    )
    _check_compiled_matches_physics(kb, kb_m, tasks, "shower")


def test_invariant_broken_initially_is_an_input_error(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    tasks.write_text("wet:\n  init: [door3_open, shower_on]\n  goal: light_on\n")
    with pytest.raises(InputError, match=r"wet\.init: the initial state breaks invariant"):
        run_merge(kb_m, kb, tasks, "wet", tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_disjunctive_goal_gets_goal_actions(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    _, out, record = merge(tmp_path, kb_m, "either", kb=kb, tasks=tasks)
    assert "(:goal (and (goal_reached)))" in (out / "problem.pddl").read_text()
    goal_actions = sorted(n for n, a in record["actions"].items() if a["kb_m_action"] is None)
    assert goal_actions == ["reach_goal_1", "reach_goal_2"]
    plan = pyperplan_plan(out)
    assert plan[-1].startswith("reach_goal_")
    replay(kb, tasks, "either", kb_m, record, plan)


def test_derived_goal_is_expanded_for_strips(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    _, out, record = merge(tmp_path, kb_m, "beans", kb=kb, tasks=tasks)
    assert "beans_cared" not in (out / "domain.pddl").read_text() + (out / "problem.pddl").read_text()
    replay(kb, tasks, "beans", kb_m, record, pyperplan_plan(out))


def _fast_downward(out: Path) -> list[str] | None:
    try:
        from importlib.resources import files

        driver = files("up_fast_downward") / "downward" / "fast-downward.py"
    except ModuleNotFoundError:
        return None
    proc = subprocess.run(
        [sys.executable, str(driver), "--alias", "lama-first", "--plan-file", str(out / "plan.sas"),
         str(out / "domain.pddl"), str(out / "problem.pddl")],
        capture_output=True, text=True, timeout=120, cwd=out,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return [line.strip().strip("()").strip() for line in (out / "plan.sas").read_text().splitlines()
            if line.startswith("(")]


def _fd_search(out: Path, search: str) -> list[str]:
    """Fast Downward's plan with an explicit search (e.g. ``astar(lmcut())``, which allows no axioms)."""
    from importlib.resources import files

    driver = files("up_fast_downward") / "downward" / "fast-downward.py"
    proc = subprocess.run(
        [sys.executable, str(driver), "--plan-file", str(out / "plan.sas"),
         str(out / "domain.pddl"), str(out / "problem.pddl"), "--search", search],
        capture_output=True, text=True, timeout=120, cwd=out,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return [line.strip().strip("()").strip() for line in (out / "plan.sas").read_text().splitlines()
            if line.startswith("(")]


def test_adl_flavour_inlines_a_derived_goal_nothing_else_reads(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    _, out, record = merge(tmp_path, kb_m, "beans", kb=kb, tasks=tasks, flavour="adl")
    domain = (out / "domain.pddl").read_text()
    assert "beans_cared" not in domain and ":derived" not in domain
    assert "(:requirements :strips :negative-preconditions)" in domain
    assert "not_" not in domain and record["complements"] == {}
    assert "(:goal (and (light_on) (shower_on)))" in (out / "problem.pddl").read_text()
    compiled = compile_merge(load_kb_m(kb_m), load_kb(kb), load_tasks(tasks, load_kb(kb))["beans"], str(tasks), "adl")
    plan = _fd_search(out, "astar(lmcut())")  # an optimal configuration: no axioms allowed
    assert simulate(compiled.strips, plan).ok
    replay(kb, tasks, "beans", kb_m, record, plan)


def test_adl_flavour_keeps_the_derived_predicates_a_rule_reads(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    kb.write_text(SHOWER.replace(
        "  - {name: light_switch",
        "  - {name: sing, on: touching(light_button), pre: ready, eff: sung}\n  - {name: light_switch",
    ).replace("  light_on: the light is on\n", "  light_on: the light is on\n  sung: the robot sang\n")
     + "    ready: beans_cared\n")  # read by a rule, and reads beans_cared: both are kept
    tasks.write_text(SHOWER_TASKS + "wet:\n  init: []\n  goal: beans_cared and sung\n")
    _, out, record = merge(tmp_path, kb_m, "wet", kb=kb, tasks=tasks, flavour="adl")
    domain = (out / "domain.pddl").read_text()
    assert "(:derived (beans_cared) (and (light_on) (shower_on)))" in domain
    assert "(:derived (ready) (and (beans_cared)))" in domain
    assert "(:requirements :strips :negative-preconditions :derived-predicates)" in domain
    assert "(:goal (and (beans_cared) (sung)))" in (out / "problem.pddl").read_text()
    plan = _fast_downward(out)
    if plan is None:
        pytest.skip("up-fast-downward is not installed")
    replay(kb, tasks, "wet", kb_m, record, plan)


def test_adl_without_negation_or_derived_is_plain_strips(tmp_path, phone_kb_m):
    """call_b with only positive rule preconditions left: no requirement beyond :strips."""
    kb = tmp_path / "pos.yaml"
    kb.write_text(
        "name: pos\npropositions:\n  pressed: a was pressed\n"
        "rules:\n  - {name: press, on: touching(a), pre: true, eff: pressed}\n"
        "axioms:\n  derived:\n    done: pressed\n"
    )
    tasks = tmp_path / "pos.tasks.yaml"
    tasks.write_text("go:\n  init: []\n  goal: done\n")
    _, out, _ = merge(tmp_path, phone_kb_m, "go", kb=kb, tasks=tasks, flavour="adl")
    domain = (out / "domain.pddl").read_text()
    assert "(:requirements :strips)" in domain and "done" not in domain
    assert pyperplan_plan(out) is not None  # pyperplan reads only :strips


def test_pddl_simulate_agrees_with_pyperplan(tmp_path, phone_kb_m):
    kb = load_kb(PHONE)
    task = load_tasks(PHONE_TASKS, kb)["call_all"]
    compiled = compile_merge(load_kb_m(phone_kb_m), kb, task, str(PHONE_TASKS))
    _, out, _ = merge(tmp_path, phone_kb_m, "call_all")
    plan = pyperplan_plan(out)
    assert simulate(compiled.strips, plan).ok
    assert not simulate(compiled.strips, plan[:-1]).goal_reached
    broken = simulate(compiled.strips, plan[1:])
    assert broken.failed_step == 0 and "precondition" in broken.failure


# --------------------------------------------------------------------------- bad inputs


def test_conflicting_rules_name_both(tmp_path, bathroom):
    kb, tasks, kb_m = bathroom
    kb.write_text(SHOWER.replace(
        "  - {name: light_switch",
        "  - {name: light_off, on: touching(light_button), pre: true, eff: not light_on}\n  - {name: light_switch",
    ))
    with pytest.raises(InputError, match="rules 'light_off' and 'light_switch' can fire together") as info:
        run_merge(kb_m, kb, tasks, "shower", tmp_path / "out")
    assert info.value.where == str(kb)


def test_bad_kb_m_names_the_item(tmp_path):
    path = write_kb_m(tmp_path / "kb_m.json", BUTTONS)
    data = json.loads(path.read_text())
    data["actions"][0]["to"] = "nowhere"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"kb_m\.json: actions\[0\]\.to: unknown region 'nowhere'"):
        run_merge(path, PHONE, PHONE_TASKS, "call_b", tmp_path / "out")


def test_unknown_task_and_flavour(tmp_path, phone_kb_m):
    with pytest.raises(InputError, match="known tasks: call_all, call_all_derived, call_b, unlock_only"):
        run_merge(phone_kb_m, PHONE, PHONE_TASKS, "call_d", tmp_path / "out")
    with pytest.raises(InputError, match="unknown flavour 'pddl3'"):
        run_merge(phone_kb_m, PHONE, PHONE_TASKS, "call_b", tmp_path / "out", "pddl3")


def test_naive_encoding_has_no_no_op_actions_and_its_own_domain_name(tmp_path, phone_kb_m):
    out = tmp_path / "naive"
    run_merge(phone_kb_m, PHONE, PHONE_TASKS, "call_all", out, naive=True)
    domain, problem = (out / "domain.pddl").read_text(), (out / "problem.pddl").read_text()
    assert "(define (domain cpmp-phone-naive)" in domain and "(:domain cpmp-phone-naive)" in problem
    assert ":effect (and)" not in domain  # LPG crashes on it, UP's writer drops it
    record = json.loads((out / "merge.json").read_text())
    assert record["encoding"] == "naive" and all(not n.endswith("__idle") for n in record["actions"])
    plan = pyperplan_plan(out)
    compiled = compile_merge(
        naive_kb_m(load_kb_m(phone_kb_m)),
        load_kb(PHONE), load_tasks(PHONE_TASKS, load_kb(PHONE))["call_all"], str(PHONE_TASKS), naive=True,
    )
    assert plan is not None and simulate(compiled.strips, plan).ok


# --------------------------------------------------------------------------- --prune

EXCLUSIVE = """\
name: exclusive
propositions: {p: set by a unless q, q: set by b unless p, r: needs p and q, s: never set}
rules:
  - {name: make_p, on: touching(a), pre: not q, eff: p}
  - {name: make_q, on: touching(b), pre: not p, eff: q}
  - {name: make_r, on: touching(c), pre: p and q, eff: r}
  - {name: make_r_too, on: touching(d), pre: s, eff: r}
"""


def _applicable_somewhere(task) -> set[str]:
    """Independent of cpmp_cli.pddl.task's search: breadth-first over plans, each applied by simulate."""
    plans, seen, used = [[]], {frozenset(task.init)}, set()
    while plans:
        plan = plans.pop(0)
        for a in task.actions:
            run = simulate(task, plan + [a.name])
            if run.failed_step is None:
                used.add(a.name)
                if run.states[-1] not in seen:
                    seen.add(run.states[-1])
                    plans.append(plan + [a.name])
    return used


@pytest.fixture
def exclusive(tmp_path):
    kb = tmp_path / "exclusive.yaml"
    kb.write_text(EXCLUSIVE)
    tasks = tmp_path / "exclusive.tasks.yaml"
    tasks.write_text("both:\n  init: []\n  goal: p\n")
    return kb, tasks, write_kb_m(tmp_path / "kb_m.json", ("a", "b", "c", "d"), scene="exclusive")


def _compiled(kb, tasks, kb_m, prune, flavour="strips"):
    loaded = load_kb(kb)
    return compile_merge(load_kb_m(kb_m), loaded, load_tasks(tasks, loaded)["both"], str(tasks), flavour, prune=prune)


@pytest.mark.parametrize("flavour", ["strips", "adl"])  # adl: negative preconditions stay negative
def test_prune_drops_exactly_the_actions_no_reachable_state_uses(tmp_path, exclusive, flavour):
    kb, tasks, kb_m = exclusive
    full = _compiled(kb, tasks, kb_m, prune=False, flavour=flavour).strips
    used = _applicable_somewhere(full)
    result = run_merge(kb_m, kb, tasks, "both", tmp_path / "pruned", flavour, prune=True)
    record = json.loads((tmp_path / "pruned" / "merge.json").read_text())
    assert record["pruned"]["method"] == "exact"
    assert set(record["pruned"]["actions"]) == {a.name for a in full.actions} - used
    assert {"go_free_to_touch_c__make_r", "go_free_to_touch_d__make_r_too"} <= set(record["pruned"]["actions"])
    assert record["counts"]["pruned_actions"] == len(record["pruned"]["actions"]) == len(result.pruning.actions)
    assert result.actions == len(full.actions) - len(record["pruned"]["actions"])
    assert not set(record["pruned"]["actions"]) & set(record["actions"])
    pruned = _compiled(kb, tasks, kb_m, prune=True, flavour=flavour).strips
    assert _applicable_somewhere(pruned) == used  # the same behaviour, fewer actions
    run_merge(kb_m, kb, tasks, "both", tmp_path / "full", flavour)
    assert _fast_downward(tmp_path / "pruned") == _fast_downward(tmp_path / "full") == ["go_free_to_touch_a__make_p"]


def test_prune_falls_back_to_the_delete_relaxation_on_large_tasks(tmp_path, exclusive, monkeypatch):
    import cpmp_cli.symbolic.merge as merge_module

    kb, tasks, kb_m = exclusive
    monkeypatch.setattr(merge_module, "EXACT_PRUNE_WORK", 1)
    compiled = _compiled(kb, tasks, kb_m, prune=True)
    # p and q are never true together, but each can be: only s's rule is provably dead
    assert compiled.pruning.method == "relaxed" and compiled.pruning.states is None
    assert compiled.pruning.actions == ("go_free_to_touch_d__make_r_too",)


def test_without_prune_merge_json_has_no_pruning_record(tmp_path, exclusive):
    kb, tasks, kb_m = exclusive
    run_merge(kb_m, kb, tasks, "both", tmp_path / "out")
    record = json.loads((tmp_path / "out" / "merge.json").read_text())
    assert "pruned" not in record and "pruned_actions" not in record["counts"]
    assert "go_free_to_touch_c__make_r" in record["actions"]


def test_prune_on_the_command_line_says_what_it_did(tmp_path, exclusive):
    from conftest import run_cpmp

    kb, tasks, kb_m = exclusive
    done = run_cpmp("merge", kb_m, "--kb", kb, "--tasks", tasks, "--task", "both", "--out", tmp_path / "o", "--prune")
    assert "(2 pruned: exact, " in done.stderr


def test_adl_files_with_negative_preconditions_alone_read_in_unified_planning_and_tarski(tmp_path, phone_kb_m):
    """The issue's complaint: every derived predicate was declared, so UP, tarski and others refused the files."""
    from tarski.io import PDDLReader as TarskiReader
    from unified_planning.io import PDDLReader

    from cpmp_cli.planning.up_run import load_task, plan_failure

    _, out, _ = merge(tmp_path, phone_kb_m, "call_all_derived", flavour="adl")
    domain, problem = out / "domain.pddl", out / "problem.pddl"
    assert "(:requirements :strips :negative-preconditions)" in domain.read_text()
    parsed = PDDLReader().parse_problem(str(domain), str(problem))
    assert "NEGATIVE_CONDITIONS" in parsed.kind.features
    reader = TarskiReader(raise_on_error=True)
    reader.parse_domain(str(domain))
    reader.parse_instance(str(problem))
    plan = _fd_search(out, "astar(lmcut())")
    assert plan_failure(load_task(domain, problem), tuple(plan)) is None


# --------------------------------------------------------------------------- found by mutation testing (docs/mutation.md)


def test_naive_merge_compiles_one_move_per_object_operation(tmp_path, phone_kb_m):
    """merge --naive: KB_O alone, every button pushed from one place; merge.json says which encoding it is."""
    cpmp = json.loads((merge(tmp_path, phone_kb_m, "call_all")[1] / "merge.json").read_text())
    assert cpmp["encoding"] == "cpmp" and "naive_moves" not in cpmp
    out = tmp_path / "naive"
    run_merge(phone_kb_m, PHONE, PHONE_TASKS, "call_all", out, naive=True)
    record = json.loads((out / "merge.json").read_text())
    assert record["encoding"] == "naive"
    assert record["naive_moves"] == {f"push_{b}": f"touching({b})" for b in BUTTONS}
    domain = (out / "domain.pddl").read_text()
    assert "go_free_to" not in domain and "push_key1" in domain


@pytest.mark.parametrize("change, where, message", [
    (lambda d: d.update(articulated={"door": {"states": "open"}}), "articulated.door", "expected a mapping with a 'states' list"),
    (lambda d: d.update(articulated=[]), ": articulated", "expected a dict, found list"),
    (lambda d: d.update(objects="a"), ": objects", "expected a list of strings, found 'a'"),
    (lambda d: d["actions"][0].update(events=[1]), "actions[0].events", "expected a list of strings, found [1]"),
    (lambda d: d["regions"][0].update(state=[]), "regions[0].state", "expected a mapping object -> state"),
    (lambda d: d["actions"][0].update(sets=["a"]), "actions[0].sets", "expected a mapping object -> state"),
    (lambda d: d.update(home_region="nowhere"), ": home_region", "unknown region 'nowhere'"),
    (lambda d: d["regions"][1].update(name="Touch A"), "regions[1].name", "expected a PDDL name, found 'Touch A'"),
    (lambda d: d.pop("actions"), "kb_m.json", "missing key 'actions'"),
])
def test_a_malformed_kb_m_names_the_item(tmp_path, change, where, message):
    """What load_kb_m checks, in-process (tests/bad_inputs runs the same through the CLI)."""
    path = write_kb_m(tmp_path / "kb_m.json", BUTTONS)
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as info:
        load_kb_m(path)
    assert info.value.where.startswith(str(path)) and info.value.where.endswith(where), info.value.where
    assert message in str(info.value)


def test_names_that_clash_are_numbered_from_2_in_the_order_taken():
    names = UniqueNames()
    assert [names.take(b) for b in ("go", "go", "press", "go")] == ["go", "go_2", "press", "go_3"]
