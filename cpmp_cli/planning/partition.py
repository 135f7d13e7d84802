"""The ``partition`` stage: PartitionKBtoTree (paper §5, Fig. 2) over the merged domain.

Pipeline: read domain.pddl, build its interaction graph (propositions are
adjacent when they occur together in an action, or in a derived predicate's
definition), tree-decompose it by eliminating propositions in the order of a
known heuristic (networkx's min-fill-in or min-degree; or, geometry-guided,
region by region of the scene, Figure 2's rooms), assign every action to a
node whose bag covers all of its propositions, and write ``partition.json`` and
``partition.dot`` (and ``partition.png`` when graphviz's ``dot`` is installed).

The tree is built from the elimination order in the textbook way: eliminating
proposition v makes the bag {v} ∪ N(v) and links it to the bag of the
neighbour eliminated next; bags contained in a neighbouring bag are then
merged into it. Every tree built so is a tree decomposition (each action's
propositions lie in one bag; the nodes holding a proposition form a subtree),
which :func:`check_partition` verifies again on every partition it reads.

Propositions are numbered in sorted order before networkx's heuristics see
them: its min-degree heuristic iterates sets of graph nodes, whose order for
strings depends on Python's hash seed, but for integers does not.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import shutil
import subprocess
from collections import Counter, defaultdict, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import networkx as nx
from networkx.algorithms.approximation.treewidth import MinDegreeHeuristic

from cpmp_cli import collector
from cpmp_cli.pddl import formula as fm
from cpmp_cli.artifacts.files import (
    OutputSet, artifact_header, read_json, write_bytes_atomic, write_json, write_text_atomic,
)
from cpmp_cli.artifacts.records import Node, Partition, read_partition
from cpmp_cli.errors import InputError
from cpmp_cli.planning import HEURISTICS
from cpmp_cli.pddl.task import StripsAction, StripsTask

log = logging.getLogger(__name__)

PARTITION_FILE = "partition.json"
DOT_FILE = "partition.dot"
PNG_FILE = "partition.png"


# --------------------------------------------------------------------------- interaction graph


def action_atoms(action: StripsAction) -> frozenset[str]:
    """Every proposition (or derived predicate) an action reads or writes."""
    return frozenset(action.pre + action.pre_neg + action.add + action.delete)


def interaction_graph(task: StripsTask) -> nx.Graph:
    """Propositions (and derived predicates) as nodes, adjacent when an action or axiom joins them."""
    graph = nx.Graph()
    graph.add_nodes_from(sorted(task.propositions + task.derived_names))
    for action in task.actions:
        graph.add_edges_from(itertools.combinations(sorted(action_atoms(action)), 2))
    for name, body in task.derived:
        graph.add_edges_from(itertools.combinations(sorted(fm.props(body) | {name}), 2))
    return graph


# --------------------------------------------------------------------------- places (geometry)


@dataclass(frozen=True)
class Places:
    """Propositions grouped by the place of the scene they belong to (Figure 2's rooms)."""

    source: str
    place_of: Mapping[str, str]  # proposition -> place; propositions not listed have none


def _place_of_region(labels: tuple[str, ...]) -> str | None:
    """A region's room (an ``in(room)`` label), else the object it touches, else none."""
    for prefix in ("in(", "touching("):
        for label in sorted(labels):
            if label.startswith(prefix) and label.endswith(")"):
                return label[len(prefix):-1]
    return None


def load_places(path: Path) -> Places:
    """Read places from a kb_m.json (each region ``(at r)`` goes to the room of its
    ``in(...)`` label, else to the object it touches; free space has none) or from a
    ``cpmp.places`` file (``{"places": {"room1": ["at room1", "light1_on", ...]}}``,
    as written by bench/scaling_domains.py)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such file (expected kb_m.json or a cpmp.places file)")
    import json

    try:
        kind = json.loads(path.read_text(encoding="utf-8")).get("format")
    except (UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        kind = None
    if kind == "cpmp.kb_m":
        from cpmp_cli.symbolic.kb_m import load_kb_m

        place_of = {}
        for region in load_kb_m(path).region_records:
            where = _place_of_region(region.labels)
            if where is not None:
                place_of[f"at {region.name}"] = where
        return Places(str(path), place_of)
    data = read_json(path, "places")  # names the file and the expected kinds on a mismatch
    places = data.get("places")
    if not isinstance(places, dict):
        raise InputError(f"{path}: places", "expected an object mapping each place to a list of propositions")
    place_of = {}
    for place, props in sorted(places.items()):
        if not isinstance(props, list) or not all(isinstance(p, str) for p in props):
            raise InputError(f"{path}: places.{place}", "expected a list of proposition names")
        for prop in props:
            if prop in place_of:
                raise InputError(f"{path}: places.{place}", f"{prop!r} is already in place {place_of[prop]!r}")
            place_of[prop] = place
    return Places(str(path), place_of)


# --------------------------------------------------------------------------- elimination


Heuristic = Callable[[dict[int, set[int]]], "int | None"]


def _min_fill_among(graph: dict[int, set[int]], candidates: list[int]) -> int:
    best, best_fill = candidates[0], None
    for node in sorted(candidates, key=lambda n: (len(graph[n]), n)):
        nbrs = graph[node]
        fill = sum(len(nbrs - graph[u]) - 1 for u in nbrs) // 2
        if best_fill is None or fill < best_fill:
            best, best_fill = node, fill
            if fill == 0:
                break
    return best


class MinFill:
    """networkx's ``min_fill_in_heuristic``, choice for choice, without its full scan per step.

    networkx sorts every remaining node by degree and returns the first of least
    fill-in, that is the least (fill-in, degree, node) (nodes are integers
    inserted in order, so its stable sort breaks ties by number); it returns
    None once the remaining graph is a clique. That sort makes a whole
    decomposition quadratic (minutes for 14 000 propositions). Here the keys
    sit in a heap; eliminating v changes the fill-in only of its neighbours and
    their neighbours, whose keys are recomputed on the next call. Call it as
    ``elimination_tree`` does: on the graph it mutates, once per elimination.
    """

    def __init__(self) -> None:
        self.heap: list[tuple[int, int, int]] = []
        self.key: dict[int, tuple[int, int]] = {}
        self.last: tuple[int, frozenset[int], int] | None = None  # (node, its neighbours, their degree sum)
        self.degree_sum = 0

    @staticmethod
    def _fill(graph: dict[int, set[int]], v: int) -> int:
        nbrs = graph[v]
        return sum(len(nbrs - graph[u]) - 1 for u in nbrs)  # twice the fill-in, as networkx counts

    def _push(self, graph: dict[int, set[int]], v: int) -> None:
        key = (self._fill(graph, v), len(graph[v]))
        if self.key.get(v) != key:
            self.key[v] = key
            heapq.heappush(self.heap, (*key, v))

    def _update(self, graph: dict[int, set[int]]) -> None:
        if self.last is None:
            for v in graph:
                self._push(graph, v)
            self.degree_sum = sum(len(n) for n in graph.values())
            return
        v, nbrs, before = self.last
        self.key.pop(v, None)
        after = sum(len(graph[a]) for a in nbrs)
        self.degree_sum += after - before - len(nbrs)
        touched = set(nbrs).union(*(graph[a] for a in nbrs))
        for u in touched:
            self._push(graph, u)

    def __call__(self, graph: dict[int, set[int]]) -> int | None:
        self._update(graph)
        n = len(graph)
        if n == 0 or self.degree_sum == n * (n - 1):  # empty, or a clique: networkx stops
            self.last = None
            return None
        while True:
            fill, degree, v = self.heap[0]
            if self.key.get(v) == (fill, degree):
                break
            heapq.heappop(self.heap)
        self.last = (v, frozenset(graph[v]), sum(len(graph[a]) for a in graph[v]))
        return v


def _geometry_heuristic(graph0: dict[int, set[int]], place: list[str | None], within: str) -> Heuristic:
    """Eliminate place by place, peripheral places first (min-degree on the graph of places);
    inside a place, by min-fill-in or min-degree; propositions without a place last."""
    names = sorted({p for p in place if p is not None})
    adjacent: dict[str, set[str]] = {p: set() for p in names}
    for u, nbrs in graph0.items():
        for v in nbrs:
            if place[u] is not None and place[v] is not None and place[u] != place[v]:
                adjacent[place[u]].add(place[v])
    order: list[str] = []
    remaining = dict((p, set(n)) for p, n in adjacent.items())
    while remaining:
        nxt = min(remaining, key=lambda p: (len(remaining[p]), p))
        order.append(nxt)
        around = remaining.pop(nxt)
        for other in around:
            remaining[other].discard(nxt)
            remaining[other] |= around - {other}
    rank = {p: i for i, p in enumerate(order)}

    def pick(graph: dict[int, set[int]]) -> int | None:
        if not graph:
            return None
        key = lambda n: rank.get(place[n], len(rank)) if place[n] is not None else len(rank)  # noqa: E731
        first = min(key(n) for n in graph)
        candidates = [n for n in graph if key(n) == first]
        if within == "min-degree":
            return min(candidates, key=lambda n: (len(graph[n]), n))
        return _min_fill_among(graph, candidates)

    return pick


def elimination_tree(n: int, edges: list[tuple[int, int]], heuristic: Heuristic) -> tuple[list[frozenset[int]], list[tuple[int, int]]]:
    """Bags and tree edges (indices into bags) from eliminating nodes 0..n-1 in the heuristic's order.

    ``heuristic`` gets the current graph (a dict of neighbour sets, mutated in
    place as networkx's treewidth_decomp does) and returns the next node, or
    None to put every remaining node into one final bag.
    """
    graph: dict[int, set[int]] = {v: set() for v in range(n)}
    for u, v in edges:
        if u != v:
            graph[u].add(v)
            graph[v].add(u)
    eliminated: list[tuple[int, frozenset[int]]] = []
    position: dict[int, int] = {}
    while graph:
        v = heuristic(graph)
        if v is None:
            break
        nbrs = graph[v]
        for a in nbrs:
            graph[a] |= nbrs - {a}
        for a in nbrs:
            graph[a].discard(v)
        del graph[v]
        position[v] = len(eliminated)
        eliminated.append((v, frozenset(nbrs)))
    bags = [frozenset({v}) | nbrs for v, nbrs in eliminated]
    tree: list[tuple[int, int]] = []
    final = len(bags)
    if graph:
        bags.append(frozenset(graph))
    for i, (v, nbrs) in enumerate(eliminated):
        later = [position[u] for u in nbrs if u in position]
        if later:
            tree.append((i, min(later)))
        elif nbrs:  # every neighbour is in the final bag
            tree.append((i, final))
        elif i != len(bags) - 1:  # a new component: hang it under the last bag
            tree.append((i, len(bags) - 1))
    return bags, tree


def _contract(bags: list[frozenset[int]], tree: list[tuple[int, int]]) -> tuple[list[frozenset[int]], list[tuple[int, int]]]:
    """Merge every bag into a neighbouring bag that contains it; renumber."""
    alive = set(range(len(bags)))
    adj: dict[int, set[int]] = {i: set() for i in alive}
    for a, b in tree:
        adj[a].add(b)
        adj[b].add(a)
    changed = True
    while changed:
        changed = False
        for i in sorted(alive):
            for j in sorted(adj[i]):
                if bags[i] <= bags[j]:
                    for k in adj[i] - {j}:
                        adj[k].discard(i)
                        adj[k].add(j)
                        adj[j].add(k)
                    adj[j].discard(i)
                    del adj[i]
                    alive.discard(i)
                    changed = True
                    break
    order = sorted(alive)
    index = {old: new for new, old in enumerate(order)}
    edges = sorted({tuple(sorted((index[a], index[b]))) for a in order for b in adj[a]})
    return [bags[i] for i in order], edges  # type: ignore[misc]


# --------------------------------------------------------------------------- the partition


def _center(count: int, edges: list[tuple[int, int]], keys: list[tuple]) -> int:
    """The tree's centre (least eccentricity: the middle of a longest path); of two, the smaller bag key."""
    adj: dict[int, list[int]] = defaultdict(list)
    for a, b in edges:
        adj[a].append(b)
        adj[b].append(a)

    def farthest(start: int) -> tuple[int, dict[int, int]]:
        parent, queue, last = {start: start}, deque([start]), start
        while queue:
            last = queue.popleft()
            for nxt in sorted(adj[last]):
                if nxt not in parent:
                    parent[nxt] = last
                    queue.append(nxt)
        return last, parent

    a, _ = farthest(0)
    b, parent = farthest(a)
    path = [b]
    while path[-1] != a:
        path.append(parent[path[-1]])
    middle = {path[(len(path) - 1) // 2], path[len(path) // 2]}
    return min(middle, key=lambda i: keys[i])


@collector.paused()
def build_partition(task: StripsTask, heuristic: str = "min-fill", places: Places | None = None) -> Partition:
    """PartitionKBtoTree: decompose the interaction graph and assign the actions."""
    if heuristic not in HEURISTICS:
        raise InputError("--heuristic", f"unknown heuristic {heuristic!r}; choose one of {list(HEURISTICS)}")
    graph = interaction_graph(task)
    names = list(graph.nodes)  # sorted
    index = {p: i for i, p in enumerate(names)}
    edges = [(index[u], index[v]) for u, v in graph.edges]
    if places is not None:
        unknown = sorted(set(places.place_of) - set(names))
        if unknown and not set(places.place_of) & set(names):
            raise InputError(places.source, f"none of its propositions are in the domain (e.g. {unknown[0]!r})")
        graph_dict = {v: set() for v in range(len(names))}
        for u, v in edges:
            graph_dict[u].add(v)
            graph_dict[v].add(u)
        place = [places.place_of.get(p) for p in names]
        pick = _geometry_heuristic(graph_dict, place, heuristic)
        label = f"geometry+{heuristic}"
    elif heuristic == "min-degree":
        pick = _networkx_min_degree()
        label = heuristic
    else:
        pick = MinFill()
        label = heuristic
    bags_i, tree_i = _contract(*elimination_tree(len(names), edges, pick)) if names else ([frozenset()], [])
    bags = [tuple(sorted(names[v] for v in bag)) for bag in bags_i]
    return _assemble(task, bags, tree_i, label, places)


def _networkx_min_degree() -> Heuristic:
    state: dict[str, MinDegreeHeuristic] = {}

    def pick(graph: dict[int, set[int]]) -> int | None:
        if "h" not in state:
            state["h"] = MinDegreeHeuristic(graph)
        return state["h"].best_node(graph)

    return pick


def _assemble(
    task: StripsTask, bags: list[tuple[str, ...]], tree: list[tuple[int, int]], label: str, places: Places | None
) -> Partition:
    """Root the tree at its centre, number nodes breadth-first, assign actions."""
    root = _center(len(bags), tree, bags)
    adj: dict[int, list[int]] = defaultdict(list)
    for a, b in tree:
        adj[a].append(b)
        adj[b].append(a)
    order, parent, depth = [root], {root: -1}, {root: 0}
    queue = deque([root])
    while queue:
        i = queue.popleft()
        for j in sorted((j for j in adj[i] if j not in parent), key=lambda j: bags[j]):
            parent[j], depth[j] = i, depth[i] + 1
            order.append(j)
            queue.append(j)
    if len(order) != len(bags):
        raise AssertionError("the elimination tree is not connected")
    number = {old: k for k, old in enumerate(order)}
    holders: dict[str, set[int]] = defaultdict(set)
    for i, bag in enumerate(bags):
        for p in bag:
            holders[p].add(i)
    assigned: dict[int, list[str]] = defaultdict(list)
    for action in task.actions:
        atoms = action_atoms(action)
        covering = set.intersection(*(holders[p] for p in atoms)) if atoms else set(range(len(bags)))
        best = min(covering, key=lambda i: (len(bags[i]), -depth[i], number[i]))
        assigned[best].append(action.name)
    nodes = []
    for i in order:
        where = None
        if places is not None:
            counts = Counter(places.place_of[p] for p in bags[i] if p in places.place_of)
            if counts:
                where = min(counts, key=lambda k: (-counts[k], k))
        nodes.append(Node(f"n{number[i]}", bags[i], tuple(sorted(assigned[i])), where))
    edges = tuple((f"n{number[parent[i]]}", f"n{number[i]}") for i in order[1:])
    return Partition(tuple(nodes), edges, label)


# --------------------------------------------------------------------------- checking a partition


def check_partition(partition: Partition, task: StripsTask, where: str) -> None:
    """Raise InputError unless ``partition`` is a tree decomposition of ``task`` covering its actions."""
    ids = [n.id for n in partition.nodes]
    if not ids or len(set(ids)) != len(ids):
        raise InputError(f"{where}: nodes", "expected at least one node and unique node ids")
    known = set(ids)
    graph = nx.Graph()
    graph.add_nodes_from(ids)
    for parent, child in partition.edges:
        if parent not in known or child not in known:
            raise InputError(f"{where}: edges", f"edge {parent}-{child} names an unknown node")
        graph.add_edge(parent, child)
    if graph.number_of_edges() != len(partition.edges) or not nx.is_tree(graph):
        raise InputError(f"{where}: edges", "the edges do not form a tree over the nodes")
    atoms = set(task.propositions) | set(task.derived_names)
    holders: dict[str, set[str]] = defaultdict(set)
    for node in partition.nodes:
        for p in node.propositions:
            if p not in atoms:
                raise InputError(f"{where}: node {node.id}", f"proposition {p!r} is not in the domain")
            holders[p].add(node.id)
    for p in sorted(atoms):
        if not holders[p]:
            raise InputError(f"{where}: nodes", f"proposition {p!r} is in no node")
        if not nx.is_connected(graph.subgraph(holders[p])):
            raise InputError(f"{where}: nodes", f"the nodes holding {p!r} are not connected in the tree")
    owner: dict[str, str] = {}
    for node in partition.nodes:
        bag = set(node.propositions)
        for name in node.actions:
            action = task.action(name)
            if action is None:
                raise InputError(f"{where}: node {node.id}", f"unknown action {name!r}")
            if name in owner:
                raise InputError(f"{where}: node {node.id}", f"action {name!r} is also assigned to {owner[name]}")
            missing = sorted(action_atoms(action) - bag)
            if missing:
                raise InputError(f"{where}: node {node.id}", f"action {name!r} uses {missing}, not in the node")
            owner[name] = node.id
    unassigned = [a.name for a in task.actions if a.name not in owner]
    if unassigned:
        raise InputError(f"{where}: nodes", f"action {unassigned[0]!r} is assigned to no node")
    for name, body in task.derived:
        clique = fm.props(body) | {name}
        if not any(clique <= set(n.propositions) for n in partition.nodes):
            raise InputError(f"{where}: nodes", f"no node holds derived {name!r} with its definition")
    if partition.root != partition.nodes[0].id or any(c == partition.root for _, c in partition.edges):
        raise InputError(f"{where}: edges", f"the first node ({partition.root}) must be the root")


# --------------------------------------------------------------------------- artifacts


def partition_record(partition: Partition, inputs: Mapping[str, Path]) -> dict:
    nodes = []
    for node in partition.nodes:
        item = {"id": node.id, "propositions": list(node.propositions), "actions": list(node.actions)}
        if node.place is not None:
            item["place"] = node.place
        nodes.append(item)
    return {
        **artifact_header("partition", inputs),
        "heuristic": partition.heuristic,
        "width": partition.width,
        "root": partition.root,
        "nodes": nodes,
        "edges": [
            {"parent": p, "child": c, "shared": list(partition.shared(p, c))} for p, c in partition.edges
        ],
        "counts": {
            "nodes": len(partition.nodes),
            "propositions": len({q for n in partition.nodes for q in n.propositions}),
            "actions": sum(len(n.actions) for n in partition.nodes),
            "largest_bag": partition.width + 1,
            "largest_shared": max((len(partition.shared(p, c)) for p, c in partition.edges), default=0),
        },
    }


def load_partition(path: Path, task: StripsTask, domain: Path) -> Partition:
    """Read partition.json, check it was made from ``domain`` and is a valid decomposition of ``task``."""
    record = read_partition(Path(path), domain)
    check_partition(record.partition, task, str(path))
    return record.partition


def _dot_label(items: tuple[str, ...], limit: int) -> str:
    shown = list(items[:limit]) + ([f"... {len(items) - limit} more"] if len(items) > limit else [])
    return "\\n".join(s.replace('"', "'") for s in shown)


def partition_dot(partition: Partition) -> str:
    """Graphviz text: one box per node (its place, size and propositions), shared propositions on edges."""
    lines = [
        "graph partition {",
        f'  label="{partition.heuristic}, width {partition.width}, {len(partition.nodes)} nodes";',
        '  node [shape=box, fontname="Helvetica", fontsize=9];',
        '  edge [fontname="Helvetica", fontsize=8];',
    ]
    for node in partition.nodes:
        title = f"{node.id}" + (f" ({node.place})" if node.place else "")
        title += f"\\n{len(node.propositions)} propositions, {len(node.actions)} actions"
        lines.append(f'  {node.id} [label="{title}\\n{_dot_label(node.propositions, 8)}"];')
    for parent, child in partition.edges:
        lines.append(f'  {parent} -- {child} [label="{_dot_label(partition.shared(parent, child), 5)}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class PartitionResult:
    partition: Partition
    paths: tuple[Path, ...]  # written files
    png_skipped: str  # why no picture was drawn ("" when drawn)

    def summary(self) -> str:
        p = self.partition
        return (
            f"partition: {len(p.nodes)} nodes, width {p.width} ({p.heuristic}), "
            f"{sum(len(n.actions) for n in p.nodes)} actions assigned"
        )


def draw_dot_png(dot_text: str, target: Path) -> str:
    """Draw graphviz text as a PNG at ``target``; '' when drawn, else why not (nothing is written then).

    The one place cpmp runs graphviz: ``cpmp partition`` draws partition.png with
    it, ``cpmp picture`` decomposition.png (pictures/figures.py).
    """
    exe = shutil.which("dot")
    if exe is None:
        return "graphviz's dot is not installed"
    try:
        done = subprocess.run([exe, "-Tpng"], input=dot_text.encode(), capture_output=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"dot failed: {exc}"
    if done.returncode != 0:
        return f"dot failed: {done.stderr.decode(errors='replace').strip()[:200]}"
    write_bytes_atomic(Path(target), done.stdout)
    return ""


def _task_to_partition(domain: Path, problem: Path | None) -> StripsTask:
    """cpmp's own domain alone; any other STRIPS domain grounded with ``problem`` (FD's translator)."""
    from cpmp_cli.pddl.reader import read_any_task, read_domain

    if problem is not None:
        return read_any_task(domain, problem).task
    try:
        return read_domain(domain)
    except InputError as own:
        from cpmp_cli.pddl.reader import beyond_cpmp

        if beyond_cpmp(own):
            raise InputError(own.where, f"{own.detail}; to ground PDDL beyond cpmp's dialect give --problem") from None
        raise


def run_partition(
    domain: Path, out_dir: Path, heuristic: str = "min-fill", places_path: Path | None = None, picture: bool = True,
    problem: Path | None = None,
) -> PartitionResult:
    """Read ``domain`` (with ``problem`` for non-cpmp PDDL), decompose it, write partition.json,
    partition.dot (and partition.png)."""
    task = _task_to_partition(Path(domain), Path(problem) if problem is not None else None)
    places = load_places(Path(places_path)) if places_path is not None else None
    partition = build_partition(task, heuristic, places)
    check_partition(partition, task, "partition built")  # a bug here would be ours
    inputs = {"domain.pddl": Path(domain)}
    if problem is not None:
        inputs["problem.pddl"] = Path(problem)
    if places_path is not None:
        inputs["places"] = Path(places_path)
    record = partition_record(partition, inputs)
    dot_text = partition_dot(partition)
    out_dir = Path(out_dir)
    with OutputSet(out_dir, "partition"):  # one set: an old partition.png goes when no new one is drawn
        write_json(out_dir / PARTITION_FILE, record)
        write_text_atomic(out_dir / DOT_FILE, dot_text)
        skipped = draw_dot_png(dot_text, out_dir / PNG_FILE) if picture else "not asked for"
    paths = [out_dir / PARTITION_FILE, out_dir / DOT_FILE]
    if not skipped:
        paths.append(out_dir / PNG_FILE)
    log.info("partition: width %d, %d nodes", partition.width, len(partition.nodes))
    return PartitionResult(partition, tuple(paths), skipped)
