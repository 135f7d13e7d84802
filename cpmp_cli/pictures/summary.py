"""A short summary of one scenario's artifacts, printed by ``make demo``.

    python -m cpmp_cli.pictures.summary build/phone build/phone/call_all
"""

from __future__ import annotations

import sys
from pathlib import Path

from cpmp_cli.artifacts import files
from cpmp_cli.artifacts.plan_file import read_plan


def summary_lines(exploration: Path, task_dir: Path) -> list[str]:
    explore = files.read_json(exploration / "explore.json", "explore")
    kb_m = files.read_json(exploration / "kb_m.json", "kb_m")
    merge = files.read_json(task_dir / "merge.json", "merge")
    plan = read_plan(task_dir / "plan.txt")
    replay = files.read_json(task_dir / "replay.json", "replay")
    dropped = [r["name"] for r in merge["rules"] if r["status"] == "dropped"]
    never = f", never touched: {', '.join(explore['unreachable'])}" if explore["unreachable"] else ""
    modes = explore["modes"]
    switches = [a for a in kb_m["actions"] if a.get("sets")]
    lines = [
        f"scene {explore['scene']}: {explore['states']} tree states in {len(modes)} mode(s) in {explore['seconds']:.1f} s "
        f"(stopped by {explore['stopped_by']}), {explore['label_changing_edges']} label-changing edges, "
        f"touched {len(explore['touched'])} objects{never}",
        f"KB_M: {len(kb_m['regions'])} regions, {len(kb_m['actions'])} actions ({len(switches)} operate objects)",
        f"merged task {merge['task']}: {merge['counts']['actions']} actions, "
        f"{merge['counts']['propositions']} propositions"
        + (f", rules dropped: {', '.join(dropped)}" if dropped else ""),
        f"plan: {len(plan)} steps; replay: {replay['states_checked']} states, "
        f"{replay['collisions']} collisions, events match: {str(replay['events_match']).lower()}, "
        f"goal reached: {str(replay['goal_reached']).lower()}, ok: {str(replay['ok']).lower()}",
    ]
    for operation in replay.get("operated", []):
        lines.append(
            f"  step {operation['step']}: {operation['object']} {operation['from']} -> {operation['to']} "
            f"(joint {operation['joint_from']:+.2f} -> {operation['joint_to']:+.2f} rad)"
        )
    if replay.get("invariants_broken") == []:
        lines.append("no invariant broken at any step")
    lines.append(f"artifacts in {exploration} and {task_dir}")
    return lines


if __name__ == "__main__":
    print("\n".join(summary_lines(Path(sys.argv[1]), Path(sys.argv[2]))))
