"""What cpmp's collision rule (docs/collision.md) costs per validity check, against the model as the file has it.

For each scene, the same random joint states (uniform in the joint box, a fixed
seed) are checked by OMPL's generated checker (``validity.ValidityChecker``) on two
models, alternating, ``--repeats`` times:

1. **rule**: the Simulator's model (``scene.collision_model``: new bitmasks,
   ignored pairs as ``<exclude>``), what explore, smoothing and replay use;
2. **file**: the MJCF compiled as it is (``scene.load_model``), what every
   check used before the rule: ``data.ncon > 0`` on the file's own bitmasks.

Also counted: how many states each model calls valid (equal for the phone and
the glasshouse, whose artifacts the rule must not change). Medians of the
per-repeat ratio rule / file; the machine is shared, so read the ratio.

    .venv/bin/python -m bench.collision_rule                  # phone, glasshouse, ur5
    .venv/bin/python -m bench.collision_rule --states 20000 --repeats 7

Writes bench/results/collision_rule.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from bench.common import RESULTS, ROOT, pyplot, save_figure, write_csv, write_json, write_text
from cpmp_cli.motion.scene import Simulator, load_model, load_scene
from cpmp_cli.motion.validity import ValidityChecker

DEFAULT_OUT = RESULTS
SCENES = ("phone", "glasshouse", "ur5")


class _FileModelSim:
    """The attributes ValidityChecker reads, over the model compiled as the file has it."""

    def __init__(self, sim: Simulator):
        import mujoco

        self.model = load_model(sim.spec.mjcf_path)
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = sim.data.qpos  # the articulated objects where the Simulator put them
        self.qpos_index = sim.qpos_index


def _time_checks(checker, states: list[list[float]]) -> tuple[float, int]:
    is_valid = checker.is_valid
    started = time.perf_counter()
    valid = sum(1 for state in states if is_valid(state))
    return time.perf_counter() - started, valid


def measure(name: str, scene: Path, count: int, repeats: int) -> dict:
    sim = Simulator(load_scene(scene))
    plain = _FileModelSim(sim)
    rng = np.random.default_rng(7)
    states = rng.uniform(sim.lower, sim.upper, size=(count, len(sim.lower))).tolist()
    rule_checker, file_checker = ValidityChecker(sim), ValidityChecker(plain)
    rows = []
    for repeat in range(repeats):
        if repeat % 2:  # alternate which goes first: warm caches and CPU frequency favour neither
            file_s, file_valid = _time_checks(file_checker, states)
            rule_s, rule_valid = _time_checks(rule_checker, states)
        else:
            rule_s, rule_valid = _time_checks(rule_checker, states)
            file_s, file_valid = _time_checks(file_checker, states)
        rows.append((rule_s, file_s, rule_valid, file_valid))
    return {
        "scene": name, "joints": len(sim.spec.joints), "states": count, "repeats": repeats,
        "ignored_pairs": len(sim.spec.ignored_pairs),
        "rule_us_per_check": round(1e6 * statistics.median(r[0] for r in rows) / count, 3),
        "file_us_per_check": round(1e6 * statistics.median(r[1] for r in rows) / count, 3),
        "ratio_median": round(statistics.median(r[0] / r[1] for r in rows), 3),
        "ratio_max": round(max(r[0] / r[1] for r in rows), 3),
        "valid_rule": rows[0][2], "valid_file": rows[0][3],
    }


def _table(results: list[dict]) -> str:
    head = ("| scene | joints | ignored pairs | states | rule µs/check | file's model µs/check | ratio (median) | "
            "ratio (max) | valid (rule) | valid (file's model) |\n|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r['scene']} | {r['joints']} | {r['ignored_pairs']} | {r['states']} | {r['rule_us_per_check']} | "
        f"{r['file_us_per_check']} | {r['ratio_median']} | {r['ratio_max']} | {r['valid_rule']} | "
        f"{r['valid_file']} |\n" for r in results)


def _plot(results: list[dict], path: Path) -> None:
    plt = pyplot()
    x = np.arange(len(results))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.bar(x - 0.2, [r["file_us_per_check"] for r in results], 0.4, label="the file's model (ncon > 0, before the rule)")
    ax.bar(x + 0.2, [r["rule_us_per_check"] for r in results], 0.4, label="the rule's model (Simulator)")
    for i, r in enumerate(results):
        ax.text(i + 0.2, r["rule_us_per_check"], f"×{r['ratio_median']}", ha="center", va="bottom")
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
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    scenes = [name for name in SCENES if (ROOT / "scenes" / name / "scene.yaml").is_file()]
    results = [measure(name, ROOT / "scenes" / name, args.states, args.repeats) for name in scenes]
    write_csv(args.out / "collision_rule.csv", results)
    write_json(args.out / "collision_rule.json", {"results": results})
    table = _table(results)
    write_text(args.out / "collision_rule.md", table)
    _plot(results, args.out / "collision_rule.png")
    print(table)


if __name__ == "__main__":
    main()
