"""mode_graph in the test's own process: certify, close, graft and attach on the phone's simulator.

Explore runs this code in its spawned child, where no test (and no mutmut) sees it; here each
function gets configurations chosen on the real phone scene (IK into a button's zone, the wall
for a collision) and the tests check the contract the rest of the pipeline relies on: every
edge changes labels at most once, at its end; every vertex carries the labels the simulator
gives it; the pieces of a label are joined by motions that keep it; chains keep their order.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest

from cpmp_cli.artifacts.graph import EDGE_CLOSURE, EDGE_GRAFT, EDGE_SPLIT, EDGE_TREE, key_pieces
from cpmp_cli.motion import ik, mode_graph
from cpmp_cli.motion.explorers import ExploreSettings
from cpmp_cli.motion.mode_graph import ModeGraph
from cpmp_cli.motion.scene import Simulator, load_scene
from cpmp_cli.motion.segments import interpolate
from conftest import PHONE_SCENE

SETTINGS = ExploreSettings()


@pytest.fixture(scope="module")
def phone():
    """The phone's simulator at explore's default clearance, and its scene."""
    spec = load_scene(PHONE_SCENE)
    return Simulator(spec, clearance=SETTINGS.clearance), spec


@pytest.fixture(scope="module")
def key1(phone):
    """A configuration whose fingertip is in key1's zone, and key1's label bit."""
    sim, spec = phone
    bit = spec.object_names.index("key1")
    q, _ = ik.zone_goal(sim, bit, np.random.default_rng(0), 200)
    assert q is not None and sim.labels_at(q) == 1 << bit
    return q, 1 << bit


def _home(spec) -> np.ndarray:
    return np.array(spec.home, dtype=np.float64)


def _crossing(sim, inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two free, label-less configurations whose straight motion passes through ``inside``'s zone."""
    for joint in range(len(inside)):
        for reach in (0.3, 0.5, 0.8):
            delta = np.zeros(len(inside))
            delta[joint] = reach
            a, b = inside - delta, inside + delta
            ends_free = all(sim.labels_at(q) == 0 and not sim.collides(q) for q in (a, b))
            if ends_free and np.any(sim.label_masks(interpolate(a, b, SETTINGS.step)[1:-1])):
                return a, b
    raise AssertionError("no crossing motion found around the zone configuration")


def _graph(sim, vertices, edges=None) -> ModeGraph:
    """A mode graph as explorers hand it over: labelled by ``sim``, tree edges, growth = vertex order."""
    vertices = np.array(vertices, dtype=np.float64)
    if edges is None:
        edges = np.stack([np.arange(len(vertices) - 1), np.arange(1, len(vertices))], axis=1)
    edges = np.array(edges, dtype=np.int64).reshape(-1, 2)
    return ModeGraph(vertices, edges, np.full(len(edges), EDGE_TREE, np.uint8), sim.label_masks(vertices),
                     np.arange(len(vertices), dtype=np.int64), len(vertices), {}, {}, True)


def _assert_certified(sim, vertices, edges, labels) -> None:
    """Every edge's interior carries its first vertex's labels: a change, if any, comes at its end."""
    for a, b in edges:
        inner = sim.label_masks(interpolate(vertices[a], vertices[b], SETTINGS.step)[1:-1])
        assert np.all(inner == labels[a]), (a, b, np.unique(inner), labels[a], labels[b])


def _keeps_label(sim, a, b, label) -> bool:
    points = interpolate(a, b, SETTINGS.step)
    return bool(np.all(sim.label_masks(points) == label)) and not any(sim.collides(p) for p in points)


def _joined(edges, a, b) -> bool:
    """Whether vertices a and b are connected by ``edges`` (a plain search, independent of key_pieces)."""
    seen, frontier = {a}, [a]
    while frontier:
        v = frontier.pop()
        for x, y in edges:
            for u, w in ((x, y), (y, x)):
                if u == v and w not in seen:
                    seen.add(w)
                    frontier.append(w)
    return b in seen


# ------------------------------------------------------------------ small pure helpers


def test_chain_points_keep_every_link_within_a_step_and_both_ends():
    waypoints = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.05], [0.1, 0.05]])
    points = mode_graph._chain_points(waypoints, 0.02)
    assert np.array_equal(points[0], waypoints[0]) and np.array_equal(points[-1], waypoints[-1])
    assert len(points) == 1 + 5 + 3 + 1  # 0.1 in 5 steps, 0.05 in 3, the repeated waypoint once
    links = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert links.max() <= 0.02 + 1e-12
    assert any(np.array_equal(p, waypoints[1]) for p in points), "every waypoint is a sample point"
    assert np.all(np.diff(points[:6, 0]) > 0) and np.all(points[6:, 0] == 0.1), "the points come in path order"


def test_chain_points_of_one_waypoint_is_a_copy_of_it():
    waypoints = np.array([[0.3, -0.2]])
    points = mode_graph._chain_points(waypoints, 0.02)
    assert np.array_equal(points, waypoints)
    points[0, 0] = 9.0
    assert waypoints[0, 0] == 0.3, "the caller's waypoints are not changed through the result"


def test_first_touch_is_the_smallest_growth_of_the_vertices_touching_each_object():
    labels = np.array([0, 1, 3, 2, 2, 0])
    growth = np.array([0, 5, 2, 7, 1, 0])
    first = mode_graph._first_touch(labels, growth, ("x", "y", "z"))
    assert first == {"x": 2, "y": 1}, "x: vertices 1 and 2; y: 2, 3 and 4; nothing touches z"
    assert all(type(v) is int for v in first.values())


def test_edge_travel_bounds_each_edge_by_its_joint_moves_times_the_lever_arms():
    rng = np.random.default_rng(3)
    vertices = rng.uniform(-1, 1, (7, 3))
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 0]])
    reach = np.array([0.7, 0.5, 0.2])
    expected = [float(np.abs(vertices[b] - vertices[a]) @ reach) for a, b in edges]
    assert np.allclose(mode_graph._edge_travel(vertices, edges, reach), expected)
    assert np.allclose(mode_graph._edge_travel(vertices, edges, reach, chunk=2), expected), "chunks cover every edge"
    assert np.allclose(mode_graph._edge_travel(vertices, edges, reach, chunk=3), expected)


def test_union_find_roots_are_the_smallest_piece_of_each_set():
    roots = mode_graph._UnionFind(np.array([0, 1, 2, 3, 4, 5, 5]))
    roots.union(3, 1)
    roots.union(5, 3)
    roots.union(4, 2)
    assert [roots.find(x) for x in range(6)] == [0, 1, 2, 1, 2, 1]
    roots.union(2, 5)
    assert {roots.find(x) for x in range(1, 6)} == {1} and roots.find(0) == 0
    roots.union(1, 3)  # already one set: nothing changes
    assert roots.find(3) == 1 and roots.find(0) == 0


# ------------------------------------------------------------------ certify


def test_an_edge_through_a_zone_is_replaced_by_its_sample_points(phone, key1):
    """The crossing edge becomes the chain of its sample points (in order, labelled, grown with the child);
    an edge far from every zone is kept as it is, as a tree edge."""
    sim, spec = phone
    a, b = _crossing(sim, key1[0])
    home = _home(spec)
    vertices = np.array([home, home + 0.05, a, b])
    edges = np.array([[0, 1], [2, 3]])
    labels, ee = mode_graph._label_vertices(sim, vertices)
    assert np.array_equal(labels, sim.label_masks(vertices)) and np.allclose(ee, sim.end_effectors(vertices))
    out_vertices, out_edges, kinds, out_labels, growth = mode_graph._certify_edges(
        sim, vertices, edges, labels, ee, SETTINGS.step)
    inner = interpolate(a, b, SETTINGS.step)[1:-1]
    assert np.array_equal(out_vertices[:4], vertices) and np.array_equal(out_vertices[4:], inner)
    assert np.array_equal(out_labels, np.concatenate([labels, sim.label_masks(inner)]))
    assert np.array_equal(growth, [0, 1, 2, 3] + [3] * len(inner)), "a split point appears with the edge's child"
    chain = [2, *range(4, 4 + len(inner)), 3]
    assert out_edges.tolist() == [[0, 1], *[[x, y] for x, y in zip(chain, chain[1:])]]
    assert kinds.tolist() == [EDGE_TREE] + [EDGE_SPLIT] * (len(chain) - 1)
    assert out_edges.dtype == np.int64 and kinds.dtype == np.uint8
    _assert_certified(sim, out_vertices, out_edges, out_labels)


def test_an_edge_that_changes_labels_only_at_its_end_is_kept(phone, key1):
    """Home to the zone: the labels are constant until the last sample point, so the edge is certified as it is."""
    sim, spec = phone
    home, inside = _home(spec), key1[0]
    points = interpolate(home, inside, SETTINGS.step)
    first_in = int(np.flatnonzero(sim.label_masks(points))[0])
    end = points[first_in]  # the first sample point inside: the motion home -> end changes labels at its end
    vertices = np.array([home, end])
    labels, ee = mode_graph._label_vertices(sim, vertices)
    out = mode_graph._certify_edges(sim, vertices, np.array([[0, 1]]), labels, ee, SETTINGS.step)
    assert out[1].tolist() == [[0, 1]] and out[2].tolist() == [EDGE_TREE] and len(out[0]) == 2
    assert labels[0] == 0 and labels[1] == key1[1]


def test_an_edge_that_enters_and_leaves_a_zone_from_inside_it_is_split(phone, key1):
    """Both ends in the zone, the middle outside: the interior changes labels twice, so the edge is cut."""
    sim, _ = phone
    inside = key1[0]
    for joint in range(len(inside)):
        away = inside.copy()
        away[joint] += 0.6
        mids = sim.label_masks(interpolate(inside, away, SETTINGS.step))
        if mids[-1] == 0 and np.any(mids == 0):
            break
    # inside -> away leaves the zone in its interior: a change before the end
    vertices = np.array([inside, away])
    labels, ee = mode_graph._label_vertices(sim, vertices)
    out_vertices, out_edges, kinds, out_labels, _ = mode_graph._certify_edges(
        sim, vertices, np.array([[0, 1]]), labels, ee, SETTINGS.step)
    assert len(out_vertices) > 2 and set(kinds.tolist()) == {EDGE_SPLIT}
    _assert_certified(sim, out_vertices, out_edges, out_labels)
    assert _joined(out_edges.tolist(), 0, 1)


# ------------------------------------------------------------------ close


def test_pieces_of_a_label_near_each_other_are_joined_by_a_straight_motion(phone, key1):
    """Four lone vertices: two in key1's zone, two free; each pair gets one edge, no new vertex."""
    sim, spec = phone
    inside = key1[0]
    other_inside = inside + np.array([0.0, 0.0, 0.0, 0.02, 0.0])
    home = _home(spec)
    vertices = np.array([inside, home, other_inside, home + np.array([0.1, 0.0, 0.0, 0.0, 0.0])])
    labels = sim.label_masks(vertices)
    assert labels.tolist() == [key1[1], 0, key1[1], 0]
    points, added = mode_graph._close_regions(sim, vertices, np.zeros((0, 2), np.int64), labels, SETTINGS)
    assert points.shape == (0, 5)
    assert sorted(added.tolist()) == [[0, 2], [1, 3]], "each edge (lower id, higher id) within one label"
    assert added.dtype == np.int64


@pytest.mark.parametrize("apart, straight", [(0.55, True), (0.75, False)])
def test_straight_joins_are_tried_up_to_two_ranges_only(phone, apart, straight):
    """Two lone free vertices: within two RRT ranges (0.6 rad) a straight motion joins them; farther apart,
    even where the straight motion is free, the way is OMPL's RRTConnect's (which adds vertices on the way)."""
    from cpmp_cli.motion.rrt import reseed

    sim, spec = phone
    home = _home(spec)
    vertices = np.array([home, home + np.array([apart, 0.0, 0.0, 0.0, 0.0])])
    assert _keeps_label(sim, vertices[0], vertices[1], 0) and apart < 3 * SETTINGS.range
    reseed(1)
    points, added = mode_graph._close_regions(sim, vertices, np.zeros((0, 2), np.int64), sim.label_masks(vertices), SETTINGS)
    if straight:
        assert len(points) == 0 and added.tolist() == [[0, 1]]
    else:
        assert len(points) >= 1 and [0, 1] not in added.tolist() and _joined(added.tolist(), 0, 1)


def test_only_the_labels_asked_for_are_closed(phone, key1):
    sim, spec = phone
    inside, home = key1[0], _home(spec)
    vertices = np.array([inside, home, inside + np.array([0.0, 0.0, 0.0, 0.02, 0.0]), home + 0.02])
    labels = sim.label_masks(vertices)
    _, added = mode_graph._close_regions(sim, vertices, np.zeros((0, 2), np.int64), labels, SETTINGS, only={0})
    assert added.tolist() == [[1, 3]]
    _, added = mode_graph._close_regions(sim, vertices, np.zeros((0, 2), np.int64), labels, SETTINGS, only={key1[1]})
    assert added.tolist() == [[0, 2]]


def test_no_closure_once_the_time_limit_has_passed(phone):
    sim, spec = phone
    home = _home(spec)
    vertices = np.array([home, home + 0.02])
    late = replace(SETTINGS, deadline=time.time() - 1.0)
    points, added = mode_graph._close_regions(sim, vertices, np.zeros((0, 2), np.int64), sim.label_masks(vertices), late)
    assert len(points) == 0 and len(added) == 0


def test_a_far_piece_is_joined_by_rrtconnect_to_the_nearest_vertex_of_the_largest_piece(phone):
    """A lone free vertex 1.2 rad from a chain of three free vertices: too far for a straight try (two ranges),
    so OMPL's RRTConnect plans a label-keeping way to the chain's vertex nearest to it; every link keeps the
    label and no collision, and the new vertices come after the old ones."""
    sim, spec = phone
    home = _home(spec)
    step = np.array([0.0, 0.05, 0.0, 0.0, 0.0])
    chain = [home + k * step for k in (2, 1, 0)]  # vertex 2 (home) is the nearest to the lone one
    lone = home + np.array([-1.2, 0.0, 0.0, 0.0, 0.0])
    vertices = np.array([*chain, lone])
    labels = sim.label_masks(vertices)
    assert not labels.any() and not any(sim.collides(q) for q in vertices)
    edges = np.array([[0, 1], [1, 2]])
    points, added = mode_graph._close_regions(sim, vertices, edges, labels, SETTINGS)
    assert len(points) >= 1, "the way comes as new vertices (OMPL's waypoints between the two ends)"
    all_vertices = np.concatenate([vertices, points])
    ids = sorted({v for link in added.tolist() for v in link})
    assert ids == [2, 3, *range(4, 4 + len(points))], "from the lone vertex to home, through the new ones only"
    assert all(a < b for a, b in added.tolist())
    assert _joined(added.tolist(), 3, 2)
    for a, b in added.tolist():
        assert _keeps_label(sim, all_vertices[a], all_vertices[b], 0)


def test_two_far_postures_in_a_zone_are_joined_inside_it_or_not_at_all(phone):
    """Two IK postures in key1's zone 3 rad apart, whose straight motion leaves it: RRTConnect joins them
    by a way that keeps key1's label throughout; with a single validity check it cannot, and then nothing
    is added rather than an edge that changes labels."""
    sim, spec = phone
    bit = spec.object_names.index("key1")
    goals = ik.zone_goals(sim, bit, np.random.default_rng(0), 200, wanted=6)
    vertices = np.array([goals[2], goals[4]])
    labels = sim.label_masks(vertices)
    assert labels.tolist() == [1 << bit] * 2 and np.linalg.norm(vertices[1] - vertices[0]) > 2 * SETTINGS.range
    assert not _keeps_label(sim, vertices[0], vertices[1], 1 << bit)
    none = np.zeros((0, 2), np.int64)
    points, added = mode_graph._close_regions(sim, vertices, none, labels, replace(SETTINGS, connect_checks=1))
    assert len(points) == 0 and len(added) == 0
    points, added = mode_graph._close_regions(sim, vertices, none, labels, SETTINGS)
    assert len(points) >= 1 and _joined(added.tolist(), 0, 1)
    everything = np.concatenate([vertices, points])
    assert np.all(sim.label_masks(points) == 1 << bit)
    for a, b in added.tolist():
        assert np.all(sim.label_masks(interpolate(everything[a], everything[b], SETTINGS.step)) == 1 << bit)
        assert not any(sim.collides(p) for p in interpolate(everything[a], everything[b], SETTINGS.step))


def test_a_connector_chain_may_come_near_the_zones_its_ends_are_near_and_nowhere_else(phone, key1):
    """RRTConnect's waypoints home -> mid -> end, where end is within the clearance of key1's zone but
    does not touch it: the chain keeps label 0 with key1's nearness allowed (its end is near key1), and
    comes back as its inner waypoint and the links (lower id, higher id). A chain through the zone does not."""
    sim, spec = phone
    home, inside = _home(spec), key1[0]
    points = interpolate(home, inside, 0.001)
    near = sim.near_masks_of_points(sim.end_effectors(points))
    at = int(np.flatnonzero((sim.label_masks(points) == 0) & (near & key1[1] != 0))[0])
    end, mid = points[at], points[at // 2]
    assert sim.near_any(np.array([home, mid])) == 0 and sim.near_any(np.array([home, end])) == key1[1]
    chain = mode_graph._certified_chain(sim, np.array([home, mid, end]), 0, SETTINGS.step, 0, 1, 2)
    assert chain is not None
    inner, links = chain
    assert len(inner) == 1 and np.array_equal(inner[0], mid) and links == [(0, 2), (1, 2)]
    through = np.array([home, inside, home + 0.05])
    assert mode_graph._certified_chain(sim, through, 0, SETTINGS.step, 0, 1, 2) is None


# ------------------------------------------------------------------ the whole contract


def test_a_finished_graph_keeps_the_contract(phone, key1):
    """home -> a -> b, where a -> b crosses key1's zone, plus two lone key1 vertices:
    labels true, edges certified, growth and first touch as documented, pieces of key1 joined."""
    sim, spec = phone
    home, inside = _home(spec), key1[0]
    a, b = _crossing(sim, inside)
    lone = inside + np.array([0.0, 0.0, 0.0, 0.02, 0.0])
    vertices = np.array([home, a, b, lone])
    edges = np.array([[0, 1], [1, 2]])
    seconds = {"grow": 1.0}
    graph = mode_graph.finish_mode_graph(sim, vertices, edges, 4, False, SETTINGS, seconds, {"states": 4})
    n = len(graph.vertices)
    assert np.array_equal(graph.labels, sim.label_masks(graph.vertices)), "every vertex carries its true labels"
    assert len(graph.growth) == n and len(graph.edge_kind) == len(graph.edges)
    assert graph.edges.dtype == np.int64 and graph.edges.min() >= 0 and graph.edges.max() < n
    _assert_certified(sim, graph.vertices, graph.edges, graph.labels)
    assert graph.tree_states == 4 and graph.saturated is False and graph.stats == {"states": 4}
    assert set(seconds) == {"grow", "label", "close"} and graph.seconds is seconds
    key1_vertices = np.flatnonzero(graph.labels == key1[1])
    assert 3 in key1_vertices and len(key1_vertices) > 1
    pieces = key_pieces(graph.labels, graph.edges)
    assert len(set(pieces[key1_vertices].tolist())) == 1, "the lone key1 vertex is joined to the crossing's"
    closures = graph.edges[graph.edge_kind == EDGE_CLOSURE]
    assert len(closures) >= 1
    for x, y in closures.tolist():
        assert graph.labels[x] == graph.labels[y] and _keeps_label(sim, graph.vertices[x], graph.vertices[y], graph.labels[x])
    # growth: the tree's vertices in order, a split point with its edge's child (2), closure points at tree_states
    assert graph.growth[:4].tolist() == [0, 1, 2, 3]
    assert set(graph.growth[4:].tolist()) <= {2, 4}
    # first touch: per object, the smallest growth among the vertices touching it (split points of edge 1 -> 2)
    expected = {}
    for bit, name in enumerate(spec.object_names):
        touching = [int(g) for g, label in zip(graph.growth, graph.labels) if label & (1 << bit)]
        if touching:
            expected[name] = min(touching)
    assert graph.first_touch == expected and expected["key1"] == 2


def test_finishing_is_deterministic(phone, key1):
    """The same graph and OMPL seed (explore reseeds per mode) give the same arrays, closure's RRTConnect ways included."""
    from cpmp_cli.motion.rrt import reseed

    sim, spec = phone
    a, b = _crossing(sim, key1[0])
    vertices = np.array([_home(spec), a, b, key1[0] + 0.02])
    edges = np.array([[0, 1], [1, 2]])
    reseed(7)
    one = mode_graph.finish_mode_graph(sim, vertices, edges, 4, True, SETTINGS, {})
    reseed(7)
    two = mode_graph.finish_mode_graph(sim, vertices, edges, 4, True, SETTINGS, {})
    for field in ("vertices", "edges", "edge_kind", "labels", "growth"):
        assert np.array_equal(getattr(one, field), getattr(two, field)), field
    assert one.first_touch == two.first_touch and one.stats == {}


# ------------------------------------------------------------------ graft, attach, close again


def test_a_graft_appends_the_path_s_sample_points_as_one_chain_from_its_start(phone, key1):
    """A zone search's path from home into key1: its sample points after the start are new vertices,
    linked in order by graft edges from the start vertex; key1, touched first by it, is recorded as grafted."""
    sim, spec = phone
    home = _home(spec)
    graph = _graph(sim, [home, home + 0.05])
    waypoints = np.array([home, (home + key1[0]) / 2, key1[0]])
    grafted = mode_graph.graft(sim, graph, 0, waypoints, SETTINGS)
    chain = mode_graph._chain_points(waypoints, SETTINGS.step)[1:]
    n = 2
    assert np.array_equal(grafted.vertices[n : n + len(chain)], chain)
    links = grafted.edges[grafted.edge_kind == EDGE_GRAFT].tolist()
    ids = [0, *range(n, n + len(chain))]
    assert links == [[x, y] for x, y in zip(ids, ids[1:])]
    assert np.array_equal(grafted.labels, sim.label_masks(grafted.vertices))
    assert grafted.grafted == ("key1",)
    assert grafted.first_touch == graph.first_touch == {}, "a graft is not growth: first_touch stays"
    assert set(grafted.growth[n:].tolist()) == {graph.tree_states}
    assert (grafted.edges.dtype, grafted.edge_kind.dtype, grafted.growth.dtype) == (np.int64, np.uint8, np.int64)
    assert np.array_equal(grafted.vertices[:n], graph.vertices) and len(graph.vertices) == n, "the old graph is unchanged"


def test_a_graft_into_a_zone_the_graph_touches_already_is_not_recorded(phone, key1):
    sim, spec = phone
    home = _home(spec)
    graph = replace(_graph(sim, [home, key1[0]]), grafted=("b",))
    grafted = mode_graph.graft(sim, graph, 0, np.array([home, key1[0] + 0.01]), SETTINGS)
    assert grafted.grafted == ("b",), "key1 was touched by the graph itself; earlier grafts are kept"


def test_a_graft_or_attach_through_a_collision_is_refused(phone):
    sim, spec = phone
    home = _home(spec)
    rng = np.random.default_rng(1)
    colliding = next(q for q in rng.uniform(sim.lower, sim.upper, (2000, 5)) if sim.collides(q))
    graph = _graph(sim, [home])
    assert mode_graph.graft(sim, graph, 0, np.array([home, colliding]), SETTINGS) is None
    assert mode_graph.attach(sim, graph, np.array([colliding, home]), 0, SETTINGS.step) is None
    assert mode_graph.graft(sim, graph, 0, np.array([home]), SETTINGS) is None, "a path without a second point"


def test_attach_adds_a_new_vertex_joined_to_its_target_by_a_closure_chain(phone):
    sim, spec = phone
    home = _home(spec)
    graph = _graph(sim, [home, home + 0.03, home + 0.06])
    start = home + np.array([0.2, 0.0, 0.0, 0.0, 0.0])
    attached, new_id = mode_graph.attach(sim, graph, np.array([start, home + 0.06]), 2, SETTINGS.step)
    assert new_id == 3 and np.array_equal(attached.vertices[new_id], start)
    chain = mode_graph._chain_points(np.array([start, home + 0.06]), SETTINGS.step)[:-1]
    assert np.array_equal(attached.vertices[3:], chain), "the target is not added again"
    links = attached.edges[attached.edge_kind == EDGE_CLOSURE].tolist()
    ids = [*range(3, 3 + len(chain)), 2]
    assert links == [[min(x, y), max(x, y)] for x, y in zip(ids, ids[1:])]
    assert attached.grafted == (), "an attach is no graft"
    assert (attached.edges.dtype, attached.edge_kind.dtype) == (np.int64, np.uint8), "tree.npz's dtypes"
    assert _joined(attached.edges.tolist(), 3, 0)


def test_close_again_joins_a_new_piece_of_the_labels_given_and_only_those(phone, key1):
    sim, spec = phone
    home, inside = _home(spec), key1[0]
    graph = _graph(sim, [home, inside, home + 0.02, inside + np.array([0.0, 0.0, 0.0, 0.02, 0.0])], edges=[[0, 1]])
    assert mode_graph.close_again(sim, graph, SETTINGS, []) is graph, "nothing asked, nothing changed"
    only_free = mode_graph.close_again(sim, graph, SETTINGS, [0])
    assert only_free.edges[len(graph.edges):].tolist() == [[0, 2]]
    assert only_free.edge_kind[len(graph.edges):].tolist() == [EDGE_CLOSURE]
    both = mode_graph.close_again(sim, graph, SETTINGS, np.array([0, key1[1]]))
    assert sorted(both.edges[len(graph.edges):].tolist()) == [[0, 2], [1, 3]]
