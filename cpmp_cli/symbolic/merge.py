"""Γ(KB_M, KB_O): merge the extracted motion actions with the object knowledge base.

Each KB_M action moves the robot between two regions and causes label events.
Physically, every KB_O rule triggered by one of those events whose ``pre``
holds before the move fires, all at once (like conditional effects). STRIPS
has no conditional effects, so each move is split by the subset S of its
triggered rules that fires: the condition "exactly the rules in S fire" is
put in DNF and every term becomes one action. Invariants are regressed
through each action's effects into its precondition, so no plan can break
them; negative literals get complement propositions ``not_<p>``.
"""

from __future__ import annotations

import hashlib
import itertools
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterable, Mapping

from cpmp_cli.pddl import formula as fm
from cpmp_cli.artifacts.files import OutputSet, artifact_header, write_json, write_text_atomic
from cpmp_cli.errors import InputError, did_you_mean
from cpmp_cli.pddl.formula import Formula
from cpmp_cli.symbolic.kb_m import KbM, Move, load_kb_m
from cpmp_cli.symbolic.kb import KnowledgeBase, Rule, Task, load_kb, load_tasks, select_task
from cpmp_cli.pddl import FLAVOURS
from cpmp_cli.pddl.task import (
    StripsAction, StripsTask, UniqueNames, at_region, domain_text, problem_text, reachable_states,
    relaxed_reachability,
)

# 2^12 subsets per move is still instant; beyond that the KB is probably wrong.
MAX_TRIGGERED_RULES = 12
GOAL_REACHED = "goal_reached"


def at(region: str) -> str:
    return at_region(region)


def complement(proposition: str) -> str:
    return f"not_{proposition}"


# --------------------------------------------------------------------------- rules kept or dropped


@dataclass(frozen=True)
class RuleReport:
    name: str
    on: str
    status: str  # "kept" | "dropped"
    reason: str
    actions: tuple[str, ...]  # the PDDL actions in which the rule fires


def _drop_reason(rule: Rule, kb_m: KbM, produced: set[str]) -> str:
    """Why ``rule`` can never fire with this robot, or "" if some move triggers it."""
    if rule.on.text in produced:
        return ""
    obj = rule.on.obj
    if obj not in kb_m.objects:
        return f"object {obj} is not in the scene{did_you_mean(obj, kb_m.objects)}"
    if obj in kb_m.unreachable:
        return f"{obj} was never touched during exploration"
    return f"no action in kb_m.json causes {rule.on.text}{did_you_mean(rule.on.text, sorted(produced))}"


# --------------------------------------------------------------------------- compiling


@dataclass(frozen=True)
class Ground:
    """A compiled action before negative literals are encoded for a flavour."""

    name: str
    pre: tuple[tuple[str, bool], ...]
    eff: tuple[tuple[str, bool], ...]
    kb_m_action: str | None
    rules: tuple[str, ...]


@dataclass(frozen=True)
class _Context:
    kb: KnowledgeBase
    kb_m: KbM
    invariants: tuple[Formula, ...]  # with derived propositions expanded
    keep_derived: bool  # ADL: derived propositions stay atoms in conditions

    def condition(self, f: Formula) -> Formula:
        return f if self.keep_derived else self.kb.expand(f)

    def possible(self, term: Mapping[str, bool]) -> bool:
        """False if no state allowed by the invariants satisfies ``term``."""
        values = dict(term)
        expanded = self.kb.expand(fm.from_term(values))
        return fm.satisfiable(fm.conj([expanded, *self.invariants]))

    def implies(self, term: Mapping[str, bool], f: Formula) -> bool:
        """True if every state allowed by the invariants that satisfies ``term`` satisfies ``f``."""
        premise = self.kb.expand(fm.from_term(term))
        return not fm.satisfiable(fm.conj([premise, *self.invariants, fm.negate(self.kb.expand(f))]))

    def simplify(self, terms: list[dict[str, bool]]) -> list[dict[str, bool]]:
        """Drop literals and terms that are redundant in every state the invariants allow.

        Only such states are reachable, so applicability along any plan is
        unchanged; the actions get shorter and fewer complements are needed.
        """
        shortened = [self._shorten(t) for t in terms]
        unique = list(dict.fromkeys(tuple(sorted(t.items())) for t in shortened))
        kept = list(unique)
        for term in unique:
            if any(other != term and self.implies(dict(term), fm.from_term(dict(other))) for other in kept):
                kept.remove(term)
        return [dict(t) for t in kept]

    def _shorten(self, term: Mapping[str, bool]) -> dict[str, bool]:
        result = dict(term)
        for name in sorted(term):
            rest = {k: v for k, v in result.items() if k != name}
            if self.implies(rest, fm.literal(name, result[name])):
                result = rest
        return result

    def regressed(self, effects: Mapping[str, bool]) -> list[Formula]:
        # An invariant the effects do not touch still holds by induction.
        return [fm.substitute(inv, effects) for inv in self.invariants if fm.props(inv) & effects.keys()]


def _joint_effects(rules: Iterable[Rule], move: Move, where: str) -> dict[str, bool]:
    effects: dict[str, bool] = {}
    setter: dict[str, str] = {}
    for rule in rules:
        for name, value in rule.eff:
            if effects.get(name, value) != value:
                raise InputError(
                    where,
                    f"rules {setter[name]!r} and {rule.name!r} can fire together on "
                    f"{move.name} ({', '.join(move.events)}) and disagree on {name!r}",
                )
            effects[name] = value
            setter.setdefault(name, rule.name)
    return effects


def _move_effects(move: Move) -> dict[str, bool]:
    if move.source == move.target:
        return {}
    return {at(move.source): False, at(move.target): True}


def _subset_actions(
    move: Move, fired: tuple[Rule, ...], silent: tuple[Rule, ...], ctx: _Context, names: UniqueNames
) -> list[Ground]:
    """The actions of ``move`` in which exactly the rules ``fired`` fire."""
    condition = fm.conj(
        [ctx.condition(r.pre) for r in fired] + [fm.negate(ctx.condition(r.pre)) for r in silent]
    )
    if not fm.satisfiable(fm.conj([ctx.kb.expand(condition), *ctx.invariants])):
        return []
    effects = {**_joint_effects(fired, move, ctx.kb.source), **ctx.kb_m.state_effects(move)}
    terms = [t for t in fm.to_dnf(fm.conj([condition, *ctx.regressed(effects)])) if ctx.possible(t)]
    terms = ctx.simplify(terms)
    base = f"{move.name}__{'_and_'.join(r.name for r in fired) or 'idle'}" if fired or silent else move.name
    rule_names = tuple(r.name for r in fired)
    return [
        Ground(
            names.take(base),
            tuple(sorted({at(move.source): True, **term}.items())),
            tuple(sorted({**effects, **_move_effects(move)}.items())),
            move.name,
            rule_names,
        )
        for term in terms
    ]


def _move_actions(move: Move, rules: tuple[Rule, ...], ctx: _Context, names: UniqueNames) -> list[Ground]:
    triggered = tuple(r for r in rules if r.on.text in move.events)
    if not triggered and not (move.sets and ctx.invariants):
        pre = ((at(move.source), True),)
        effects = {**ctx.kb_m.state_effects(move), **_move_effects(move)}
        return [Ground(names.take(move.name), pre, tuple(sorted(effects.items())), move.name, ())]
    if len(triggered) > MAX_TRIGGERED_RULES:
        raise InputError(
            ctx.kb.source,
            f"{len(triggered)} rules are triggered by {move.name} ({', '.join(move.events)}); "
            f"at most {MAX_TRIGGERED_RULES} are supported",
        )
    actions: list[Ground] = []
    for size in range(len(triggered) + 1):
        for fired in itertools.combinations(triggered, size):
            silent = tuple(r for r in triggered if r not in fired)
            actions.extend(_subset_actions(move, fired, silent, ctx, names))
    return actions


def _goal_actions(goal_terms: list[dict[str, bool]], names: UniqueNames) -> list[Ground]:
    return [
        Ground(names.take(f"reach_goal_{k}"), tuple(sorted(t.items())), ((GOAL_REACHED, True),), None, ())
        for k, t in enumerate(goal_terms, start=1)
    ]


def _goal_terms(task: Task, ctx: _Context, where: str) -> list[dict[str, bool]]:
    terms = fm.to_dnf(ctx.condition(task.goal))
    possible = [t for t in terms if ctx.possible(t)]
    if not possible:
        why = "is unsatisfiable" if not terms else "contradicts the invariants"
        raise InputError(f"{where}: {task.name}.goal", f"the goal {fm.to_text(task.goal)!r} {why}")
    return ctx.simplify(possible)


# --------------------------------------------------------------------------- encoding for a flavour


def _negated(actions: Iterable[Ground], goal: Mapping[str, bool]) -> list[str]:
    """Propositions some precondition or the goal requires to be false."""
    names = {p for a in actions for p, v in a.pre if not v} | {p for p, v in goal.items() if not v}
    return sorted(names)


def _condition(literals: Iterable[tuple[str, bool]], adl: bool) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(positive atoms, negated atoms) of a condition; STRIPS reads ``not p`` as ``not_p``."""
    pos = [p for p, v in literals if v]
    neg = [p for p, v in literals if not v]
    if not adl:
        pos, neg = pos + [complement(p) for p in neg], []
    return tuple(sorted(pos)), tuple(sorted(neg))


def _strips_action(g: Ground, complemented: set[str], adl: bool) -> StripsAction:
    pos, neg = _condition(g.pre, adl)
    add = [p for p, v in g.eff if v] + [complement(p) for p, v in g.eff if not v and p in complemented]
    delete = [p for p, v in g.eff if not v] + [complement(p) for p, v in g.eff if v and p in complemented]
    return StripsAction(g.name, pos, tuple(sorted(add)), tuple(sorted(delete)), neg)


def _pddl_name(text: str) -> str:
    name = re.sub(r"[^a-z0-9_-]+", "-", text.lower()).strip("-")
    return name if re.match(r"[a-z]", name) else f"t-{name}"


@dataclass(frozen=True)
class Pruning:
    """What ``--prune`` removed: actions no reachable state can use, and how that was decided."""

    method: str  # "exact" (every reachable state enumerated) or "relaxed" (delete relaxation)
    states: int | None  # reachable states, when enumerated
    actions: tuple[str, ...]  # the pruned actions, sorted


@dataclass(frozen=True)
class Compiled:
    """The merged task and where each of its actions came from."""

    strips: StripsTask
    actions: tuple[Ground, ...]  # sorted by name
    rules: tuple[RuleReport, ...]  # in KB order
    complements: tuple[tuple[str, str], ...]  # (not_p, p)
    pruning: Pruning | None = None


# Exact pruning enumerates reachable states while states x actions stays below this
# (a few seconds in Python); beyond it the delete relaxation decides.
EXACT_PRUNE_WORK = 20_000_000


def never_used_actions(task: StripsTask) -> Pruning:
    """Actions applicable in no reachable state: exactly when the states can be enumerated, else
    those the delete relaxation never reaches (a subset: sound, not complete)."""
    limit = max(1, EXACT_PRUNE_WORK // max(1, len(task.actions)))
    exact = reachable_states(task, limit)
    if exact is not None:
        states, used = exact
        return Pruning("exact", states, tuple(sorted(a.name for a in task.actions if a.name not in used)))
    _, fired = relaxed_reachability(task)
    return Pruning("relaxed", None, tuple(sorted(a.name for a in task.actions if a.name not in fired)))


def compile_merge(
    kb_m: KbM, kb: KnowledgeBase, task: Task, tasks_where: str, flavour: str = "strips", naive: bool = False,
    prune: bool = False,
) -> Compiled:
    """Γ(KB_M, KB_O) for one task, without writing anything.

    ``naive`` only names the domain ``<name>-naive``, so that its files are
    never taken for the real domain's (``kb_m`` is then naive_kb_m's).
    ``prune`` drops the actions no reachable state can use (:func:`never_used_actions`)
    and encodes the task again without them (complements only they needed go too).
    """
    if flavour not in FLAVOURS:
        raise InputError("--flavour", f"unknown flavour {flavour!r}; expected one of {', '.join(FLAVOURS)}")
    adl = flavour == "adl"
    _check_shared_states(kb_m, kb, task, tasks_where)
    ctx = _Context(kb, kb_m, tuple(kb.expand(inv) for inv in kb.invariants), keep_derived=adl)
    produced = {e for m in kb_m.moves for e in m.events}
    reasons = {r.name: _drop_reason(r, kb_m, produced) for r in kb.rules}
    kept = tuple(r for r in kb.rules if not reasons[r.name])
    names = UniqueNames()
    grounds = [g for m in kb_m.moves for g in _move_actions(m, kept, ctx, names)]
    # An action that changes nothing is never needed by a plan (the naive encoding's idle
    # pushes are such); ``:effect (and)`` also crashes LPG and is dropped by UP's writer.
    grounds = [g for g in grounds if g.eff]
    used_derived = _derived_in_preconditions(kb, grounds) if adl else set()
    if adl:  # a derived goal nothing else reads is inlined: FD's optimal searches allow no axioms
        task = replace(task, goal=_expand_except(kb, task.goal, used_derived))
    goal_terms = _goal_terms(task, ctx, tasks_where)
    if len(goal_terms) > 1:
        grounds += _goal_actions(goal_terms, names)
        goal: dict[str, bool] = {GOAL_REACHED: True}
    else:
        goal = goal_terms[0]
    grounds.sort(key=lambda g: g.name)
    derived = tuple((n, body) for n, body in kb.derived if n in used_derived)
    strips, complements = _encode(kb_m, kb, task, grounds, goal, adl, len(goal_terms) > 1, derived, naive)
    pruning = None
    if prune:
        pruning = never_used_actions(strips)
        dead = set(pruning.actions)
        grounds = [g for g in grounds if g.name not in dead]
        strips, complements = _encode(kb_m, kb, task, grounds, goal, adl, len(goal_terms) > 1, derived, naive)
    reports = tuple(_report(r, reasons[r.name], grounds) for r in kb.rules)
    return Compiled(strips, tuple(grounds), reports, complements, pruning)


def _derived_in_preconditions(kb: KnowledgeBase, grounds: Iterable[Ground]) -> set[str]:
    """Derived propositions some action reads, with those their definitions read (ADL keeps them)."""
    definitions = dict(kb.derived)
    used = {p for g in grounds for p, _ in g.pre if p in definitions}
    for name, body in reversed(kb.derived):  # definitions mention only earlier names
        if name in used:
            used |= fm.props(body) & definitions.keys()
    return used


def _expand_except(kb: KnowledgeBase, f: Formula, keep: set[str]) -> Formula:
    """``f`` with every derived proposition not in ``keep`` replaced by its definition."""
    for name, definition in reversed(kb.derived):
        if name not in keep and name in fm.props(f):
            f = fm.replace(f, {name: definition})
    return f


def _encode(
    kb_m: KbM, kb: KnowledgeBase, task: Task, grounds: list[Ground], goal: dict[str, bool],
    adl: bool, goal_action: bool, derived: tuple[tuple[str, Formula], ...], naive: bool,
) -> tuple[StripsTask, tuple[tuple[str, str], ...]]:
    complemented = set() if adl else set(_negated(grounds, goal))
    complements = tuple(sorted((complement(p), p) for p in complemented))
    atoms = {at(r) for r in kb_m.regions} | set(kb.proposition_names) | set(kb_m.state_atoms)
    atoms |= {c for c, _ in complements}
    if goal_action:
        atoms.add(GOAL_REACHED)
    true_at_start = {*task.init, *kb_m.initial_state_atoms}
    init = {at(kb_m.home_region), *true_at_start} | {c for c, p in complements if p not in true_at_start}
    goal_pos, goal_neg = _condition(goal.items(), adl)
    strips = StripsTask(
        name=_pddl_name(f"cpmp-{kb.name}" + ("-naive" if naive else "")),
        problem=_pddl_name(f"{kb.name}-{task.name}"),
        propositions=tuple(sorted(atoms)),
        actions=tuple(_strips_action(g, complemented, adl) for g in grounds),
        init=tuple(sorted(init)),
        goal=goal_pos,
        goal_neg=goal_neg,
        derived=derived,
    )
    return strips, complements


def _check_shared_states(kb_m: KbM, kb: KnowledgeBase, task: Task, tasks_where: str) -> None:
    """KB_O may name the states of articulated objects (``door1_open``), but only the robot changes them.

    Its rules may not set them, and the task must start them as the scene does.
    """
    shared = set(kb_m.state_atoms) & set(kb.proposition_names)
    for rule in kb.rules:
        for name, _ in rule.eff:
            if name in shared:
                raise InputError(
                    kb.source,
                    f"rule {rule.name!r} sets {name!r}, the state of an articulated object: "
                    "only the robot's operations change it",
                )
    for name in sorted(shared):
        in_scene = name in kb_m.initial_state_atoms
        if (name in task.init) != in_scene:
            raise InputError(
                f"{tasks_where}: {task.name}.init",
                f"{name!r} is {'false' if not in_scene else 'true'} where exploration started "
                f"({kb_m.home_region}); the task says otherwise",
            )


def _report(rule: Rule, reason: str, grounds: list[Ground]) -> RuleReport:
    actions = tuple(g.name for g in grounds if rule.name in g.rules)
    if reason:
        return RuleReport(rule.name, rule.on.text, "dropped", reason, ())
    if not actions:
        reason = "never fires: its pre or its effects contradict the invariants"
    return RuleReport(rule.name, rule.on.text, "kept", reason, actions)


# --------------------------------------------------------------------------- the stage


@dataclass(frozen=True)
class MergeResult:
    domain: Path
    problem: Path
    merge_json: Path
    actions: int
    propositions: int
    rules_kept: int
    rules_dropped: int
    dropped: tuple[tuple[str, str], ...]  # (rule, reason)
    pruning: Pruning | None = None

    def summary(self) -> str:
        pruned = ""
        if self.pruning is not None:
            how = f"exact, {self.pruning.states} reachable states" if self.pruning.states is not None else "relaxed"
            pruned = f" ({len(self.pruning.actions)} pruned: {how})"
        return (
            f"merge: {self.actions} actions{pruned}, {self.propositions} propositions, "
            f"{self.rules_kept} rules kept, {self.rules_dropped} dropped"
        )


def _record(
    compiled: Compiled, kb_m: KbM, kb: KnowledgeBase, task: Task, flavour: str, inputs: Mapping[str, Path]
) -> dict[str, Any]:
    return {
        **artifact_header("merge", inputs),
        "scene": kb_m.scene,
        "home_region": kb_m.home_region,
        "task": task.name,
        "task_def": {"description": task.description, "init": list(task.init), "goal": fm.to_text(task.goal)},
        "flavour": flavour,
        "kb": kb.to_json(),
        "rules": [
            {"name": r.name, "on": r.on, "status": r.status, "reason": r.reason, "actions": list(r.actions)}
            for r in compiled.rules
        ],
        "actions": {g.name: {"kb_m_action": g.kb_m_action, "rules": list(g.rules)} for g in compiled.actions},
        "complements": dict(compiled.complements),
        "counts": {
            "actions": len(compiled.strips.actions),
            "propositions": len(compiled.strips.propositions),
            "rules_kept": sum(r.status == "kept" for r in compiled.rules),
            "rules_dropped": sum(r.status == "dropped" for r in compiled.rules),
        },
    }


def run_merge(
    kb_m_path: Path, kb_path: Path, tasks_path: Path, task: str, out_dir: Path, flavour: str = "strips",
    naive: bool = False, prune: bool = False,
) -> MergeResult:
    """Merge kb_m.json with a KB_O file for one task; write domain, problem and merge.json.

    With ``naive``, KB_M's regions and motions are ignored: every object is
    assumed reachable (the hierarchical encoding of the paper's Sec. 3).
    """
    kb_m = load_kb_m(Path(kb_m_path))
    if naive:
        from cpmp_cli.symbolic.naive import naive_kb_m, target_events

        kb_m = naive_kb_m(kb_m)
    kb = load_kb(Path(kb_path))
    chosen = select_task(load_tasks(Path(tasks_path), kb), task, str(tasks_path))
    compiled = compile_merge(kb_m, kb, chosen, str(tasks_path), flavour, naive, prune)
    inputs = {"kb_m.json": Path(kb_m_path), "kb": Path(kb_path), "tasks": Path(tasks_path)}
    record = _record(compiled, kb_m, kb, chosen, flavour, inputs)
    if compiled.pruning is not None:  # only with --prune: merge.json stays as it was otherwise
        p = compiled.pruning
        record["pruned"] = {"method": p.method, "reachable_states": p.states, "actions": list(p.actions)}
        record["counts"]["pruned_actions"] = len(p.actions)
    record["encoding"] = "naive" if naive else "cpmp"
    if naive:
        record["naive_moves"] = target_events(kb_m)
    # Render everything before writing anything, so a failure leaves no partial output.
    domain, problem = domain_text(compiled.strips), problem_text(compiled.strips)
    # What merge wrote, so that decode can tell a plan for these files from another.
    record["outputs"] = {
        "domain.pddl": hashlib.sha256(domain.encode("utf-8")).hexdigest(),
        "problem.pddl": hashlib.sha256(problem.encode("utf-8")).hexdigest(),
    }
    out_dir = Path(out_dir)
    paths = out_dir / "domain.pddl", out_dir / "problem.pddl", out_dir / "merge.json"
    with OutputSet(out_dir, "merge"):  # the three files together or not at all
        write_text_atomic(paths[0], domain)
        write_text_atomic(paths[1], problem)
        write_json(paths[2], record)
    counts = record["counts"]
    return MergeResult(
        *paths,
        actions=counts["actions"],
        propositions=counts["propositions"],
        rules_kept=counts["rules_kept"],
        rules_dropped=counts["rules_dropped"],
        dropped=tuple((r.name, r.reason) for r in compiled.rules if r.status == "dropped"),
        pruning=compiled.pruning,
    )
