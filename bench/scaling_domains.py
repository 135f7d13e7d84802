"""Families of merged domains that grow with N while their treewidth stays bounded.

Each family is built from a small *unit*: a KB_M (regions and the moves between
them, as extract writes kb_m.json) and a KB_O (rules, invariants), merged by
``cpmp merge`` itself (cpmp_cli.symbolic.merge.run_merge), so the unit's actions carry
exactly merge's encoding: one action per rule subset and DNF term,
complements ``not_<p>``, invariants regressed into preconditions. The unit is
then copied N times with its names prefixed and its shared regions renamed,
and the copies are joined into one domain:

- ``rooms-chain`` / ``rooms-tree``: the glasshouse pattern of the paper's
  Figure 1. Room 1 has a light; every other room i is behind a locked door
  from its parent room (room i-1 in a chain, room i//2 in a binary tree). In
  the parent room are the door's lock button, its outer handle and the valve
  of room i's shower; in room i are the inner handle and the light. Rules:
  buttons toggle, a handle opens a closed unlocked door and closes an open
  one. Interlocks (invariants): the shower runs only while the door is closed,
  a locked door is closed. Passing the doorway needs the door open (the mode
  in which that motion exists). Task ``tour``: every light on, every shower
  on, every door closed and locked, robot back in room 1. Task ``trapped``
  (unsolvable; the delete relaxation still reaches it): every light on and the
  robot in room N behind its locked door, whose lock button is outside.
- ``keypads``: N copies of the phone keypad (kb/phone.yaml) along a wall, one
  free region in front of each, the free regions joined in a row. Task
  ``call_all``: numbers A, B and C called on every keypad.

Every instance is written as ``domain.pddl``, ``problem.pddl`` and
``places.json`` (a cpmp.places file: which room or keypad each proposition
belongs to, for ``cpmp partition --places``), so any planner can rerun it::

    .venv/bin/python -m bench.scaling_domains --family rooms-chain --n 8 --out /tmp/rooms-8
"""

from __future__ import annotations

import argparse
import json
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from bench.common import ROOT
from cpmp_cli.artifacts.files import dumps_canonical, write_text_atomic
from cpmp_cli.pddl.reader import read_task
from cpmp_cli.pddl.task import StripsAction, StripsTask, domain_text, problem_text
from cpmp_cli.symbolic.merge import run_merge

FAMILIES = ("rooms-chain", "rooms-tree", "keypads")
TASKS = {"rooms-chain": ("tour", "trapped"), "rooms-tree": ("tour", "trapped"), "keypads": ("call_all",)}

_DOOR_KB = """\
name: door_unit
propositions:
  light_on: the room's light is on
  valve_on: the room's shower runs (its valve is in the parent room)
  door_open: the door from the parent room is open
  door_locked: the door from the parent room is locked
rules:
  - {name: light_on, on: touching(light), pre: not light_on, eff: light_on}
  - {name: light_off, on: touching(light), pre: light_on, eff: not light_on}
  - {name: valve_on, on: touching(valve), pre: not valve_on, eff: valve_on}
  - {name: valve_off, on: touching(valve), pre: valve_on, eff: not valve_on}
  - {name: open_out, on: touching(handle_out), pre: not door_open and not door_locked, eff: door_open}
  - {name: close_out, on: touching(handle_out), pre: door_open, eff: not door_open}
  - {name: open_in, on: touching(handle_in), pre: not door_open and not door_locked, eff: door_open}
  - {name: close_in, on: touching(handle_in), pre: door_open, eff: not door_open}
  - {name: lock, on: touching(lockbtn), pre: not door_locked, eff: door_locked}
  - {name: unlock, on: touching(lockbtn), pre: door_locked, eff: not door_locked}
axioms:
  invariants:
    - not valve_on or not door_open
    - not door_locked or not door_open
"""
_DOOR_TASKS = """\
tour: {init: [door_locked], goal: light_on and valve_on and not door_open and door_locked}
trapped: {init: [door_locked], goal: light_on and door_locked}
"""
_ROOT_KB = """\
name: root_unit
propositions:
  light_on: the room's light is on
rules:
  - {name: light_on, on: touching(light), pre: not light_on, eff: light_on}
  - {name: light_off, on: touching(light), pre: light_on, eff: not light_on}
"""
_ROOT_TASKS = "tour: {init: [], goal: light_on}\ntrapped: {init: [], goal: light_on}\n"

# (region, the region it is entered from): every move has a reverse.
_DOOR_REGIONS = {"valve": "parent", "lockbtn": "parent", "handle_out": "parent", "handle_in": "room", "light": "room"}
_ROOT_REGIONS = {"light": "room"}
_KEYPAD_BUTTONS = ("a", "b", "c", "call", "key1", "key2", "lock", "unlock")
PASSAGE = "go_parent_to_room"


def _object(region: str) -> str:
    return region.removeprefix("touch_")


def _kb_m(regions: dict[str, str], home: str, passage: bool) -> dict:
    """A kb_m.json record: each touch region entered from (and left back to) its free region.

    The object a region touches is its name without ``touch_`` (``touch_key1``: key1).
    """
    names = sorted(set(regions) | set(regions.values()))
    actions = []
    for touch, free in regions.items():
        obj = _object(touch)
        actions.append({"name": f"go_{free}_to_{touch}", "from": free, "to": touch, "events": [f"touching({obj})"], "edges": []})
        actions.append({"name": f"go_{touch}_to_{free}", "from": touch, "to": free, "events": [f"released({obj})"], "edges": []})
    if passage:
        actions.append({"name": PASSAGE, "from": "parent", "to": "room", "events": [], "edges": []})
        actions.append({"name": "go_room_to_parent", "from": "room", "to": "parent", "events": [], "edges": []})
    return {
        "format": "cpmp.kb_m", "version": 1, "inputs": {}, "scene": "unit",
        "objects": sorted(map(_object, regions)), "touched": sorted(map(_object, regions)), "unreachable": [],
        "home_region": home,
        "regions": [
            {"name": r, "labels": [f"touching({_object(r)})"] if r in regions else [], "mode": "default",
             "vertices": 1, "representative": 0}
            for r in names
        ],
        "actions": sorted(actions, key=lambda a: a["name"]),
    }


def merge_unit(kb_text: str, tasks_text: str, regions: dict[str, str], home: str, task: str, passage: bool) -> StripsTask:
    """Run cpmp's merge on one unit and read the merged task back."""
    with tempfile.TemporaryDirectory(prefix="cpmp-unit-") as tmp:
        folder = Path(tmp)
        (folder / "kb_m.json").write_text(dumps_canonical(_kb_m(regions, home, passage)))
        (folder / "unit.yaml").write_text(kb_text)
        (folder / "unit.tasks.yaml").write_text(tasks_text)
        run_merge(folder / "kb_m.json", folder / "unit.yaml", folder / "unit.tasks.yaml", task, folder)
        return read_task(folder / "domain.pddl", folder / "problem.pddl")


@dataclass(frozen=True)
class Renaming:
    prefix: str  # of actions and KB propositions, e.g. "r3_"
    regions: dict[str, str]  # unit region -> domain region

    def atom(self, atom: str) -> str:
        if atom.startswith("at "):
            return f"at {self.regions[atom[3:]]}"
        if atom.startswith("not_"):
            return f"not_{self.prefix}{atom[4:]}"
        return f"{self.prefix}{atom}"

    def atoms(self, atoms: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(sorted(self.atom(a) for a in atoms))

    def action(self, a: StripsAction) -> StripsAction:
        return StripsAction(f"{self.prefix}{a.name}", self.atoms(a.pre), self.atoms(a.add), self.atoms(a.delete), self.atoms(a.pre_neg))


def _copy(unit: StripsTask, renaming: Renaming, passage_needs: str | None = None) -> list[StripsAction]:
    actions = []
    for a in unit.actions:
        if passage_needs and a.name.split("__")[0] in (PASSAGE, "go_room_to_parent"):
            a = replace(a, pre=tuple(sorted(a.pre + (passage_needs,))))
        actions.append(renaming.action(a))
    return actions


@dataclass(frozen=True)
class Instance:
    task: StripsTask
    places: dict[str, list[str]]  # place -> propositions


def _assemble(name: str, problem: str, actions: list[StripsAction], init: set[str], goal: set[str], places: dict) -> Instance:
    atoms = {p for a in actions for p in a.pre + a.add + a.delete} | init | goal
    task = StripsTask(
        name=name, problem=problem, propositions=tuple(sorted(atoms)),
        actions=tuple(sorted(actions, key=lambda a: a.name)), init=tuple(sorted(init)), goal=tuple(sorted(goal)),
    )
    placed = {place: sorted(p for p in props if p in atoms) for place, props in places.items()}
    return Instance(task, placed)


def rooms(n: int, shape: str, task: str) -> Instance:
    """The glasshouse pattern: n rooms in a chain or a binary tree (see the module docstring)."""
    if n < 2:
        raise ValueError("rooms need n >= 2")
    parent = {i: (i - 1 if shape == "chain" else i // 2) for i in range(2, n + 1)}
    root_unit = merge_unit(_ROOT_KB, _ROOT_TASKS, _ROOT_REGIONS, "room", task, passage=False)
    door_unit = merge_unit(_DOOR_KB, _DOOR_TASKS, _DOOR_REGIONS, "parent", task, passage=True)
    units = [(Renaming("r1_", {"room": "r1", "light": "r1_light"}), root_unit, None, 1, {"light": 1})]
    for i, p in parent.items():
        regions = {"parent": f"r{p}", "room": f"r{i}", **{r: f"r{i}_{r}" for r in _DOOR_REGIONS}}
        inside = {r: (p if side == "parent" else i) for r, side in _DOOR_REGIONS.items()}
        units.append((Renaming(f"r{i}_", regions), door_unit, "door_open", i, inside))
    actions: list[StripsAction] = []
    init, goal = {"at r1"}, set()
    places: dict[str, set[str]] = {}
    for renaming, unit, needs, i, inside in units:
        actions += _copy(unit, renaming, needs)
        init |= {renaming.atom(a) for a in unit.init if not a.startswith("at ")}
        goal |= {renaming.atom(a) for a in unit.goal if not a.startswith("at ")}
        places.setdefault(f"room{i}", set()).update(
            [f"at r{i}"] + [renaming.atom(p) for p in unit.propositions if not p.startswith("at ")]
        )
        for region, room in inside.items():
            places.setdefault(f"room{room}", set()).add(f"at r{i}_{region}")
    if task == "tour":
        goal.add("at r1")
    else:  # trapped: in the last room, behind its locked door
        goal = {a for a in goal if a.endswith("light_on")} | {f"at r{n}", f"r{n}_door_locked"}
    return _assemble(f"rooms-{shape}-{n}", f"rooms-{shape}-{n}-{task}", actions, init, goal, places)


def keypads(n: int, task: str = "call_all") -> Instance:
    """n phone keypads (kb/phone.yaml) in a row, each with a free region in front of it."""
    if n < 1:
        raise ValueError("keypads need n >= 1")
    kb = ROOT / "kb" / "phone.yaml"
    unit = merge_unit(kb.read_text(), (ROOT / "kb" / "phone.tasks.yaml").read_text(),
                      {f"touch_{b}": "free" for b in _KEYPAD_BUTTONS}, "free", task, passage=False)
    actions: list[StripsAction] = []
    init, goal = {"at k1_free"}, set()
    places: dict[str, set[str]] = {}
    for k in range(1, n + 1):
        regions = {"free": f"k{k}_free", **{f"touch_{b}": f"k{k}_touch_{b}" for b in _KEYPAD_BUTTONS}}
        renaming = Renaming(f"k{k}_", regions)
        actions += _copy(unit, renaming)
        init |= {renaming.atom(a) for a in unit.init if not a.startswith("at ")}
        goal |= {renaming.atom(a) for a in unit.goal}
        places[f"keypad{k}"] = {renaming.atom(p) for p in unit.propositions}
        if k < n:
            here, there = f"at k{k}_free", f"at k{k + 1}_free"
            actions.append(StripsAction(f"go_k{k}_free_to_k{k + 1}_free", (here,), (there,), (here,)))
            actions.append(StripsAction(f"go_k{k + 1}_free_to_k{k}_free", (there,), (here,), (there,)))
    return _assemble(f"keypads-{n}", f"keypads-{n}-{task}", actions, init, goal, places)


def generate(family: str, n: int, task: str | None = None) -> Instance:
    task = task or TASKS[family][0]
    if task not in TASKS[family]:
        raise ValueError(f"family {family} has tasks {TASKS[family]}, not {task!r}")
    if family == "keypads":
        return keypads(n, task)
    return rooms(n, family.split("-")[1], task)


def write_instance(instance: Instance, out: Path) -> tuple[Path, Path, Path]:
    out = Path(out)
    paths = out / "domain.pddl", out / "problem.pddl", out / "places.json"
    write_text_atomic(paths[0], domain_text(instance.task))
    write_text_atomic(paths[1], problem_text(instance.task))
    record = {"format": "cpmp.places", "version": 1, "inputs": {}, "places": instance.places}
    write_text_atomic(paths[2], json.dumps(record, indent=2, sort_keys=True) + "\n")
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=FAMILIES, required=True)
    parser.add_argument("--n", type=int, required=True)
    parser.add_argument("--task", default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    instance = generate(args.family, args.n, args.task)
    for path in write_instance(instance, args.out):
        print(path)


if __name__ == "__main__":
    main()
