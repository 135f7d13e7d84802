"""Exploration inside one mode: grow OMPL's RRT, label, certify, close.

The paper's FindActionFromMP starts from "a random tree in C-space built by a
motion planner". In one mode (the articulated objects held at their states) we
grow OMPL's RRT from the home configuration with MuJoCo as the validity
checker, towards a goal that is never satisfied, until the state budget is
spent. Then every vertex gets its labels (the mapping function), and the graph
is made ready for extraction and decoding:

1. *certify*: an edge whose sample points change labels in its interior is
   replaced by the chain of its sample points, so that afterwards every edge
   changes labels at most once, at its end (replay then sees exactly the label
   events that extraction reads off the graph);
2. *close*: RRT trees cut same-label sets into many pieces (a branch that passes
   through a zone leaves a detached free piece behind it; a button is reached in
   postures far apart in joint space). Pieces of one label are joined by short
   label-keeping motions or by OMPL RRTConnect queries inside the label.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
# With the module, not in the first closure: scipy's import (~0.25 s) is the process's start-up, and timed
# inside a closure it made most of the "close" phase of a small run (explore.json's seconds_by_phase).
from scipy.spatial import cKDTree

from cpmp_cli.artifacts.graph import EDGE_CLOSURE, EDGE_GRAFT, EDGE_SPLIT, EDGE_TREE, key_pieces
from cpmp_cli.motion.segments import interpolate, interpolate_edge
from cpmp_cli.motion.scene import Simulator


@dataclass
class ModeGraph:
    """One mode's certified, closed graph; vertex ids are local to the mode (0 is home)."""

    vertices: np.ndarray  # (n, joints)
    edges: np.ndarray  # (m, 2)
    edge_kind: np.ndarray  # (m,)
    labels: np.ndarray  # (n,) touch bitmask
    growth: np.ndarray  # (n,) tree states when the vertex appeared
    tree_states: int
    first_touch: dict[str, int]
    seconds: dict[str, float]
    saturated: bool  # the saturation rule, not the budget, stopped the growth
    stats: dict = field(default_factory=dict)  # what the explorer that grew it reports about its work
    grafted: tuple[str, ...] = ()  # zones first touched by a zone search's path, not by growth (sorted)


def finish_mode_graph(sim: Simulator, vertices: np.ndarray, edges: np.ndarray, tree_states: int, saturated: bool,
                      settings, seconds: dict, stats: dict | None = None) -> ModeGraph:
    """Label, certify and close a grown graph (vertex 0 home, edges checked motions) into a mode's graph.

    Any explorer's output goes through here, so every mode graph obeys the same
    contract whoever grew it: every edge changes labels at most once, at its end,
    and the pieces of a label are joined where motions allow.
    """
    started = time.perf_counter()
    labels, ee = _label_vertices(sim, vertices)
    objects = sim.spec.object_names
    first_touch = _first_touch(labels, np.arange(len(vertices)), objects)
    vertices, edges, kinds, labels, growth = _certify_edges(sim, vertices, edges, labels, ee, settings.step)
    for name, at in _first_touch(labels, growth, objects).items():
        first_touch[name] = min(first_touch.get(name, at), at)
    seconds["label"] = time.perf_counter() - started

    started = time.perf_counter()
    joining_points, closure = _close_regions(sim, vertices, edges, labels, settings)
    if len(joining_points):
        vertices = np.concatenate([vertices, joining_points])
        labels = np.concatenate([labels, sim.label_masks(joining_points)])
        growth = np.concatenate([growth, np.full(len(joining_points), tree_states, dtype=np.int64)])
    if len(closure):
        edges = np.concatenate([edges, closure])
        kinds = np.concatenate([kinds, np.full(len(closure), EDGE_CLOSURE, dtype=np.uint8)])
    seconds["close"] = time.perf_counter() - started
    return ModeGraph(vertices, edges.astype(np.int64), kinds, labels, growth, tree_states, first_touch, seconds,
                     saturated, dict(stats or {}))


def graft(sim: Simulator, graph: ModeGraph, start: int, waypoints: np.ndarray, settings) -> ModeGraph | None:
    """The graph with OMPL's path from vertex ``start`` added as a chain of its sample points, then closed again.

    Every link of the chain is at most one step long, so its sample points are
    its two ends, both checked here: the chain is certified by construction.
    None when a sample point collides (OMPL checked its own points, not ours).
    A path into one zone may cross others: the stretches it leaves behind are
    new pieces, joined by ``close_again`` like any others. Zones the chain
    touches first in this mode are recorded as ``grafted`` (their
    ``first_touch`` stays the growth's: a graft is not growth).
    """
    points = _chain_points(waypoints, settings.step)[1:]
    if not len(points) or any(sim.collides(p) for p in points):
        return None
    n = len(graph.vertices)
    ids = [start, *range(n, n + len(points))]
    grafted = _with_chain(sim, graph, points, list(zip(ids, ids[1:])), EDGE_GRAFT)
    return close_again(sim, grafted, settings, np.unique(grafted.labels[n:]))


def attach(sim: Simulator, graph: ModeGraph, waypoints: np.ndarray, target: int, step: float):
    """Add ``waypoints[0]`` as a new vertex joined to vertex ``target`` by the chain of the waypoints' sample points.

    ``waypoints`` run from the new configuration to ``graph.vertices[target]``
    (OMPL's path, any labels on the way). Like ``graft``, every link is at most
    a step, so the chain is certified by construction; the labels it passes
    through split it into region pieces that closure then joins. Returns the
    new graph and the new vertex's id, or None when a sample point collides.
    """
    points = _chain_points(waypoints, step)[:-1]  # the target is a vertex already
    if not len(points) or any(sim.collides(p) for p in points):
        return None
    n = len(graph.vertices)
    ids = [*range(n, n + len(points)), target]
    return _with_chain(sim, graph, points, [(min(a, b), max(a, b)) for a, b in zip(ids, ids[1:])], EDGE_CLOSURE), n


def _chain_points(waypoints: np.ndarray, step: float) -> np.ndarray:
    """The sample points of a polyline, every link at most ``step`` long, both ends included."""
    pieces = [interpolate(a, b, step)[1:] for a, b in zip(waypoints, waypoints[1:])]
    return np.concatenate([waypoints[:1], *pieces]) if pieces else waypoints[:1].copy()


def _with_chain(sim: Simulator, graph: ModeGraph, points: np.ndarray, links: list, kind: int) -> ModeGraph:
    """``graph`` with new vertices ``points`` (labelled here) and edges ``links`` of one kind."""
    labels = sim.label_masks(points)
    known = np.bitwise_or.reduce(graph.labels) if len(graph.labels) else 0
    new_mask = int(np.bitwise_or.reduce(labels)) & ~int(known)
    grafted = set(graph.grafted)
    if kind == EDGE_GRAFT:
        grafted |= {name for bit, name in enumerate(sim.spec.object_names) if new_mask & (1 << bit)}
    return _extended(graph, points, labels, np.array(links, dtype=np.int64).reshape(-1, 2), kind,
                     grafted=tuple(sorted(grafted)))


def _extended(graph: ModeGraph, points: np.ndarray, labels: np.ndarray, links: np.ndarray, kind: int,
              **changes) -> ModeGraph:
    """``graph`` with vertices ``points`` (their ``labels``) and edges ``links`` of one kind appended."""
    return replace(
        graph,
        vertices=np.concatenate([graph.vertices, points]),
        edges=np.concatenate([graph.edges, links]).astype(np.int64),
        edge_kind=np.concatenate([graph.edge_kind, np.full(len(links), kind, dtype=np.uint8)]),
        labels=np.concatenate([graph.labels, labels]),
        growth=np.concatenate([graph.growth, np.full(len(points), graph.tree_states, dtype=np.int64)]),
        first_touch=dict(graph.first_touch),
        **changes,
    )


def close_again(sim: Simulator, graph: ModeGraph, settings, labels) -> ModeGraph:
    """Region closure rerun for ``labels`` after the graph changed (a graft, a switch's join).

    A chain added after the first closure can leave new pieces behind it: a
    zone search's path that crosses another zone leaves a free stretch between
    the two that no closure joined. Closure must hold for the final graph, so
    every change is followed by this.
    """
    joining_points, closure = _close_regions(sim, graph.vertices, graph.edges, graph.labels, settings,
                                             only=set(int(x) for x in labels))
    if not len(closure):
        return graph
    return _extended(graph, joining_points, sim.label_masks(joining_points), closure, EDGE_CLOSURE)


def _label_vertices(sim: Simulator, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Label bitmask (n,) and end-effector position (n, 3) of every vertex."""
    ee = sim.end_effectors(vertices)
    return sim.masks_of_points(ee), ee


def _first_touch(labels: np.ndarray, growth: np.ndarray, objects: tuple[str, ...]) -> dict[str, int]:
    """For each object some vertex touches: the growth index (state count) of its first touch."""
    first = {}
    for bit, name in enumerate(objects):
        touching = np.flatnonzero(labels & (1 << bit))
        if len(touching):
            first[name] = int(growth[touching].min())
    return first


def _certify_edges(sim, vertices, edges, labels, ee, step):
    """Replace every edge whose interior changes labels by the chain of its sample points.

    Only edges that can reach a zone are sampled: the end-effector moves at most
    ``|dq| . reach`` along an edge (``reach`` bounds each joint's lever arm), so an
    edge starting farther than that from every zone keeps its labels.
    """
    reach = sim.lever_arms()
    margin = sim.zone_distances(ee)  # (n,) distance to the nearest zone's bounding sphere
    suspicious = np.flatnonzero(margin[edges[:, 0]] <= _edge_travel(vertices, edges, reach))

    growth = np.arange(len(vertices), dtype=np.int64)
    new_points, new_labels, new_growth = [], [], []
    keep = np.ones(len(edges), dtype=bool)
    chains = []
    next_id = len(vertices)
    for e in suspicious:
        parent, child = edges[e]
        points = interpolate(vertices[parent], vertices[child], step)
        inner = sim.label_masks(points[1:-1])
        if np.all(inner == labels[parent]):
            continue  # constant until the end: a certified edge as it is
        keep[e] = False
        ids = [parent, *range(next_id, next_id + len(inner)), child]
        next_id += len(inner)
        new_points.append(points[1:-1])
        new_labels.append(inner)
        new_growth.append(np.full(len(inner), child, dtype=np.int64))
        chains.extend(zip(ids[:-1], ids[1:]))
    kinds = np.full(int(keep.sum()), EDGE_TREE, dtype=np.uint8)
    if not chains:
        return vertices, edges, kinds, labels, growth
    vertices = np.concatenate([vertices, *new_points])
    labels = np.concatenate([labels, *new_labels])
    growth = np.concatenate([growth, *new_growth])
    edges = np.concatenate([edges[keep], np.array(chains, dtype=np.int64)])
    kinds = np.concatenate([kinds, np.full(len(chains), EDGE_SPLIT, dtype=np.uint8)])
    return vertices, edges, kinds, labels, growth


def _edge_travel(vertices: np.ndarray, edges: np.ndarray, reach: np.ndarray, chunk: int = 1 << 16) -> np.ndarray:
    """``|dq| . reach`` per edge, a chunk of edges at a time (whole-graph temporaries cost ~300 bytes an edge)."""
    travel = np.empty(len(edges))
    for start in range(0, len(edges), chunk):
        part = edges[start : start + chunk]
        travel[start : start + chunk] = np.abs(vertices[part[:, 1]] - vertices[part[:, 0]]) @ reach
    return travel


def _close_regions(sim, vertices, edges, labels, settings, only: set[int] | None = None):
    """Join the pieces of each label into as few pieces as motions allow.

    Each piece but the largest of its label first tries, vertex by vertex,
    straight motions to the nearest same-label vertices of other pieces (at most
    ``closure_neighbors`` tries per vertex, none longer than two RRT ranges);
    a piece still apart then asks OMPL's RRTConnect for a path that keeps the
    label, from its first vertex to the nearest vertex of the largest piece.
    Returns new vertices (k, d) and the edges (m, 2) that join, over old and new ids.
    ``only``: the labels to close (all when None).
    """
    from cpmp_cli.motion.rrt import LabelConnector

    n = len(vertices)
    piece = key_pieces(labels, edges)  # within one mode the labels are the keys
    roots = _UnionFind(piece)
    connector = LabelConnector(sim, settings.step, settings.connect_checks, settings.deadline)
    added, new_vertices = [], []
    for label in np.unique(labels):
        if only is not None and int(label) not in only:
            continue
        if settings.out_of_time():
            break  # the audit reports the pieces left apart
        members = np.flatnonzero(labels == label)
        pieces, sizes = np.unique(piece[members], return_counts=True)
        if len(pieces) < 2:
            continue
        index = cKDTree(vertices[members])
        biggest = int(pieces[np.argmax(sizes)])
        in_biggest = members[piece[members] == biggest]
        biggest_index = None  # built when a first RRTConnect query needs it: most labels never do
        size_of = dict(zip(pieces.tolist(), sizes.tolist()))
        first_of = {}
        for member in members:  # ascending vertex id: deterministic
            first_of.setdefault(int(piece[member]), int(member))
        for member in members[piece[members] != biggest]:
            if roots.find(piece[member]) == roots.find(biggest):
                continue
            own = size_of[int(piece[member])]
            joined = _join_straight(sim, vertices, members, index, piece, roots, member, own, label, settings, added)
            if joined or first_of[int(piece[member])] != member:
                continue
            if biggest_index is None:
                biggest_index = cKDTree(vertices[in_biggest])
            target = int(in_biggest[biggest_index.query(vertices[member])[1]])
            waypoints = connector.connect(vertices[member], vertices[target], label)
            if waypoints is None:
                continue
            chain = _certified_chain(sim, waypoints, label, settings.step, member, target, n + len(new_vertices))
            if chain is None:
                continue
            inner, links = chain
            new_vertices.extend(inner)
            added.extend(links)
            roots.union(piece[member], piece[target])
    points = np.array(new_vertices, dtype=np.float64).reshape(-1, vertices.shape[1])
    return points, np.array(added, dtype=np.int64).reshape(-1, 2)


def _join_straight(sim, vertices, members, index, piece, roots, member, own, label, settings, added) -> bool:
    """Try straight motions from ``member`` (in a piece of ``own`` vertices) to near vertices of other pieces.

    Records the first motion that works; the query asks for ``own`` more
    neighbours than it tries, since the nearest ones are mostly in its own piece.
    """
    k = min(len(members), own + settings.closure_neighbors)
    dist, near = index.query(vertices[member], k=k, distance_upper_bound=2 * settings.range)
    tries = 0
    for d, j in zip(np.atleast_1d(dist), np.atleast_1d(near)):
        if not np.isfinite(d) or tries >= settings.closure_neighbors:
            break
        other = members[j]
        if roots.find(piece[other]) == roots.find(piece[member]):
            continue
        tries += 1
        if _motion_keeps_label(sim, vertices[member], vertices[other], label, settings.step):
            added.append((int(min(member, other)), int(max(member, other))))
            roots.union(piece[member], piece[other])
            return True
    return False


def _certified_chain(sim, waypoints, label, step, start_id, goal_id, next_id):
    """OMPL's waypoints as new vertices and edges, each edge re-checked at our sample points.

    RRTConnect checks goal-tree motions in the other direction, so its sample
    points may differ from ours in the last bits; an edge that fails our check
    rejects the whole chain.
    """
    ids = [start_id, *range(next_id, next_id + len(waypoints) - 2), goal_id]
    near = sim.near_any(waypoints[[0, -1]])  # the zones its ends are near: the chain may be near them too
    for (a, b), qa, qb in zip(zip(ids, ids[1:]), waypoints, waypoints[1:]):
        points = interpolate_edge(qa, qb, a, b, step)
        if np.any(sim.labels_keeping(points, label | near) != label) or any(sim.collides(p) for p in points):
            return None
    links = [(min(a, b), max(a, b)) for a, b in zip(ids, ids[1:])]
    return list(waypoints[1:-1]), links


def _motion_keeps_label(sim: Simulator, a: np.ndarray, b: np.ndarray, label: int, step: float) -> bool:
    """True when every sample point of a -> b is collision-free and keeps ``label``.

    Keeping a label (``Simulator.labels_keeping``): touching exactly its zones
    and, with a clearance, near no zone but its own and those a or b is near.
    """
    points = interpolate(a, b, step)[1:-1]
    if np.any(sim.labels_keeping(points, label | sim.near_any(np.array([a, b]))) != label):
        return False  # cheaper than collisions, so tested first
    return not any(sim.collides(point) for point in points)


class _UnionFind:
    def __init__(self, pieces: np.ndarray):
        self.parent = list(range(int(pieces.max()) + 1))

    def find(self, x: int) -> int:
        while self.parent[x] != x:
            self.parent[x] = self.parent[self.parent[x]]
            x = self.parent[x]
        return x

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)
