"""The partition stage: interaction graph, tree decompositions, action assignment, artifacts, bad input."""

from __future__ import annotations

import itertools
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT, load_bench, run_cpmp
from cpmp_cli.artifacts.files import sha256_file
from cpmp_cli.planning import partition as part
from cpmp_cli.errors import InputError
from cpmp_cli.pddl.task import StripsAction, StripsTask, domain_text, problem_text
from cpmp_cli.pddl.reader import read_domain, read_task

FIXTURES = Path(__file__).parent / "fixtures"
CORRIDOR = FIXTURES / "pddl" / "corridor"


@pytest.fixture(scope="module")
def domains():
    return load_bench("scaling_domains")


def is_tree_decomposition(p: part.Partition, task: StripsTask) -> list[str]:
    """Independent check (not check_partition): the three properties, as networkx sees them."""
    problems = []
    tree = nx.Graph()
    tree.add_nodes_from(n.id for n in p.nodes)
    tree.add_edges_from(p.edges)
    if not nx.is_tree(tree):
        problems.append("not a tree")
    bags = {n.id: set(n.propositions) for n in p.nodes}
    for prop in task.propositions:
        holders = [i for i, bag in bags.items() if prop in bag]
        if not holders or not nx.is_connected(tree.subgraph(holders)):
            problems.append(f"{prop} not in a connected set of nodes")
    owner = {a: n.id for n in p.nodes for a in n.actions}
    for action in task.actions:
        atoms = set(action.pre + action.add + action.delete + action.pre_neg)
        if action.name not in owner or not atoms <= bags[owner[action.name]]:
            problems.append(f"{action.name} not covered by its node")
    if sum(len(n.actions) for n in p.nodes) != len(task.actions):
        problems.append("an action is assigned twice")
    return problems


# --------------------------------------------------------------------------- the graph and the tree


def test_interaction_graph_joins_propositions_of_one_action_and_of_one_axiom():
    task = StripsTask(
        "d", "p", ("a", "b", "c", "d"),
        (StripsAction("x", ("a",), ("b",), ()), StripsAction("y", ("c",), (), ("c",))),
        (), (), derived=(("e", part.fm.conj([part.fm.Var("c"), part.fm.Var("d")])),),
    )
    graph = part.interaction_graph(task)
    assert sorted(graph.nodes) == ["a", "b", "c", "d", "e"]
    assert sorted(tuple(sorted(e)) for e in graph.edges) == [("a", "b"), ("c", "d"), ("c", "e"), ("d", "e")]


def chain_task(n: int) -> StripsTask:
    """Moves along a path of n places: the interaction graph is a path, treewidth 1."""
    props = tuple(sorted(f"at p{i}" for i in range(n)))
    actions = []
    for i in range(n - 1):
        a, b = f"at p{i}", f"at p{i + 1}"
        actions += [StripsAction(f"go-{i}-{i + 1}", (a,), (b,), (a,)), StripsAction(f"go-{i + 1}-{i}", (b,), (a,), (b,))]
    return StripsTask("chain", "p", props, tuple(sorted(actions, key=lambda a: a.name)), ("at p0",), (f"at p{n - 1}",))


@pytest.mark.parametrize("heuristic", part.HEURISTICS)
def test_a_path_has_width_one_and_a_cycle_width_two(heuristic):
    path = part.build_partition(chain_task(12), heuristic)
    assert path.width == 1 and len(path.nodes) == 11
    ring = chain_task(6)
    closing = StripsAction("go-5-0", ("at p5",), ("at p0",), ("at p5",))
    ring = StripsTask("ring", "p", ring.propositions, tuple(sorted(ring.actions + (closing,), key=lambda a: a.name)), ring.init, ring.goal)
    assert part.build_partition(ring, heuristic).width == 2


def test_the_root_is_the_centre_of_the_tree():
    p = part.build_partition(chain_task(9), "min-fill")
    tree = nx.Graph(list(p.edges))
    ecc = nx.eccentricity(tree)
    assert ecc[p.root] == min(ecc.values())


def random_tasks():
    """Small STRIPS tasks over 2-9 propositions with random actions."""
    @st.composite
    def build(draw):
        n = draw(st.integers(2, 9))
        props = [f"p{i}" for i in range(n)]
        actions = []
        for k in range(draw(st.integers(1, 8))):
            used = draw(st.lists(st.sampled_from(props), min_size=1, max_size=4, unique=True))
            pre = tuple(sorted(draw(st.lists(st.sampled_from(used), unique=True))))
            add = tuple(sorted(draw(st.lists(st.sampled_from(used), unique=True))))
            delete = tuple(sorted(set(used) - set(add) - set(draw(st.lists(st.sampled_from(used), unique=True)))))
            actions.append(StripsAction(f"a{k}", pre, add, delete))
        return StripsTask("r", "p", tuple(sorted(props)), tuple(actions), (), ())
    return build()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task=random_tasks(), heuristic=st.sampled_from(part.HEURISTICS))
def test_every_partition_is_a_tree_decomposition_covering_every_action(task, heuristic):
    p = part.build_partition(task, heuristic)
    assert is_tree_decomposition(p, task) == []
    assert p.width == max(len(n.propositions) for n in p.nodes) - 1
    part.check_partition(p, task, "built")


def test_geometry_guided_partition_of_the_room_chain_labels_nodes_by_room(domains, tmp_path):
    instance = domains.generate("rooms-chain", 4)
    paths = domains.write_instance(instance, tmp_path)
    task = read_domain(paths[0])
    places = part.load_places(paths[2])
    p = part.build_partition(task, "min-fill", places)
    assert p.heuristic == "geometry+min-fill"
    assert is_tree_decomposition(p, task) == []
    assert {n.place for n in p.nodes} == {"room1", "room2", "room3", "room4"}
    # Each room's light node holds that room's light and nothing of another room.
    for i in range(1, 5):
        light = next(n for n in p.nodes if f"at r{i}_light" in n.propositions)
        assert light.place == f"room{i}"


def test_places_from_kb_m_put_touch_regions_with_their_object(tmp_path):
    kb_m = {
        "format": "cpmp.kb_m", "version": 1, "inputs": {}, "objects": ["key1"], "home_region": "free", "actions": [],
        "regions": [
            {"name": "free", "labels": []},
            {"name": "touch_key1", "labels": ["touching(key1)"]},
            {"name": "touch_key1_2", "labels": ["touching(key1)"]},
            {"name": "hall", "labels": ["in(main_room)", "touching(key1)"]},
        ],
    }
    (tmp_path / "kb_m.json").write_text(json.dumps(kb_m))
    places = part.load_places(tmp_path / "kb_m.json")
    assert places.place_of == {"at touch_key1": "key1", "at touch_key1_2": "key1", "at hall": "main_room"}


# --------------------------------------------------------------------------- the stage and its artifacts


def test_partition_stage_writes_json_dot_and_picture(tmp_path):
    done = run_cpmp("partition", CORRIDOR / "domain.pddl", "--out", tmp_path)
    assert "partition:" in done.stderr and "width" in done.stderr
    record = json.loads((tmp_path / "partition.json").read_text())
    assert record["format"] == "cpmp.partition" and record["heuristic"] == "min-fill"
    assert record["width"] == max(len(n["propositions"]) for n in record["nodes"]) - 1
    assert record["root"] == record["nodes"][0]["id"]
    for edge in record["edges"]:
        bags = {n["id"]: set(n["propositions"]) for n in record["nodes"]}
        assert edge["shared"] == sorted(bags[edge["parent"]] & bags[edge["child"]])
    assert (tmp_path / "partition.dot").read_text().startswith("graph partition {")
    if shutil.which("dot"):
        assert (tmp_path / "partition.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    else:
        assert "no picture" in done.stderr


def test_without_graphviz_the_dot_file_is_still_written(tmp_path, monkeypatch):
    monkeypatch.setattr(part.shutil, "which", lambda name: None)
    result = part.run_partition(CORRIDOR / "domain.pddl", tmp_path)
    assert result.png_skipped == "graphviz's dot is not installed"
    # (the set's bookkeeping, .cpmp.lock and .partition.set.json, aside)
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == ["partition.dot", "partition.json"]


def test_same_domain_gives_byte_identical_artifacts_whatever_the_hash_seed(tmp_path):
    outs = []
    for seed in ("1", "2"):
        out = tmp_path / seed
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run(
            [sys.executable, "-m", "cpmp_cli", "partition", str(FIXTURES / "factored" / "relay" / "domain.pddl"),
             "--out", str(out), "--heuristic", "min-degree"],
            check=True, env=env, capture_output=True, cwd=ROOT,
        )
        outs.append({name: (out / name).read_bytes() for name in ("partition.json", "partition.dot")})
    assert outs[0] == outs[1]


def test_the_partition_records_the_domain_it_was_made_from(tmp_path):
    run_cpmp("partition", CORRIDOR / "domain.pddl", "--out", tmp_path)
    record = json.loads((tmp_path / "partition.json").read_text())
    assert record["inputs"]["domain.pddl"] == sha256_file(CORRIDOR / "domain.pddl")


# --------------------------------------------------------------------------- bad input


def test_missing_domain_exits_3_naming_it(tmp_path):
    done = run_cpmp("partition", tmp_path / "nope.pddl", "--out", tmp_path, check=False)
    assert done.returncode == 3
    assert "nope.pddl" in done.stderr and "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_malformed_domain_names_the_file_and_the_line(tmp_path):
    bad = tmp_path / "domain.pddl"
    bad.write_text("(define (domain d)\n  (:predicates (a))\n  (:action x :parameters () :precondition (b) :effect (a)))\n")
    done = run_cpmp("partition", bad, "--out", tmp_path / "out", check=False)
    assert done.returncode == 3
    line = done.stderr.strip()
    assert f"{bad}, line 3" in line and "undeclared predicate 'b'" in line
    assert not (tmp_path / "out").exists()


def test_unknown_heuristic_is_a_usage_error(tmp_path):
    done = run_cpmp("partition", CORRIDOR / "domain.pddl", "--heuristic", "random", "--out", tmp_path, check=False)
    assert done.returncode == 2 and "min-fill" in done.stderr


def test_places_file_of_another_kind_is_refused(tmp_path):
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "cpmp.merge", "version": 1}))
    done = run_cpmp("partition", CORRIDOR / "domain.pddl", "--places", other, "--out", tmp_path / "o", check=False)
    assert done.returncode == 3 and "other.json" in done.stderr and "cpmp.places" in done.stderr


@pytest.fixture(scope="module")
def corridor_partition(tmp_path_factory) -> bytes:
    """partition.json of the corridor fixture, written once by ``cpmp partition``."""
    out = tmp_path_factory.mktemp("corridor_partition")
    run_cpmp("partition", CORRIDOR / "domain.pddl", "--out", out)
    return (out / "partition.json").read_bytes()


@pytest.fixture
def stored(corridor_partition, tmp_path) -> tuple[Path, dict]:
    """A fresh copy of the corridor's partition.json for a test to damage, and its record."""
    path = tmp_path / "partition.json"
    path.write_bytes(corridor_partition)
    return path, json.loads(corridor_partition)


def test_loading_rejects_a_partition_of_another_domain(stored, tmp_path):
    path, _ = stored
    other = tmp_path / "domain.pddl"
    other.write_text((CORRIDOR / "domain.pddl").read_text() + "\n; edited\n")
    task = read_task(other, CORRIDOR / "problem.pddl")
    with pytest.raises(InputError, match="made from another domain"):
        part.load_partition(path, task, other)


@pytest.mark.parametrize(
    "damage,message",
    [
        (lambda r: r["nodes"][-1]["actions"].append(r["nodes"][0]["actions"][0]), "also assigned"),
        (lambda r: r["nodes"][0].update(actions=[]), "assigned to no node"),
        (lambda r: r["edges"].pop(), "do not form a tree"),
        (lambda r: r["nodes"][0]["propositions"].append("ghost"), "'ghost' is not in the domain"),
        (lambda r: r.update(version=99), "format version 99"),
    ],
)
def test_loading_rejects_a_damaged_partition_naming_the_item(stored, damage, message):
    path, record = stored
    damage(record)
    path.write_text(json.dumps(record))
    task = read_task(CORRIDOR / "domain.pddl", CORRIDOR / "problem.pddl")
    with pytest.raises(InputError, match=message):
        part.load_partition(path, task, CORRIDOR / "domain.pddl")


def test_an_action_moved_to_a_node_that_does_not_cover_it_is_named(stored):
    path, record = stored
    task = read_task(CORRIDOR / "domain.pddl", CORRIDOR / "problem.pddl")
    bags = {n["id"]: set(n["propositions"]) for n in record["nodes"]}
    for node, other in itertools.permutations(record["nodes"], 2):
        for name in node["actions"]:
            atoms = set(task.action(name).pre + task.action(name).add + task.action(name).delete)
            if not atoms <= bags[other["id"]]:
                node["actions"].remove(name)
                other["actions"].append(name)
                path.write_text(json.dumps(record))
                with pytest.raises(InputError, match=f"action '{name}' uses"):
                    part.load_partition(path, task, CORRIDOR / "domain.pddl")
                return
    pytest.fail("the corridor's partition has a single bag")


def test_the_domain_reader_round_trips_what_the_writer_writes(domains, tmp_path):
    task = domains.generate("keypads", 2).task
    (tmp_path / "d.pddl").write_text(domain_text(task))
    (tmp_path / "p.pddl").write_text(problem_text(task))
    assert read_task(tmp_path / "d.pddl", tmp_path / "p.pddl") == task


@given(st.integers(0, 40), st.floats(0.0, 0.5), st.randoms(use_true_random=False))
@settings(max_examples=150, deadline=None)
def test_min_fill_chooses_exactly_as_networkx_does(n, density, rng):
    """partition.MinFill is networkx's min_fill_in_heuristic made incremental: same order, same tree."""
    from networkx.algorithms.approximation.treewidth import min_fill_in_heuristic

    from cpmp_cli.planning.partition import MinFill, elimination_tree

    edges = [(u, v) for u in range(n) for v in range(u + 1, n) if rng.random() < density]
    assert elimination_tree(n, edges, MinFill()) == elimination_tree(n, edges, min_fill_in_heuristic)
