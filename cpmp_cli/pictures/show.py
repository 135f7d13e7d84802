"""``cpmp show ARTIFACT``: a readable summary of any artifact, recognised by its format.

Each describer turns one artifact into lines and tables (``Report``); the CLI
prints them with rich in a terminal and as plain, aligned text otherwise (a
pipe, a file, a test). Plans are explained step by step: the move each step
makes and what it does to which proposition, from ``merge.json`` (and
``kb_m.json``) beside the plan when they are there.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from cpmp_cli.artifacts.records import (
    Audit, MergeRecord, made_from, read_explore, read_merge, read_partition, read_path, read_replay, severity,
)
from cpmp_cli.errors import InputError

JSON_KINDS = ("explore", "kb_m", "merge", "partition", "path", "replay")
READS = "tree.npz, explore.json, kb_m.json, domain.pddl, problem.pddl, merge.json, partition.json, plan.txt, path.json, replay.json"


@dataclass(frozen=True)
class Table:
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass
class Report:
    """What ``show`` prints: a heading, then lines (``str``) and tables, in order."""

    kind: str
    path: Path
    blocks: list = field(default_factory=list)

    def line(self, text: str) -> None:
        self.blocks.append(text)

    def table(self, title: str, columns: tuple[str, ...], rows) -> None:
        self.blocks.append(Table(title, columns, tuple(tuple(str(c) for c in r) for r in rows)))


def _join(items, empty: str = "-") -> str:
    items = [str(i) for i in items]
    return ", ".join(items) if items else empty


# --------------------------------------------------------------------------- kinds


def artifact_kind(path: Path) -> str:
    """'tree', one of JSON_KINDS, 'domain', 'problem' or 'plan' (InputError when it is none of them)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, f"no such file (cpmp show reads {READS})")
    if path.suffix == ".npz":
        return "tree"
    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(path, f"not valid JSON ({exc}); the file may be truncated") from None
        found = data.get("format") if isinstance(data, dict) else None
        kind = found[len("cpmp."):] if isinstance(found, str) and found.startswith("cpmp.") else None
        if kind not in JSON_KINDS:
            raise InputError(path, f"format {found!r} is not one cpmp show reads ({READS})")
        return kind
    if path.suffix == ".pddl":
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise InputError(path, "not UTF-8 text (expected PDDL)") from None
        match = re.search(r"\(\s*define\s*\(\s*(domain|problem)\b", text, re.IGNORECASE)
        if match is None:
            raise InputError(path, "expected (define (domain ...)) or (define (problem ...))")
        return match.group(1).lower()
    return "plan"


def describe(path: Path) -> Report:
    """The report of the artifact at ``path``; InputError (naming the file) for anything malformed."""
    path = Path(path)
    kind = artifact_kind(path)
    report = Report(kind, path)
    try:
        DESCRIBERS[kind](path, report)
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise InputError(path, f"unexpected content for a {kind} artifact ({type(exc).__name__}: {exc})") from None
    return report


def _tree(path: Path, report: Report) -> None:
    import numpy as np

    from cpmp_cli.artifacts import graph as g

    tree, meta = g.read_tree(path)
    kinds = {g.EDGE_TREE: "tree", g.EDGE_SPLIT: "split", g.EDGE_CLOSURE: "closure", g.EDGE_SWITCH: "switch", g.EDGE_GRAFT: "graft"}
    by_kind = np.bincount(tree.edge_kind.astype(np.int64), minlength=len(kinds))
    report.line(f"exploration graph of scene {tree.scene}: {len(tree.vertices)} vertices, {len(tree.edges)} edges, "
                f"{len(tree.mode_states)} mode(s)")
    report.line(f"joints: {_join(tree.joints)}; objects: {_join(tree.objects)}; sampling step {tree.step:g} rad")
    report.line("edges by kind: " + ", ".join(f"{name} {int(by_kind[k])}" for k, name in sorted(kinds.items())))
    keys = tree.keys
    changing = int(np.sum(keys[tree.edges[:, 0]] != keys[tree.edges[:, 1]])) if len(tree.edges) else 0
    report.line(f"label-changing edges: {changing}; seed {meta.settings.get('seed', '-')}; clearance {_mm(meta.clearance)}")
    rows = []
    for m, states in enumerate(tree.mode_states):
        here = tree.modes == m
        masks = sorted({int(v) for v in np.unique(tree.labels[here])})
        touched = sorted({o for mask in masks for o in g.touched_objects(mask, tree.objects)})
        name = ", ".join(f"{o} {s}" for o, s in zip(tree.articulated, states)) or "(no articulated objects)"
        rows.append((m, name, int(here.sum()), len(masks), _join(touched)))
    report.table("modes", ("mode", "objects", "vertices", "label sets", "touched"), rows)


def _explore(path: Path, report: Report) -> None:
    data = read_explore(path)
    report.line(f"exploration of scene {data.scene} (seed {data.seed}, clearance {_mm(data.clearance)}): {data.states} tree states, "
                f"{data.edges} edges ({data.label_changing_edges} change labels) in {data.seconds:.1f} s")
    report.line(f"stopped by {data.stopped_by}; saturated: {str(data.saturated).lower()}; "
                f"{data.grafts} graft(s), {data.switches} mode switch(es)")
    report.line(f"touched: {_join(data.touched)}; never touched: {_join(data.unreachable, 'none')}")
    if data.seconds_by_phase:
        report.line("seconds by phase: " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(data.seconds_by_phase.items())))
    rows = [
        (m.name, _join(f"{o} {s}" for o, s in m.objects), "-" if m.states is None else m.states,
         m.stopped_by or "-", _join(m.reachable))
        for m in data.modes
    ]
    report.table("modes", ("mode", "objects", "states", "stopped by", "reachable from home"), rows)
    _audit(data.audit, report)
    if data.switch_attempts:
        report.table("mode switches sought (one row per piece of a handle zone)",
                     ("object", "from", "to", "candidates", "sweep blocked", "label joins", "other joins", "result"),
                     [(a.object, a.source, a.target, a.candidates, a.sweep_blocked, a.label_joins_tried,
                       a.free_joins_tried, a.result) for a in data.switch_attempts])


def _audit(audit: Audit | None, report: Report) -> None:
    """The completeness audit: what the graph may miss (cpmp_cli/motion/audit.py), one row per finding."""
    if audit is None:
        report.line("completeness audit: none (explored before audits: explore it again)")
    elif not audit.findings:
        report.line("completeness audit: no findings")
    else:
        title = ("completeness audit: the graph may miss actions" if not audit.complete
                 else "completeness audit: no gap (warnings and notes only)")
        report.table(title, ("severity", "finding", "what"),
                     [(severity(f), f["kind"], f["message"]) for f in audit.by_severity()])


def _kb_m(path: Path, report: Report) -> None:
    from cpmp_cli.symbolic.kb_m import load_kb_m

    kb_m = load_kb_m(path)
    switches = [m for m in kb_m.moves if m.sets]
    changing = "-" if kb_m.label_changing_edges is None else kb_m.label_changing_edges
    report.line(f"KB_M of scene {kb_m.scene}: {len(kb_m.regions)} regions, {len(kb_m.moves)} actions "
                f"({len(switches)} operate objects), {changing} label-changing edges")
    report.line(f"home region: {kb_m.home_region}; touched: {_join(kb_m.touched)}; "
                f"unreachable: {_join(sorted(kb_m.unreachable), 'none')}")
    report.table("regions", ("region", "mode", "labels", "vertices", "pieces"),
                 [(r.name, r.mode or "-", _join(r.labels, "free"), "-" if r.vertices is None else r.vertices, r.pieces)
                  for r in kb_m.region_records])
    report.table("actions", ("action", "from", "to", "events", "edges"),
                 [(m.name, m.source, m.target, _join(m.events), len(m.edges)) for m in kb_m.moves])
    if kb_m.audit is not None:
        _audit(kb_m.audit, report)


def _domain(path: Path, report: Report) -> None:
    from cpmp_cli.pddl.reader import read_domain

    task = read_domain(path)
    report.line(f"PDDL domain {task.name} ({task.flavour}): {len(task.actions)} actions, "
                f"{len(task.propositions)} propositions, {len(task.derived)} derived")
    report.table("actions", ("action", "precondition", "adds", "deletes"), [
        (a.name, _join(list(a.pre) + [f"not {p}" for p in a.pre_neg]), _join(a.add), _join(a.delete)) for a in task.actions
    ])


def _problem(path: Path, report: Report) -> None:
    from cpmp_cli.pddl.reader import read_task

    domain = path.with_name("domain.pddl")
    if not domain.is_file():
        raise InputError(path, f"a problem is read with its domain, and there is no {domain}")
    task = read_task(domain, path)
    report.line(f"PDDL problem {task.problem} of domain {task.name}: {len(task.init)} initial atoms, "
                f"{len(task.goal) + len(task.goal_neg)} goal literals")
    report.line(f"goal: {_join(list(task.goal) + [f'not {p}' for p in task.goal_neg])}")
    report.table("initial state", ("atom",), [(atom,) for atom in task.init])


def _merge(path: Path, report: Report) -> None:
    merge = read_merge(path)
    counts = merge.counts
    report.line(f"merged task {merge.task} of scene {merge.scene} ({merge.encoding} encoding, {merge.flavour}): "
                f"{counts['actions']} actions, {counts['propositions']} propositions, "
                f"{counts['rules_kept']} rules kept, {counts['rules_dropped']} dropped")
    report.line(f"goal: {merge.task_def.goal}; initially true: {_join(merge.task_def.init, 'nothing')}")
    report.table("propositions", ("proposition", "meaning"), sorted(merge.kb.get("propositions", {}).items()))
    report.table("rules", ("rule", "on", "pre", "effect", "status", "actions", "reason"), [
        (r.name, r.on, str(merge.kb_rule(r.name).get("pre", "-")), _effects(merge.rule_effects(r.name)), r.status,
         len(r.actions), r.reason or "-")
        for r in merge.rules
    ])


def _effects(eff: dict) -> str:
    return _join(f"{p} := {str(v).lower()}" for p, v in sorted(eff.items()))


def _partition(path: Path, report: Report) -> None:
    tree = read_partition(path).partition
    actions = sum(len(n.actions) for n in tree.nodes)
    propositions = {p for n in tree.nodes for p in n.propositions}
    report.line(f"partition ({tree.heuristic}): {len(tree.nodes)} nodes, width {tree.width}, "
                f"{len(propositions)} propositions, {actions} actions assigned; root {tree.root}")
    parent = {c: p for p, c in tree.edges}
    report.table("nodes", ("node", "parent", "place", "propositions", "actions", "bag"), [
        (n.id, parent.get(n.id, "-"), n.place or "-", len(n.propositions), len(n.actions),
         _join(n.propositions[:4]) + (" ..." if len(n.propositions) > 4 else ""))
        for n in tree.nodes
    ])
    report.table("edges", ("parent", "child", "shared"), [(p, c, _join(tree.shared(p, c))) for p, c in tree.edges])


def _plan(path: Path, report: Report) -> None:
    from cpmp_cli.artifacts.plan_file import read_plan

    steps = read_plan(path)
    merge_path = path.with_name("merge.json")
    if not merge_path.is_file():
        report.line(f"plan of {len(steps)} steps (no merge.json beside it to say what they do)")
        report.table("steps", ("step", "action"), [(i, s) for i, s in enumerate(steps, start=1)])
        return
    merge = read_merge(merge_path)
    kb_m = _kb_m_of(merge)
    rows, touched = [], set()
    for number, name in enumerate(steps, start=1):
        entry = merge.actions.get(name)
        if entry is None:
            raise InputError(f"{path}, step {number}", f"action {name!r} is not in {merge_path}")
        move = kb_m.move(entry.kb_m_action or "") if kb_m else None
        eff = {kb_m.state_atom(obj, state): True for obj, state in move.sets} if move else {}
        for rule in entry.rules:
            eff.update(merge.rule_effects(rule))
        touched.update(eff)
        where = f"{move.source} -> {move.target}" if move else (entry.kb_m_action or "no motion")
        rows.append((number, name, where, _join(move.events if move else ()), _join(entry.rules), _effects(eff)))
    report.line(f"plan of {len(steps)} steps for task {merge.task} ({merge.encoding} encoding); "
                f"it changes {_join(sorted(touched), 'no proposition')}")
    if not kb_m:
        report.line("(no kb_m.json made the merge beside it or one folder up: moves are shown by name)")
    report.table("steps", ("step", "action", "move", "events", "rules fired", "effects"), rows)


def _kb_m_of(merge: MergeRecord):
    """kb_m.json beside merge.json or one folder up, if it is the one merge was made from (else None)."""
    from cpmp_cli.symbolic.kb_m import load_kb_m

    merge_path = merge.header.path
    for candidate in (merge_path.with_name("kb_m.json"), merge_path.parent.parent / "kb_m.json"):
        if candidate.is_file() and made_from(merge, "kb_m.json", candidate):
            return load_kb_m(candidate)
    return None


def _path(path: Path, report: Report) -> None:
    data = read_path(path)
    steps = data.steps
    vertices = sum(max(len(s.vertices) - 1, 0) for s in steps)
    if data.length is None:
        raise InputError(path, "'length' is missing; decode again")
    line = f"decoded path: {len(steps)} steps, {vertices} graph edges, joint-space length {data.length:.2f} rad"
    if data.duration is not None:
        line += f", duration {data.duration:.1f} s"
    report.line(line)
    after = data.smoothed
    if "length" in after:
        report.line(f"smoothed: {after['length']:.2f} rad" + (f", {after['duration']:.1f} s" if "duration" in after else ""))
    if data.trajectory is not None:
        report.line(f"trajectory: {len(data.trajectory.samples)} samples, {data.trajectory.profile} profile, "
                    f"{data.trajectory.sweeps} sweep(s)")
    rows = []
    for s in steps:
        mode_names = [", ".join(f"{o} {st}" for o, st in zip(data.articulated, data.mode_states[m])) or "-"
                      for m in sorted(set(s.modes))]
        timing = f"{s.t_start:.1f}-{s.t_end:.1f}" if s.t_start is not None else "-"
        rows.append((s.step, s.action, f"{s.source} -> {s.target}" if s.source else "no motion",
                     _join(s.events), len(s.vertices), " / ".join(mode_names), timing))
    report.table("steps", ("step", "action", "move", "events", "vertices", "mode", "t (s)"), rows)


def _mm(metres: float | None) -> str:
    return "-" if metres is None else f"{metres * 1000:.3g} mm"


def _clearance_line(clearance) -> str:
    """replay.json's clearance: what was required, the nearest obstacle and zone not entered, kept or not."""
    obstacle, zone = clearance.get("obstacles") or {}, clearance.get("zones_not_entered") or {}
    near = f"nearest obstacle {_mm(obstacle.get('minimum'))}"
    if obstacle.get("geoms"):
        near += f" ({' / '.join(obstacle['geoms'])}, step {obstacle.get('step')})"
    elif obstacle.get("measured_up_to") is not None:
        near += f" (none within {_mm(obstacle['measured_up_to'])})"
    far = f"nearest zone not entered {_mm(zone.get('minimum'))}"
    if zone.get("zone"):
        far += f" ({zone['zone']}, step {zone.get('step')})"
    return (f"clearance {_mm(clearance.get('required'))} required: {near}; {far}; "
            f"kept: {str(bool(clearance.get('kept'))).lower()}")


def _replay(path: Path, report: Report) -> None:
    data = read_replay(path)
    report.line(f"replay: ok {str(data.ok).lower()}; {data.states_checked} states checked, "
                f"{data.collisions} collisions; events match: {str(data.events_match).lower()}; "
                f"goal reached: {str(data.goal_reached).lower()}")
    report.line(f"final state: {_join(data.final_state, 'nothing true')}; "
                f"invariants broken: {len(data.invariants_broken or ())}")
    if data.clearance is not None:
        report.line(_clearance_line(data.clearance))
    report.table("steps", ("step", "events seen", "rules fired"),
                 [(r.step, _join(r.events), _join(r.fired)) for r in data.rules_fired])
    if data.operated:
        report.table("objects operated", ("step", "object", "from", "to", "joint"), [
            (o.step, o.object, o.source, o.target, f"{o.joint_from:+.2f} -> {o.joint_to:+.2f} rad") for o in data.operated
        ])


DESCRIBERS: dict[str, Callable[[Path, Report], None]] = {
    "tree": _tree, "explore": _explore, "kb_m": _kb_m, "domain": _domain, "problem": _problem, "merge": _merge,
    "partition": _partition, "plan": _plan, "path": _path, "replay": _replay,
}


# --------------------------------------------------------------------------- printing


def plain_text(report: Report) -> str:
    """The report as aligned plain text (no colour, no box drawing), one line per row."""
    out = [f"{report.path} ({report.kind})"]
    for block in report.blocks:
        if isinstance(block, str):
            out.append(block)
            continue
        out.append("")
        out.append(f"{block.title} ({len(block.rows)})")
        widths = [max([len(c)] + [len(r[i]) for r in block.rows]) for i, c in enumerate(block.columns)]
        out.append("  ".join(c.ljust(w) for c, w in zip(block.columns, widths)).rstrip())
        out.append("  ".join("-" * w for w in widths))
        out += ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in block.rows]
    return "\n".join(out) + "\n"


def print_rich(report: Report) -> None:
    """The report with rich: a bold heading, then lines and tables that wrap to the terminal."""
    from rich.console import Console
    from rich.table import Table as RichTable
    from rich.text import Text

    console = Console()
    console.print(Text(f"{report.path} ({report.kind})", style="bold"))
    for block in report.blocks:
        if isinstance(block, str):
            console.print(Text(block))
            continue
        table = RichTable(title=Text(f"{block.title} ({len(block.rows)})"), title_justify="left", header_style="bold")
        for column in block.columns:
            table.add_column(Text(column), overflow="fold")
        for row in block.rows:
            table.add_row(*(Text(cell) for cell in row))
        console.print(table)
