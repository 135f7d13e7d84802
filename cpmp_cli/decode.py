"""Stage 5, decode: the paper's LocalPlan, then a replay in MuJoCo that checks it.

Each plan step names a merged action, which names a KB_M action (a move from
one region to another). The robot walks the shortest graph path inside its
current region to one of the action's transition edges and crosses it; paths
inside a region stay inside it, so they cause no label event of their own.

The replay walks the path through every sample point of every edge
(``motion.interpolate_edge``, the points explore certified) and asks MuJoCo,
independently of the graph's bookkeeping, whether each point collides and which
labels hold. It is ``ok`` when nothing collides, the label events seen equal
those the plan implies, and the knowledge base, driven by the events seen (all
rules whose precondition holds fire), ends in a state that satisfies the goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from cpmp_cli import artifacts, formula as fm, kb as kbo
from cpmp_cli.errors import InputError, ReplayFailedError
from cpmp_cli.extract import events_between, find_regions
from cpmp_cli.graph import Tree, read_tree
from cpmp_cli.motion import interpolate_edge
from cpmp_cli.plan import read_plan
from cpmp_cli.scene import Simulator, load_scene


@dataclass(frozen=True)
class Step:
    """One decoded plan step: the vertices the robot passes through, in order."""

    index: int
    action: str  # the merged (PDDL) action
    kb_m_action: str | None  # None for actions without motion (e.g. reach_goal)
    source: str | None
    target: str | None
    events: tuple[str, ...]
    vertices: tuple[int, ...]  # starts at the vertex the previous step ended on


class _RegionWalker:
    """Shortest paths inside regions: a graph of the same-region edges, weighted by length."""

    def __init__(self, tree: Tree, region_of: np.ndarray):
        self.tree = tree
        self.region_of = region_of
        e = tree.edges
        inside = region_of[e[:, 0]] == region_of[e[:, 1]]
        a, b = e[inside, 0], e[inside, 1]
        lengths = np.linalg.norm(tree.vertices[a] - tree.vertices[b], axis=1)
        n = len(tree.vertices)
        # A tiny floor keeps zero-length edges (a split point on a vertex) in the sparse graph.
        weights = np.maximum(lengths, 1e-12)
        self.graph = csr_matrix((np.concatenate([weights, weights]), (np.concatenate([a, b]), np.concatenate([b, a]))), shape=(n, n))

    def to_transition(self, start: int, crossings: list[tuple[int, int]]) -> list[int]:
        """Vertices from ``start`` to the nearest crossing's source, then its target."""
        dist, pred = dijkstra(self.graph, directed=False, indices=start, return_predecessors=True)
        best = None
        for u, w in crossings:
            if not np.isfinite(dist[u]):
                continue
            cost = dist[u] + float(np.linalg.norm(self.tree.vertices[u] - self.tree.vertices[w]))
            if best is None or cost < best[0]:
                best = (cost, u, w)
        if best is None:
            return []
        _, u, w = best
        walk = [u]
        while walk[-1] != start:
            walk.append(int(pred[walk[-1]]))
        return walk[::-1] + [w]


def _crossings(action: dict, tree: Tree) -> list[tuple[int, int]]:
    """(source vertex, target vertex) of each edge the KB_M action was extracted from."""
    out = []
    for edge_id, forward in action["edges"]:
        a, b = (int(v) for v in tree.edges[edge_id])
        out.append((a, b) if forward else (b, a))
    return sorted(out)


def decode_plan(plan: tuple[str, ...], merge: dict, kb_m: dict, tree: Tree, inputs: "DecodeInputs") -> list[Step]:
    """Map every plan step to a walk on the graph, starting at home (vertex 0)."""
    regions, region_of = find_regions(tree)
    names = [r.name for r in regions]
    if sorted(names) != sorted(r["name"] for r in kb_m["regions"]):
        raise InputError(inputs.kb_m, "its regions differ from the tree's: extract it again")
    kb_m_actions = {a["name"]: a for a in kb_m["actions"]}
    walker = _RegionWalker(tree, region_of)
    plan_path = inputs.plan
    current, steps = 0, []
    for index, name in enumerate(plan):
        if name not in merge["actions"]:
            raise InputError(plan_path, f"step {index + 1}: unknown action '{name}' (not in merge.json)")
        kb_m_name = merge["actions"][name]["kb_m_action"]
        if kb_m_name is None:
            steps.append(Step(index, name, None, None, None, (), (current,)))
            continue
        if kb_m_name not in kb_m_actions:
            raise InputError(inputs.merge, f"action '{name}' refers to '{kb_m_name}', which {inputs.kb_m} does not have")
        action = kb_m_actions[kb_m_name]
        here = names[region_of[current]]
        if here != action["from"]:
            raise InputError(plan_path, f"step {index + 1}: '{name}' starts in {action['from']} but the robot is in {here}")
        walk = walker.to_transition(current, _crossings(action, tree))
        if not walk:
            raise InputError(plan_path, f"step {index + 1}: no graph path inside {here} reaches '{kb_m_name}'")
        steps.append(Step(index, name, kb_m_name, action["from"], action["to"], tuple(action["events"]), tuple(walk)))
        current = walk[-1]
    return steps


def path_record(steps: list[Step], tree: Tree) -> dict:
    """The body of path.json: per step the action and the joint configurations."""
    length = 0.0
    out = []
    for s in steps:
        q = tree.vertices[list(s.vertices)]
        length += float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()) if len(q) > 1 else 0.0
        out.append({
            "step": s.index + 1,
            "action": s.action,
            "kb_m_action": s.kb_m_action,
            "from": s.source,
            "to": s.target,
            "events": list(s.events),
            "vertices": list(s.vertices),
            "modes": [int(m) for m in tree.modes[list(s.vertices)]],
            "configurations": q.tolist(),
        })
    return {
        "joints": list(tree.joints),
        "step_length": tree.step,
        "articulated": list(tree.articulated),
        "mode_states": [list(m) for m in tree.mode_states],
        "steps": out,
        "length": round(length, 6),
    }


def _segments(step: dict, path: dict):
    """The step's walk as segments: ('move', points, mode) or ('switch', q, object, values, mode after).

    Points come from ``interpolate_edge`` (as explore certified them), without
    the vertex the segment starts on; a switch holds the robot at ``q`` while
    the object sweeps through ``values``.
    """
    joints = len(path["joints"])
    q = np.array(step["configurations"], dtype=np.float64).reshape(-1, joints)
    ids, modes = step["vertices"], step["modes"]
    for k in range(len(ids) - 1):
        if modes[k] == modes[k + 1]:
            points = interpolate_edge(q[k], q[k + 1], ids[k], ids[k + 1], path["step_length"])[1:]
            yield "move", points, modes[k]
            continue
        before, after = path["mode_states"][modes[k]], path["mode_states"][modes[k + 1]]
        for obj, old, new in zip(path["articulated"], before, after):
            if old != new:
                yield "switch", q[k], obj, (old, new), modes[k + 1]


def _mode_state_values(kb: kbo.KnowledgeBase, path: dict, mode: int) -> dict[str, bool]:
    """KB propositions that name an articulated object's state (``door1_open``), as the mode has them."""
    out = {}
    for obj, state in zip(path["articulated"], path["mode_states"][mode]):
        for name in kb.proposition_names:
            if name.startswith(f"{obj}_"):
                out[name] = name == f"{obj}_{state}"
    return out


class _Replay:
    """Counts collisions and collects label and mode events while the path is walked."""

    def __init__(self, sim: Simulator, path: dict):
        self.sim, self.path = sim, path
        self.collisions, self.checked, self.first_collision = 0, 0, None
        self.previous = None
        self.operated = []

    def _check(self, q, step_number: int) -> int:
        self.checked += 1
        if self.sim.collides(q):
            self.collisions += 1
            if self.first_collision is None:
                self.first_collision = {"step": step_number, "contacts": [list(p) for p in self.sim.contact_pairs(q)]}
        return self.sim.label_mask()

    def _label_events(self, mask: int) -> list[str]:
        events = [] if self.previous is None or mask == self.previous else list(
            events_between(self.previous, mask, self.sim.spec.object_names)
        )
        self.previous = mask
        return events

    def start(self, q, mode: int) -> None:
        self.sim.set_mode(tuple(self.path["mode_states"][mode]))
        self.previous = self._check(q, 1)

    def walk(self, step: dict) -> list[str]:
        events = []
        for segment in _segments(step, self.path):
            if segment[0] == "move":
                _, points, mode = segment
                for point in points:
                    events += self._label_events(self._check(point, step["step"]))
                continue
            _, q, obj, (old, new), mode_after = segment
            events += self._sweep(step["step"], q, obj, old, new)
            self.sim.set_mode(tuple(self.path["mode_states"][mode_after]))
            events += self._label_events(self._check(q, step["step"]))
        return events

    def _sweep(self, step_number: int, q, obj: str, old: str, new: str) -> list[str]:
        from cpmp_cli.explore import sweep_values

        spec_obj = next(o for o in self.sim.spec.articulated if o.name == obj)
        values = sweep_values(spec_obj.value(old), spec_obj.value(new), self.path["step_length"])
        events = []
        for value in values[1:]:
            self.sim.set_object_value(obj, value)
            self.sim.set_configuration(q)
            events += self._label_events(self._check(q, step_number))
        self.operated.append({"step": step_number, "object": obj, "from": old, "to": new,
                              "joint_from": float(values[0]), "joint_to": float(values[-1]), "samples": len(values)})
        return events + [f"{new}({obj})"]


def replay(path: dict, sim: Simulator, kb: kbo.KnowledgeBase, task: kbo.Task) -> dict:
    """Walk every sample point of the path in MuJoCo; compare events; drive the KB."""
    seen, expected, fired_log, broken = [], [], [], []
    state = task.initial_state(kb)
    run = _Replay(sim, path)
    if path["steps"]:
        first = path["steps"][0]
        run.start(np.array(first["configurations"][0]), first["modes"][0])
        state.update(_mode_state_values(kb, path, first["modes"][0]))
    for step in path["steps"]:
        step_events = run.walk(step)
        seen.extend(step_events)
        expected.extend(step["events"])
        state, fired = kbo.apply_events(kb, state, step_events)
        state.update(_mode_state_values(kb, path, step["modes"][-1]))
        fired_log.append({"step": step["step"], "events": step_events, "fired": list(fired)})
        broken += [{"step": step["step"], "invariant": fm.to_text(kb.invariants[i])} for i in kbo.broken_invariants(kb, state)]
    goal_reached = kb.holds(task.goal, state)
    events_match = seen_in_steps(fired_log, path)
    return {
        "ok": bool(run.collisions == 0 and events_match and goal_reached and not broken),
        "collisions": run.collisions,
        "first_collision": run.first_collision,
        "states_checked": run.checked,
        "events": seen,
        "expected_events": expected,
        "events_match": events_match,
        "goal_reached": bool(goal_reached),
        "invariants_broken": broken,
        "final_state": sorted(p for p, v in state.items() if v),
        "rules_fired": fired_log,
        "operated": run.operated,
        "steps": len(path["steps"]),
    }


def seen_in_steps(fired_log: list[dict], path: dict) -> bool:
    """Each step saw exactly the events it implies (events of one step in any order)."""
    return all(sorted(log["events"]) == sorted(step["events"]) for log, step in zip(fired_log, path["steps"]))


@dataclass(frozen=True)
class DecodeInputs:
    plan: Path
    merge: Path
    kb_m: Path
    tree: Path
    scene: Path


def run_decode(inputs: DecodeInputs, out_dir: Path) -> dict:
    """Decode plan.txt into path.json and replay it into replay.json.

    Raises ReplayFailedError (after writing both files) when the replay is not ok.
    """
    out_dir = Path(out_dir)
    plan = read_plan(inputs.plan)
    merge = artifacts.read_json(inputs.merge, "merge")
    kb_m = artifacts.read_json(inputs.kb_m, "kb_m")
    tree, _ = read_tree(inputs.tree)
    _check_provenance(inputs, kb_m, merge)
    spec = load_scene(inputs.scene)
    if spec.joints != tree.joints or spec.object_names != tree.objects:
        raise InputError(spec.yaml_path, f"joints or objects differ from those {inputs.tree} was explored with")
    kb, task = _kb_and_task(merge, str(inputs.merge))

    if merge.get("encoding") == "naive":
        plan, merge = _refine_naive(plan, merge, kb_m, inputs)
    steps = decode_plan(plan, merge, kb_m, tree, inputs)
    path = path_record(steps, tree)
    files = {"plan.txt": inputs.plan, "merge.json": inputs.merge, "kb_m.json": inputs.kb_m, "tree.npz": inputs.tree}
    artifacts.write_json(out_dir / "path.json", {**artifacts.artifact_header("path", files), **path})
    result = replay(path, Simulator(spec), kb, task)
    artifacts.write_json(
        out_dir / "replay.json",
        {**artifacts.artifact_header("replay", {**files, **spec.input_files}), **result},
    )
    if not result["ok"]:
        raise ReplayFailedError(_failure_line(result, out_dir / "replay.json"))
    return result


def _refine_naive(plan: tuple[str, ...], merge: dict, kb_m: dict, inputs: DecodeInputs) -> tuple[tuple[str, ...], dict]:
    """A naive plan as KB_M actions, or ReplayFailedError naming its first step without motion."""
    from cpmp_cli.naive import refine

    moves, names = [], []
    for number, name in enumerate(plan, start=1):
        if name not in merge["actions"]:
            raise InputError(inputs.plan, f"step {number}: unknown action '{name}' (not in merge.json)")
        if merge["actions"][name]["kb_m_action"] is not None:
            moves.append(merge["actions"][name]["kb_m_action"])
            names.append(name)
    rule_events = {r["on"] for r in merge["rules"] if r["status"] == "kept"}
    realised, failure = refine(moves, merge["naive_moves"], kb_m, rule_events)
    if failure is not None:
        number, move, region = failure
        mode = next(r for r in kb_m["regions"] if r["name"] == region)["state"]
        where = ", ".join(f"{o} {s}" for o, s in sorted(mode.items())) or "the initial mode"
        raise ReplayFailedError(
            f"{inputs.plan}: step {number} ({names[number - 1]}) has no motion: from region {region} ({where}) "
            f"no KB_M path causes {merge['naive_moves'][move]} without other effects, so the naive plan has "
            "no downward refinement"
        )
    as_kb_m = {"actions": {a: {"kb_m_action": a, "rules": []} for a in realised}}
    return tuple(realised), as_kb_m


def _kb_and_task(merge: dict, where: str) -> tuple[kbo.KnowledgeBase, kbo.Task]:
    """The knowledge base and task merge used, as merge.json records them."""
    kb = kbo.kb_from_json(merge["kb"], where)
    task_def = merge["task_def"]
    goal = fm.parse(task_def["goal"], f"{where}: task_def.goal")
    return kb, kbo.Task(merge["task"], task_def.get("description", ""), tuple(sorted(task_def["init"])), goal)


def _check_provenance(inputs: DecodeInputs, kb_m: dict, merge: dict) -> None:
    """Refuse artifacts that were made from other inputs than the ones given."""
    pairs = [(kb_m, "tree.npz", inputs.tree, inputs.kb_m), (merge, "kb_m.json", inputs.kb_m, inputs.merge)]
    for record, name, path, holder in pairs:
        if record["inputs"].get(name) != artifacts.sha256_file(path):
            raise InputError(holder, f"was made from another {name} than {path}; rerun the stages after it")


def _failure_line(result: dict, where: Path) -> str:
    if result["collisions"]:
        c = result["first_collision"]
        return f"replay collides at {result['collisions']} states (first in step {c['step']}: {c['contacts']}); see {where}"
    if not result["events_match"]:
        return f"replay saw events {result['events']} but the plan implies {result['expected_events']}; see {where}"
    if result["invariants_broken"]:
        first = result["invariants_broken"][0]
        return f"replay breaks invariant {first['invariant']!r} at step {first['step']}; see {where}"
    return f"replay ends in {result['final_state']}, which does not satisfy the goal; see {where}"
