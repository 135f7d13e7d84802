"""What the capsules' shadow cylinders (docs/collision.md) cost per validity check, and what they catch.

MuJoCo's capsule-box collider misses a capsule whose axis passes through a box
with both ends outside it; ``scene.collision_model`` therefore gives every
collision capsule a cylinder of its size, which MuJoCo's convex collision
checks. For each scene, the same random joint states (fixed seed) are checked
by the validity checker OMPL calls (``validity.ValidityChecker``) on the Simulator's model
with and without the shadows, alternating which goes first, ``--repeats``
times. Also counted: the states each model calls valid (the shadows may only
remove states: those whose link passes through a box).

    .venv/bin/python -m bench.capsule_shadow                   # phone, glasshouse, ur5
    .venv/bin/python -m bench.capsule_shadow --states 5000 --repeats 3

Writes bench/results/capsule_shadow.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from unittest import mock

import numpy as np

from bench.common import RESULTS, ROOT, pyplot, save_figure, write_csv, write_json, write_text
from cpmp_cli.motion import scene
from cpmp_cli.motion.validity import ValidityChecker

SCENES = ("phone", "glasshouse", "ur5")


def _simulators(folder: Path) -> tuple[scene.Simulator, scene.Simulator]:
    spec = scene.load_scene(folder)
    with_shadows = scene.Simulator(spec)
    with mock.patch.object(scene, "_add_capsule_shadows", lambda mj_spec: None):
        without = scene.Simulator(spec, scene._compile_spec(spec.mjcf_path, spec.ignored_pairs))
    return with_shadows, without


def _time_checks(checker, states: list[list[float]]) -> tuple[float, int]:
    is_valid = checker.is_valid
    started = time.perf_counter()
    valid = sum(1 for state in states if is_valid(state))
    return time.perf_counter() - started, valid


def measure(name: str, folder: Path, count: int, repeats: int) -> dict:
    shadowed, plain = _simulators(folder)
    states = np.random.default_rng(7).uniform(shadowed.lower, shadowed.upper, (count, len(shadowed.lower))).tolist()
    checkers = {"shadows": ValidityChecker(shadowed), "none": ValidityChecker(plain)}
    rows = []
    for repeat in range(repeats):
        order = ("shadows", "none") if repeat % 2 == 0 else ("none", "shadows")
        rows.append({kind: _time_checks(checkers[kind], states) for kind in order})
    return {
        "scene": name, "states": count, "repeats": repeats,
        "shadows": int(sum(scene.is_shadow(shadowed.model, g) for g in range(shadowed.model.ngeom))),
        "with_us_per_check": round(1e6 * statistics.median(r["shadows"][0] for r in rows) / count, 3),
        "without_us_per_check": round(1e6 * statistics.median(r["none"][0] for r in rows) / count, 3),
        "ratio_median": round(statistics.median(r["shadows"][0] / r["none"][0] for r in rows), 3),
        "valid_with": rows[0]["shadows"][1], "valid_without": rows[0]["none"][1],
    }


def _table(results: list[dict]) -> str:
    head = ("| scene | shadow cylinders | states | µs/check with | µs/check without | ratio (median) | "
            "valid with | valid without |\n|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r['scene']} | {r['shadows']} | {r['states']} | {r['with_us_per_check']} | {r['without_us_per_check']} | "
        f"{r['ratio_median']} | {r['valid_with']} | {r['valid_without']} |\n" for r in results)


def _plot(results: list[dict], path: Path) -> None:
    plt = pyplot()
    x = np.arange(len(results))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.bar(x - 0.2, [r["without_us_per_check"] for r in results], 0.4, label="capsules only (MuJoCo's capsule-box)")
    ax.bar(x + 0.2, [r["with_us_per_check"] for r in results], 0.4, label="with shadow cylinders (cpmp)")
    for i, r in enumerate(results):
        ax.text(i + 0.2, r["with_us_per_check"], f"×{r['ratio_median']}", ha="center", va="bottom")
    ax.set_xticks(x, [r["scene"] for r in results])
    ax.set_ylabel("µs per validity check (median)")
    ax.set_title("OMPL's generated checker on the same random states")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--states", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    folders = [ROOT / "scenes" / name for name in SCENES if (ROOT / "scenes" / name / "scene.yaml").is_file()]
    results = [measure(folder.name, folder, args.states, args.repeats) for folder in folders]
    write_csv(args.out / "capsule_shadow.csv", results)
    write_json(args.out / "capsule_shadow.json", {"results": results})
    table = _table(results)
    write_text(args.out / "capsule_shadow.md", table)
    _plot(results, args.out / "capsule_shadow.png")
    print(table)


if __name__ == "__main__":
    main()
