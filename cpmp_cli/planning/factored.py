"""FactoredPlan (paper Algorithm 4): plan in a tree-decomposed STRIPS task, leaves to root.

Every node of the partition owns the actions assigned to it and the
propositions of its bag; it shares the separator S (its bag ∩ its parent's)
with the rest of the task and nothing else, so whatever happens outside its
subtree reaches it only through S, between the runs of its own actions.

**PartPlan** (one node, once its children are done). A *segment* is a run of
the node's own actions and its children's abstract actions; between two
segments the parent may change S to any value it allows (see below). The
node's *internal state* X is the value of its private propositions plus the
state of each child's message. Starting from the initial X, and breadth-first
in the number of segments, the node explores, for every X found so far and
every S-value s the parent may set, every state its segment can reach. A
segment from X with S = s to a state with private part X' and S = s' is an
abstract action (s → s', X → X') for the parent. ``depth`` bounds the number
of segments (interactions with the parent) of this search: when a level adds
no new internal state before the bound, the node's behaviour is *complete*
(saturated); otherwise the states first met at the bound are kept without
their continuations and the node is *cut*.

**SendMessage**: the internal states are merged when they are bisimilar
(same goal status and, for every s, the same set of (s', class) they can
reach in one segment): the parent sees only the classes, a few per node,
however large the subtree below. Each class keeps its abstract actions
(s → s', class → class'), with the length of the shortest concrete segment.

**Root**: a uniform-cost search over the root's bag and the classes of its
children finds a plan; abstract actions are expanded back down the tree
(each class step is replayed from the concrete internal state it was taken
in, which bisimulation guarantees is possible), and the concrete plan is
simulated on the whole task before it is returned.

What the parent may set S to: any value consistent with the task's
invariants that hold in every reachable state, namely propositions fixed by
the delete relaxation (never reachable, or never deleted) and verified
"at most one" / "exactly one" groups (a region of ``(at ?r)``, a proposition
and its complement ``not_<p>``).

Outcomes: a plan; ``UnsolvableError`` when the goal is unreachable even in
the delete relaxation, or when the root's search is exhausted while every
message is complete (the search was then exact); ``LimitReachedError`` ("no
plan within depth d") when it is exhausted and some node was cut.

Before messages are built the partition is reshaped for the search: leaves
with at most one private proposition that changes are folded into their
parent (a child message costs more than one more proposition of the parent),
and a node with more than two children gets a chain of helper nodes, each
holding one child and the rest (their bag is the union of the separators below
them), so that no search ranges over the product of many children.
"""

from __future__ import annotations

import bisect
import heapq
import time
from collections import defaultdict, deque
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Iterable, Sequence

from cpmp_cli import collector
from cpmp_cli.errors import InputError, LimitReachedError, UnsolvableError
from cpmp_cli.pddl.task import StripsAction, StripsTask, relaxed_reachability
from cpmp_cli.planning import DEFAULT_DEPTH

# Beyond these a node is too wide to search: the outcome is "no plan within the limits" (exit 5).
MAX_SEPARATOR_VALUES = 1 << 16
MAX_LOCAL_STATES = 2_000_000


# --------------------------------------------------------------------------- task analysis


@dataclass(frozen=True)
class Analysis:
    """What holds in every reachable state, from the delete relaxation and invariant checks."""

    reachable_actions: frozenset[str]
    never_true: frozenset[str]  # not reachable even in the delete relaxation
    always_true: frozenset[str]  # initially true and never deleted by a reachable action
    groups: tuple[tuple[frozenset[str], bool], ...]  # (members, exactly_one); at most one holds in any case

    @property
    def group_rank(self) -> list[int]:
        """Per group, the rank of its sorted members: a stable order to enumerate groups in."""
        if "_group_rank" not in self.__dict__:
            ranked = sorted(range(len(self.groups)), key=lambda gi: sorted(self.groups[gi][0]))
            rank = [0] * len(self.groups)
            for r, gi in enumerate(ranked):
                rank[gi] = r
            object.__setattr__(self, "_group_rank", rank)
        return self.__dict__["_group_rank"]

    @property
    def groups_of(self) -> dict[str, tuple[int, ...]]:
        """Proposition -> indices of the groups it belongs to."""
        if "_groups_of" not in self.__dict__:
            index: dict[str, list[int]] = defaultdict(list)
            for gi, (members, _) in enumerate(self.groups):
                for p in members:
                    index[p].append(gi)
            object.__setattr__(self, "_groups_of", {p: tuple(v) for p, v in index.items()})
        return self.__dict__["_groups_of"]


def _at_most_one(group: frozenset[str], adders: Iterable[StripsAction], init: set[str]) -> bool:
    """By induction over states: no action can make two members true at once.

    ``adders`` are the actions that add some member (no other action can break it).
    """
    if len(group & init) > 1:
        return False
    for a in adders:
        added = group.intersection(a.add)
        if len(added) > 1:
            return False
        (g,) = added
        known = group.intersection(a.pre)
        ruled_out = set(a.delete) | set(a.pre_neg)  # (counted, not built: groups can be large)
        if len(group.intersection(ruled_out)) - (g in ruled_out) == len(group) - 1:  # every other member
            continue
        if known == {g}:  # g already true, so no other member is
            continue
        if len(known) == 1 and known <= set(a.delete):  # the one true member is deleted
            continue
        return False
    return True


def _at_least_one(group: frozenset[str], deleters: Iterable[StripsAction], init: set[str]) -> bool:
    """No action can make every member false (``deleters`` delete some member)."""
    if not group & init:
        return False
    for a in deleters:
        if group.intersection(a.add):
            continue
        if group.intersection(a.pre) - set(a.delete):
            continue
        return False
    return True


def _candidate_groups(task: StripsTask) -> list[frozenset[str]]:
    """Every unary predicate's atoms, and each proposition with its complement ``not_<p>``."""
    by_predicate: dict[str, set[str]] = defaultdict(set)
    atoms = set(task.propositions)
    for p in task.propositions:
        if " " in p:
            by_predicate[p.split(" ")[0]].add(p)
    candidates = [frozenset(v) for _, v in sorted(by_predicate.items()) if len(v) > 1]
    candidates += [frozenset({p, f"not_{p}"}) for p in sorted(atoms) if f"not_{p}" in atoms]
    return candidates


def analyse(task: StripsTask, candidates: Iterable[Iterable[str]] = ()) -> Analysis:
    """``candidates``: more "at most one" groups to try (a grounder's mutex groups); each is verified."""
    reached, fired = relaxed_reachability(task)
    actions = [a for a in task.actions if a.name in fired]
    deleted = {p for a in actions for p in a.delete}
    init = set(task.init)
    adders: dict[str, list[StripsAction]] = defaultdict(list)
    deleters: dict[str, list[StripsAction]] = defaultdict(list)
    for a in actions:
        for p in a.add:
            adders[p].append(a)
        for p in a.delete:
            deleters[p].append(a)

    def touching(index: dict[str, list[StripsAction]], group: frozenset[str]) -> list[StripsAction]:
        return list({a.name: a for p in sorted(group) for a in index[p]}.values())

    groups = []
    tried = list(dict.fromkeys(_candidate_groups(task) + [frozenset(g) for g in candidates]))
    for group in tried:
        live = frozenset(group & reached)
        if len(live) > 1 and _at_most_one(live, touching(adders, live), init):
            groups.append((live, _at_least_one(live, touching(deleters, live), init)))
    return Analysis(
        frozenset(fired),
        frozenset(set(task.propositions) - reached),
        frozenset(init - deleted),
        tuple(groups),
    )


# --------------------------------------------------------------------------- the planner's tree


@dataclass
class TreeNode:
    id: str
    atoms: set[str]
    actions: list[StripsAction]
    children: list["TreeNode"] = field(default_factory=list)
    parent: "TreeNode | None" = None

    def separator(self) -> set[str]:
        return self.atoms & self.parent.atoms if self.parent else set()


def _tree_from_partition(partition, task: StripsTask, analysis: Analysis) -> TreeNode:
    by_id = {}
    named = {a.name: a for a in task.actions}
    for node in partition.nodes:
        actions = [named[a] for a in node.actions if a in analysis.reachable_actions]
        by_id[node.id] = TreeNode(node.id, set(node.propositions) - set(task.derived_names), actions)
    for parent, child in partition.edges:
        by_id[child].parent = by_id[parent]
        by_id[parent].children.append(by_id[child])
    return by_id[partition.root]


def _post_order(root: TreeNode) -> list[TreeNode]:
    order, stack = [], [(root, False)]
    while stack:
        node, done = stack.pop()
        if done:
            order.append(node)
            continue
        stack.append((node, True))
        for child in reversed(node.children):
            stack.append((child, False))
    return order


def reshape(root: TreeNode, analysis: Analysis) -> TreeNode:
    """Fold tiny leaves into their parents; give no node more than two children."""
    fixed = analysis.never_true | analysis.always_true
    for node in _post_order(root):
        parent = node.parent
        if parent is None or node.children:
            continue
        if len(node.atoms - parent.atoms - fixed) <= 1:
            parent.atoms |= node.atoms
            parent.actions += node.actions
            parent.children.remove(node)
    for node in _post_order(root):
        _binarize(node, node.id, 1)
    return root


def _binarize(node: TreeNode, base: str, serial: int) -> None:
    """Chain helper nodes ``<base>+1``, ``<base>+2``... so that ``node`` keeps two children."""
    while len(node.children) > 2:
        kids = sorted(node.children, key=lambda c: (-len(c.separator()), c.id))
        keep, rest = kids[0], kids[1:]
        helper = TreeNode(f"{base}+{serial}", set().union(*(c.separator() for c in rest)), [], rest, node)
        for child in rest:
            child.parent = helper
        node.children = [keep, helper]
        node, serial = helper, serial + 1


class SubtreeIndex:
    """Which propositions a node's subtree holds, without a set per node (a chain's would be quadratic).

    In a tree decomposition the nodes holding a proposition p are connected, so
    the subtree of ``node`` holds p exactly when ``node`` holds it or the
    topmost holder of p lies inside the subtree: an interval of a pre-order
    numbering. Per group, the numbers of its members' topmost holders are kept
    sorted, so "the subtree holds every member" is two bisections.
    """

    def __init__(self, root: TreeNode, post_order: list[TreeNode], analysis: Analysis):
        self.first: dict[str, int] = {}
        self.last: dict[str, int] = {}
        top: dict[str, int] = {}
        stack, number = [root], 0
        while stack:  # pre-order: a node before its subtree, so the first holder met is the topmost
            node = stack.pop()
            self.first[node.id] = number
            for p in node.atoms:
                top.setdefault(p, number)
            number += 1
            stack.extend(reversed(node.children))
        size: dict[str, int] = {}
        for node in post_order:
            size[node.id] = 1 + sum(size[c.id] for c in node.children)
            self.last[node.id] = self.first[node.id] + size[node.id] - 1
        self.top = top
        self.groups = [(members, sorted(top.get(p, -1) for p in members)) for members, _ in analysis.groups]

    def holds_group(self, node: TreeNode, gi: int) -> bool:
        members, tops = self.groups[gi]
        lo, hi = self.first[node.id], self.last[node.id]
        inside = bisect.bisect_right(tops, hi) - bisect.bisect_left(tops, lo)
        outside_but_here = sum(1 for p in node.atoms if p in members and not lo <= self.top.get(p, -1) <= hi)
        return inside + outside_but_here == len(members)


# --------------------------------------------------------------------------- messages


@dataclass
class Message:
    """What a node sends its parent: classes of internal states and their abstract actions.

    S-values are codes over the node's separator atoms (``sep``, bit i is sep[i]).
    """

    sep: tuple[str, ...]
    initial: int
    accepting: list[bool]
    trans: dict[tuple[int, int], list[tuple[int, int, int]]]  # (class, s) -> [(s', class', cost)]
    complete: bool
    occupied: list[int]  # per class: bits of the invariant groups with a true member hidden below S


@dataclass
class NodeStats:
    id: str
    bag: int
    separator: int
    children: int
    actions: int
    internal_states: int
    local_states: int
    classes: int
    levels: int
    complete: bool


class _Child:
    """A child's message seen from its parent's bits."""

    def __init__(self, solver: "NodeSolver", index: dict[str, int]):
        self.solver = solver
        msg = solver.message
        self.positions = [index[a] for a in msg.sep]
        self.mask = sum(1 << b for b in self.positions)
        self.accepting = msg.accepting
        self.occupied = msg.occupied
        self.initial = msg.initial
        self._codes: dict[int, int] = {}
        self.trans: dict[tuple[int, int], list[tuple[int, int, int, int, int]]] = {}
        for (q, s), items in msg.trans.items():
            self.trans[(q, self.to_parent(s))] = [(self.to_parent(s2), q2, cost, s, s2) for s2, q2, cost in items]

    def to_parent(self, code: int) -> int:
        """The parent's bits for a child S-value code."""
        bits = self._codes.get(code)
        if bits is None:
            bits = self._codes[code] = sum(1 << b for i, b in enumerate(self.positions) if code >> i & 1)
        return bits


# An edge label in a node's local graph: ("a", action index) or ("c", child, class before, s, s', class after).
Label = tuple


class NodeSolver:
    """PartPlan for one node: explores segments, minimises, and later expands its plan steps."""

    def __init__(
        self, node: TreeNode, kids: list["NodeSolver"], analysis: Analysis, goal: tuple[set[str], set[str]],
        depth: int, covered: "SubtreeIndex", init: set[str],
    ):
        self.node = node
        sep = sorted(node.separator())
        private = sorted(node.atoms - set(sep))
        self.atoms = sep + private  # separator atoms take the low bits: a state's S-value is v & smask
        self.index = {a: i for i, a in enumerate(self.atoms)}
        self.smask = (1 << len(sep)) - 1
        self.pmask = ((1 << len(self.atoms)) - 1) & ~self.smask
        self.depth = depth
        bit = lambda names: sum(1 << self.index[p] for p in names if p in self.index)  # noqa: E731
        # over the bag, not over the task's goal or initial state (which grow with the task)
        among = lambda names: sum(1 << self.index[p] for p in private if p in names)  # noqa: E731
        self.acts = [(bit(a.pre), bit(a.pre_neg), bit(a.add), bit(a.delete)) for a in node.actions]
        self.kids = [_Child(k, self.index) for k in kids]
        gpos, gneg = goal
        self.goal_pos = among(gpos)
        self.goal_neg = among(gneg)
        self._environment(analysis, sep, private, covered)
        self.init_private = among(init)
        self.message: Message | None = None

    # ----------------------------------------------------------------- what the parent may set

    def _environment(self, analysis: Analysis, sep: list[str], private: list[str], covered: "SubtreeIndex") -> None:
        """Candidate S-values, and the groups that restrict them.

        ``covered`` says which propositions the subtree holds. A group with a true
        member hidden in the subtree (in this node's private part or, as a
        message's ``occupied`` says, in a child's) has no true member in S; an
        "exactly one" group that lies wholly in the subtree and has no hidden
        true member has exactly one true member in S.
        """
        fixed_true = sum(1 << self.index[p] for p in sep if p in analysis.always_true)
        free = [p for p in sep if p not in analysis.always_true and p not in analysis.never_true]
        self.own_groups = []  # (group id, private members' bits) for occupancy
        self.groups = []  # (group id, S members' bits, exactly one in S unless occupied)
        for gi in sorted({gi for p in self.atoms for gi in analysis.groups_of.get(p, ())}):
            members, exact = analysis.groups[gi]
            pbits = sum(1 << self.index[p] for p in private if p in members)
            if pbits:
                self.own_groups.append((gi, pbits))
            if any(p in members for p in free):
                sbits = sum(1 << self.index[p] for p in sep if p in members)
                self.groups.append((gi, sbits, exact and covered.holds_group(self.node, gi)))
        # Enumerate group by group (a group of k members has k + 1 values, not 2^k).
        choices, used = [], set()
        for gi in sorted(
            (gi for gi, _, _ in self.groups),
            key=lambda gi: (-len(analysis.groups[gi][0].intersection(free)), analysis.group_rank[gi]),
        ):
            members = analysis.groups[gi][0]
            part = [p for p in free if p in members and p not in used]
            if len(part) > 1:
                used.update(part)
                choices.append([0] + [1 << self.index[p] for p in part])
        choices += [[0, 1 << self.index[p]] for p in free if p not in used]
        count = 1
        for choice in choices:
            count *= len(choice)
        if count > MAX_SEPARATOR_VALUES:
            raise LimitReachedError(
                f"node {self.node.id} shares {len(sep)} propositions with its parent ({count} possible values,"
                f" more than {MAX_SEPARATOR_VALUES}): this partition is too wide for the factored planner"
            )
        values = []
        for combo in product(*choices):
            v = fixed_true | sum(combo)
            if all(bin(v & g).count("1") <= 1 for _, g, _ in self.groups):
                values.append(v)
        self.candidates = sorted(values)
        self.relevant = sum(1 << gi for gi, _, _ in self.groups)
        self._allowed: dict[int, list[int]] = {}

    def occupancy(self, priv: int, cs: tuple[int, ...]) -> int:
        """Bits of the groups with a true member hidden from the parent (private here or below)."""
        occ = 0
        for gi, pbits in self.own_groups:
            if priv & pbits:
                occ |= 1 << gi
        for kid, q in zip(self.kids, cs):
            occ |= kid.occupied[q]
        return occ

    def allowed(self, occ: int) -> list[int]:
        """S-values the parent may have set while the groups ``occ`` are occupied below."""
        key = occ & self.relevant
        if key not in self._allowed:
            ok = []
            for s in self.candidates:
                good = True
                for gi, sbits, exact in self.groups:
                    if key >> gi & 1:
                        if s & sbits:
                            good = False
                            break
                    elif exact and not s & sbits:
                        good = False
                        break
                if good:
                    ok.append(s)
            self._allowed[key] = ok
        return self._allowed[key]

    # ----------------------------------------------------------------- the local graph

    def successors(self, v: int, cs: tuple[int, ...]) -> list[tuple[int, tuple[int, ...], int, Label]]:
        out = []
        for i, (pre, neg, add, dele) in enumerate(self.acts):
            if v & pre == pre and not v & neg:
                v2 = (v & ~dele) | add
                if v2 != v:
                    out.append((v2, cs, 1, ("a", i)))
        for j, kid in enumerate(self.kids):
            for s2p, q2, cost, s, s2 in kid.trans.get((cs[j], v & kid.mask), ()):
                out.append(((v & ~kid.mask) | s2p, cs[:j] + (q2,) + cs[j + 1:], cost, ("c", j, cs[j], s, s2, q2)))
        return out

    def accepting_state(self, v: int, cs: tuple[int, ...]) -> bool:
        return (
            v & self.goal_pos == self.goal_pos
            and not v & self.goal_neg
            and all(kid.accepting[q] for kid, q in zip(self.kids, cs))
        )

    def build(self) -> Message:
        """Explore segments level by level, then merge bisimilar internal states."""
        init_cs = tuple(kid.initial for kid in self.kids)
        self.nodes: list[tuple[int, tuple[int, ...]]] = []
        self.node_id: dict[tuple[int, tuple[int, ...]], int] = {}
        self.succ: list[list[tuple[int, int, Label]]] = []
        self.xs: list[tuple[int, tuple[int, ...]]] = []
        self.x_id: dict[tuple[int, tuple[int, ...]], int] = {}
        self.x_of_node: list[int] = []
        self.occ_of_x: list[int] = []
        self.starts: dict[tuple[int, int], int] = {}
        self.x0 = self._x(self.init_private, init_cs)
        frontier = [self.x0]
        levels = 0
        while frontier and levels < self.depth:
            levels += 1
            queue = deque()
            for x in frontier:
                priv, cs = self.xs[x]
                for s in self.allowed(self.occ_of_x[x]):
                    nid, new = self._node(priv | s, cs)
                    self.starts[(x, s)] = nid
                    if new:
                        queue.append(nid)
            seen_x = len(self.xs)
            while queue:
                nid = queue.popleft()
                v, cs = self.nodes[nid]
                edges = self.succ[nid]
                for v2, cs2, cost, label in self.successors(v, cs):
                    tid, new = self._node(v2, cs2)
                    edges.append((tid, cost, label))
                    if new:
                        queue.append(tid)
            frontier = list(range(seen_x, len(self.xs)))
        self.cut = bool(frontier)
        self.levels = levels
        self.has_starts = [False] * len(self.xs)
        for x, _ in self.starts:
            self.has_starts[x] = True
        self._minimise()
        return self._message()

    def _x(self, priv: int, cs: tuple[int, ...]) -> int:
        key = (priv, cs)
        x = self.x_id.get(key)
        if x is None:
            x = self.x_id[key] = len(self.xs)
            self.xs.append(key)
            self.occ_of_x.append(self.occupancy(priv, cs))
        return x

    def _node(self, v: int, cs: tuple[int, ...]) -> tuple[int, bool]:
        key = (v, cs)
        nid = self.node_id.get(key)
        if nid is not None:
            return nid, False
        nid = self.node_id[key] = len(self.nodes)
        if nid >= MAX_LOCAL_STATES:
            raise LimitReachedError(
                f"node {self.node.id} reached {MAX_LOCAL_STATES} local states (bag of {len(self.atoms)}"
                f" propositions, {len(self.kids)} children): too wide for the factored planner"
            )
        self.nodes.append(key)
        self.succ.append([])
        self.x_of_node.append(self._x(v & self.pmask, cs))
        return nid, True

    # ----------------------------------------------------------------- minimisation

    def _sccs(self) -> tuple[list[int], list[list[int]]]:
        """Tarjan's strongly connected components (iterative); components come out sinks first."""
        n = len(self.nodes)
        index = [-1] * n
        low = [0] * n
        on_stack = [False] * n
        stack: list[int] = []
        comp = [-1] * n
        comps: list[list[int]] = []
        counter = 0
        for root in range(n):
            if index[root] != -1:
                continue
            work = [(root, 0)]
            index[root] = low[root] = counter
            counter += 1
            stack.append(root)
            on_stack[root] = True
            while work:
                node, i = work[-1]
                edges = self.succ[node]
                if i < len(edges):
                    work[-1] = (node, i + 1)
                    t = edges[i][0]
                    if index[t] == -1:
                        index[t] = low[t] = counter
                        counter += 1
                        stack.append(t)
                        on_stack[t] = True
                        work.append((t, 0))
                    elif on_stack[t]:
                        low[node] = min(low[node], index[t])
                    continue
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    members = []
                    while True:
                        w = stack.pop()
                        on_stack[w] = False
                        comp[w] = len(comps)
                        members.append(w)
                        if w == node:
                            break
                    comps.append(members)
        return comp, comps

    def _minimise(self) -> None:
        comp, comps = self._sccs()
        succ_comps = [sorted({comp[t] for m in members for t, _, _ in self.succ[m]} - {c}) for c, members in enumerate(comps)]
        accepting = [self.accepting_state(priv, cs) for priv, cs in self.xs]
        key0 = [(accepting[x], self.has_starts[x], self.occ_of_x[x]) for x in range(len(self.xs))]
        block = self._renumber(key0)
        starts_of: dict[int, list[tuple[int, int]]] = defaultdict(list)
        for (x, s), nid in sorted(self.starts.items()):
            starts_of[x].append((s, comp[nid]))
        while True:
            reach = self._reach(comps, succ_comps, block)
            sigs = [
                (block[x], frozenset((s, reach[c]) for s, c in starts_of.get(x, ())))
                for x in range(len(self.xs))
            ]
            new_block = self._renumber(sigs)
            if max(new_block, default=-1) == max(block, default=-1):
                break
            block = new_block
        self.block = block
        self.comp, self.comps, self.succ_comps = comp, comps, succ_comps
        self.accepting_x = accepting

    def _reach(self, comps, succ_comps, block) -> list[frozenset]:
        """For each component, the (S-value, class) pairs of every node it can reach (sinks first)."""
        reach: list[frozenset] = []
        for c, members in enumerate(comps):
            own = {(self.nodes[m][0] & self.smask, block[self.x_of_node[m]]) for m in members}
            for d in succ_comps[c]:
                own |= reach[d]
            reach.append(frozenset(own))
        return reach

    @staticmethod
    def _renumber(keys: list) -> list[int]:
        ids: dict = {}
        return [ids.setdefault(k, len(ids)) for k in keys]

    def _message(self) -> Message:
        classes = max(self.block, default=-1) + 1
        rep = [-1] * classes
        for x, b in enumerate(self.block):
            if rep[b] == -1:
                rep[b] = x
        accepting = [self.accepting_x[rep[b]] for b in range(classes)]
        trans: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
        for b in range(classes):
            x = rep[b]
            for s in (self.allowed(self.occ_of_x[x]) if self.has_starts[x] else ()):
                nid = self.starts[(x, s)]
                best = self._distances(nid)
                items = sorted((s2, q2, cost) for (s2, q2), cost in best.items() if (s2, q2) != (s, b))
                if items:
                    trans[(b, s)] = items
        complete = not self.cut and all(kid.solver.message.complete for kid in self.kids)
        occupied = [self.occ_of_x[rep[b]] for b in range(classes)]
        self.message = Message(
            tuple(self.atoms[: self.smask.bit_length()]), self.block[self.x0], accepting, trans, complete, occupied
        )
        return self.message

    def _distances(self, start: int) -> dict[tuple[int, int], int]:
        """Cheapest segment cost from ``start`` to each (S-value, class) it reaches."""
        dist = {start: 0}
        heap = [(0, start)]
        best: dict[tuple[int, int], int] = {}
        while heap:
            d, n = heapq.heappop(heap)
            if d > dist[n]:
                continue
            key = (self.nodes[n][0] & self.smask, self.block[self.x_of_node[n]])
            if key not in best:
                best[key] = d
            for t, cost, _ in self.succ[n]:
                nd = d + cost
                if nd < dist.get(t, 1 << 60):
                    dist[t] = nd
                    heapq.heappush(heap, (nd, t))
        return best

    # ----------------------------------------------------------------- expansion

    def _path(self, start: int, goal) -> tuple[list[Label], int]:
        """Cheapest path of local edges from ``start`` to a node satisfying ``goal(node id)``."""
        dist = {start: 0}
        back: dict[int, tuple[int, Label]] = {}
        heap = [(0, start)]
        while heap:
            d, n = heapq.heappop(heap)
            if d > dist[n]:
                continue
            if goal(n):
                end, labels = n, []
                while n != start:
                    n, label = back[n]
                    labels.append(label)
                return labels[::-1], end
            for t, cost, label in self.succ[n]:
                nd = d + cost
                if nd < dist.get(t, 1 << 60):
                    dist[t] = nd
                    back[t] = (n, label)
                    heapq.heappush(heap, (nd, t))
        raise AssertionError(f"node {self.node.id}: a class step has no concrete segment")

    def segments_for(self, steps: list[tuple[int, int, int]]) -> list[list[Label]]:
        """The local edges realising each class step (s, s', class') the parent took, in order."""
        x = self.x0
        segments: list[list[Label]] = []
        for s, s2, q2 in steps:
            start = self.starts[(x, s)]
            labels, end = self._path(
                start, lambda n: self.nodes[n][0] & self.smask == s2 and self.block[self.x_of_node[n]] == q2
            )
            segments.append(labels)
            x = self.x_of_node[end]
        return segments

    def child_steps(self, segments: list[list[Label]]) -> list[list[tuple[int, int, int]]]:
        """Per child, the class steps these segments take in it, in order."""
        per_child: list[list[tuple[int, int, int]]] = [[] for _ in self.kids]
        for labels in segments:
            for label in labels:
                if label[0] == "c":
                    _, j, _, s, s2, q2 = label
                    per_child[j].append((s, s2, q2))
        return per_child

    def assemble(self, segments: list[list[Label]], kid_outputs: list[list[list[str]]]) -> list[list[str]]:
        """Concrete actions per segment: child steps replaced by the children's segments, in order."""
        expanded = [iter(out) for out in kid_outputs]
        out = []
        for labels in segments:
            actions: list[str] = []
            for label in labels:
                if label[0] == "a":
                    actions.append(self.node.actions[label[1]].name)
                else:
                    actions.extend(next(expanded[label[1]]))
            out.append(actions)
        return out

    def stats(self) -> NodeStats:
        return NodeStats(
            self.node.id, len(self.atoms), self.smask.bit_length(), len(self.kids), len(self.node.actions),
            len(self.xs), len(self.nodes), len(self.message.accepting) if self.message else 0, self.levels,
            bool(self.message and self.message.complete),
        )


class RootSolver(NodeSolver):
    """The root: a uniform-cost search from the initial state to the goal over its local graph."""

    def solve(self, init: set[str]) -> list[str] | None:
        v0 = sum(1 << self.index[p] for p in init if p in self.index)
        cs0 = tuple(kid.initial for kid in self.kids)
        self.nodes, self.node_id, self.succ = [], {}, []
        self.xs, self.x_id, self.x_of_node, self.occ_of_x = [], {}, [], []
        start, _ = self._node(v0, cs0)
        dist = {start: 0}
        heap = [(0, start)]
        expanded = set()
        while heap:
            d, n = heapq.heappop(heap)
            if n in expanded:
                continue
            expanded.add(n)
            v, cs = self.nodes[n]
            if self.accepting_state(v, cs):
                self.levels = 0
                return self._plan_to(start, n)
            for v2, cs2, cost, label in self.successors(v, cs):
                tid, _ = self._node(v2, cs2)
                self.succ[n].append((tid, cost, label))
                if d + cost < dist.get(tid, 1 << 60):
                    dist[tid] = d + cost
                    heapq.heappush(heap, (d + cost, tid))
        self.levels = 0
        return None

    def _plan_to(self, start: int, goal: int) -> list[str]:
        labels, _ = self._path(start, lambda n: n == goal)
        (actions,) = expand_down(self, [labels])
        return actions


def expand_down(top: NodeSolver, segments: list[list[Label]]) -> list[list[str]]:
    """Concrete actions of ``top``'s segments, expanding every abstract step down the tree.

    Two passes without recursion (a chain's tree is as deep as the chain): top
    down, each node finds the local paths of the class steps its parent took and
    hands its children theirs; bottom up, each node splices its children's
    concrete segments into its own.
    """
    visited: list[tuple[NodeSolver, list[list[Label]]]] = []
    stack = [(top, segments)]
    while stack:
        solver, segs = stack.pop()
        visited.append((solver, segs))
        for kid, steps in zip(solver.kids, solver.child_steps(segs)):
            stack.append((kid.solver, kid.solver.segments_for(steps) if steps else []))
    outputs: dict[int, list[list[str]]] = {}
    for solver, segs in reversed(visited):  # every node after all of its descendants
        kid_outputs = [outputs.pop(id(kid.solver)) for kid in solver.kids]
        outputs[id(solver)] = solver.assemble(segs, kid_outputs)
    return outputs[id(top)]


# --------------------------------------------------------------------------- the planner


@dataclass(frozen=True)
class FactoredPlan:
    steps: tuple[str, ...]
    depth: int
    width: int  # of the partition used
    nodes: tuple[NodeStats, ...]
    seconds: float


def _goal_atoms(task: StripsTask) -> tuple[set[str], set[str]]:
    return set(task.goal), set(task.goal_neg)


@collector.paused()
def factored_plan(
    task: StripsTask, partition, depth: int = DEFAULT_DEPTH, groups: Iterable[Iterable[str]] = ()
) -> FactoredPlan:
    """Algorithm 4 on ``partition`` (a cpmp_cli.planning.partition.Partition of ``task``).

    ``groups``: candidate mutex groups from a grounder (pddl_read.Grounded.groups).

    Returns a plan that has been simulated on ``task``; raises UnsolvableError
    (proven) or LimitReachedError (no plan within ``depth``).
    """
    if task.derived:
        raise InputError(
            "--planner factored", "derived predicates are not supported; merge with --flavour strips"
        )
    if depth < 1:
        raise InputError("--depth", f"expected a positive number of segments, got {depth}")
    started = time.perf_counter()
    analysis = analyse(task, groups)
    goal_pos, goal_neg = _goal_atoms(task)
    reached = set(task.propositions) - analysis.never_true
    if not goal_pos <= reached or goal_neg & analysis.always_true:
        missing = sorted(goal_pos - reached) or sorted(goal_neg & analysis.always_true)
        raise UnsolvableError(
            f"the goal is unreachable even ignoring delete effects (proven): {missing[0]!r} can never be"
            f" {'true' if missing[0] in goal_pos else 'false'}"
        )
    root = reshape(_tree_from_partition(partition, task, analysis), analysis)
    init = set(task.init)
    solvers: dict[str, NodeSolver] = {}
    order = _post_order(root)
    covered = SubtreeIndex(root, order, analysis)
    for node in order:
        kids = [solvers[c.id] for c in node.children]
        cls = RootSolver if node is root else NodeSolver
        solver = cls(node, kids, analysis, (goal_pos, goal_neg), depth, covered, init)
        if node is not root:
            solver.build()
        solvers[node.id] = solver
    top = solvers[root.id]
    assert isinstance(top, RootSolver)
    steps = top.solve(init)
    stats = tuple(solvers[n.id].stats() for n in order[:-1])
    seconds = time.perf_counter() - started
    if steps is None:
        cut = sorted(s.node.id for s in solvers.values() if getattr(s, "cut", False))
        if not cut:
            raise UnsolvableError(
                "the factored search is exhaustive and found no plan: every node's message is complete"
                f" (saturated within depth {depth}), so the task is unsolvable (proven)"
            )
        raise LimitReachedError(
            f"no plan within depth {depth}: {len(cut)} node(s) ({', '.join(cut[:5])}"
            f"{', ...' if len(cut) > 5 else ''}) still found new states at the bound; raise --depth"
        )
    failure = _replay(task, steps)
    if failure:
        raise AssertionError(f"the factored plan does not solve the task: {failure}")
    width = max(len(n.propositions) for n in partition.nodes) - 1
    return FactoredPlan(tuple(steps), depth, width, stats, seconds)


def _replay(task: StripsTask, steps: Sequence[str]) -> str:
    """Apply the plan to the whole task; why it fails, or ''. (pddl.simulate's semantics, indexed by name.)"""
    actions = {a.name: a for a in task.actions}
    state = set(task.init)
    for number, name in enumerate(steps, start=1):
        a = actions[name]
        if not state.issuperset(a.pre) or state.intersection(a.pre_neg):
            return f"step {number} ({name}) is not applicable"
        state.difference_update(a.delete)
        state.update(a.add)
    if not state.issuperset(task.goal) or state.intersection(task.goal_neg):
        return f"the goal does not hold after {len(steps)} steps"
    return ""


# --------------------------------------------------------------------------- on files


def solve_files(domain: Path, problem: Path, plan: Path, partition: Path | None = None,
                heuristic: str = "min-fill", depth: int = DEFAULT_DEPTH) -> dict:
    """Algorithm 4 on two PDDL files: write the plan (IPC format) to ``plan``; a summary of the search.

    What ``cpmp plan --planner factored`` runs, in a fresh process of its own
    (``processes.run_in_fresh_process``: the search is pure Python and may take
    the stage's whole time limit). Any STRIPS PDDL is read (Fast Downward's
    grounder beyond cpmp's own dialect). Raises InputError (the files, the
    partition), UnsolvableError or LimitReachedError (the depth bound).
    """
    from cpmp_cli.artifacts.files import write_text_atomic
    from cpmp_cli.artifacts.plan_file import format_plan
    from cpmp_cli.planning.partition import build_partition, load_partition
    from cpmp_cli.pddl.reader import read_any_task

    started = time.perf_counter()
    grounded = read_any_task(Path(domain), Path(problem))
    task = grounded.task
    decomposition = (load_partition(Path(partition), task, Path(domain)) if partition is not None
                     else build_partition(task, heuristic))
    result = factored_plan(task, decomposition, depth, grounded.groups)
    write_text_atomic(Path(plan), format_plan(tuple(grounded.plan_step(s) for s in result.steps)))
    return {
        "grounder": grounded.grounder,
        "steps": len(result.steps),
        "width": result.width,
        "depth": result.depth,
        "nodes": len(result.nodes) + 1,
        "largest_local_graph": max((n.local_states for n in result.nodes), default=0),
        "largest_message": max((n.classes for n in result.nodes), default=0),
        "complete": all(n.complete for n in result.nodes),
        "seconds": round(time.perf_counter() - started, 3),
    }
