"""A short summary of one scenario's artifacts, printed by ``make demo``.

    python -m cpmp_cli.pictures.summary build/phone build/phone/call_all
"""

from __future__ import annotations

import sys
from pathlib import Path

from cpmp_cli.artifacts.plan_file import read_plan
from cpmp_cli.artifacts.records import read_explore, read_merge, read_replay
from cpmp_cli.symbolic.kb_m import load_kb_m


def summary_lines(exploration: Path, task_dir: Path) -> list[str]:
    explore = read_explore(exploration / "explore.json")
    kb_m = load_kb_m(exploration / "kb_m.json")
    merge = read_merge(task_dir / "merge.json")
    plan = read_plan(task_dir / "plan.txt")
    replay = read_replay(task_dir / "replay.json")
    dropped = [r.name for r in merge.rules if r.status == "dropped"]
    never = f", never touched: {', '.join(explore.unreachable)}" if explore.unreachable else ""
    switches = [m for m in kb_m.moves if m.sets]
    lines = [
        f"scene {explore.scene}: {explore.states} tree states in {len(explore.modes)} mode(s) in {explore.seconds:.1f} s "
        f"(stopped by {explore.stopped_by}), {explore.label_changing_edges} label-changing edges, "
        f"touched {len(explore.touched)} objects{never}",
        f"KB_M: {len(kb_m.regions)} regions, {len(kb_m.moves)} actions ({len(switches)} operate objects)",
        f"merged task {merge.task}: {merge.counts['actions']} actions, "
        f"{merge.counts['propositions']} propositions"
        + (f", rules dropped: {', '.join(dropped)}" if dropped else ""),
        f"plan: {len(plan)} steps; replay: {replay.states_checked} states, "
        f"{replay.collisions} collisions, events match: {str(replay.events_match).lower()}, "
        f"goal reached: {str(replay.goal_reached).lower()}, ok: {str(replay.ok).lower()}",
    ]
    for operation in replay.operated:
        lines.append(
            f"  step {operation.step}: {operation.object} {operation.source} -> {operation.target} "
            f"(joint {operation.joint_from:+.2f} -> {operation.joint_to:+.2f} rad)"
        )
    if replay.invariants_broken == ():
        lines.append("no invariant broken at any step")
    lines.append(f"artifacts in {exploration} and {task_dir}")
    return lines


if __name__ == "__main__":
    print("\n".join(summary_lines(Path(sys.argv[1]), Path(sys.argv[2]))))
