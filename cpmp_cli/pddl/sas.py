"""Validate a plan on any PDDL Fast Downward reads: ground it with FD's translator, replay on the SAS task.

cpmp's own grounded files are checked by cpmp_cli/pddl/reader.py and
``pddl.simulate`` in milliseconds. Other PDDL (typed, lifted, with constants,
equality, quantifiers, conditional effects, derived predicates: the domains of
pddlgym or the IPC) is grounded by the same translator Fast Downward uses, run
as a subprocess under the caller's time limit, with the options that keep
every operator a valid plan may use (``--keep-unimportant-variables``,
``--keep-unreachable-facts``, ``--keep-no-ops``). The plan is then replayed
on the translator's finite-domain (SAS) task, axioms included, here. That
reader accepts what unified-planning's refuses (an action and a predicate
sharing a name, object names starting with a digit) because it is FD's own.

Operators the translator drops are relaxed-unreachable ones: no valid plan
can use them, so a step naming one fails as "no applicable operator".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

TRANSLATE_OPTIONS = ("--keep-unimportant-variables", "--keep-unreachable-facts", "--keep-no-ops")


@dataclass(frozen=True)
class SasOperator:
    name: str  # "move a b", lower case, as in the plan
    prevail: tuple[tuple[int, int], ...]  # (var, value) that must hold
    effects: tuple[tuple[tuple[tuple[int, int], ...], int, int, int], ...]  # (conditions, var, pre, post)


@dataclass(frozen=True)
class SasTask:
    """The part of an FD ``output.sas`` file a plan replay needs."""

    layers: tuple[int, ...]  # axiom layer per variable, -1 for a state variable
    value_names: tuple[tuple[str, ...], ...]
    init: tuple[int, ...]
    goal: tuple[tuple[int, int], ...]
    operators: dict[str, tuple[SasOperator, ...]]  # by name: a name may be grounded once per set of effects
    axioms: tuple[tuple[tuple[tuple[int, int], ...], int, int], ...]  # (conditions, var, post)

    def fact(self, var: int, value: int) -> str:
        """FD's name of a fact, readable: ``at(a)`` for ``Atom at(a)``, ``not at(a)`` for its negation."""
        name = self.value_names[var][value]
        for prefix, shown in (("Atom ", ""), ("NegatedAtom ", "not ")):
            if name.startswith(prefix):
                return shown + name[len(prefix):]
        return f"variable {var} = {name}"


class _Lines:
    def __init__(self, text: str):
        self._lines: Iterator[str] = iter(text.splitlines())

    def next(self) -> str:
        return next(self._lines).strip()

    def expect(self, word: str) -> None:
        line = self.next()
        if line != word:
            raise ValueError(f"expected {word!r} in the SAS file, found {line!r}")

    def ints(self) -> list[int]:
        return [int(x) for x in self.next().split()]

    def pairs(self, count: int) -> tuple[tuple[int, int], ...]:
        return tuple(tuple(self.ints()) for _ in range(count))  # type: ignore[misc]


def read_sas(path: Path) -> SasTask:
    """Parse FD's translator output (format version 3)."""
    lines = _Lines(Path(path).read_text(encoding="utf-8"))
    lines.expect("begin_version")
    if lines.next() != "3":
        raise ValueError("only SAS format version 3 is read")
    lines.expect("end_version")
    lines.expect("begin_metric")
    lines.next()
    lines.expect("end_metric")
    layers, names = [], []
    for _ in range(int(lines.next())):
        lines.expect("begin_variable")
        lines.next()  # the variable's name
        layers.append(int(lines.next()))
        names.append(tuple(lines.next() for _ in range(int(lines.next()))))
        lines.expect("end_variable")
    for _ in range(int(lines.next())):  # mutex groups: not needed to replay
        lines.expect("begin_mutex_group")
        lines.pairs(int(lines.next()))
        lines.expect("end_mutex_group")
    lines.expect("begin_state")
    init = tuple(int(lines.next()) for _ in layers)
    lines.expect("end_state")
    lines.expect("begin_goal")
    goal = lines.pairs(int(lines.next()))
    lines.expect("end_goal")
    operators: dict[str, list[SasOperator]] = {}
    for _ in range(int(lines.next())):
        lines.expect("begin_operator")
        name = " ".join(lines.next().lower().split())
        prevail = lines.pairs(int(lines.next()))
        effects = []
        for _ in range(int(lines.next())):
            numbers = lines.ints()
            count = numbers[0]
            conditions = tuple(zip(numbers[1:1 + 2 * count:2], numbers[2:2 + 2 * count:2]))
            var, pre, post = numbers[1 + 2 * count:]
            effects.append((conditions, var, pre, post))
        lines.next()  # cost
        lines.expect("end_operator")
        operators.setdefault(name, []).append(SasOperator(name, prevail, tuple(effects)))
    axioms = []
    for _ in range(int(lines.next())):
        lines.expect("begin_rule")
        conditions = lines.pairs(int(lines.next()))
        var, _pre, post = lines.ints()
        axioms.append((conditions, var, post))
        lines.expect("end_rule")
    return SasTask(tuple(layers), tuple(names), init, goal,
                   {k: tuple(v) for k, v in operators.items()}, tuple(axioms))


def _holds(state: list[int], facts) -> bool:
    return all(state[var] == value for var, value in facts)


def _with_axioms(task: SasTask, state: list[int]) -> list[int]:
    """The state with every derived variable evaluated, layer by layer (FD's stratified semantics)."""
    state = list(state)
    for var, layer in enumerate(task.layers):
        if layer >= 0:
            state[var] = task.init[var]  # a derived variable's default (negation as failure)
    for layer in sorted({task.layers[var] for _, var, _ in task.axioms}):
        rules = [rule for rule in task.axioms if task.layers[rule[1]] == layer]
        changed = True
        while changed:
            changed = False
            for conditions, var, post in rules:
                if state[var] != post and _holds(state, conditions):
                    state[var] = post
                    changed = True
    return state


def _applicable(operator: SasOperator, state: list[int]) -> bool:
    return _holds(state, operator.prevail) and all(
        pre == -1 or state[var] == pre for _, var, pre, _ in operator.effects
    )


def replay_failure(task: SasTask, steps: tuple[str, ...]) -> str | None:
    """Why ``steps`` do not solve ``task`` (first failing step or unmet goal), or None."""
    state = list(task.init)
    for number, step in enumerate(steps, start=1):
        state = _with_axioms(task, state)
        candidates = task.operators.get(step, ())
        if not candidates:
            return f"step {number} ({step}): no such grounded operator (an unknown action or arguments, or it can never apply)"
        operator = next((op for op in candidates if _applicable(op, state)), None)
        if operator is None:
            var, value = _first_unmet(task, candidates[0], state)
            return f"step {number} ({step}) is not applicable: preconditions [{task.fact(var, value)}] do not hold"
        old = list(state)
        for conditions, var, _, post in operator.effects:
            if _holds(old, conditions):
                state[var] = post
    state = _with_axioms(task, state)
    unmet = [task.fact(var, value) for var, value in task.goal if state[var] != value]
    if unmet:
        return f"after all {len(steps)} steps the goal does not hold (unmet: {', '.join(unmet)})"
    return None


def _first_unmet(task: SasTask, operator: SasOperator, state: list[int]) -> tuple[int, int]:
    for var, value in operator.prevail:
        if state[var] != value:
            return var, value
    return next((var, pre) for _, var, pre, _ in operator.effects if pre != -1 and state[var] != pre)
