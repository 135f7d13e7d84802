"""Benchmark decode's smoothing and timing: path length and duration before and after, per scene and seed.

For each scene (phone, task call_all, explore's default budget; glasshouse,
task water_and_light, budget 10000, as ``make phone`` and ``make glasshouse``
run them) and each seed, runs explore -> extract -> merge -> plan -> decode
through the installed ``cpmp`` console script in a temporary folder and reads
from ``path.json`` the joint-space length and the timed duration of the path as
decoded on the graph (before) and after smoothing, with the scene's default
limits, and from ``replay.json`` whether the replay is ok.

    .venv/bin/python -m bench.trajectories                  # seeds 1 2 3, both scenes
    .venv/bin/python -m bench.trajectories --seeds 1 --scenes phone

Writes into --out (default bench/results/):

    trajectories.csv   one row per scene x seed: lengths (rad), durations (s), walks smoothed/rejected, replay ok
    trajectories.json  the same per seed, and per scene the medians over seeds
    trajectories.png   median length and duration before and after, per scene
    trajectories.md    the Markdown table printed to stdout

Lengths and durations are deterministic for a seed (no wall clock is measured).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from bench.common import (
    GLASSHOUSE_KB, GLASSHOUSE_SCENE, PHONE_KB, PHONE_SCENE, RESULTS, pyplot, run_cpmp, save_figure, say,
    write_csv, write_json, write_text
)

DEFAULT_OUT = RESULTS
SCENES = {  # scene -> (scene folder, KB, task, explore budget or None for cpmp's default)
    "phone": (PHONE_SCENE, PHONE_KB, "call_all", None),
    "glasshouse": (GLASSHOUSE_SCENE, GLASSHOUSE_KB, "water_and_light", 10000),
}
FIGURES = ("length_before", "length_after", "duration_before", "duration_after")


def measure(scene: str, seed: int, folder: Path) -> dict:
    scene_dir, kb, task, budget = SCENES[scene]
    run_cpmp("explore", scene_dir, "--out", folder, "--seed", seed, *(["--budget", budget] if budget else []))
    run_cpmp("extract", folder / "tree.npz")
    run_cpmp("merge", folder / "kb_m.json", "--kb", kb, "--task", task, "--out", folder / task)
    run_cpmp("plan", folder / task / "domain.pddl")
    run_cpmp("decode", folder / task / "plan.txt", "--scene", scene_dir, "--kb-m", folder / "kb_m.json")
    path = json.loads((folder / task / "path.json").read_text())
    replay = json.loads((folder / task / "replay.json").read_text())
    smoothing = path["smoothing"]
    return {
        "scene": scene, "seed": seed, "task": task, "budget": budget, "plan_steps": len(path["steps"]),
        "length_before": smoothing["before"]["length"], "length_after": smoothing["after"]["length"],
        "duration_before": smoothing["before"]["duration"], "duration_after": smoothing["after"]["duration"],
        "walks": smoothing["walks"], "smoothed": smoothing["smoothed"], "unchanged": smoothing["unchanged"],
        "rejected": smoothing["rejected"], "samples": len(path["trajectory"]["samples"]),
        "replay_ok": replay["ok"], "limits": replay["limits"],
    }


def medians(rows: list[dict]) -> dict:
    out = {key: round(statistics.median(r[key] for r in rows), 3) for key in FIGURES}
    for quantity in ("length", "duration"):  # the median of the per-seed ratios after / before
        ratios = [r[f"{quantity}_after"] / r[f"{quantity}_before"] for r in rows]
        out[f"{quantity}_ratio"] = round(statistics.median(ratios), 3)
    out["seeds"] = [r["seed"] for r in rows]
    return out


def write_plot(path: Path, summary: dict) -> None:
    plt = pyplot()
    scenes = list(summary)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), dpi=120)
    for ax, (quantity, unit) in zip(axes, (("length", "rad"), ("duration", "s"))):
        width = 0.38
        for k, (when, colour) in enumerate((("before", "#9aa5b1"), ("after", "#d9822b"))):
            heights = [summary[s][f"{quantity}_{when}"] for s in scenes]
            xs = [i + (k - 0.5) * width for i in range(len(scenes))]
            bars = ax.bar(xs, heights, width, label=f"{when} smoothing", color=colour, edgecolor="#333333")
            for bar, h in zip(bars, heights):
                ax.text(bar.get_x() + bar.get_width() / 2, h, f"{h:.1f}", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(range(len(scenes)), scenes)
        ax.set_ylabel(f"path {quantity} ({unit})")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    seeds = ", ".join(str(s) for s in next(iter(summary.values()))["seeds"])
    fig.suptitle(f"cpmp decode: smoothing and timing, median over seeds {seeds}", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def table(summary: dict) -> str:
    lines = [
        "| scene (median of seeds) | length before (rad) | length after (rad, x after/before) | duration before (s) "
        "| duration after (s, x after/before) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for scene, m in summary.items():
        lines.append(
            f"| {scene} | {m['length_before']:.1f} | {m['length_after']:.1f} (x{m['length_ratio']:.2f}) | "
            f"{m['duration_before']:.1f} | {m['duration_after']:.1f} (x{m['duration_ratio']:.2f}) |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--scenes", nargs="+", choices=sorted(SCENES), default=list(SCENES))
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="cpmp-bench-trajectories-") as tmp:
        for scene in args.scenes:
            for seed in args.seeds:
                say(f"{scene} seed {seed} ...")
                rows.append(measure(scene, seed, Path(tmp) / f"{scene}_{seed}"))
    summary = {scene: medians([r for r in rows if r["scene"] == scene]) for scene in args.scenes}
    args.out.mkdir(parents=True, exist_ok=True)
    columns = ["scene", "seed", "plan_steps", *FIGURES, "walks", "smoothed", "unchanged", "rejected", "samples",
               "replay_ok"]
    write_csv(args.out / "trajectories.csv", rows, columns, extra="ignore")
    record = {"seeds": rows, "median": summary,
              "note": "limits: scene defaults (a joint crosses its range in 4 s, full speed in 0.5 s)"}
    write_json(args.out / "trajectories.json", record, sort_keys=True)
    write_plot(args.out / "trajectories.png", summary)
    text = table(summary)
    write_text(args.out / "trajectories.md", text)
    print(text, end="")
    return 0 if all(r["replay_ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
