"""Loading KB_O and tasks files: the phone KB, the physical semantics, bad inputs."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

from cpmp_cli.pddl import formula as fm
from cpmp_cli.errors import InputError
from cpmp_cli.symbolic.kb import (
    apply_events,
    broken_invariants,
    kb_from_json,
    load_kb,
    load_tasks,
    select_task,
)

ROOT = Path(__file__).resolve().parents[1]
PHONE = ROOT / "kb" / "phone.yaml"
PHONE_TASKS = ROOT / "kb" / "phone.tasks.yaml"
BUTTONS = {"key1", "key2", "unlock", "lock", "a", "b", "c", "call"}


def test_phone_kb_loads():
    kb = load_kb(PHONE)
    assert kb.name == "phone"
    assert {r.on.obj for r in kb.rules} == BUTTONS
    assert all(meaning for _, meaning in kb.propositions)
    assert {"locked", "called_a", "called_b", "called_c"} <= set(kb.proposition_names)
    tasks = load_tasks(PHONE_TASKS, kb)
    assert {"call_all", "call_b"} <= set(tasks)
    assert tasks["call_all"].init == ("locked",)
    assert fm.to_dnf(tasks["call_all"].goal) == [{"called_a": True, "called_b": True, "called_c": True}]


def _push(kb, state, *buttons):
    for button in buttons:
        state, _ = apply_events(kb, state, [f"touching({button})"])
        assert broken_invariants(kb, state) == [], f"after {button}: {state}"
    return state


def test_phone_keypad_logic():
    kb = load_kb(PHONE)
    start = load_tasks(PHONE_TASKS, kb)["call_b"].initial_state(kb)
    # Numbers do nothing while locked, and unlock needs both keys.
    assert _push(kb, start, "b", "call") == start
    assert _push(kb, start, "key1", "unlock")["locked"]
    after = _push(kb, start, "key2", "key1", "unlock", "a", "b", "call")
    assert after["called_b"] and not after["called_a"]
    assert after["locked"], "the keypad locks itself again after a call"
    assert not any(after[f"selected_{n}"] for n in "abc")
    relocked = _push(kb, start, "key1", "key2", "unlock", "c", "lock", "call")
    assert not relocked["called_c"]


def test_released_events_fire_nothing_in_phone():
    kb = load_kb(PHONE)
    state = {p: False for p in kb.proposition_names} | {"locked": True}
    assert apply_events(kb, state, [f"released({b})" for b in BUTTONS]) == (state, ())


def test_every_reachable_phone_state_keeps_the_invariants():
    kb = load_kb(PHONE)
    start = load_tasks(PHONE_TASKS, kb)["call_all"].initial_state(kb)
    seen, frontier = {tuple(sorted(start.items()))}, [start]
    while frontier:
        state = frontier.pop()
        for button in sorted(BUTTONS):
            nxt, _ = apply_events(kb, state, [f"touching({button})"])
            assert broken_invariants(kb, nxt) == []
            key = tuple(sorted(nxt.items()))
            if key not in seen:
                seen.add(key)
                frontier.append(nxt)
    assert any(dict(s)["called_a"] and dict(s)["called_b"] and dict(s)["called_c"] for s in seen)


def test_json_round_trip_keeps_the_semantics():
    kb = load_kb(PHONE)
    again = kb_from_json(kb.to_json(), "merge.json")
    assert again.to_json() == kb.to_json()
    names = kb.proposition_names
    for values in itertools.islice(itertools.product([False, True], repeat=len(names)), 0, None, 7):
        state = dict(zip(names, values))
        for button in BUTTONS:
            events = [f"touching({button})"]
            assert apply_events(again, state, events) == apply_events(kb, state, events)


def test_derived_definitions_expand_in_dependency_order(tmp_path):
    path = _write(tmp_path, "d.yaml", BASE.replace(
        "axioms:\n", "axioms:\n  derived:\n    ready: armed and open_\n    armed: key1_pushed and not locked\n"
    ).replace("  key1_pushed:", "  open_: the lid is open\n  key1_pushed:"))
    kb = load_kb(path)
    assert kb.derived_names == ("armed", "ready")
    assert fm.props(kb.expand(fm.Var("ready"))) == {"key1_pushed", "locked", "open_"}


# --------------------------------------------------------------------------- bad inputs

BASE = """\
name: tiny
propositions:
  locked: the keypad is locked
  key1_pushed: key1 was pushed
rules:
  - name: push_key1
    on: touching(key1)
    pre: locked
    eff: key1_pushed
  - name: unlock
    on: touching(unlock)
    pre: locked and key1_pushed
    eff: [not locked, not key1_pushed]
axioms:
  invariants:
    - locked or not key1_pushed
"""

TASKS = """\
open:
  init: [locked]
  goal: not locked
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "old, new, item, expected",
    [
        ("pre: locked\n", "pre: locked\n  eff: x\n", "line", "YAML syntax error"),
        ("name: tiny", "name: tiny\nrulez: []", "bad.yaml", "unknown key 'rulez' in the knowledge base; allowed keys: name, description"),
        ("    pre: locked\n", "    effect: locked\n", "rules[0]", "unknown key 'effect' in the rule; allowed keys: name"),
        ("    eff: key1_pushed\n", "", "rules[0]", "missing key 'eff' in the rule (required keys: name, on, eff)"),
        ("name: unlock", "name: push_key1", "rules[1].name", "duplicate rule name 'push_key1'"),
        ("pre: locked\n", "pre: lokced\n", "rules[0].pre", "unknown proposition 'lokced' (did you mean 'locked'?)"),
        ("on: touching(key1)", "on: touching key1", "rules[0].on", "expected an event touching(<object>)"),
        ("on: touching(key1)", "on: touching key1", "rules[0].on", "released(<object>)"),
        ("eff: key1_pushed", "eff: key1_pushed or locked", "rules[0].eff", "conjunction of literals"),
        ("[not locked, not key1_pushed]", "[not locked, locked]", "rules[1].eff", "sets 'locked' both true and false"),
        ("[not locked, not key1_pushed]", "[not locked, not kei1_pushed]", "rules[1].eff[1]", "did you mean 'key1_pushed'"),
        ("- locked or not key1_pushed", "- locked or", "axioms.invariants[0]", "expected a proposition at column 10"),
        ("  key1_pushed: key1 was pushed", "  locked: again", "line 4", "duplicate key 'locked'"),
        ("  key1_pushed: key1 was pushed", "  at: no", "propositions.at", "reserved"),
        ("  key1_pushed: key1 was pushed", "  key1_pushed: 3", "propositions.key1_pushed", "expected a string"),
        ("invariants:", "invariant:", "axioms", "unknown key 'invariant' in axioms; allowed keys: invariants, derived"),
        ("name: tiny", "name: [tiny]", "bad.yaml: name", "expected a non-empty string"),
        ("pre: locked\n", "pre: 3\n", "rules[0].pre", "expected a formula (a string)"),
    ],
)
def test_bad_kb_names_file_and_item(tmp_path, old, new, item, expected):
    assert old in BASE
    path = _write(tmp_path, "bad.yaml", BASE.replace(old, new, 1))
    with pytest.raises(InputError) as info:
        load_kb(path)
    message = str(info.value)
    assert str(path) in message
    assert item in message
    assert expected in message


def test_derived_cycle_is_refused(tmp_path):
    text = BASE.replace("axioms:\n", "axioms:\n  derived:\n    p: q and locked\n    q: not p\n")
    with pytest.raises(InputError, match=r"axioms\.derived: .*depend on themselves: p -> q -> p"):
        load_kb(_write(tmp_path, "bad.yaml", text))


def test_effect_may_not_set_a_derived_proposition(tmp_path):
    text = BASE.replace("axioms:\n", "axioms:\n  derived:\n    open: not locked\n").replace(
        "eff: key1_pushed", "eff: open"
    )
    with pytest.raises(InputError, match=r"rules\[0\]\.eff: 'open' is a derived proposition"):
        load_kb(_write(tmp_path, "bad.yaml", text))


@pytest.mark.parametrize(
    "text, item, expected",
    [
        ("open:\n  init: [lockd]\n  goal: locked\n", "open.init[0]", "did you mean 'locked'"),
        ("open:\n  init: [key1_pushed]\n  goal: locked\n", "open.init", "breaks invariant axioms.invariants[0]"),
        ("open:\n  init: []\n  goal: locked or\n", "open.goal", "column"),
        ("open:\n  init: []\n  gaol: locked\n", "open", "unknown key 'gaol' in the task"),
        ("open:\n  init: []\n", "open", "missing key 'goal' in the task"),
        ("open:\n  init: locked\n  goal: locked\n", "open.init", "expected a list"),
        ("[1, 2]\n", "tasks.yaml", "expected a mapping task name"),
    ],
)
def test_bad_tasks_name_file_and_item(tmp_path, text, item, expected):
    kb = load_kb(_write(tmp_path, "kb.yaml", BASE))
    path = _write(tmp_path, "tasks.yaml", text)
    with pytest.raises(InputError) as info:
        load_tasks(path, kb)
    message = str(info.value)
    assert str(path) in message and item in message and expected in message


def test_unknown_task_lists_the_known_ones(tmp_path):
    kb = load_kb(_write(tmp_path, "kb.yaml", BASE))
    tasks = load_tasks(_write(tmp_path, "tasks.yaml", TASKS + "close:\n  init: []\n  goal: locked\n"), kb)
    with pytest.raises(InputError, match=r"tasks\.yaml: no task 'opne' \(did you mean 'open'\?\); known tasks: close, open"):
        select_task(tasks, "opne", str(tmp_path / "tasks.yaml"))


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_kb(tmp_path / "nope.yaml")


# --------------------------------------------------------------------------- found by mutation testing (docs/mutation.md)


def test_a_kb_remembers_its_file(tmp_path):
    """merge's and decode's messages name the KB a rule or invariant comes from (kb.source)."""
    path = _write(tmp_path, "kb.yaml", BASE)
    kb = load_kb(path)
    assert kb.source == str(path)
    assert kb_from_json(kb.to_json(), "merge.json: kb").source == "merge.json: kb"


def test_derived_must_be_a_mapping(tmp_path):
    path = _write(tmp_path, "kb.yaml", BASE.replace("axioms:\n", "axioms:\n  derived: [ready]\n"))
    with pytest.raises(InputError) as info:
        load_kb(path)
    assert info.value.where == f"{path}: axioms.derived"
    assert "expected a mapping derived name -> formula, found a list (['ready'])" in str(info.value)


def test_tasks_file_that_is_a_list_says_what_it_found(tmp_path):
    kb = load_kb(_write(tmp_path, "kb.yaml", BASE))
    path = _write(tmp_path, "kb.tasks.yaml", "[1, 2]\n")
    with pytest.raises(InputError, match=re.escape("found a list ([1, 2])")):
        load_tasks(path, kb)


def test_a_goal_nested_too_deeply_names_the_task_and_its_goal(tmp_path):
    kb = load_kb(_write(tmp_path, "kb.yaml", BASE))
    goal = "(" * 5000 + "locked" + ")" * 5000
    path = _write(tmp_path, "kb.tasks.yaml", f"open:\n  init: [locked]\n  goal: '{goal}'\n")
    with pytest.raises(InputError) as info:
        load_tasks(path, kb)
    assert info.value.where == f"{path}: open.goal" and "nested too deeply" in str(info.value)
