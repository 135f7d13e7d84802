"""Is a grounded task solvable? Decided exactly, cheaply for small tasks, by Fast Downward beyond.

why-not re-plans many small variants of one unsolvable task (cpmp_cli/planning/relax.py).
Starting Fast Downward costs about half a second per call (its translator is a
Python process), which is more than a whole exact search takes on the tasks
cpmp merges for a scene of a few buttons. So :func:`decide` tries, in order:

1. relaxed reachability (no deletes): a goal atom never reachable that way
   proves the task unsolvable at once;
2. an exact breadth-first search over the reachable states, up to
   ``max_states`` states (STRIPS without derived predicates only): exhaustion
   proves unsolvability, a goal state gives a shortest plan;
3. Fast Downward (``run_fast_downward`` on the task's PDDL, written to a
   temporary folder) for what is bigger, under the remaining time.

Each answer says which of the three decided it. An answer of ``None`` means
undecided within the limits (the time ran out, or Fast Downward stopped).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from cpmp_cli.artifacts.files import work_folder
from cpmp_cli.errors import CpmpError, LimitReachedError, UnsolvableError
from cpmp_cli.pddl.task import StripsTask, domain_text, problem_text, reachable_atoms

# A cap on the states the Python search keeps (one int and one parent link each),
# so its memory stays bounded; beyond it Fast Downward's C++ search is the better tool.
# The phone's unsolvable variants have a few hundred reachable states.
MAX_SEARCH_STATES = 200_000
_CLOCK_EVERY = 512  # expansions between two looks at the clock


@dataclass(frozen=True)
class Verdict:
    solvable: bool | None  # None: undecided within the limits
    by: str  # "relaxation" | "search" | "fast downward" | "limit"
    states: int = 0  # states the exact search generated
    plan: tuple[str, ...] | None = None  # a shortest plan when the exact search found one


def relaxed_goal_reachable(task: StripsTask) -> bool:
    """True unless some goal atom stays false even when no action deletes anything."""
    return set(task.goal) <= reachable_atoms(task)


class _Bits:
    """Atoms as bits of one int, so a state is an int and tests are masks."""

    def __init__(self, task: StripsTask):
        atoms = sorted(set(task.propositions) | set(task.init))
        self.bit = {atom: 1 << i for i, atom in enumerate(atoms)}

    def mask(self, atoms) -> int:
        result = 0
        for atom in atoms:
            result |= self.bit[atom]
        return result


def search(task: StripsTask, deadline: float, max_states: int = MAX_SEARCH_STATES) -> Verdict:
    """Exact breadth-first search; ``solvable`` None when the states or the time ran out."""
    if task.derived:
        return Verdict(None, "limit")
    bits = _Bits(task)
    actions = [
        (a.name, bits.mask(a.pre), bits.mask(a.pre_neg), bits.mask(a.add), bits.mask(a.delete))
        for a in task.actions
    ]
    goal, goal_neg = bits.mask(task.goal), bits.mask(task.goal_neg)
    start = bits.mask(task.init)
    parent: dict[int, tuple[int, int] | None] = {start: None}
    queue = deque([start])
    expanded = 0
    while queue:
        state = queue.popleft()
        if state & goal == goal and not state & goal_neg:
            return Verdict(True, "search", len(parent), _plan(parent, state, actions))
        expanded += 1
        if expanded % _CLOCK_EVERY == 0 and time.monotonic() > deadline:
            return Verdict(None, "limit", len(parent))
        for k, (_, pre, pre_neg, add, delete) in enumerate(actions):
            if state & pre == pre and not state & pre_neg:
                nxt = (state & ~delete) | add
                if nxt not in parent:
                    parent[nxt] = (state, k)
                    if len(parent) > max_states:
                        return Verdict(None, "limit", len(parent))
                    queue.append(nxt)
    return Verdict(False, "search", len(parent))


def _plan(parent: dict, state: int, actions: list) -> tuple[str, ...]:
    steps = []
    while parent[state] is not None:
        state, k = parent[state]
        steps.append(actions[k][0])
    return tuple(reversed(steps))


def fast_downward(task: StripsTask, time_limit: float) -> Verdict:
    """Fast Downward on the task's PDDL; only its proven answers count."""
    from cpmp_cli.planning.plan import PlanJob, run_fast_downward

    if time_limit < 1:
        return Verdict(None, "limit")
    with work_folder("whynot") as tmp:
        folder = Path(tmp)
        (folder / "domain.pddl").write_text(domain_text(task), encoding="utf-8")
        (folder / "problem.pddl").write_text(problem_text(task), encoding="utf-8")
        job = PlanJob(folder / "domain.pddl", folder / "problem.pddl", folder, time_limit)
        try:
            run_fast_downward(job)
        except UnsolvableError:
            return Verdict(False, "fast downward")
        except (LimitReachedError, CpmpError):
            return Verdict(None, "limit")
    return Verdict(True, "fast downward")


def decide(task: StripsTask, time_limit: float, max_states: int = MAX_SEARCH_STATES) -> Verdict:
    """Solvable, unsolvable or undecided within ``time_limit`` seconds (see the module doc)."""
    deadline = time.monotonic() + time_limit
    if not relaxed_goal_reachable(task):
        return Verdict(False, "relaxation")
    verdict = search(task, deadline, max_states)
    if verdict.solvable is not None or time.monotonic() >= deadline:
        return verdict
    fd = fast_downward(task, deadline - time.monotonic())
    return Verdict(fd.solvable, fd.by, verdict.states)
