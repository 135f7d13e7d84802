"""Propositional PDDL: a grounded task value type, deterministic writers, a plan checker.

The default flavour is plain STRIPS (0-ary predicates, positive preconditions,
add and delete effects), which every planner reads. The ADL flavour adds
negative preconditions and ``:derived`` predicates, and declares only the
requirements the task uses: a task with negative preconditions alone says
``:strips :negative-preconditions`` (which unified-planning, tarski and Fast
Downward read), and ``:derived-predicates`` appears only with a ``:derived``.

Reachability (:func:`relaxed_reachability`, :func:`reachable_states`) lives
here too: ``merge --prune``, the factored planner and ``plan``'s "why not"
all ask which atoms and actions a task can ever reach.
"""

from __future__ import annotations

import re
from collections import defaultdict, deque
from dataclasses import dataclass
from typing import Iterable, Mapping

from cpmp_cli.pddl import formula as fm
from cpmp_cli.pddl.formula import Formula

PDDL_NAME_RE = re.compile(r"[a-z][a-z0-9_-]*\Z")


def _check_names(names: Iterable[str], what: str) -> None:
    for name in names:
        if not PDDL_NAME_RE.match(name):
            raise ValueError(f"{what} {name!r} is not a PDDL name [a-z][a-z0-9_-]*")


def _check_atoms(atoms: Iterable[str], what: str) -> None:
    """Atoms are ``name`` (0-ary) or ``name arg`` (unary, see :func:`at_region`)."""
    for atom in atoms:
        parts = atom.split(" ")
        if len(parts) > 2:
            raise ValueError(f"{what} {atom!r} has more than one argument")
        _check_names(parts, what)


def at_region(region: str) -> str:
    """The atom ``(at <region>)``: where the robot is.

    Regions are constants of one unary predicate rather than 0-ary predicates of
    their own: with hundreds of 0-ary predicates Fast Downward's translator spent
    9 s of a 9.3 s run searching invariants; with ``at`` it takes 0.05 s, and it
    reads as the paper writes it.
    """
    return f"at {region}"


class UniqueNames:
    """Hands out unique names: ``base``, then ``base_2``, ``base_3``, ... (merge's actions, grounded atoms)."""

    def __init__(self) -> None:
        self.used: set[str] = set()

    def take(self, base: str) -> str:
        name, k = base, 1
        while name in self.used:
            k += 1
            name = f"{base}_{k}"
        self.used.add(name)
        return name


def _check_sorted_unique(items: tuple[str, ...], what: str) -> None:
    if list(items) != sorted(set(items)):
        raise ValueError(f"{what} must be a sorted tuple without repeats, got {items!r}")


@dataclass(frozen=True)
class StripsAction:
    """A grounded action; every field is a sorted tuple of proposition names."""

    name: str
    pre: tuple[str, ...]
    add: tuple[str, ...]
    delete: tuple[str, ...]
    pre_neg: tuple[str, ...] = ()  # ADL flavour: atoms that must be false

    def __post_init__(self) -> None:
        _check_names([self.name], "action name")
        for field in ("pre", "add", "delete", "pre_neg"):
            _check_sorted_unique(getattr(self, field), f"{self.name}.{field}")
        if set(self.add) & set(self.delete):
            raise ValueError(f"{self.name} adds and deletes {sorted(set(self.add) & set(self.delete))}")
        if set(self.pre) & set(self.pre_neg):
            raise ValueError(f"{self.name} requires {sorted(set(self.pre) & set(self.pre_neg))} both ways")


@dataclass(frozen=True)
class StripsTask:
    """A grounded propositional planning task, checked when built."""

    name: str  # the domain name
    problem: str  # the problem name
    propositions: tuple[str, ...]  # sorted; derived predicates are not listed here
    actions: tuple[StripsAction, ...]  # sorted by name
    init: tuple[str, ...]
    goal: tuple[str, ...]
    goal_neg: tuple[str, ...] = ()
    derived: tuple[tuple[str, Formula], ...] = ()  # each body mentions only earlier derived names

    def __post_init__(self) -> None:
        _check_names([self.name, self.problem], "task name")
        _check_atoms(self.propositions, "proposition")
        _check_names(self.derived_names, "derived predicate")
        for field in ("propositions", "init", "goal", "goal_neg"):
            _check_sorted_unique(getattr(self, field), field)
        names = [a.name for a in self.actions]
        _check_sorted_unique(tuple(names), "action names")
        self._check_references()

    def _check_references(self) -> None:
        atoms = set(self.propositions)
        derived = set(self.derived_names)
        if atoms & derived:
            raise ValueError(f"derived predicates {sorted(atoms & derived)} are also propositions")
        seen: set[str] = set()
        for name, body in self.derived:
            if not fm.props(body) <= atoms | seen:
                raise ValueError(f"derived {name!r} mentions {sorted(fm.props(body) - atoms - seen)}")
            seen.add(name)
        readable = atoms | derived
        self._within(set(self.init), atoms, "init")
        self._within(set(self.goal) | set(self.goal_neg), readable, "goal")
        for a in self.actions:
            self._within(set(a.pre) | set(a.pre_neg), readable, f"{a.name} precondition")
            self._within(set(a.add) | set(a.delete), atoms, f"{a.name} effect")

    @staticmethod
    def _within(used: set[str], known: set[str], what: str) -> None:
        if not used <= known:
            raise ValueError(f"{what} mentions undeclared {sorted(used - known)}")

    @property
    def derived_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.derived)

    @property
    def flavour(self) -> str:
        negative = bool(self.goal_neg) or any(a.pre_neg for a in self.actions)
        return "adl" if negative or self.derived else "strips"

    def action(self, name: str) -> StripsAction | None:
        for a in self.actions:
            if a.name == name:
                return a
        return None


# --------------------------------------------------------------------------- writers


def _atom(name: str) -> str:
    return f"({name})"


def _conjunction(pos: Iterable[str], neg: Iterable[str] = ()) -> str:
    parts = [_atom(p) for p in pos] + [f"(not {_atom(p)})" for p in neg]
    return f"(and {' '.join(parts)})" if parts else "(and)"


def _dnf_condition(body: Formula) -> str:
    """A derived body as a DNF, so negation only ever applies to atoms."""
    terms = fm.to_dnf(body)
    conjunctions = [
        _conjunction([p for p, v in t.items() if v], [p for p, v in t.items() if not v]) for t in terms
    ]
    if len(conjunctions) == 1:
        return conjunctions[0]
    return f"(or {' '.join(conjunctions)})" if conjunctions else "(or)"


def _requirements(task: StripsTask) -> str:
    bodies = [fm.to_dnf(body) for _, body in task.derived]
    negative = (
        bool(task.goal_neg)
        or any(a.pre_neg for a in task.actions)
        or any(False in t.values() for terms in bodies for t in terms)
    )
    requirements = [":strips"]
    if negative:
        requirements.append(":negative-preconditions")
    if any(len(terms) != 1 for terms in bodies):
        requirements.append(":disjunctive-preconditions")
    if task.derived:
        requirements.append(":derived-predicates")
    return " ".join(requirements)


def _action_text(a: StripsAction) -> list[str]:
    return [
        f"  (:action {a.name}",
        "    :parameters ()",
        f"    :precondition {_conjunction(a.pre, a.pre_neg)}",
        f"    :effect {_conjunction(a.add, a.delete)})",
    ]


def domain_text(task: StripsTask) -> str:
    """The domain file: predicates, derived predicates, then actions, all sorted."""
    nullary = sorted(p for p in task.propositions + task.derived_names if " " not in p)
    unary = sorted({p.split(" ")[0] for p in task.propositions if " " in p})
    constants = sorted({p.split(" ")[1] for p in task.propositions if " " in p})
    lines = [
        f"(define (domain {task.name})",
        f"  (:requirements {_requirements(task)})",
    ]
    if constants:
        lines += ["  (:constants", *[f"    {c}" for c in constants], "  )"]
    lines += [
        "  (:predicates",
        *[f"    ({p} ?x)" for p in unary],
        *[f"    {_atom(p)}" for p in nullary],
        "  )",
    ]
    for name, body in task.derived:
        lines.append(f"  (:derived {_atom(name)} {_dnf_condition(body)})")
    for a in task.actions:
        lines.extend(_action_text(a))
    lines.append(")")
    return "\n".join(lines) + "\n"


def problem_text(task: StripsTask) -> str:
    lines = [
        f"(define (problem {task.problem})",
        f"  (:domain {task.name})",
        "  (:init",
        *[f"    {_atom(p)}" for p in task.init],
        "  )",
        f"  (:goal {_conjunction(task.goal, task.goal_neg)})",
        ")",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- plan checker


@dataclass(frozen=True)
class Simulation:
    """What happened when a plan was applied step by step."""

    states: tuple[frozenset[str], ...]  # the initial state, then the state after each applied step
    failed_step: int | None  # index of the first action that could not be applied
    failure: str  # why it could not be applied ("" when none failed)
    goal_reached: bool

    @property
    def ok(self) -> bool:
        return self.failed_step is None and self.goal_reached


def _closure(task: StripsTask, state: frozenset[str]) -> dict[str, bool]:
    """The truth of every atom and derived predicate in ``state``."""
    values = {p: p in state for p in task.propositions}
    for name, body in task.derived:
        values[name] = fm.evaluate(body, values)
    return values


def _unmet(values: Mapping[str, bool], pos: Iterable[str], neg: Iterable[str]) -> list[str]:
    return [p for p in pos if not values[p]] + [f"not {p}" for p in neg if values[p]]


def normalize_action_name(text: str) -> str:
    """``(Go_A )`` as planners print it -> ``go_a``."""
    return text.strip().strip("()").strip().lower()


def simulate(task: StripsTask, action_names: Iterable[str]) -> Simulation:
    """Apply the named actions from the initial state and say whether the goal holds."""
    state = frozenset(task.init)
    states = [state]
    for i, raw in enumerate(action_names):
        action = task.action(normalize_action_name(raw))
        if action is None:
            return Simulation(tuple(states), i, f"unknown action {raw!r}", False)
        unmet = _unmet(_closure(task, state), action.pre, action.pre_neg)
        if unmet:
            return Simulation(tuple(states), i, f"{action.name}: precondition {unmet} does not hold", False)
        state = (state - set(action.delete)) | set(action.add)
        states.append(state)
    reached = not _unmet(_closure(task, state), task.goal, task.goal_neg)
    return Simulation(tuple(states), None, "", reached)


# --------------------------------------------------------------------------- reachability


def _derived_relaxed(task: StripsTask, reached: set[str]) -> set[str]:
    """Derived predicates that may hold once ``reached`` may: negated literals count as satisfiable."""
    holds: set[str] = set()
    for name, body in task.derived:  # bodies mention only earlier derived names
        terms = fm.to_dnf(body)
        if any(all(p in reached or p in holds for p, v in t.items() if v) for t in terms):
            holds.add(name)
    return holds


def relaxed_reachability(task: StripsTask) -> tuple[set[str], set[str]]:
    """(atoms, action names) reachable when delete effects and negative conditions are ignored.

    The atoms include the derived predicates that may hold.

    Sound for "never": an atom outside the first set is false in every
    reachable state and an action outside the second never applies. The
    fixpoint counts, per action, the preconditions still missing (linear in
    the task's size). Derived predicates are recomputed as atoms appear.
    """
    reached = set(task.init)
    fired: set[str] = set()
    waiting: dict[str, list[StripsAction]] = defaultdict(list)
    missing: dict[str, int] = {}
    queue: deque[StripsAction] = deque()
    derived = set(task.derived_names)
    for a in task.actions:
        need = set(a.pre) - reached
        missing[a.name] = len(need)
        for p in need:
            waiting[p].append(a)
        if not need:
            queue.append(a)

    def reach(p: str) -> None:
        reached.add(p)
        for b in waiting.pop(p, ()):
            missing[b.name] -= 1
            if missing[b.name] == 0:
                queue.append(b)

    for p in _derived_relaxed(task, reached):
        reach(p)
    while queue:
        while queue:
            a = queue.popleft()
            if a.name in fired:
                continue
            fired.add(a.name)
            for p in a.add:
                if p not in reached:
                    reach(p)
        if derived:
            for p in _derived_relaxed(task, reached) - reached:
                reach(p)
    return reached, fired


def reachable_atoms(task: StripsTask) -> set[str]:
    """Atoms some action sequence can make true when no action deletes anything."""
    return relaxed_reachability(task)[0]


def reachable_states(task: StripsTask, limit: int) -> tuple[int, set[str]] | None:
    """Exact reachability by breadth-first search: (states, names of actions applicable in one).

    None when more than ``limit`` states are reachable (then only the relaxed
    analysis is affordable). Applicability is :func:`simulate`'s: negative
    preconditions and derived predicates are evaluated in each state. States
    are bit sets over the propositions, so a state costs one pass over the
    actions.
    """
    bit = {p: 1 << i for i, p in enumerate(task.propositions)}
    mask = lambda atoms: sum(bit.get(p, 0) for p in atoms)  # noqa: E731
    derived = set(task.derived_names)
    acts = [(a.name, mask(a.pre), mask(a.pre_neg), mask(a.add), mask(a.delete), a) for a in task.actions]
    start = mask(task.init)
    seen = {start}
    queue = deque([start])
    used: set[str] = set()
    while queue:
        state = queue.popleft()
        values = _closure(task, frozenset(p for p, b in bit.items() if state & b)) if derived else None
        for name, pre, neg, add, dele, a in acts:
            if values is not None and (set(a.pre + a.pre_neg) & derived):
                if _unmet(values, a.pre, a.pre_neg):
                    continue
            elif state & pre != pre or state & neg:
                continue
            used.add(name)
            nxt = (state & ~dele) | add
            if nxt not in seen:
                if len(seen) >= limit:
                    return None
                seen.add(nxt)
                queue.append(nxt)
    return len(seen), used
