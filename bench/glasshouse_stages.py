"""Benchmark the glasshouse scene (the paper's Figures 1, 2 and 6) stage by stage.

For each seed, runs explore -> extract -> merge -> plan -> decode through the
installed ``cpmp`` console script (one subprocess per stage, in a temporary
folder, chained as the Makefile's ``make glasshouse`` target), then the naive
hierarchical encoding on the same KB_M: ``merge --naive`` -> ``plan`` ->
``decode``, where decode is expected to refuse the naive plan (exit 6) and name
the first step that has no motion. Times every stage's wall clock and reads
from the artifacts what the paper's glasshouse argument is about: the door
modes explored and the objects reachable from home in each (Figure 6), the
mode-switch actions extracted, the plan, the doors it operates in the replay,
the invariant, and the naive plan's rejection.

    .venv/bin/python -m bench.glasshouse_stages                 # seeds 1 2 3, budget 10000 per mode
    .venv/bin/python -m bench.glasshouse_stages --seeds 1 2 --budget 7000

Writes into --out (default bench/results/):

    glasshouse_stages[_<task>][_b<budget>].csv   one row per seed x stage: seed, stage, wall_seconds, exit_code
    glasshouse_stages....json   per seed: counts, reachable sets, plans, per-stage seconds; a `median` block
    glasshouse_stages....png    median wall time per stage, min-max error bars
    glasshouse_stages....md     the Markdown report printed to stdout

(the suffixes appear only when --task or --budget differ from the defaults).
A stage that exits with another code than expected is recorded with its exit
code, the stages that need its output are skipped for that seed (empty CSV
cells), and the benchmark carries on. Timings are wall clock on whatever machine
runs this, including each subprocess's start-up: read medians, not single runs.
Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from itertools import product
from pathlib import Path
from typing import Any, Optional

from bench.common import (
    GLASSHOUSE_KB, GLASSHOUSE_SCENE, RESULTS, count_plan_steps, cpmp_command, fmt, git_revision,
    machine, median, pyplot, read_json, run_chain, save_figure, say, stage_seconds, utc_now, write_csv,
    write_json, write_text
)

SCENE = GLASSHOUSE_SCENE
KB = GLASSHOUSE_KB
DEFAULT_OUT = RESULTS
DEFAULT_TASK = "water_and_light"
DEFAULT_BUDGET = 10000  # the Makefile's GLASSHOUSE_BUDGET
MAIN_STAGES = ("explore", "extract", "merge", "plan", "decode")
NAIVE_STAGES = ("naive_merge", "naive_plan", "naive_decode")
STAGES = MAIN_STAGES + NAIVE_STAGES
# The stage each stage needs (its output) and the exit code it is expected to end with.
NEEDS = {"extract": "explore", "merge": "extract", "plan": "merge", "decode": "plan",
         "naive_merge": "extract", "naive_plan": "naive_merge", "naive_decode": "naive_plan"}
EXPECTED_EXIT = {stage: 0 for stage in STAGES} | {"naive_decode": 6}

NUMERIC_COUNTS = (
    "modes_explored", "tree_states", "vertices", "edges", "label_changing_edges", "modes_saturated",
    "switches", "regions", "actions", "switch_actions", "touched", "merged_actions", "propositions",
    "plan_steps", "door_operations", "replay_collisions", "replay_invariants_broken", "replay_states_checked",
    "naive_merged_actions", "naive_plan_steps",
)


# --------------------------------------------------------------------------- the scene's door modes


def door_modes(scene: Path = SCENE) -> list[dict]:
    """Every combination of the articulated objects' states (the 8 door modes), named as explore names them.

    Ordered by how many objects are away from their initial state, then by name.
    """
    import yaml

    spec = yaml.safe_load((scene / "scene.yaml").read_text(encoding="utf-8"))
    doors = {name: obj for name, obj in spec["objects"].items() if obj.get("kind") == "articulated"}
    names = list(doors)
    modes = []
    for states in product(*(list(doors[n]["states"]) for n in names)):
        objects = dict(zip(names, states))
        changed = [f"{n}_{s}" for n, s in objects.items() if s != doors[n]["initial"]]
        modes.append({"name": "_".join(changed) or "initial", "objects": objects, "changed": len(changed)})
    modes.sort(key=lambda m: (m["changed"], m["name"]))
    return modes


# --------------------------------------------------------------------------- running


def stage_commands(seed_dir: Path, task: str, budget: int, seed: int) -> dict:
    """The command line of every stage, as the Makefile chains them, plus the naive encoding."""
    task_dir, naive_dir, kb_m = seed_dir / task, seed_dir / "naive", seed_dir / "kb_m.json"
    merge = ["merge", str(kb_m), "--kb", str(KB), "--task", task]
    return {
        "explore": ["explore", str(SCENE), "--out", str(seed_dir), "--budget", str(budget), "--seed", str(seed)],
        "extract": ["extract", str(seed_dir / "tree.npz"), "--out", str(seed_dir)],
        "merge": [*merge, "--out", str(task_dir)],
        "plan": ["plan", str(task_dir / "domain.pddl"), "--out", str(task_dir)],
        "decode": ["decode", str(task_dir / "plan.txt"), "--scene", str(SCENE), "--kb-m", str(kb_m),
                   "--out", str(task_dir)],
        "naive_merge": [*merge, "--out", str(naive_dir), "--naive"],
        "naive_plan": ["plan", str(naive_dir / "domain.pddl"), "--out", str(naive_dir)],
        "naive_decode": ["decode", str(naive_dir / "plan.txt"), "--scene", str(SCENE), "--kb-m", str(kb_m),
                         "--out", str(naive_dir)],
    }


def first_line(log: Path, seed_dir: Path) -> str:
    """The first non-blank stderr line, with the temporary folder's path cut to ``<run>/``."""
    try:
        text = log.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    line = next((l.strip() for l in text.splitlines() if l.strip()), "")
    return line.replace(str(seed_dir) + os.sep, "<run>/").replace(str(seed_dir), "<run>")


def run_seed(work: Path, task: str, budget: int, seed: int) -> dict:
    """Every stage for one seed; a stage whose input stage ended unexpectedly is skipped."""
    seed_dir = work / f"seed_{seed}"
    seed_dir.mkdir(parents=True)

    def progress(stage: str, entry: dict, log: Path) -> None:
        if entry["exit_code"] is None:
            say(f"  seed {seed} {stage:12s} skipped ({entry['skipped_after']} failed)")
            return
        entry["expected_exit_code"] = EXPECTED_EXIT[stage]
        entry["first_stderr_line"] = first_line(log, seed_dir)
        say(f"  seed {seed} {stage:12s} {entry['seconds']:8.2f} s  exit {entry['exit_code']}  "
            f"{entry['first_stderr_line'][:110]}")

    stages = run_chain(stage_commands(seed_dir, task, budget, seed), seed_dir, needs=NEEDS, expected=EXPECTED_EXIT,
                       progress=progress)
    record = {"seed": seed, "stages": stages,
              "ok": all(stages[s]["exit_code"] == EXPECTED_EXIT[s] for s in STAGES)}
    record.update(read_counts(seed_dir, seed_dir / task, seed_dir / "naive"))
    decode = stages["naive_decode"]
    record["naive_decode_exit_code"] = decode["exit_code"]
    record["naive_decode_message"] = decode.get("first_stderr_line") if decode["exit_code"] is not None else None
    return record


def plan_lines(path: Path) -> Optional[list[str]]:
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError:
        return None
    return [line.strip() for line in lines if line.strip() and not line.strip().startswith(";")]


def read_counts(seed_dir: Path, task_dir: Path, naive_dir: Path) -> dict:
    """The measures of one run, from whichever artifacts its stages wrote (None when absent)."""
    explore = read_json(seed_dir / "explore.json") or {}
    kb_m = read_json(seed_dir / "kb_m.json") or {}
    merge = read_json(task_dir / "merge.json") or {}
    replay = read_json(task_dir / "replay.json") or {}
    naive = read_json(naive_dir / "merge.json") or {}

    def length(record: dict, key: str) -> Optional[int]:
        value = record.get(key)
        return len(value) if isinstance(value, (list, dict)) else None

    modes = explore.get("modes") or []
    actions = kb_m.get("actions")
    operated = replay.get("operated")
    broken = replay.get("invariants_broken")
    return {
        "budget": (explore.get("settings") or {}).get("budget"),
        "modes_explored": len(modes) if explore else None,
        "modes_left": explore.get("modes_left"),
        "tree_states": explore.get("states"),
        "vertices": explore.get("vertices"),
        "edges": explore.get("edges"),
        "label_changing_edges": explore.get("label_changing_edges"),
        "states_per_mode": {m["name"]: m.get("states") for m in modes},
        "saturated": explore.get("saturated"),
        "stopped_by": explore.get("stopped_by"),
        "modes_saturated": sum(1 for m in modes if m.get("saturated")) if explore else None,
        "modes_not_saturated": [m["name"] for m in modes if not m.get("saturated")],
        "mode_objects": {m["name"]: m.get("objects") for m in modes},
        "reachable_per_mode": {m["name"]: sorted(m.get("reachable") or []) for m in modes},
        "first_touch_state_per_mode": {m["name"]: m.get("first_touch_state") for m in modes},
        "switches": length(explore, "switches"),
        "switch_list": explore.get("switches"),
        "explore_seconds_reported": explore.get("seconds"),
        "explore_seconds_by_phase": explore.get("seconds_by_phase"),
        "touched": length(explore, "touched"),
        "unreachable_objects": explore.get("unreachable"),
        "regions": length(kb_m, "regions"),
        "actions": len(actions) if actions is not None else None,
        "switch_actions": sum(1 for a in actions if a.get("sets")) if actions is not None else None,
        "merged_actions": (merge.get("counts") or {}).get("actions"),
        "propositions": (merge.get("counts") or {}).get("propositions"),
        "plan_steps": count_plan_steps(task_dir / "plan.txt"),
        "plan": plan_lines(task_dir / "plan.txt"),
        "door_operations": len(operated) if operated is not None else None,
        "operated": [{k: o.get(k) for k in ("step", "object", "from", "to")} for o in operated or []],
        "replay_ok": replay.get("ok"),
        "replay_goal_reached": replay.get("goal_reached"),
        "replay_events_match": replay.get("events_match"),
        "replay_collisions": replay.get("collisions"),
        "replay_invariants_broken": len(broken) if broken is not None else None,
        "invariants_broken": broken,
        "replay_final_state": replay.get("final_state"),
        "replay_states_checked": replay.get("states_checked"),
        "naive_merged_actions": (naive.get("counts") or {}).get("actions"),
        "naive_plan_steps": count_plan_steps(naive_dir / "plan.txt"),
        "naive_plan": plan_lines(naive_dir / "plan.txt"),
        "naive_replay_written": (naive_dir / "replay.json").exists(),
    }


# --------------------------------------------------------------------------- summarising


def summarise(runs: list[dict]) -> dict:
    """Medians over seeds of every stage's seconds (seeds where it ended as expected) and every count."""
    block: dict[str, Any] = stage_seconds(runs, STAGES, EXPECTED_EXIT)
    for group, stages in (("total_seconds", MAIN_STAGES), ("naive_total_seconds", NAIVE_STAGES)):
        totals = [sum(run["stages"][s]["seconds"] for s in stages) for run in runs
                  if all(run["stages"][s]["exit_code"] == EXPECTED_EXIT[s] for s in stages)]
        block[group] = median(totals)
    for key in NUMERIC_COUNTS:
        block[key] = median([run.get(key) for run in runs])
    per_mode = [n for run in runs for n in (run.get("states_per_mode") or {}).values()]
    block["states_per_mode"] = median(per_mode)
    phases = sorted({p for run in runs for p in (run.get("explore_seconds_by_phase") or {})})
    block["explore_seconds_by_phase"] = {
        p: median([(run.get("explore_seconds_by_phase") or {}).get(p) for run in runs]) for p in phases
    }
    block["saturated_seeds"] = sum(1 for run in runs if run.get("saturated") is True)
    block["replay_ok_seeds"] = sum(1 for run in runs if run.get("replay_ok") is True)
    block["naive_rejected_seeds"] = sum(1 for run in runs if run.get("naive_decode_exit_code") == 6)
    block["seeds"] = len(runs)
    return block


def spread(runs: list[dict], med: dict, key: str) -> tuple[str, str]:
    """(median, min–max) cells for a numeric measure."""
    values = [run.get(key) for run in runs if run.get(key) is not None]
    if not values:
        return "—", "—"
    rng = fmt(min(values)) if min(values) == max(values) else f"{fmt(min(values))}–{fmt(max(values))}"
    return fmt(med[key]), rng


def seeds_text(runs: list[dict], pick) -> str:
    """``value`` when every seed agrees, else ``seed 1: a; seed 2: b``."""
    values = [pick(run) for run in runs]
    if all(v == values[0] for v in values):
        return values[0]
    return "; ".join(f"seed {run['seed']}: {v}" for run, v in zip(runs, values))


def measures_table(result: dict) -> list[str]:
    runs, med = result["seeds"], result["median"]
    n = len(runs)
    modes_total = len(result["door_modes"])
    rows: list[tuple[str, str, str]] = []

    def add(label: str, key: str, suffix: str = "") -> None:
        m, r = spread(runs, med, key)
        rows.append((label, m + suffix if m != "—" else m, r))

    add("door modes explored", "modes_explored", f" of {modes_total}")
    add("tree states in all", "tree_states")
    per_mode = [v for run in runs for v in (run.get("states_per_mode") or {}).values() if v is not None]
    rows.append(("tree states per mode", fmt(med["states_per_mode"]),
                 f"{min(per_mode)}–{max(per_mode)}" if per_mode and min(per_mode) != max(per_mode)
                 else (str(per_mode[0]) if per_mode else "—")))
    add("modes saturated", "modes_saturated")
    rows.append(("exploration saturated (all modes)", f"{med['saturated_seeds']}/{n} seeds",
                 "stopped_by: " + seeds_text(runs, lambda r: str(r.get("stopped_by")))))
    add("mode switches found by explore", "switches")
    add("label-changing edges", "label_changing_edges")
    add("regions", "regions")
    add("KB_M actions", "actions")
    add("  of which mode switches (non-empty `sets`)", "switch_actions")
    add("merged actions (PDDL)", "merged_actions")
    add("plan steps", "plan_steps")
    add("door operations in the replay", "door_operations")
    rows.append(("replay ok", f"{med['replay_ok_seeds']}/{n} seeds", ""))
    add("replay collisions", "replay_collisions")
    add("invariants broken in the replay", "replay_invariants_broken")
    add("naive encoding: merged actions", "naive_merged_actions")
    add("naive plan steps", "naive_plan_steps")
    rows.append(("naive plan rejected by decode (exit 6)", f"{med['naive_rejected_seeds']}/{n} seeds",
                 "exit " + seeds_text(runs, lambda r: str(r.get("naive_decode_exit_code")))))
    for stage in STAGES:
        lo, hi = med["stage_seconds_min"][stage], med["stage_seconds_max"][stage]
        cell = fmt(med["stage_seconds"][stage], 2)
        rng = f"{lo:.2f}–{hi:.2f}" if lo is not None else "—"
        if med["stage_ok_seeds"][stage] < n:
            rng += f" [{med['stage_ok_seeds'][stage]}/{n} seeds as expected]"
        rows.append((f"wall time: {stage} (s)", cell, rng))
        if stage == "explore":
            for phase, seconds in med["explore_seconds_by_phase"].items():
                rows.append((f"  explore phase: {phase} (s)", fmt(seconds, 2), ""))
    rows.append(("wall time: explore to decode (s)", fmt(med["total_seconds"], 2), ""))
    rows.append(("wall time: naive merge, plan, decode (s)", fmt(med["naive_total_seconds"], 2), ""))
    return [f"| measure | median of {n} seed{'s' if n != 1 else ''} | min–max |", "|---|---|---|",
            *(f"| {a} | {b} | {c} |" for a, b, c in rows)]


def reachable_table(result: dict) -> list[str]:
    """Rows: the door modes; columns: objects reachable from home (one column, or one per seed if they differ)."""
    runs = result["seeds"]
    cells: list[list[str]] = []  # per mode, per seed
    unsaturated: list[str] = []
    for mode in result["door_modes"]:
        row = []
        for run in runs:
            name = next((n for n, objs in (run.get("mode_objects") or {}).items() if objs == mode["objects"]), None)
            if name is None:
                row.append("not reached" if run.get("modes_explored") is not None else "—")
            else:
                row.append(", ".join(run["reachable_per_mode"][name]) or "nothing")
        cells.append(row)
        missing = [str(run["seed"]) for run in runs
                   if any(run.get("mode_objects", {}).get(n) == mode["objects"] for n in run.get("modes_not_saturated") or [])]
        unsaturated.append(", ".join(missing) or "—")
    same = all(len(set(row)) == 1 for row in cells)
    seeds = " ".join(str(run["seed"]) for run in runs)
    head = [f"reachable from home (seeds {seeds})"] if same else [f"reachable from home, seed {run['seed']}" for run in runs]
    lines = ["| mode | doors open | " + " | ".join(head) + " | not saturated in seed |",
             "|---|---|" + "---|" * len(head) + "---|"]
    for mode, row, unsat in zip(result["door_modes"], cells, unsaturated):
        open_doors = ", ".join(n for n, s in mode["objects"].items() if s == "open") or "none"
        shown = row[:1] if same else row
        lines.append(f"| `{mode['name']}` | {open_doors} | " + " | ".join(shown) + f" | {unsat} |")
    return lines


def markdown_report(result: dict) -> str:
    runs, settings = result["seeds"], result["settings"]
    budgets = sorted({run["budget"] for run in runs if run.get("budget") is not None})
    lines = [
        f"Glasshouse scene (Figures 1, 2, 6), task {settings['task']}, budget "
        f"{', '.join(map(str, budgets)) or settings['budget']} states per mode, seeds "
        f"{' '.join(str(run['seed']) for run in runs)}; ranges are min–max over seeds.",
        "",
        *measures_table(result),
        "",
        "Reachable objects per mode (explore.json `modes[].reachable`: objects touched in the mode's "
        "tree grown from home; Figure 6). \"not saturated\": an object was first touched in the last "
        "quarter of that mode's budget.",
        "",
        *reachable_table(result),
    ]
    failed = [f"seed {run['seed']}: {s} exit {run['stages'][s]['exit_code']} (expected {EXPECTED_EXIT[s]})"
              for run in runs for s in STAGES
              if run["stages"][s]["exit_code"] not in (EXPECTED_EXIT[s], None)]
    if failed:
        lines += ["", "Unexpected exits: " + "; ".join(failed) + "."]
    if len(budgets) > 1:
        lines += ["", f"Warning: the seeds ran with different budgets ({', '.join(map(str, budgets))})."]
    first = next((run for run in runs if run["seed"] == 1), runs[0] if runs else None)
    if first is not None:
        seed = first["seed"]
        ops = ", ".join(f"step {o['step']}: {o['object']} {o['from']}→{o['to']}" for o in first.get("operated") or [])
        lines += ["", f"Plan of seed {seed} ({fmt(first.get('plan_steps'))} steps; replay ok: "
                  f"{first.get('replay_ok')}; doors operated: {ops or 'none'}):", "", "```",
                  *(first.get("plan") or ["(no plan)"]), "```",
                  "", f"Naive plan of seed {seed} (`merge --naive`: KB_O alone, every object assumed reachable):",
                  "", "```", *(first.get("naive_plan") or ["(no plan)"]), "```", "",
                  f"`cpmp decode` on it: exit {first.get('naive_decode_exit_code')}, first stderr line:", "",
                  "```", first.get("naive_decode_message") or "(none)", "```"]
    return "\n".join(lines) + "\n"


def write_stage_csv(path: Path, runs: list[dict]) -> None:
    """One row per seed and stage; a skipped stage's cells are empty."""
    rows = [{"seed": run["seed"], "stage": stage,
             "wall_seconds": None if run["stages"][stage]["seconds"] is None else f"{run['stages'][stage]['seconds']:.3f}",
             "exit_code": run["stages"][stage]["exit_code"]}
            for run in runs for stage in STAGES]
    write_csv(path, rows, ["seed", "stage", "wall_seconds", "exit_code"])


def write_plot(path: Path, result: dict) -> None:
    plt = pyplot()
    med = result["median"]
    stages = list(STAGES)
    heights = [med["stage_seconds"][s] or 0.0 for s in stages]
    lower = [h - (med["stage_seconds_min"][s] if med["stage_seconds_min"][s] is not None else h)
             for s, h in zip(stages, heights)]
    upper = [(med["stage_seconds_max"][s] if med["stage_seconds_max"][s] is not None else h) - h
             for s, h in zip(stages, heights)]
    colours = ["#d9822b" if s in MAIN_STAGES else "#8a8f98" for s in stages]
    edges = ["#5c3a12" if s in MAIN_STAGES else "#3d4047" for s in stages]
    labels = [s.replace("naive_", "naive\n") for s in stages]
    fig, ax = plt.subplots(figsize=(8.5, 4.4), dpi=120)
    bars = ax.bar(labels, heights, yerr=[lower, upper], capsize=5, color=colours, edgecolor=edges)
    top = max((h + u for h, u in zip(heights, upper)), default=1.0) or 1.0
    for bar, stage, h, u in zip(bars, stages, heights, upper):
        ok = med["stage_ok_seeds"][stage]
        label = f"{h:.2f} s" if ok else "failed"
        if 0 < ok < len(result["seeds"]):
            label += f"\n({ok}/{len(result['seeds'])} seeds)"
        ax.text(bar.get_x() + bar.get_width() / 2, h + u + top * 0.015, label, ha="center", va="bottom", fontsize=8)
    settings = result["settings"]
    budgets = sorted({run["budget"] for run in result["seeds"] if run.get("budget") is not None})
    ax.set_title(f"cpmp glasshouse, task {settings['task']}, budget {', '.join(map(str, budgets)) or '?'} per mode: "
                 f"median of {len(result['seeds'])} seeds (min–max bars)\n"
                 "orange: the pipeline; grey: the naive encoding (decode expected to exit 6)", fontsize=9)
    ax.set_ylabel("wall time per stage (s)")
    ax.set_ylim(0, top * 1.12)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


# --------------------------------------------------------------------------- main


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="explore seeds (default 1 2 3)")
    parser.add_argument("--budget", type=int, default=DEFAULT_BUDGET,
                        help=f"explore's state budget per mode (default {DEFAULT_BUDGET}, as the Makefile)")
    parser.add_argument("--task", default=DEFAULT_TASK,
                        help=f"task of kb/glasshouse.tasks.yaml (default {DEFAULT_TASK})")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results folder (default bench/results)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary run folders and print where")
    args = parser.parse_args(argv)
    if args.budget < 1:
        parser.error("--budget must be positive")
    return args


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="cpmp-bench-glasshouse-"))
    try:
        say(f"glasshouse_stages: task {args.task}, budget {args.budget} per mode, seeds "
            f"{' '.join(map(str, args.seeds))}, work folder {work}")
        runs = [run_seed(work, args.task, args.budget, seed) for seed in args.seeds]
    finally:
        if args.keep:
            say(f"glasshouse_stages: kept the run folders in {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)

    result = {
        "format": "cpmp.bench.glasshouse_stages",
        "version": 1,
        "settings": {
            "seeds": args.seeds,
            "budget": args.budget,
            "task": args.task,
            "scene": "scenes/glasshouse",
            "kb": "kb/glasshouse.yaml",
            "cpmp": " ".join(cpmp_command()),
            "git": git_revision(),
            "expected_exit_codes": EXPECTED_EXIT,
        },
        "machine": machine(),
        "date": utc_now(),
        "door_modes": door_modes(),
        "seeds": runs,
    }
    result["median"] = summarise(runs)

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    stem = out / ("glasshouse_stages" + (f"_{args.task}" if args.task != DEFAULT_TASK else "")
                  + (f"_b{args.budget}" if args.budget != DEFAULT_BUDGET else ""))
    report = markdown_report(result)
    write_stage_csv(stem.with_suffix(".csv"), runs)
    write_json(stem.with_suffix(".json"), result, sort_keys=True)
    write_text(stem.with_suffix(".md"), report)
    write_plot(stem.with_suffix(".png"), result)
    sys.stdout.write(report)
    say(f"glasshouse_stages: wrote {stem}.csv, .json, .md and .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
