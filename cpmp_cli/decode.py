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
            "configurations": q.tolist(),
        })
    return {"joints": list(tree.joints), "step_length": tree.step, "steps": out, "length": round(length, 6)}


def _walk_points(step: dict, joints: int, step_length: float) -> np.ndarray:
    """Every sample point of a step's walk, without the vertex it starts on."""
    q = np.array(step["configurations"], dtype=np.float64).reshape(-1, joints)
    ids = step["vertices"]
    pieces = [interpolate_edge(q[k], q[k + 1], ids[k], ids[k + 1], step_length)[1:] for k in range(len(ids) - 1)]
    return np.concatenate(pieces) if pieces else np.empty((0, joints))


def replay(path: dict, sim: Simulator, kb: kbo.KnowledgeBase, task: kbo.Task) -> dict:
    """Walk every sample point of the path in MuJoCo; compare events; drive the KB."""
    joints = len(path["joints"])
    collisions, checked, first_collision = 0, 0, None
    seen, expected, fired_log = [], [], []
    state = task.initial_state(kb)
    start = np.array(path["steps"][0]["configurations"][0]) if path["steps"] else None
    previous = sim.labels_at(start) if start is not None else 0
    for step in path["steps"]:
        step_events = []
        for point in _walk_points(step, joints, path["step_length"]):
            checked += 1
            if sim.collides(point):
                collisions += 1
                if first_collision is None:
                    first_collision = {"step": step["step"], "contacts": [list(p) for p in sim.contact_pairs(point)]}
            mask = sim.label_mask()
            if mask != previous:
                step_events.extend(events_between(previous, mask, sim.spec.object_names))
            previous = mask
        seen.extend(step_events)
        expected.extend(step["events"])
        state, fired = kbo.apply_events(kb, state, step_events)
        fired_log.append({"step": step["step"], "events": step_events, "fired": list(fired)})
    goal_reached = kb.holds(task.goal, state)
    return {
        "ok": bool(collisions == 0 and seen == expected and goal_reached),
        "collisions": collisions,
        "first_collision": first_collision,
        "states_checked": checked,
        "events": seen,
        "expected_events": expected,
        "events_match": seen == expected,
        "goal_reached": bool(goal_reached),
        "final_state": sorted(p for p, v in state.items() if v),
        "rules_fired": fired_log,
        "steps": len(path["steps"]),
    }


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
    return f"replay ends in {result['final_state']}, which does not satisfy the goal; see {where}"
