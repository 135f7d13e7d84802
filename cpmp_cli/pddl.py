"""Propositional PDDL: a grounded task value type, deterministic writers, a plan checker.

The default flavour is plain STRIPS (0-ary predicates, positive preconditions,
add and delete effects), which every planner reads. The ADL flavour adds
negative preconditions and ``:derived`` predicates; Fast Downward reads it,
pyperplan and unified-planning's PDDLReader do not.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

from cpmp_cli import formula as fm
from cpmp_cli.artifacts import write_text_atomic
from cpmp_cli.formula import Formula

PDDL_NAME_RE = re.compile(r"[a-z][a-z0-9_-]*\Z")
FLAVOURS = ("strips", "adl")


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


def write_task(task: StripsTask, domain_path: Path, problem_path: Path) -> None:
    """Write both files; each is written atomically."""
    domain, problem = domain_text(task), problem_text(task)
    write_text_atomic(domain_path, domain)
    write_text_atomic(problem_path, problem)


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
