"""Typed, frozen records of the JSON artifacts the stages read, one reader each, and one provenance check.

Every stage that reads explore.json, merge.json, partition.json or replay.json
reads it here (kb_m.json: ``cpmp_cli.symbolic.kb_m.load_kb_m``, which checks
PDDL names and so sits in the symbolic layer, built on this module's
``Header`` and ``Audit``). A reader checks the format and version
(``files.read_json``) and the shape of what its consumers use, naming the item
of a hand-edited file that is wrong; consumers then use attributes, not keys.

Each artifact records the SHA-256 of the files it was made from (its header's
``inputs``). ``require_input`` is the one check that a given file is the one an
artifact was made from, with one wording: ``<artifact>: was made from another
<name> than <file>; <what to rerun>``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from cpmp_cli.artifacts.files import read_json, sha256_file
from cpmp_cli.errors import InputError

# How an artifact came from its inputs, in the provenance message ("was decoded on another tree.npz").
_MADE = {"path": "decoded on", "replay": "replayed from", "plan": "planned for"}


# --------------------------------------------------------------------------- provenance


@dataclass(frozen=True)
class Header:
    """Which artifact a record came from and the SHA-256 of each input it was made from (by file name)."""

    path: Path
    kind: str
    inputs: Mapping[str, str]


def header_of(path: Path, kind: str, data: Mapping[str, Any]) -> Header:
    """The header of an artifact's JSON (or tree.npz's meta); ``inputs`` may be absent (nothing recorded)."""
    inputs = data.get("inputs", {})
    if not isinstance(inputs, dict) or not all(isinstance(v, str) for v in inputs.values()):
        raise InputError(f"{path}: inputs", f"expected a mapping of file names to SHA-256 hashes, found {str(inputs)[:60]}")
    return Header(Path(path), kind, dict(inputs))


def _header(record_or_header: Any) -> Header:
    return record_or_header if isinstance(record_or_header, Header) else record_or_header.header


def made_from(record_or_header: Any, name: str, path: Path) -> bool:
    """True if the artifact recorded ``path``'s SHA-256 as its input ``name`` (False when nothing is recorded)."""
    return _header(record_or_header).inputs.get(name) == sha256_file(Path(path))


def require_input(record_or_header: Any, name: str, source: Path | str, rerun: str, digest: str | None = None) -> None:
    """Refuse an artifact made from another ``name`` than ``source`` (InputError naming the artifact).

    ``digest`` is the SHA-256 expected when ``source`` is not a file to hash
    (a plan is checked against the hashes merge.json says it wrote).
    """
    header = _header(record_or_header)
    expected = sha256_file(Path(source)) if digest is None else digest
    if header.inputs.get(name) != expected:
        made = _MADE.get(header.kind, "made from")
        raise InputError(header.path, f"was {made} another {name} than {source}; {rerun}")


def read_plan_header(path: Path) -> Header | None:
    """The header of a plan cpmp wrote: the PDDL files it was planned for (None: another tool's plan)."""
    from cpmp_cli.artifacts.plan_file import read_provenance

    planned = read_provenance(path)
    return None if planned is None else Header(Path(path), "plan", planned)


# --------------------------------------------------------------------------- checked fields

_MISSING = object()
_TYPE_NAMES = {dict: "an object", list: "a list", str: "a string", int: "an integer", bool: "true or false",
               float: "a number", (int, float): "a number"}


def _field(data: Mapping[str, Any], key: str, kind: Any, where: str, default: Any = _MISSING) -> Any:
    """``data[key]``, of type ``kind``; InputError naming ``where: key`` when missing (without a default) or mistyped."""
    if key not in data:
        if default is _MISSING:
            raise InputError(f"{where}: {key}", f"missing; expected {_TYPE_NAMES.get(kind, kind)}")
        return default
    value = data[key]
    wrong_bool = isinstance(value, bool) and kind is not bool
    if wrong_bool or not isinstance(value, kind):
        raise InputError(f"{where}: {key}", f"expected {_TYPE_NAMES.get(kind, kind)}, found {str(value)[:60]!r}")
    return value


def _strings(data: Mapping[str, Any], key: str, where: str, default: Any = _MISSING) -> tuple[str, ...]:
    value = _field(data, key, list, where, default)
    if not all(isinstance(v, str) for v in value):
        raise InputError(f"{where}: {key}", f"expected a list of strings, found {str(value)[:60]}")
    return tuple(value)


def _objects(data: Mapping[str, Any], key: str, where: str) -> list[tuple[str, dict]]:
    """The items of a list of JSON objects, each with its name for errors (``where: key[i]``); absent: none."""
    items = _field(data, key, list, where, [])
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            raise InputError(f"{where}: {key}[{i}]", f"expected an object, found {str(item)[:60]!r}")
    return [(f"{where}: {key}[{i}]", item) for i, item in enumerate(items)]


def _frozen(mapping: Mapping) -> Mapping:
    return dict(mapping)  # a copy: records are not pickled with mappingproxies (worker processes)


# --------------------------------------------------------------------------- the completeness audit


# A finding's severity (cpmp_cli/motion/audit.py, docs/completeness.md): a gap fails explore --strict,
# a warning and a note do not. In this order why-not and cpmp show list them.
SEVERITIES = ("gap", "warning", "note")


def severity(finding: Mapping[str, Any]) -> str:
    """A finding's severity; one written before severities existed is a gap (--strict failed on every finding)."""
    return str(finding.get("severity", "gap"))


@dataclass(frozen=True)
class Audit:
    """Exploration's completeness audit (explore.json and kb_m.json ``audit``): findings as written."""

    complete: bool  # no finding is a gap
    findings: tuple[Mapping[str, Any], ...]  # each has "kind" and "message"; other keys depend on the kind

    @property
    def messages(self) -> tuple[str, ...]:
        return tuple(str(f.get("message") or f["kind"]) for f in self.findings)

    def by_severity(self) -> tuple[Mapping[str, Any], ...]:
        """The findings, gaps first, then warnings, then notes (each group in the file's order)."""
        rank = {level: k for k, level in enumerate(SEVERITIES)}
        return tuple(sorted(self.findings, key=lambda f: rank.get(severity(f), 0)))


def read_audit(data: Mapping[str, Any], where: str) -> Audit | None:
    """The ``audit`` of an explore.json or kb_m.json; None for one explored before audits."""
    audit = data.get("audit")
    if audit is None:
        return None
    if not isinstance(audit, dict):
        raise InputError(f"{where}: audit", f"expected an object, found {str(audit)[:60]!r}")
    findings = []
    for item, finding in _objects(audit, "findings", f"{where}: audit"):
        _field(finding, "kind", str, item)
        _field(finding, "message", str, item, "")
        level = _field(finding, "severity", str, item, "gap")
        if level not in SEVERITIES:
            raise InputError(f"{item}: severity", f"expected one of {', '.join(SEVERITIES)}, found {level!r}")
        findings.append(_frozen(finding))
    gaps = any(severity(f) == "gap" for f in findings)
    return Audit(bool(_field(audit, "complete", bool, f"{where}: audit", not gaps)), tuple(findings))


# --------------------------------------------------------------------------- explore.json


@dataclass(frozen=True)
class ExploreMode:
    name: str
    objects: tuple[tuple[str, str], ...]  # (articulated object, state), sorted
    states: int | None
    stopped_by: str | None
    reachable: tuple[str, ...]


@dataclass(frozen=True)
class SwitchAttempt:
    """One search for a mode switch (explore.json ``switch_attempts``)."""

    object: str
    source: str  # the state switched from
    target: str
    candidates: int
    sweep_blocked: int
    label_joins_tried: int
    free_joins_tried: int
    result: str


@dataclass(frozen=True)
class ExploreRecord:
    """explore.json: what exploration did, as ``show``, the summary and why-not report it."""

    header: Header
    scene: str
    seed: int
    states: int
    edges: int
    label_changing_edges: int
    seconds: float
    stopped_by: str
    saturated: bool
    touched: tuple[str, ...]
    unreachable: tuple[str, ...]
    modes: tuple[ExploreMode, ...]
    grafts: int
    switches: int
    seconds_by_phase: Mapping[str, float]
    audit: Audit | None
    switch_attempts: tuple[SwitchAttempt, ...]
    clearance: float  # metres (0 in runs explored before the option existed)


def read_explore(path: Path) -> ExploreRecord:
    """Read explore.json (format cpmp.explore)."""
    data = read_json(path, "explore")
    where = str(path)
    modes = []
    for item, mode in _objects(data, "modes", where):
        objects = _field(mode, "objects", dict, item, {})
        modes.append(ExploreMode(
            _field(mode, "name", str, item), tuple(sorted((str(o), str(s)) for o, s in objects.items())),
            _field(mode, "states", int, item, None), _field(mode, "stopped_by", str, item, None),
            _strings(mode, "reachable", item, []),
        ))
    attempts = []
    for item, a in _objects(data, "switch_attempts", where):
        number = lambda key: _field(a, key, int, item)  # noqa: E731
        attempts.append(SwitchAttempt(
            _field(a, "object", str, item), _field(a, "from", str, item), _field(a, "to", str, item),
            number("candidates"), number("sweep_blocked"), number("label_joins_tried"), number("free_joins_tried"),
            _field(a, "result", str, item),
        ))
    phases = _field(data, "seconds_by_phase", dict, where, {})
    settings = _field(data, "settings", dict, where, {})
    return ExploreRecord(
        header_of(path, "explore", data), _field(data, "scene", str, where), _field(data, "seed", int, where),
        _field(data, "states", int, where), _field(data, "edges", int, where),
        _field(data, "label_changing_edges", int, where), float(_field(data, "seconds", (int, float), where)),
        _field(data, "stopped_by", str, where), _field(data, "saturated", bool, where),
        _strings(data, "touched", where), _strings(data, "unreachable", where), tuple(modes),
        len(_field(data, "grafts", list, where, [])), len(_field(data, "switches", list, where, [])),
        _frozen({str(k): float(v) for k, v in phases.items()}), read_audit(data, where), tuple(attempts),
        float(_field(settings, "clearance", (int, float), f"{where}: settings", 0.0)),
    )


# --------------------------------------------------------------------------- merge.json


@dataclass(frozen=True)
class MergedAction:
    """A merged (PDDL) action: the KB_M move it makes (None: no motion) and the rules it fires."""

    kb_m_action: str | None
    rules: tuple[str, ...]


@dataclass(frozen=True)
class MergeRule:
    """What merge did with one KB_O rule: ``kept`` (with the actions that fire it) or ``dropped`` (and why)."""

    name: str
    on: str  # the label event that triggers it
    status: str
    reason: str
    actions: tuple[str, ...]


@dataclass(frozen=True)
class TaskDef:
    goal: str
    init: tuple[str, ...]
    description: str


@dataclass(frozen=True)
class MergeRecord:
    """merge.json: the merged task, its actions and rules, and the hashes of the PDDL files merge wrote."""

    header: Header
    task: str
    scene: str
    encoding: str  # "cpmp" or "naive"
    flavour: str
    counts: Mapping[str, int]
    task_def: TaskDef
    kb: Mapping[str, Any]  # the KB_O as written (cpmp_cli.symbolic.kb.kb_from_json reads it)
    actions: Mapping[str, MergedAction]
    rules: tuple[MergeRule, ...]
    outputs: Mapping[str, str] | None  # SHA-256 of domain.pddl and problem.pddl (None: an older merge.json)
    naive_moves: Mapping[str, str]  # naive encoding: KB_M move -> the event it stands for

    def wrote(self, name: str, path: Path) -> bool:
        """True if merge wrote ``path`` as its output ``name`` (domain.pddl, problem.pddl)."""
        return self.outputs is not None and self.outputs.get(name) == sha256_file(Path(path))

    def kb_rule(self, name: str) -> Mapping[str, Any]:
        """The KB_O rule named ``name`` as written ({} if none): its ``pre`` and ``eff``."""
        rules = self.kb.get("rules", [])
        return next((r for r in rules if isinstance(r, dict) and r.get("name") == name), {}) if isinstance(rules, list) else {}

    def rule_effects(self, name: str) -> dict[str, bool]:
        eff = self.kb_rule(name).get("eff", {})
        return dict(eff) if isinstance(eff, dict) else {}

    @property
    def kept_events(self) -> set[str]:
        return {r.on for r in self.rules if r.status == "kept"}


def _merge_shape(data: Mapping[str, Any], path: Path) -> None:
    """The parts of merge.json that decode reads, each of the type it expects (one message for all)."""
    for key, kind in (("inputs", dict), ("kb", dict), ("actions", dict), ("rules", list), ("task_def", dict), ("task", str)):
        if not isinstance(data.get(key), kind):
            found = type(data[key]).__name__ if key in data else "nothing"
            raise InputError(path, f"'{key}' must be a {kind.__name__}, found {found}; merge again")


def read_merge(path: Path) -> MergeRecord:
    """Read merge.json (format cpmp.merge)."""
    data = read_json(path, "merge")
    _merge_shape(data, path)
    where = str(path)
    actions = {}
    for name, entry in sorted(data["actions"].items()):
        item = f"{where}: actions.{name}"
        if not isinstance(entry, dict):
            raise InputError(item, f"expected an object, found {str(entry)[:60]!r}")
        move = entry.get("kb_m_action")
        if move is not None and not isinstance(move, str):
            raise InputError(f"{item}.kb_m_action", f"expected a KB_M action's name or null, found {move!r}")
        actions[name] = MergedAction(move, _strings(entry, "rules", item, []))
    rules = [
        MergeRule(_field(r, "name", str, item), _field(r, "on", str, item), _field(r, "status", str, item),
                  _field(r, "reason", str, item, "") or "", _strings(r, "actions", item, []))
        for item, r in _objects(data, "rules", where)
    ]
    task_def = data["task_def"]
    outputs = _field(data, "outputs", dict, where, None)
    counts = _field(data, "counts", dict, where, {})
    return MergeRecord(
        header_of(path, "merge", data), data["task"], str(data.get("scene", "")), _field(data, "encoding", str, where, "cpmp"),
        _field(data, "flavour", str, where, "strips"), _frozen(counts),
        TaskDef(_field(task_def, "goal", str, f"{where}: task_def"), _strings(task_def, "init", f"{where}: task_def"),
                _field(task_def, "description", str, f"{where}: task_def", "")),
        _frozen(data["kb"]), _frozen(actions), tuple(rules), None if outputs is None else _frozen(outputs),
        _frozen(_field(data, "naive_moves", dict, where, None) or {}),
    )


# --------------------------------------------------------------------------- partition.json


@dataclass(frozen=True)
class Node:
    """A node of a tree decomposition: its bag of propositions and the actions assigned to it."""

    id: str
    propositions: tuple[str, ...]  # the bag, sorted
    actions: tuple[str, ...]  # actions assigned here, sorted
    place: str | None  # the place most of its propositions belong to (geometry-guided only)


@dataclass(frozen=True)
class Partition:
    """A tree decomposition of a task's interaction graph with every action assigned to a node."""

    nodes: tuple[Node, ...]  # n0 is the root, then breadth-first
    edges: tuple[tuple[str, str], ...]  # (parent, child)
    heuristic: str

    @property
    def width(self) -> int:
        return max((len(n.propositions) for n in self.nodes), default=1) - 1

    @property
    def root(self) -> str:
        return self.nodes[0].id

    def node(self, node_id: str) -> Node:
        return next(n for n in self.nodes if n.id == node_id)

    def shared(self, parent: str, child: str) -> tuple[str, ...]:
        return tuple(sorted(set(self.node(parent).propositions) & set(self.node(child).propositions)))

    def children(self) -> dict[str, list[str]]:
        kids: dict[str, list[str]] = {n.id: [] for n in self.nodes}
        for parent, child in self.edges:
            kids[parent].append(child)
        return kids


@dataclass(frozen=True)
class PartitionRecord:
    """partition.json: the decomposition (a tree rooted at its first node) and the domain it was made from."""

    header: Header
    partition: Partition


def read_partition(path: Path, domain: Path | None = None) -> PartitionRecord:
    """Read partition.json (format cpmp.partition) and check it is a tree rooted at its first node.

    With ``domain``, first refuse a partition made from another domain (its
    nodes would be of another task, whatever their shape). Whether it
    decomposes a given task is ``planning.partition.check_partition``'s to say.
    """
    data = read_json(Path(path), "partition")
    header = header_of(path, "partition", data)
    if domain is not None:
        require_input(header, "domain.pddl", domain, "rerun `cpmp partition`")
    where = str(path)
    raw_nodes = data.get("nodes")
    if not isinstance(raw_nodes, list) or not raw_nodes:
        raise InputError(f"{where}: nodes", "expected a non-empty list of nodes")
    nodes = []
    for i, raw in enumerate(raw_nodes):
        item = f"{where}: nodes[{i}]"
        if not isinstance(raw, dict) or not isinstance(raw.get("id"), str):
            raise InputError(item, "expected an object with an id")
        place = raw.get("place")
        nodes.append(Node(raw["id"], _strings(raw, "propositions", item), _strings(raw, "actions", item),
                          place if isinstance(place, str) else None))
    ids = [n.id for n in nodes]
    if len(set(ids)) != len(ids):
        raise InputError(f"{where}: nodes", "two nodes share an id")
    edges = []
    for item, raw in _objects(data, "edges", where):
        if raw.get("parent") not in ids or raw.get("child") not in ids:
            raise InputError(item, "expected parent and child ids of listed nodes")
        edges.append((raw["parent"], raw["child"]))
    if data.get("root") != ids[0]:
        raise InputError(f"{where}: root", f"expected the first node's id {ids[0]!r}, found {data.get('root')!r}")
    partition = Partition(tuple(nodes), tuple(edges), str(data.get("heuristic", "")))
    _check_rooted_tree(partition, where)
    return PartitionRecord(header, partition)


def _check_rooted_tree(partition: Partition, where: str) -> None:
    """Each node but the root has one parent, and every node hangs from the root."""
    children = [c for _, c in partition.edges]
    kids, seen, queue = partition.children(), {partition.root}, [partition.root]
    if len(children) == len(partition.nodes) - 1 and len(set(children)) == len(children) and partition.root not in children:
        while queue:
            for child in kids[queue.pop()]:
                seen.add(child)
                queue.append(child)
    if len(seen) != len(partition.nodes):
        raise InputError(
            f"{where}: edges", f"the edges do not form a tree over the nodes: not a tree rooted at {partition.root} "
            "(each other node needs one parent)")


# --------------------------------------------------------------------------- replay.json


@dataclass(frozen=True)
class FiredStep:
    step: int
    events: tuple[str, ...]  # seen in the replay
    fired: tuple[str, ...]  # the rules they fired


@dataclass(frozen=True)
class Operation:
    """An articulated object changed state during the replay."""

    step: int
    object: str
    source: str  # the state it left
    target: str
    joint_from: float
    joint_to: float


@dataclass(frozen=True)
class ReplayRecord:
    """replay.json: the verdict of decode's replay and what it saw."""

    header: Header
    ok: bool
    states_checked: int
    collisions: int
    events_match: bool
    goal_reached: bool
    final_state: tuple[str, ...]
    invariants_broken: tuple[Mapping[str, Any], ...] | None  # None: not recorded
    rules_fired: tuple[FiredStep, ...]
    operated: tuple[Operation, ...]
    clearance: Mapping[str, Any] | None  # required, nearest obstacle, nearest zone not entered, kept


def read_replay(path: Path) -> ReplayRecord:
    """Read replay.json (format cpmp.replay)."""
    data = read_json(path, "replay")
    where = str(path)
    fired = [FiredStep(_field(r, "step", int, item), _strings(r, "events", item), _strings(r, "fired", item))
             for item, r in _objects(data, "rules_fired", where)]
    operated = [
        Operation(_field(o, "step", int, item), _field(o, "object", str, item), _field(o, "from", str, item),
                  _field(o, "to", str, item), float(_field(o, "joint_from", (int, float), item)),
                  float(_field(o, "joint_to", (int, float), item)))
        for item, o in _objects(data, "operated", where)
    ]
    clearance = _frozen(_field(data, "clearance", dict, where)) if "clearance" in data else None
    broken = None
    if "invariants_broken" in data:
        broken = tuple(_frozen(b) for _, b in _objects(data, "invariants_broken", where))
    return ReplayRecord(
        header_of(path, "replay", data), _field(data, "ok", bool, where), _field(data, "states_checked", int, where),
        _field(data, "collisions", int, where), _field(data, "events_match", bool, where),
        _field(data, "goal_reached", bool, where), _strings(data, "final_state", where), broken, tuple(fired),
        tuple(operated), clearance,
    )


# --------------------------------------------------------------------------- path.json


@dataclass(frozen=True)
class PathStep:
    """One decoded plan step: its graph walk (configurations, their modes and vertices) and its times."""

    step: int  # 1-based, in order
    action: str  # the merged action, as the plan names it
    kb_m_action: str | None  # None: a step without motion
    source: str | None  # the KB_M regions it goes from and to
    target: str | None
    events: tuple[str, ...]
    vertices: tuple[int, ...]
    modes: tuple[int, ...]  # indices into PathRecord.mode_states
    configurations: tuple[tuple[float, ...], ...]
    t_start: float | None  # None: an untimed path
    t_end: float | None


@dataclass(frozen=True)
class Sample:
    """One sample of the timed trajectory."""

    t: float
    q: tuple[float, ...]
    objects: tuple[float, ...]  # the articulated objects' joint values
    mode: int
    step: int  # 0: the start, before the first step
    poses: tuple[tuple[float, ...], ...] | None = None  # per movable object, its pose (x y z, qw qx qy qz)


@dataclass(frozen=True)
class Trajectory:
    profile: str
    samples: tuple[Sample, ...]  # times non-decreasing
    sweeps: int  # object sweeps timed


@dataclass(frozen=True)
class PathRecord:
    """path.json: the decoded path, checked for shape (``pictures.view.check_path`` checks it fits a scene)."""

    header: Header
    joints: tuple[str, ...]
    articulated: tuple[str, ...]
    mode_states: tuple[tuple[str, ...], ...]  # per mode, each articulated object's state
    step_length: float
    steps: tuple[PathStep, ...]
    length: float | None  # joint-space length of the graph walk (rad)
    duration: float | None  # of the timed trajectory (s)
    smoothed: Mapping[str, float]  # smoothing.after: length (rad) and duration (s), when recorded
    trajectory: Trajectory | None  # None: decoded before timing


def _finite_numbers(value: Any, count: int) -> bool:
    return isinstance(value, list) and len(value) == count and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value
    )


def _optional_number(data: Mapping[str, Any], key: str, where: str) -> float | None:
    value = data.get(key)
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise InputError(where, f"'{key}' must be a number, found {str(value)[:60]!r}")
    return None if value is None else float(value)


def read_path(path: Path) -> PathRecord:
    """Read path.json (format cpmp.path) and check its shape: steps in order, modes in range, samples in time order."""
    data = read_json(path, "path")
    joints, articulated = data.get("joints"), data.get("articulated")
    for key, names in (("joints", joints), ("articulated", articulated)):
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise InputError(path, f"'{key}' must be a list of names")
    modes = data.get("mode_states")
    if not isinstance(modes, list) or not modes:
        raise InputError(path, "'mode_states' must be a non-empty list")
    for i, states in enumerate(modes):
        if not isinstance(states, list) or len(states) != len(articulated) or not all(isinstance(s, str) for s in states):
            raise InputError(path, f"mode_states[{i}] must list one state per articulated object")
    step_length = data.get("step_length")
    if isinstance(step_length, bool) or not isinstance(step_length, (int, float)) or step_length <= 0:
        raise InputError(path, "'step_length' must be a positive number")
    steps = data.get("steps")
    if not isinstance(steps, list):
        raise InputError(path, "'steps' must be a list")
    records = tuple(_path_step(step, i, path, len(joints), len(modes)) for i, step in enumerate(steps))
    smoothed = (data.get("smoothing") or {}).get("after") if isinstance(data.get("smoothing"), dict) else None
    trajectory = _trajectory(data["trajectory"], path, len(joints), len(articulated), len(modes), len(steps)) \
        if "trajectory" in data else None
    return PathRecord(
        header_of(path, "path", data), tuple(joints), tuple(articulated), tuple(tuple(s) for s in modes),
        float(step_length), records, _optional_number(data, "length", str(path)),
        _optional_number(data, "duration", str(path)),
        {k: float(v) for k, v in smoothed.items() if k in ("length", "duration")} if isinstance(smoothed, dict) else {},
        trajectory,
    )


def _path_step(step: Any, i: int, path: Path, joints: int, modes: int) -> PathStep:
    item = f"steps[{i}]"
    if not isinstance(step, dict) or not all(k in step for k in ("step", "action", "configurations", "modes", "vertices")):
        raise InputError(path, f"{item} needs step, action, configurations, modes and vertices")
    if step["step"] != i + 1:
        raise InputError(path, f"{item}.step is {step['step']!r}; expected {i + 1} (steps in order)")
    q = step["configurations"]
    if not isinstance(q, list) or not q or not all(_finite_numbers(c, joints) for c in q):
        raise InputError(path, f"{item}.configurations must be a non-empty list of {joints}-joint configurations")
    if not isinstance(step["modes"], list) or not isinstance(step["vertices"], list) \
            or not (len(step["modes"]) == len(step["vertices"]) == len(q)):
        raise InputError(path, f"{item}: configurations, modes and vertices differ in length")
    if any(isinstance(m, bool) or not isinstance(m, int) or not 0 <= m < modes for m in step["modes"]):
        raise InputError(path, f"{item}.modes must be indices into mode_states")
    names = [step.get(key) for key in ("action", "kb_m_action", "from", "to")]
    if not isinstance(names[0], str) or not all(n is None or isinstance(n, str) for n in names[1:]):
        raise InputError(path, f"{item}: action, kb_m_action, from and to must be names (or null but the action)")
    events = step.get("events", [])
    if not isinstance(events, list) or not all(isinstance(e, str) for e in events):
        raise InputError(path, f"{item}.events must be a list of label events")
    return PathStep(
        i + 1, names[0], names[1], names[2], names[3], tuple(events), tuple(step["vertices"]), tuple(step["modes"]),
        tuple(tuple(float(v) for v in c) for c in q),
        _optional_number(step, "t_start", f"{path}: {item}"), _optional_number(step, "t_end", f"{path}: {item}"),
    )


def _trajectory(trajectory: Any, path: Path, joints: int, articulated: int, modes: int, steps: int) -> Trajectory:
    """decode's timed trajectory: samples {t, q, objects, mode, step}, times non-decreasing."""
    samples = trajectory.get("samples") if isinstance(trajectory, dict) else None
    if not isinstance(samples, list) or not samples:
        raise InputError(path, "trajectory.samples must be a non-empty list")
    last, out = -math.inf, []
    for i, sample in enumerate(samples):
        item = f"trajectory.samples[{i}]"
        ok = (
            isinstance(sample, dict) and _finite_numbers([sample.get("t")], 1) and _finite_numbers(sample.get("q"), joints)
            and _finite_numbers(sample.get("objects"), articulated)
            and isinstance(sample.get("mode"), int) and 0 <= sample["mode"] < modes
            and isinstance(sample.get("step"), int) and 0 <= sample["step"] <= steps
        )
        if not ok:
            raise InputError(path, f"{item} needs t, q ({joints} joints), objects, mode and step")
        if sample["t"] < last:
            raise InputError(path, f"{item}.t goes back in time ({sample['t']} after {last})")
        last = sample["t"]
        poses = sample.get("poses")
        if poses is not None and (not isinstance(poses, list) or not all(_finite_numbers(p, 7) for p in poses)):
            raise InputError(path, f"{item}.poses must be a list of poses (x, y, z, qw, qx, qy, qz), "
                             "one per movable object")
        out.append(Sample(float(sample["t"]), tuple(float(v) for v in sample["q"]),
                          tuple(float(v) for v in sample["objects"]), sample["mode"], sample["step"],
                          None if poses is None else tuple(tuple(float(v) for v in p) for p in poses)))
    sweeps = trajectory.get("sweeps", [])
    return Trajectory(str(trajectory.get("profile", "-")), tuple(out), len(sweeps) if isinstance(sweeps, list) else 0)
