"""Algorithm 3 on small graphs: regions, actions and their edges."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from cpmp_cli.symbolic.extract import events_between, extract_actions, find_regions
from cpmp_cli.artifacts.graph import EDGE_TREE, Tree, mode_name, mode_tag

OBJECTS = ("a", "b")


def make_tree(parents: list[int], labels: list[int], modes: list[int] | None = None) -> Tree:
    """A toy graph; with ``modes``, vertices live in the modes of one door (closed = 0, open = 1)."""
    n = len(labels)
    edges = np.array([(parents[i - 1], i) for i in range(1, n)], dtype=np.int64).reshape(-1, 2)
    return Tree(
        vertices=np.arange(n, dtype=np.float64)[:, None] * np.ones((1, 2)),
        edges=edges,
        edge_kind=np.full(len(edges), EDGE_TREE, dtype=np.uint8),
        labels=np.array(labels, dtype=np.int64),
        modes=np.array(modes if modes is not None else [0] * n, dtype=np.int64),
        growth=np.arange(n, dtype=np.int64),
        joints=("j1", "j2"),
        objects=OBJECTS,
        step=0.1,
        scene="toy",
        articulated=("door",),
        mode_states=(("closed",), ("open",)),
        initial_mode=("closed",),
        verbs=(("door", "closed", "close"),),
        state_names=(("closed", "open"),),
    )


def test_a_path_through_a_zone_gives_the_paper_figure_3_regions():
    # 0-1-2-3-4-5: free, free, a, a, free, b. The free piece past a also reaches b: its own region.
    tree = make_tree([0, 1, 2, 3, 4], [0, 0, 1, 1, 0, 2])
    ex = extract_actions(tree)
    assert [r.name for r in ex.regions] == ["free", "touch_a", "free_2", "touch_b"]
    assert ex.home_region == "free"
    by_name = {a.name: a for a in ex.actions}
    assert set(by_name) == {
        "go_free_to_touch_a", "go_touch_a_to_free", "go_touch_a_to_free_2", "go_free_2_to_touch_a",
        "go_free_2_to_touch_b", "go_touch_b_to_free_2",
    }
    assert by_name["go_free_to_touch_a"].events == ("touching(a)",)
    assert by_name["go_touch_a_to_free_2"].events == ("released(a)",)
    assert by_name["go_free_to_touch_a"].edges == ((1, True),)
    assert by_name["go_touch_a_to_free"].edges == ((1, False),)


def test_pieces_no_plan_can_tell_apart_are_one_region():
    # 0-1-2-3-4: free, free, a, a, free. Both free pieces offer only zone a: one region of two pieces.
    tree = make_tree([0, 1, 2, 3], [0, 0, 1, 1, 0])
    ex = extract_actions(tree)
    assert [(r.name, r.pieces, r.vertices) for r in ex.regions] == [("free", 2, 3), ("touch_a", 1, 2)]
    by_name = {a.name: a for a in ex.actions}
    assert set(by_name) == {"go_free_to_touch_a", "go_touch_a_to_free"}
    assert by_name["go_free_to_touch_a"].edges == ((1, True), (3, False))


def test_edges_with_the_same_region_pair_are_one_action():
    # a star: home (free) with three children in zone a, joined to each other by the same region
    tree = make_tree([0, 0, 0, 1], [0, 1, 1, 0, 1])
    # vertices 1, 2 are separate pieces of a (not adjacent), so first make them one region:
    tree = Tree(**{**tree.__dict__, "edges": np.vstack([tree.edges, [[1, 2]]]),
                   "edge_kind": np.zeros(len(tree.edges) + 1, dtype=np.uint8)})
    ex = extract_actions(tree)
    enter = next(a for a in ex.actions if a.name == "go_free_to_touch_a")
    assert [e for e, _ in enter.edges] == [0, 1]


def test_events_name_entered_and_left_zones():
    assert events_between(0b01, 0b10, OBJECTS) == ("released(a)", "touching(b)")
    assert events_between(0, 0b11, OBJECTS) == ("touching(a)", "touching(b)")
    assert events_between(0b11, 0b11, OBJECTS) == ()


def test_a_mode_switch_is_named_after_what_it_does():
    # 0-1 free/touching a in the closed mode, 2 the same configuration with the door open
    tree = make_tree([0, 1], [0, 1, 1], modes=[0, 0, 1])
    ex = extract_actions(tree)
    names = {a.name: a for a in ex.actions}
    assert [r.name for r in ex.regions] == ["free", "touch_a", "door_open__touch_a"]
    assert names["open_door"].sets == (("door", "open"),) and names["open_door"].events == ("open(door)",)
    assert names["close_door"].sets == (("door", "closed"),)  # the verb from the scene
    assert names["close_door"].source == "door_open__touch_a"


@st.composite
def random_trees(draw):
    n = draw(st.integers(min_value=1, max_value=40))
    parents = [draw(st.integers(min_value=0, max_value=i - 1)) for i in range(1, n)]
    labels = draw(st.lists(st.integers(min_value=0, max_value=3), min_size=n, max_size=n))
    modes = draw(st.lists(st.integers(min_value=0, max_value=1), min_size=n, max_size=n))
    return make_tree(parents, labels, modes)


@settings(max_examples=200, deadline=None)
@given(random_trees())
def test_properties_of_extraction_on_random_trees(tree):
    ex = extract_actions(tree)
    regions, region_of = find_regions(tree)
    names = [r.name for r in regions]
    assert len(set(names)) == len(names)
    assert len({a.name for a in ex.actions}) == len(ex.actions)
    # a region holds one mode and label; its pieces are connected by same-label edges
    from cpmp_cli.artifacts.graph import key_pieces

    piece = key_pieces(tree.keys, tree.edges)
    for index, region in enumerate(regions):
        members = np.flatnonzero(region_of == index)
        assert set(tree.labels[members]) == {region.mask}
        assert set(tree.modes[members]) == {region.mode}
        assert region.vertices == len(members) and region.representative == members.min()
        assert region.pieces == len(set(piece[members].tolist()))
    # every piece of a region offers the same actions: (events, target region) sets agree
    offers: dict[int, set] = {}
    for action in ex.actions:
        for edge_id, forward in action.edges:
            a = tree.edges[edge_id][0 if forward else 1]
            offers.setdefault(int(piece[a]), set()).add((action.events, action.target))
    for index in range(len(regions)):
        members = np.flatnonzero(region_of == index)
        assert len({frozenset(offers.get(int(p), set())) for p in set(piece[members].tolist())}) == 1
    keys = tree.keys
    changing = {int(e) for e in np.flatnonzero(keys[tree.edges[:, 0]] != keys[tree.edges[:, 1]])}
    seen: dict[int, list[bool]] = {}
    for action in ex.actions:
        assert action.events, "an action changes labels"
        for edge_id, forward in action.edges:
            a, b = tree.edges[edge_id] if forward else tree.edges[edge_id][::-1]
            assert names[region_of[a]] == action.source and names[region_of[b]] == action.target
            seen.setdefault(edge_id, []).append(forward)
        assert any((a.source, a.target) == (action.target, action.source) for a in ex.actions), "every action has its reverse"
    # every label-changing edge is in exactly one action each way, and no other edge is
    assert set(seen) == changing
    assert all(sorted(v) == [False, True] for v in seen.values())


def test_a_mode_is_named_by_the_objects_not_in_their_initial_state():
    articulated, initial = ("door1", "door2", "door3"), ("closed", "closed", "closed")
    assert mode_tag(articulated, initial, initial) == "" and mode_name(articulated, initial, initial) == "initial"
    opened = ("open", "closed", "open")
    assert mode_tag(articulated, opened, initial) == mode_name(articulated, opened, initial) == "door1_open_door3_open"
