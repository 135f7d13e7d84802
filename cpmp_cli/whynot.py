"""Why a task is unsolvable, in terms of the scene: said when ``plan`` proves it so.

Three kinds of reason, found from the artifacts beside the PDDL files:

- goal propositions that no action can make true, even ignoring every delete
  effect (a relaxed reachability fixpoint over the merged STRIPS task);
- the knowledge-base rules that could make them true, and why those were
  dropped at merge (their trigger never happened while exploring), with the
  exploration's size ("light_button was never touched in 80000 states of 4 modes");
- the objects exploration never reached.

When every goal proposition is reachable once deletes are ignored, the
ordering is what makes the task impossible: the invariants are named then.
"""

from __future__ import annotations

import json
from pathlib import Path

from cpmp_cli.artifacts import sha256_file
from cpmp_cli.errors import CpmpError
from cpmp_cli.pddl import reachable_atoms as relaxed_reachable  # the one fixpoint, in the pddl layer
from cpmp_cli.pddl_read import read_task


def _beside(domain: Path, name: str) -> Path | None:
    """An artifact in the domain's folder or its parent (the Makefile's layout)."""
    for folder in (domain.parent, domain.parent.parent):
        if (folder / name).is_file():
            return folder / name
    return None


def _load(path: Path | None) -> dict | None:
    try:
        return json.loads(path.read_text()) if path else None
    except (OSError, json.JSONDecodeError):
        return None


def explain(domain: Path, problem: Path) -> list[str]:
    """Lines saying why the task cannot be solved; empty when nothing can be said."""
    try:
        task = read_task(Path(domain), Path(problem))
    except CpmpError:
        return []
    reached = relaxed_reachable(task)
    missing = sorted(set(task.goal) - reached)
    merge_path = _beside(Path(domain), "merge.json")
    merge = _load(merge_path)
    kb_m_path = _beside(Path(domain), "kb_m.json")
    kb_m = _load(kb_m_path)
    if merge and kb_m_path and merge.get("inputs", {}).get("kb_m.json") != sha256_file(kb_m_path):
        kb_m = None  # another exploration's: its facts would mislead
    explore = _load(kb_m_path.with_name("explore.json")) if kb_m_path else None
    lines = []
    if missing:
        lines.append(f"no action can make {', '.join(missing)} true, even ignoring every delete effect")
        lines += _rule_reasons(missing, merge, explore)
    elif merge:
        invariants = merge["kb"]["axioms"]["invariants"]
        lines.append(
            "every goal proposition can be made true on its own; their order cannot: "
            + (f"the invariants {invariants} forbid every way" if invariants else "rule preconditions forbid it")
        )
    if kb_m and kb_m.get("unreachable"):
        lines.append(f"objects never reached during exploration: {', '.join(kb_m['unreachable'])}")
    return lines


def _rule_reasons(missing: list[str], merge: dict | None, explore: dict | None) -> list[str]:
    if not merge:
        return []
    size = ""
    if explore:
        modes = len(explore.get("modes", [])) or 1
        size = f" in {explore['states']} states of {modes} mode{'s' if modes != 1 else ''}"
    effects = {r["name"]: r["eff"] for r in merge["kb"]["rules"]}
    lines = []
    for rule in merge["rules"]:
        makes = sorted(p for p, v in effects.get(rule["name"], {}).items() if v and p in missing)
        if not makes:
            continue
        if rule["status"] == "dropped":
            reason = rule["reason"]
            if reason.endswith("never touched during exploration"):
                reason = reason.replace("during exploration", f"during exploration{size}")
            lines.append(f"rule {rule['name']} ({rule['on']}) would make {', '.join(makes)} true, but {reason}")
        else:
            lines.append(f"rule {rule['name']} ({rule['on']}) would make {', '.join(makes)} true, but none of its actions is ever applicable")
    return lines
