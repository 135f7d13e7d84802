#!/usr/bin/env python3
"""Why cpmp's validity checker is generated code: its speed against the ways without ``exec``, side by side.

``cpmp_cli.motion.validity.ValidityChecker`` is the one function OMPL calls
for every state explore, the label connector and the path simplifier check.
It is generated with one ``qpos[k] = state[i]`` line per joint. This script
checks the same OMPL states (allocated by OMPL, uniform in the joint box, a
fixed seed) with it and with checkers written without generated code, in one
process, ``--repeats`` times, in chunks of ``--chunk`` states that every
checker checks in turn (the order rotating chunk by chunk):

- **generated**: ``ValidityChecker`` (what cpmp runs);
- **itemgetter**: ``qpos[a:b] = itemgetter(0, .., d-1)(state)`` (joints contiguous in qpos only);
- **slice**: ``qpos[a:b] = state[0:d]`` (the state's slice is a Python list);
- **index array**: ``qpos[index] = state[0:d]`` (what the label connector's and the simplifier's
  own checkers did before there was one);
- **loop**: ``for i, k in joints: qpos[k] = state[i]``;
- **no check** (``return True``): the cost of calling a Python function, the floor.

Three variants are measured: collision only (explore's RRT); label-keeping
(collision-free *and* the label asked, the connector's and the simplifier's),
asked for the most common label of the states, so most states reach MuJoCo's
collision test; and the assignment alone (state to qpos, no MuJoCo call: the
only part in which the checkers differ, so the least noisy comparison). Every checker must give the same answer on every state (the
script stops otherwise). µs per check and the ratio checker / generated are
medians over chunks (the ratio's quartiles too): a chunk takes about a
millisecond, so most run undisturbed, and a busy moment of the shared machine
falls on both sides of a ratio. Read the ratios.

    .venv/bin/python bench/validity_checker.py                      # phone, glasshouse, ur5
    .venv/bin/python bench/validity_checker.py --states 20000 --repeats 9

Writes bench/results/validity_checker.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import csv
import json
import operator
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cpmp_cli.motion.rrt import joint_space_information  # noqa: E402
from cpmp_cli.motion.scene import Simulator, load_scene  # noqa: E402
from cpmp_cli.motion.validity import ValidityChecker  # noqa: E402

DEFAULT_OUT = ROOT / "bench" / "results"
SCENES = ("phone", "glasshouse", "ur5")
GENERATED = "generated"


class _Label:
    """The label a label-keeping closure asks for (None: collision only), read at every call, as cpmp's checker does."""

    def __init__(self, label: int | None):
        self.label = label
        self.checks = 0


def _closure(sim, how: str, box: _Label, variant: str):
    """A checker without generated code: ``how`` says how the OMPL state reaches MuJoCo's qpos.

    Each body is written out in full, as a hand-written checker would be (a
    shared helper would add a Python call per check to these and not to the
    generated one). ``variant`` 'assignment' stops after the assignment (no
    MuJoCo call): the part in which the checkers differ, measured alone.
    """
    import mujoco

    model, data = sim.model, sim.data
    qpos, index, d = data.qpos, sim.qpos_index, len(sim.qpos_index)
    kinematics, collision, label_mask = mujoco.mj_kinematics, mujoco.mj_collision, sim.label_mask
    first = int(index[0])
    span = slice(first, first + d)
    contiguous = np.array_equal(index, np.arange(first, first + d))
    pick = operator.itemgetter(*range(d)) if d > 1 else (lambda s: (s[0],))
    joints = tuple((i, int(k)) for i, k in enumerate(index))
    if how in ("itemgetter", "slice") and not contiguous:
        return None

    # ---- itemgetter: qpos[a:b] = itemgetter(0, .., d-1)(state)
    def itemgetter_assignment(state):
        box.checks += 1
        qpos[span] = pick(state)
        return True

    def itemgetter_collision(state):
        box.checks += 1
        qpos[span] = pick(state)
        kinematics(model, data)
        collision(model, data)
        return data.ncon == 0

    def itemgetter_label(state):
        box.checks += 1
        qpos[span] = pick(state)
        kinematics(model, data)
        if box.label is not None and label_mask() != box.label:
            return False
        collision(model, data)
        return data.ncon == 0

    # ---- slice: qpos[a:b] = state[0:d]
    def slice_assignment(state):
        box.checks += 1
        qpos[span] = state[0:d]
        return True

    def slice_collision(state):
        box.checks += 1
        qpos[span] = state[0:d]
        kinematics(model, data)
        collision(model, data)
        return data.ncon == 0

    def slice_label(state):
        box.checks += 1
        qpos[span] = state[0:d]
        kinematics(model, data)
        if box.label is not None and label_mask() != box.label:
            return False
        collision(model, data)
        return data.ncon == 0

    # ---- index array: qpos[index] = state[0:d] (the connector's and the simplifier's checkers before)
    def index_assignment(state):
        box.checks += 1
        qpos[index] = state[0:d]
        return True

    def index_collision(state):
        box.checks += 1
        qpos[index] = state[0:d]
        kinematics(model, data)
        collision(model, data)
        return data.ncon == 0

    def index_label(state):
        box.checks += 1
        qpos[index] = state[0:d]
        kinematics(model, data)
        if box.label is not None and label_mask() != box.label:
            return False
        collision(model, data)
        return data.ncon == 0

    # ---- loop: for i, k in joints: qpos[k] = state[i]
    def loop_assignment(state):
        box.checks += 1
        for i, k in joints:
            qpos[k] = state[i]
        return True

    def loop_collision(state):
        box.checks += 1
        for i, k in joints:
            qpos[k] = state[i]
        kinematics(model, data)
        collision(model, data)
        return data.ncon == 0

    def loop_label(state):
        box.checks += 1
        for i, k in joints:
            qpos[k] = state[i]
        kinematics(model, data)
        if box.label is not None and label_mask() != box.label:
            return False
        collision(model, data)
        return data.ncon == 0

    prefix = {"itemgetter": "itemgetter", "slice": "slice", "index array": "index", "loop": "loop"}[how]
    suffix = {"assignment": "assignment", "collision": "collision", "label-keeping": "label"}[variant]
    return locals()[f"{prefix}_{suffix}"]


def _generated_assignment(sim):
    """The generated checker's assignment lines alone, made as ``validity._generate`` makes them."""
    lines = "".join(f"    qpos[{int(at)}] = state[{i}]\n" for i, at in enumerate(sim.qpos_index))
    source = "def assign(state):\n    box.checks += 1\n" + lines + "    return True\n"
    scope = {"box": _Label(None), "qpos": sim.data.qpos}
    exec(compile(source, "<bench assignment>", "exec"), scope)  # fixed source, as validity.py makes it
    return scope["assign"]


def _no_check(_state) -> bool:
    return True


def _checkers(sim, variant: str, label: int | None) -> dict:
    """The checkers of a variant, the generated one first: cpmp's own, or for 'assignment' its assignment lines."""
    assign_only = variant == "assignment"
    if assign_only:
        out = {GENERATED: _generated_assignment(sim)}
    else:
        generated = ValidityChecker(sim, keep_label=label is not None)
        generated.label = label
        out = {GENERATED: generated.is_valid}
    for how in ("itemgetter", "slice", "index array", "loop"):
        fn = _closure(sim, how, _Label(label), variant)
        if fn is not None:
            out[how] = fn
    out["no check"] = _no_check
    return out


def _time(fn, states) -> tuple[float, list[bool]]:
    answers = []
    keep = answers.append
    started = time.perf_counter()
    for state in states:
        keep(fn(state))
    return time.perf_counter() - started, answers


def _rounds(checkers: dict, states: list, repeats: int, chunk: int, where: str) -> tuple[dict, dict, int]:
    """Per chunk: seconds per check and the ratio to the generated checker, every checker on the same chunk in turn.

    The states go in chunks of ``chunk``; each chunk is checked by every
    checker, in an order that rotates chunk by chunk, before the next chunk:
    on a shared machine a busy moment then falls on all checkers alike. Every
    checker must answer as the generated one does on every state.
    """
    names = list(checkers)
    per_check = {n: [] for n in names}
    ratios = {n: [] for n in names}
    valid = 0
    turn = 0
    for repeat in range(repeats):
        for at in range(0, len(states), chunk):
            part = states[at : at + chunk]
            order = names[turn % len(names):] + names[: turn % len(names)]
            turn += 1
            took, answers = {}, {}
            for n in order:
                took[n], answers[n] = _time(checkers[n], part)
            for n in names:
                per_check[n].append(took[n] / len(part))
                ratios[n].append(took[n] / took[GENERATED])
                if n != "no check" and answers[n] != answers[GENERATED]:
                    raise SystemExit(f"{where}: checker '{n}' disagrees with the generated one")
            if repeat == 0:
                valid += sum(answers[GENERATED])
    return per_check, ratios, valid


def measure(name: str, scene: Path, count: int, repeats: int, chunk: int) -> list[dict]:
    sim = Simulator(load_scene(scene))
    space, si = joint_space_information(sim, 0.01, _no_check)
    d = len(sim.lower)
    rng = np.random.default_rng(7)
    configurations = rng.uniform(sim.lower, sim.upper, size=(count, d))
    states = []
    for q in configurations:  # real OMPL states: their __getitem__ is what the checkers pay for
        state = si.allocState()
        state[0:d] = q.tolist()
        states.append(state)
    masks = sim.label_masks(configurations)
    common = int(np.bincount(masks).argmax())
    rows = []
    for variant, label in (("assignment", None), ("collision", None), ("label-keeping", common)):
        per_check, ratios, valid = _rounds(_checkers(sim, variant, label), states, repeats, chunk, f"{name} {variant}")
        for n in per_check:
            median = statistics.median(per_check[n])
            rows.append({
                "scene": name, "variant": variant, "checker": n, "joints": d, "states": count, "repeats": repeats,
                "chunk": chunk, "label": "" if label is None else label, "valid": "" if n == "no check" else valid,
                "us_per_check": round(1e6 * median, 3),
                "checks_per_second": round(1 / median),
                "ratio_to_generated": round(statistics.median(ratios[n]), 3),
                "ratio_q1": round(float(np.percentile(ratios[n], 25)), 3),
                "ratio_q3": round(float(np.percentile(ratios[n], 75)), 3),
            })
    del states, si, space
    return rows


def _table(rows: list[dict]) -> str:
    head = ("| scene | variant | checker | µs/check (median) | checks/s | ratio to generated (median) | "
            "ratio quartiles | valid states |\n|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r['scene']} ({r['joints']} joints) | {r['variant']} | {r['checker']} | {r['us_per_check']} | "
        f"{r['checks_per_second']} | {r['ratio_to_generated']} | {r['ratio_q1']}–{r['ratio_q3']} | {r['valid']} |\n"
        for r in rows)


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys((r["scene"], r["variant"]) for r in rows))  # in the table's order
    checkers = [c for c in dict.fromkeys(r["checker"] for r in rows) if c != "no check"]
    width = 0.8 / len(checkers)
    fig, ax = plt.subplots(figsize=(9, 5))
    for k, checker in enumerate(checkers):
        values = []
        for scene, variant in groups:
            match = [r for r in rows if (r["scene"], r["variant"], r["checker"]) == (scene, variant, checker)]
            values.append(match[0]["ratio_to_generated"] if match else np.nan)
        ax.bar(np.arange(len(groups)) + (k - (len(checkers) - 1) / 2) * width, values, width, label=checker)
    ax.axhline(1.0, color="black", linewidth=0.8)
    ax.set_xticks(np.arange(len(groups)), [f"{s}\n{v}" for s, v in groups], fontsize=8)
    ax.set_ylabel("time per check / generated checker's (median)")
    ax.set_ylim(bottom=0.8)
    ax.set_title("OMPL validity checkers on the same states: generated code vs none")
    ax.legend(fontsize=8, ncol=len(checkers), loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _describe() -> str:
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True,
                              text=True, check=False).stdout.strip()
    except OSError:
        return ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--states", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--chunk", type=int, default=100, help="states checked by one checker before the next takes its turn")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    scenes = [name for name in SCENES if (ROOT / "scenes" / name / "scene.yaml").is_file()]
    rows = [row for name in scenes for row in measure(name, ROOT / "scenes" / name, args.states, args.repeats, args.chunk)]
    with open(args.out / "validity_checker.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    settings = {"states": args.states, "repeats": args.repeats, "chunk": args.chunk, "git": _describe(), "python": platform.python_version(),
                "machine": platform.machine(), "cpus": __import__("os").cpu_count()}
    (args.out / "validity_checker.json").write_text(json.dumps({"settings": settings, "results": rows}, indent=2) + "\n")
    table = _table(rows)
    (args.out / "validity_checker.md").write_text(table)
    _plot(rows, args.out / "validity_checker.png")
    print(table)


if __name__ == "__main__":
    main()
