"""KB_M as every stage reads it: kb_m.json's regions and moves, checked.

extract writes kb_m.json; this module is its one reader (merge, why-not, the
naive baseline, partition's places, decode, show, the pictures): typed records
(``KbM``, ``Region``, ``Move``), naming the item when a hand-edited file has
the wrong shape. It sits in the symbolic layer because it checks PDDL names;
its header and audit are cpmp_cli/artifacts/records.py's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from cpmp_cli.artifacts.files import read_json
from cpmp_cli.artifacts.records import Audit, Header, header_of, read_audit
from cpmp_cli.errors import InputError
from cpmp_cli.pddl.task import PDDL_NAME_RE


@dataclass(frozen=True)
class Move:
    """One KB_M action: the robot goes from region ``source`` to ``target``."""

    name: str
    source: str
    target: str
    events: tuple[str, ...]
    sets: tuple[tuple[str, str], ...] = ()  # (articulated object, new state): a mode switch
    edges: tuple[tuple[int, bool], ...] = ()  # (tree.npz edge, crossed forward) it was extracted from


@dataclass(frozen=True)
class Region:
    """One KB_M region: a connected piece of C-space under one label set, in one mode."""

    name: str
    labels: tuple[str, ...]  # e.g. touching(key1), in(room1); none: free space
    mode: str | None
    state: Mapping[str, str]  # articulated object -> its state in the region's mode
    vertices: int | None  # tree vertices in it
    pieces: int  # pieces of the graph joined into it


@dataclass(frozen=True)
class KbM:
    """kb_m.json, checked: what merge compiles, and what decode, show and the pictures read."""

    path: str
    scene: str
    objects: tuple[str, ...]
    unreachable: frozenset[str]  # objects in the scene that no region touches
    home_region: str
    regions: tuple[str, ...]
    moves: tuple[Move, ...]  # sorted by name
    articulated: tuple[tuple[str, tuple[str, ...]], ...] = ()  # (object, its states)
    home_state: tuple[tuple[str, str], ...] = ()  # (object, state) where the robot starts
    header: Header | None = None  # the file and the tree.npz it was made from (None: built, not read)
    region_records: tuple[Region, ...] = ()  # in file order
    touched: tuple[str, ...] = ()
    label_changing_edges: int | None = None
    audit: Audit | None = None

    def region(self, name: str) -> Region:
        return next(r for r in self.region_records if r.name == name)

    def move(self, name: str) -> Move | None:
        return next((m for m in self.moves if m.name == name), None)

    def state_atom(self, obj: str, state: str) -> str:
        """The KB_M proposition that an articulated object is in a state: ``door1_open``."""
        return f"{obj}_{state}"

    @property
    def state_atoms(self) -> tuple[str, ...]:
        return tuple(sorted(self.state_atom(o, s) for o, states in self.articulated for s in states))

    @property
    def initial_state_atoms(self) -> frozenset[str]:
        return frozenset(self.state_atom(o, s) for o, s in self.home_state)

    def state_effects(self, move: "Move") -> dict[str, bool]:
        """A mode switch makes its object's new state true and every other state false."""
        states = dict(self.articulated)
        effects = {}
        for obj, new in move.sets:
            for state in states[obj]:
                effects[self.state_atom(obj, state)] = state == new
        return effects


def _string_list(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(where, f"expected a list of strings, found {value!r}")
    return tuple(value)


def _field(data: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in data:
        raise InputError(where, f"missing key {key!r}")
    return data[key]


def _move(data: Any, where: str, regions: set[str]) -> Move:
    if not isinstance(data, dict):
        raise InputError(where, f"expected an action object, found {data!r}")
    name = _field(data, "name", where)
    if not isinstance(name, str) or not PDDL_NAME_RE.match(name):
        raise InputError(f"{where}.name", f"expected a PDDL name [a-z][a-z0-9_-]*, found {name!r}")
    ends = []
    for key in ("from", "to"):
        region = _field(data, key, where)
        if region not in regions:
            raise InputError(f"{where}.{key}", f"unknown region {region!r}")
        ends.append(region)
    events = _string_list(_field(data, "events", where), f"{where}.events")
    sets = data.get("sets", {})
    if not isinstance(sets, dict) or not all(isinstance(v, str) for v in sets.values()):
        raise InputError(f"{where}.sets", f"expected a mapping object -> state, found {sets!r}")
    return Move(name, ends[0], ends[1], tuple(sorted(set(events))), tuple(sorted(sets.items())),
                _edges(data.get("edges", []), f"{where}.edges"))


def _edges(value: Any, where: str) -> tuple[tuple[int, bool], ...]:
    ok = isinstance(value, list) and all(
        isinstance(e, list) and len(e) == 2 and isinstance(e[0], int) and not isinstance(e[0], bool) for e in value
    )
    if not ok:
        raise InputError(where, f"expected a list of [edge, forward] pairs, found {str(value)[:60]}")
    return tuple((e[0], bool(e[1])) for e in value)


def _region(data: dict, where: str) -> Region:
    labels = _string_list(_field(data, "labels", where), f"{where}.labels")
    mode = data.get("mode")
    vertices, pieces = data.get("vertices"), data.get("pieces", 1)
    if not (mode is None or isinstance(mode, str)) or not (vertices is None or isinstance(vertices, int)) or not isinstance(pieces, int):
        raise InputError(where, "expected a mode name and whole numbers of vertices and pieces")
    return Region(data["name"], labels, mode, dict(data.get("state", {})), vertices, pieces)


def load_kb_m(path: Path) -> KbM:
    """Read kb_m.json (format cpmp.kb_m) and check what merge relies on."""
    data = read_json(path, "kb_m")
    try:
        return _kb_m_from(data, str(path))
    except (KeyError, TypeError, AttributeError, ValueError, StopIteration) as exc:
        # a hand-edited file of the right kind and version but the wrong shape
        raise InputError(path, f"malformed kb_m.json ({type(exc).__name__}: {exc}); run extract again") from None


def _check_kb_m_shape(data: dict, where: str) -> None:
    """The containers merge walks, with the item named when one has the wrong type."""
    for key, kind in (("regions", list), ("actions", list), ("articulated", dict)):
        if key in data and not isinstance(data[key], kind):
            raise InputError(f"{where}: {key}", f"expected a {kind.__name__}, found {type(data[key]).__name__}")
    for name, info in data.get("articulated", {}).items():
        if not isinstance(info, dict) or not isinstance(info.get("states"), list):
            raise InputError(f"{where}: articulated.{name}", "expected a mapping with a 'states' list")
    for i, region in enumerate(data.get("regions", [])):
        if isinstance(region, dict) and not isinstance(region.get("state", {}), dict):
            raise InputError(f"{where}: regions[{i}].state", "expected a mapping object -> state")


def _kb_m_from(data: dict, where: str) -> KbM:
    _check_kb_m_shape(data, where)
    objects = _string_list(_field(data, "objects", where), f"{where}: objects")
    regions, records = [], []
    for i, region in enumerate(_field(data, "regions", where)):
        name = region.get("name") if isinstance(region, dict) else None
        if not isinstance(name, str) or not PDDL_NAME_RE.match(name):
            raise InputError(f"{where}: regions[{i}].name", f"expected a PDDL name, found {name!r}")
        regions.append(name)
        records.append(_region(region, f"{where}: regions[{i}]"))
    if len(set(regions)) != len(regions):
        raise InputError(f"{where}: regions", "region names repeat")
    home = _field(data, "home_region", where)
    if home not in regions:
        raise InputError(f"{where}: home_region", f"unknown region {home!r} (not one of the regions)")
    actions = _field(data, "actions", where)
    if not isinstance(actions, list):
        raise InputError(f"{where}: actions", "expected a list of actions")
    moves = [_move(a, f"{where}: actions[{i}]", set(regions)) for i, a in enumerate(actions)]
    if len({m.name for m in moves}) != len(moves):
        raise InputError(f"{where}: actions", "action names repeat")
    unreachable = set(_string_list(data.get("unreachable", []), f"{where}: unreachable"))
    if "touched" in data:
        unreachable |= set(objects) - set(_string_list(data["touched"], f"{where}: touched"))
    articulated = data.get("articulated", {})
    if not isinstance(articulated, dict):
        raise InputError(f"{where}: articulated", "expected a mapping object -> {states, initial}")
    home_record = next(r for r in records if r.name == home)
    changing = data.get("label_changing_edges")
    return KbM(
        where, str(data.get("scene", "")), objects, frozenset(unreachable), home,
        tuple(regions), tuple(sorted(moves, key=lambda m: m.name)),
        tuple(sorted((o, tuple(info["states"])) for o, info in articulated.items())),
        tuple(sorted(home_record.state.items())),
        header_of(Path(where), "kb_m", data), tuple(records),
        _string_list(data.get("touched", []), f"{where}: touched"),
        changing if isinstance(changing, int) else None, read_audit(data, where),
    )
