"""Benchmark the phone scene stage by stage, for the report table in README.md.

For each seed, runs explore -> extract -> merge -> plan -> decode through the
installed ``cpmp`` console script (one subprocess per stage, in a temporary
folder), times each stage's wall clock, and reads the counts the paper's §7
reports (tree states, label-changing edges, actions) and the rest of the
pipeline's outcome (regions, buttons touched, plan steps, replay) from the
stages' own artifacts.

    .venv/bin/python -m bench.phone_stages                     # 5 joints, seeds 1 2 3
    .venv/bin/python -m bench.phone_stages --joints 7 --seeds 1 2 --budget 80000

Writes into --out (default bench/results/), for N joints:

    phone_stages_<N>j[_b<budget>].csv   one row per seed x stage: joints, seed, stage, wall_seconds, exit_code
    phone_stages_<N>j.json  per seed: counts and per-stage seconds; a `median` block over seeds
    phone_stages_<N>j.png   median wall time per stage, min-max error bars
    phone_stages_<N>j.md    the Markdown table printed to stdout

A stage that exits non-zero is recorded with its exit code (the stages after it
are skipped for that seed: their CSV cells are empty); it does not stop the
benchmark. Timings are wall clock on whatever machine runs this, including each
subprocess's start-up (Python and library imports): read medians, not single runs.
Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Optional

from bench.common import (
    PHONE_KB, PHONE_SCENE, RESULTS, count_plan_steps, cpmp_command, fmt, generate_phone, git_revision,
    machine, median, pyplot, read_json, run_chain, save_figure, say, stage_seconds, utc_now, write_csv,
    write_json, write_text
)

DEFAULT_OUT = RESULTS
DEFAULT_JOINTS = 5  # the committed scenes/phone is the 5-joint arm
STAGES = ("explore", "extract", "merge", "plan", "decode")

# What §7 of the paper reports, per table row (the paper gives no timings).
PAPER = {
    "tree_states": "80000",
    "label_changing_edges": "33",
    "actions": "8 for 8 buttons",
    "regions": "n/a",
    "merged_actions": "n/a",
    "touched": "8 of 8 (implied)",
    "plan_steps": "not reported",
    "replay_ok": "shown in simulation (Fig. 8)",
}
# Counts whose median the JSON's `median` block holds.
NUMERIC_COUNTS = (
    "tree_states", "vertices", "edges", "label_changing_edges", "regions", "actions",
    "objects", "touched", "unreachable", "merged_actions", "propositions", "rules_kept",
    "rules_dropped", "plan_steps", "replay_collisions", "replay_events", "replay_states_checked",
)


# --------------------------------------------------------------------------- running


def stage_commands(seed_dir: Path, scene: Path, task: str, budget: Optional[int], seed: int) -> dict:
    """The command line of every stage, as the Makefile chains them."""
    task_dir = seed_dir / task
    explore = ["explore", str(scene), "--out", str(seed_dir), "--seed", str(seed)]
    if budget is not None:
        explore += ["--budget", str(budget)]
    return {
        "explore": explore,
        "extract": ["extract", str(seed_dir / "tree.npz"), "--out", str(seed_dir)],
        "merge": ["merge", str(seed_dir / "kb_m.json"), "--kb", str(PHONE_KB), "--task", task,
                  "--out", str(task_dir)],
        "plan": ["plan", str(task_dir / "domain.pddl"), "--out", str(task_dir)],
        "decode": ["decode", str(task_dir / "plan.txt"), "--scene", str(scene),
                   "--kb-m", str(seed_dir / "kb_m.json"), "--out", str(task_dir)],
    }


def run_seed(work: Path, scene: Path, task: str, budget: Optional[int], seed: int) -> dict:
    """Every stage for one seed; a failing stage skips the ones after it."""
    seed_dir = work / f"seed_{seed}"
    seed_dir.mkdir(parents=True)

    def progress(stage: str, entry: dict, log: Path) -> None:
        if entry["exit_code"] is None:
            say(f"  seed {seed} {stage:8s} skipped ({entry['skipped_after']} failed)")
        else:
            say(f"  seed {seed} {stage:8s} {entry['seconds']:8.2f} s  exit {entry['exit_code']}  {entry['message']}")

    stages = run_chain(stage_commands(seed_dir, scene, task, budget, seed), seed_dir, progress=progress)
    record = {"seed": seed, "stages": stages, "ok": all(entry["exit_code"] == 0 for entry in stages.values())}
    record.update(read_counts(seed_dir, seed_dir / task))
    return record


def read_counts(seed_dir: Path, task_dir: Path) -> dict:
    """The counts of one run, from whichever artifacts its stages wrote (None when absent)."""
    explore = read_json(seed_dir / "explore.json") or {}
    kb_m = read_json(seed_dir / "kb_m.json") or {}
    merge = read_json(task_dir / "merge.json") or {}
    replay = read_json(task_dir / "replay.json") or {}
    merge_counts = merge.get("counts") or {}

    def length(record: dict, key: str) -> Optional[int]:
        value = record.get(key)
        return len(value) if isinstance(value, (list, dict)) else None

    objects = kb_m.get("objects")
    if objects is None and explore:
        objects = explore.get("touched", []) + explore.get("unreachable", [])
    touched = kb_m.get("touched", explore.get("touched"))
    unreachable = kb_m.get("unreachable", explore.get("unreachable"))
    return {
        "budget": (explore.get("settings") or {}).get("budget"),
        "tree_states": explore.get("states"),
        "vertices": explore.get("vertices"),
        "edges": explore.get("edges"),
        "saturated": explore.get("saturated"),
        "explore_seconds_reported": explore.get("seconds"),
        "explore_seconds_by_phase": explore.get("seconds_by_phase"),
        "label_changing_edges": kb_m.get("label_changing_edges", explore.get("label_changing_edges")),
        "regions": length(kb_m, "regions"),
        "actions": length(kb_m, "actions"),
        "objects": len(objects) if objects is not None else None,
        "touched": len(touched) if touched is not None else None,
        "unreachable": len(unreachable) if unreachable is not None else None,
        "unreachable_objects": unreachable,
        "merged_actions": merge_counts.get("actions"),
        "propositions": merge_counts.get("propositions"),
        "rules_kept": merge_counts.get("rules_kept"),
        "rules_dropped": merge_counts.get("rules_dropped"),
        "plan_steps": count_plan_steps(task_dir / "plan.txt"),
        "replay_ok": replay.get("ok"),
        "replay_goal_reached": replay.get("goal_reached"),
        "replay_events_match": replay.get("events_match"),
        "replay_collisions": replay.get("collisions"),
        "replay_events": length(replay, "events"),
        "replay_states_checked": replay.get("states_checked"),
    }


def prepare_scene(joints: int, work: Path) -> tuple[Path, Optional[float]]:
    """The committed scene for 5 joints; otherwise one generated into the work folder (and its seconds)."""
    if joints == DEFAULT_JOINTS:
        return PHONE_SCENE, None
    start = time.perf_counter()
    scene = generate_phone(joints, work / "scene")
    return scene, round(time.perf_counter() - start, 3)


# --------------------------------------------------------------------------- summarising


def summarise(runs: list[dict]) -> dict:
    """Medians over seeds of every stage's seconds (successful runs of it) and every count."""
    block: dict[str, Any] = stage_seconds(runs, STAGES)
    totals = [sum(run["stages"][s]["seconds"] for s in STAGES) for run in runs if run["ok"]]
    block["total_seconds"] = median(totals)
    for key in NUMERIC_COUNTS:
        block[key] = median([run.get(key) for run in runs])
    phases = sorted({p for run in runs for p in (run.get("explore_seconds_by_phase") or {})})
    block["explore_seconds_by_phase"] = {
        p: median([(run.get("explore_seconds_by_phase") or {}).get(p) for run in runs]) for p in phases
    }
    block["replay_ok_seeds"] = sum(1 for run in runs if run.get("replay_ok") is True)
    block["seeds"] = len(runs)
    return block


def markdown_table(result: dict) -> str:
    runs, med, settings = result["seeds"], result["median"], result["settings"]
    n = len(runs)
    budgets = sorted({run["budget"] for run in runs if run.get("budget") is not None})
    budget_text = ", ".join(map(str, budgets)) or "?"
    if settings["budget"] is None:
        budget_text += " (cpmp's default)"
    never = sorted({o for run in runs for o in (run.get("unreachable_objects") or [])})
    failed = [f"seed {run['seed']}: {s} exit {run['stages'][s]['exit_code']}"
              for run in runs for s in STAGES if run["stages"][s]["exit_code"] not in (0, None)]

    def spread(key: str) -> str:
        values = [run.get(key) for run in runs if run.get(key) is not None]
        if not values:
            return "—"
        text = fmt(med[key])
        return text if min(values) == max(values) else f"{text} ({fmt(min(values))}–{fmt(max(values))})"

    objects = fmt(med["objects"])
    touched = f"{spread('touched')} of {objects}"
    if never:
        touched += f"; never touched in some seed: {', '.join(never)}"
    replay = f"{med['replay_ok_seeds']}/{n} seeds"
    collisions = [run.get("replay_collisions") for run in runs if run.get("replay_collisions") is not None]
    if collisions:
        replay += f", {sum(collisions)} collisions"
    rows = [
        ("tree states", PAPER["tree_states"], spread("tree_states")),
        ("label-changing edges", PAPER["label_changing_edges"], spread("label_changing_edges")),
        ("actions (KB_M)", PAPER["actions"], f"{spread('actions')} for {objects} buttons"),
        ("regions", PAPER["regions"], spread("regions")),
        ("buttons touched", PAPER["touched"], touched),
        ("merged actions (PDDL)", PAPER["merged_actions"], spread("merged_actions")),
        ("plan steps", PAPER["plan_steps"], spread("plan_steps")),
        ("replay ok", PAPER["replay_ok"], replay),
    ]
    for stage in STAGES:
        lo, hi = med["stage_seconds_min"][stage], med["stage_seconds_max"][stage]
        cell = fmt(med["stage_seconds"][stage], 2)
        if lo is not None and n > 1:
            cell += f" ({lo:.2f}–{hi:.2f})"
        if med["stage_ok_seeds"][stage] < n:
            cell += f" [{med['stage_ok_seeds'][stage]}/{n} seeds ok]"
        rows.append((f"wall time: {stage} (s)", "not reported", cell))
        if stage == "explore":
            for phase, seconds in med["explore_seconds_by_phase"].items():
                rows.append((f"  explore phase: {phase} (s)", "not reported", fmt(seconds, 2)))
    rows.append(("wall time: all stages (s)", "not reported", fmt(med["total_seconds"], 2)))

    header = f"cpmp (median of {n} seed{'s' if n != 1 else ''})"
    lines = [
        f"Phone scene, {settings['joints']} joints, task {settings['task']}, budget {budget_text}, "
        f"seeds {' '.join(str(run['seed']) for run in runs)}; ranges are min–max over seeds.",
        "",
        f"| measure | paper (§7) | {header} |",
        "|---|---|---|",
        *(f"| {a} | {b} | {c} |" for a, b, c in rows),
    ]
    if len(budgets) > 1:
        lines += ["", f"Warning: the seeds ran with different budgets ({', '.join(map(str, budgets))}); "
                  "did cpmp's default change during the run? The medians mix them."]
    if failed:
        lines += ["", "Failed stages: " + "; ".join(failed) + "."]
    return "\n".join(lines) + "\n"


def write_stage_csv(path: Path, joints: int, runs: list[dict]) -> None:
    """One row per seed and stage; a skipped stage's cells are empty."""
    rows = []
    for run in runs:
        for stage in STAGES:
            entry = run["stages"][stage]
            rows.append({"joints": joints, "seed": run["seed"], "stage": stage,
                         "wall_seconds": None if entry["seconds"] is None else f"{entry['seconds']:.3f}",
                         "exit_code": entry["exit_code"]})
    write_csv(path, rows, ["joints", "seed", "stage", "wall_seconds", "exit_code"])


def write_plot(path: Path, result: dict) -> None:
    plt = pyplot()
    med = result["median"]
    stages = list(STAGES)
    heights = [med["stage_seconds"][s] or 0.0 for s in stages]
    lower = [h - (med["stage_seconds_min"][s] if med["stage_seconds_min"][s] is not None else h)
             for s, h in zip(stages, heights)]
    upper = [(med["stage_seconds_max"][s] if med["stage_seconds_max"][s] is not None else h) - h
             for s, h in zip(stages, heights)]
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    bars = ax.bar(stages, heights, yerr=[lower, upper], capsize=6, color="#d9822b", edgecolor="#5c3a12")
    top = max((h + u for h, u in zip(heights, upper)), default=1.0) or 1.0
    for bar, stage, h, u in zip(bars, stages, heights, upper):
        ok = med["stage_ok_seeds"][stage]
        label = f"{h:.2f} s" if ok else "failed"
        ax.text(bar.get_x() + bar.get_width() / 2, h + u + top * 0.015, label, ha="center", va="bottom", fontsize=9)
    settings = result["settings"]
    budgets = sorted({run["budget"] for run in result["seeds"] if run.get("budget") is not None})
    ax.set_title(f"cpmp phone scene, {settings['joints']} joints, budget {', '.join(map(str, budgets)) or '?'}: "
                 f"median of {len(result['seeds'])} seeds (min–max bars)", fontsize=10)
    ax.set_ylabel("wall time per stage (s)")
    ax.set_ylim(0, top * 1.12)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


# --------------------------------------------------------------------------- main


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--joints", type=int, default=DEFAULT_JOINTS,
                        help="arm joints (default 5, the committed scene; others are generated)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="explore seeds (default 1 2 3)")
    parser.add_argument("--budget", type=int, default=None,
                        help="explore's state budget (default: cpmp's own default, not passed)")
    parser.add_argument("--task", default="call_all", help="task of kb/phone.tasks.yaml (default call_all)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results folder (default bench/results)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary run folders and print where")
    args = parser.parse_args(argv)
    if args.joints < 2:
        parser.error("--joints must be at least 2")
    return args


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix=f"cpmp-bench-{args.joints}j-"))
    try:
        scene, generate_seconds = prepare_scene(args.joints, work)
        say(f"phone_stages: {args.joints} joints, seeds {' '.join(map(str, args.seeds))}, "
            f"scene {scene}, work folder {work}")
        runs = [run_seed(work, scene, args.task, args.budget, seed) for seed in args.seeds]
    finally:
        if args.keep:
            say(f"phone_stages: kept the run folders in {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)

    result = {
        "format": "cpmp.bench.phone_stages",
        "version": 1,
        "settings": {
            "joints": args.joints,
            "seeds": args.seeds,
            "budget": args.budget,
            "task": args.task,
            "scene": "scenes/phone" if args.joints == DEFAULT_JOINTS else f"generate.py --joints {args.joints}",
            "scene_generation_seconds": generate_seconds,
            "cpmp": " ".join(cpmp_command()),
            "git": git_revision(),
        },
        "machine": machine(),
        "date": utc_now(),
        "paper": PAPER,
        "seeds": runs,
    }
    result["median"] = summarise(runs)

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    stem = out / (f"phone_stages_{args.joints}j" + (f"_b{args.budget}" if args.budget else ""))
    table = markdown_table(result)
    write_stage_csv(stem.with_suffix(".csv"), args.joints, runs)
    write_json(stem.with_suffix(".json"), result, sort_keys=True)
    write_text(stem.with_suffix(".md"), table)
    write_plot(stem.with_suffix(".png"), result)
    sys.stdout.write(table)
    say(f"phone_stages: wrote {stem}.csv, .json, .md and .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
