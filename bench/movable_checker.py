"""Does carrying movable objects slow the validity checker of scenes that have none? Before and after, side by side.

Movable objects changed the Simulator and the one validity checker
(``cpmp_cli.motion.validity``); in a scene without movable objects the
generated source is meant to be the one before. This script times the checker
of a baseline revision (``--base``, default ``main``; its ``cpmp_cli`` taken
with ``git archive``) and of this checkout on the same OMPL-free states
(uniform in the joint box, a fixed seed), collision-only and label-keeping,
for phone, glasshouse and UR5. Each measurement is a fresh process (two
``cpmp_cli`` versions cannot share one); the two versions alternate, the
order rotating, ``--repeats`` times, so a busy moment of the shared machine
falls on both. Reported: per version the median µs per check, and the median
of the per-repeat ratios this / base.

    .venv/bin/python -m bench.movable_checker
    .venv/bin/python -m bench.movable_checker --states 20000 --repeats 9 --base 1f53183

Writes movable_checker.csv / .json / .md / .png into --out (default bench/results/).
Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from bench.common import (
    RESULTS, ROOT, git_revision, machine, pyplot, save_figure, say, utc_now, write_csv, write_json, write_text,
)

SCENES = {"phone": ROOT / "scenes" / "phone", "glasshouse": ROOT / "scenes" / "glasshouse", "ur5": ROOT / "scenes" / "ur5"}
VARIANTS = ("collision", "label")

# Run in a fresh process with one cpmp_cli first on sys.path: times the checker on seeded states.
PROBE = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
from cpmp_cli.motion.scene import Simulator, load_scene
from cpmp_cli.motion.validity import ValidityChecker
sim = Simulator(load_scene(sys.argv[2]))
count, variant = int(sys.argv[3]), sys.argv[4]
states = [list(map(float, q)) for q in np.random.default_rng(7).uniform(sim.lower, sim.upper, size=(count, len(sim.lower)))]
checker = ValidityChecker(sim, keep_label=variant == "label")
if variant == "label":
    checker.keep(int(np.bincount(sim.label_masks(np.array(states))).argmax()))
answers = [checker.is_valid(s) for s in states[:200]]  # warm up
best = float("inf")
for _ in range(3):
    start = time.perf_counter()
    answers = [checker.is_valid(s) for s in states]
    best = min(best, time.perf_counter() - start)
print(json.dumps({"us_per_check": best / count * 1e6, "valid": sum(answers)}))
"""


def base_tree(revision: str, folder: Path) -> Path:
    """The baseline's cpmp_cli, extracted from git into ``folder``."""
    archive = subprocess.run(["git", "archive", revision, "cpmp_cli"], cwd=ROOT, capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def probe(tree: Path, scene: Path, states: int, variant: str) -> dict:
    done = subprocess.run([sys.executable, "-c", PROBE, str(tree), str(scene), str(states), variant],
                          capture_output=True, text=True, cwd=tree)
    if done.returncode != 0:
        raise SystemExit(f"movable_checker: the probe failed in {tree}: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default=None, help="the baseline revision (default: where this branch left main)")
    parser.add_argument("--states", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = ["git", "rev-parse", args.base] if args.base else ["git", "merge-base", "HEAD", "main"]
    base_revision = subprocess.run(base, cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    rows, summary = [], []
    with tempfile.TemporaryDirectory(prefix="cpmp-checker-") as work:
        trees = {"base": base_tree(base_revision, Path(work)), "this": ROOT}
        for name in args.scenes:
            for variant in VARIANTS:
                say(f"movable_checker: {name}, {variant} ...")
                runs = {"base": [], "this": []}
                for repeat in range(args.repeats):
                    order = ("base", "this") if repeat % 2 == 0 else ("this", "base")
                    for version in order:
                        result = probe(trees[version], SCENES[name], args.states, variant)
                        runs[version].append(result)
                        rows.append({"scene": name, "variant": variant, "repeat": repeat, "version": version,
                                     "us_per_check": round(result["us_per_check"], 4), "valid": result["valid"]})
                if {r["valid"] for r in runs["base"]} != {r["valid"] for r in runs["this"]}:
                    raise SystemExit(f"movable_checker: {name} {variant}: the two checkers disagree on the states")
                ratios = [t["us_per_check"] / b["us_per_check"] for t, b in zip(runs["this"], runs["base"])]
                summary.append({
                    "scene": name, "variant": variant,
                    "base_us": round(statistics.median(r["us_per_check"] for r in runs["base"]), 3),
                    "this_us": round(statistics.median(r["us_per_check"] for r in runs["this"]), 3),
                    "ratio_median": round(statistics.median(ratios), 4),
                    "ratio_min": round(min(ratios), 4), "ratio_max": round(max(ratios), 4),
                })
    stem = args.out / "movable_checker"
    write_csv(stem.with_suffix(".csv"), rows)
    write_json(stem.with_suffix(".json"), {"benchmark": "movable_checker", "date": utc_now(), "revision": git_revision(),
                                           "base": base_revision, "machine": machine(),
                                           "settings": {"states": args.states, "repeats": args.repeats},
                                           "summary": summary, "runs": rows})
    text = (f"# The validity checker before and after movable objects (scenes without any)\n\n"
            f"`python -m bench.movable_checker`: base {base_revision[:10]}, {args.states} states, {args.repeats} repeats "
            "alternating; µs per check are medians, the ratio is this / base per repeat (median, min, max).\n\n"
            "| scene | checker | base µs | this µs | ratio | min | max |\n|---|---|---|---|---|---|---|\n"
            + "".join(f"| {s['scene']} | {s['variant']} | {s['base_us']} | {s['this_us']} | {s['ratio_median']} "
                      f"| {s['ratio_min']} | {s['ratio_max']} |\n" for s in summary))
    write_text(stem.with_suffix(".md"), text)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    labels = [f"{s['scene']}\n{s['variant']}" for s in summary]
    ax.bar(range(len(summary)), [s["ratio_median"] for s in summary],
           yerr=[[s["ratio_median"] - s["ratio_min"] for s in summary], [s["ratio_max"] - s["ratio_median"] for s in summary]])
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xticks=range(len(summary)), xticklabels=labels, ylabel="this / base (µs per check)",
           title="validity checker, scenes without movable objects")
    fig.tight_layout()
    save_figure(fig, stem.with_suffix(".png"), dpi=110)
    print(text)


if __name__ == "__main__":
    main()
