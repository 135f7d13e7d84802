"""The naive hierarchical encoding the paper argues against (Sec. 3), and its refinement check.

A hierarchical planner without KB_M assumes every object is reachable: it has
one abstract action per object operation (``push_light_button``,
``open_door1``) whose only preconditions are KB_O's. ``naive_kb_m`` builds that
domain's moves from the scene's objects alone (no regions, no motions), so
``merge --naive`` compiles it with the same machinery as the real merge.

``refine`` then asks, step by step, whether KB_M has a motion that realises the
abstract step from where the robot is: a path of KB_M actions inside the
current mode whose events trigger no rule, ending with the step's event. The
first step without one has no downward refinement: the plan cannot be executed.
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace
from typing import Mapping

from cpmp_cli.symbolic.kb_m import KbM, Move

ANYWHERE = "anywhere"  # the one place of the naive encoding: every object is in reach


def naive_kb_m(kb_m: KbM) -> KbM:
    """Moves for every object operation, as if every object were reachable from everywhere."""
    articulated = dict(kb_m.articulated)
    moves = []
    for obj in kb_m.objects:
        if obj in articulated:
            for state in articulated[obj]:
                moves.append(Move(f"{state}_{obj}", ANYWHERE, ANYWHERE, (f"{state}({obj})",), ((obj, state),)))
        else:
            moves.append(Move(f"push_{obj}", ANYWHERE, ANYWHERE, (f"released({obj})", f"touching({obj})")))
    return replace(
        kb_m, regions=(ANYWHERE,), home_region=ANYWHERE, unreachable=frozenset(),
        moves=tuple(sorted(moves, key=lambda m: m.name)),
    )


def target_events(kb_m: KbM) -> dict[str, str]:
    """The event each naive move stands for: ``touching(o)`` for a push, ``<state>(o)`` for an operation."""
    return {m.name: next(e for e in m.events if not e.startswith("released(")) for m in kb_m.moves}


def refine(
    plan_moves: list[str], targets: Mapping[str, str], kb_m: KbM, rule_events: set[str]
) -> tuple[list[str], tuple[int, str, str] | None]:
    """KB_M actions realising each naive step in turn, or the first step that has none.

    Returns (the KB_M actions found so far, None) when every step refines, or
    (those found before the failure, (step number, move, region it failed from)).
    """
    modes = {r.name: r.mode for r in kb_m.region_records}
    outgoing: dict[str, list[Move]] = {}
    for move in kb_m.moves:
        outgoing.setdefault(move.source, []).append(move)
    here, realised = kb_m.home_region, []
    for number, move in enumerate(plan_moves, start=1):
        path = _search(here, targets[move], outgoing, rule_events, modes)
        if path is None:
            return realised, (number, move, here)
        realised += [m.name for m in path]
        here = path[-1].target if path else here
    return realised, None


def _search(start: str, target: str, outgoing: dict, rule_events: set[str], modes: dict) -> list[Move] | None:
    """Breadth-first over KB_M actions that stay in the mode and cause no rule, to one that causes ``target``."""
    mode = modes[start]
    parents: dict[str, tuple[str, Move] | None] = {start: None}
    queue = deque([start])
    while queue:
        region = queue.popleft()
        for move in sorted(outgoing.get(region, []), key=lambda m: m.name):
            events = set(move.events)
            if target in events and not (events - {target}) & rule_events:
                return _walk_back(parents, region) + [move]
            silent = not move.sets and not events & rule_events
            if silent and modes[move.target] == mode and move.target not in parents:
                parents[move.target] = (region, move)
                queue.append(move.target)
    return None


def _walk_back(parents: dict, region: str) -> list[Move]:
    path = []
    while parents[region] is not None:
        region, move = parents[region]
        path.append(move)
    return path[::-1]
