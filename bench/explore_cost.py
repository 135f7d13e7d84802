"""The explorer's cost per collision-checked state against MuJoCo's own, in one process.

For each scene and explorer, repeated ``--repeats`` times, alternating:

1. **explorer**: ``rrt.grow_tree`` exactly as ``cpmp explore`` runs it (OMPL's
   RRT, the Python validity checker, the labelling recorder, the parent
   mapping), timed; its validity checks counted;
2. **recording**: the same growth again from the same task seed (``rrt.reseed``
   makes it repeat exactly), with a checker that also keeps every state it is
   asked about, to know *which* states the explorer checked;
3. **plain loop**: ``mj_kinematics`` + ``mj_collision`` over those states, the
   least any explorer using MuJoCo can spend on them, timed.

4. **OMPL alone**: OMPL's RRT over the same joint box, as many states, with a
   checker that does nothing: what OMPL itself costs per check (its
   nearest-neighbour query per extension grows with the joints).

The ratio explorer / plain loop is what OMPL, the Python crossing and our
bookkeeping add on top of MuJoCo per state; explorer / (plain loop + OMPL
alone) is what cpmp's own code adds. Medians over repeats, timed by the
process's CPU time (``CLOCK``); the machine is shared, so read ratios (measured
side by side), not absolute times.

    .venv/bin/python -m bench.explore_cost                 # phone 5 and 9 joints, glasshouse; uniform and adaptive
    .venv/bin/python -m bench.explore_cost --repeats 3 --budget 10000
    .venv/bin/python -m bench.explore_cost --scenes phone-5   # one scene

Writes bench/results/explore_cost.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import (
    GLASSHOUSE_SCENE, PHONE_SCENE, RESULTS, generate_phone, git_revision, machine, pyplot, save_figure, utc_now,
    write_csv, write_json, write_text
)
from cpmp_cli.motion import rrt
from cpmp_cli.motion.explore import ExploreSettings, task_seed
from cpmp_cli.motion.scene import Simulator, load_scene

DEFAULT_OUT = RESULTS
# Every timing here is this process's CPU time: on the shared machine it leaves out the time other
# processes held the CPU. By wall clock, under a load of 3.5 on 2 cores, the same code's UR5 ratios
# a minute apart were 0.90 and 1.19 (uniform), 1.23 and 1.81 (adaptive).
CLOCK = time.process_time


class _RecordingChecker(rrt.ValidityChecker):
    """The explorer's checker that also keeps a copy of every state it is asked about."""

    def __init__(self, sim):
        super().__init__(sim)
        checked = self.checked = []
        inner = self.is_valid

        def is_valid(state) -> bool:
            checked.append(state[0 : len(sim.lower)])
            return inner(state)

        self.is_valid = is_valid


def _grow(sim, home, settings, seed, recording: bool):
    """One growth from ``seed``; (seconds, seconds in IK, validity checks, tree size, checked states or None)."""
    from cpmp_cli.motion import ik

    original, original_goal = rrt.ValidityChecker, ik.zone_goal
    made, in_ik = [], [0.0]

    def timed_goal(*args):
        started = CLOCK()
        try:
            return original_goal(*args)
        finally:
            in_ik[0] += CLOCK() - started

    def factory(s):
        checker = (_RecordingChecker if recording else original)(s)
        made.append(checker)
        return checker

    rrt.ValidityChecker = factory
    ik.zone_goal = timed_goal
    try:
        rrt.reseed(seed)
        started = CLOCK()
        vertices, _, _, stats = rrt.grow_tree(sim, home, settings, settings.saturation_window)
        seconds = CLOCK() - started
    finally:
        rrt.ValidityChecker, ik.zone_goal = original, original_goal
    states = np.array(made[0].checked) if recording else None
    return seconds, in_ik[0], stats["validity_checks"], len(vertices), states


def _plain_loop(sim, states: np.ndarray) -> float:
    """Seconds for MuJoCo alone to check ``states`` (the same calls the checker makes, nothing else)."""
    import mujoco

    model, data = sim.model, sim.data
    first, dimension = int(sim.qpos_index[0]), states.shape[1]
    qpos = data.qpos
    free = 0
    started = CLOCK()
    for row in states:
        qpos[first : first + dimension] = row
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        free += data.ncon == 0
    return CLOCK() - started


def _ompl_alone(sim, settings, states: int) -> tuple[float, int]:
    """OMPL's RRT over the same joint box with a checker that does nothing: (seconds, checks).

    What OMPL itself spends per check (nearest-neighbour query, sampling,
    interpolation, the call into Python) before any MuJoCo or cpmp code runs:
    the floor under any explorer built on OMPL's RRT from Python.
    """
    from ompl import base as ob
    from ompl import geometric as og

    counts = {"checks": 0, "states": 1}

    def free(_state) -> bool:
        counts["checks"] += 1
        return True

    space, si = rrt.joint_space_information(sim, settings.step, free)

    class Count(ob.Goal):
        def isSatisfied(self, *_):
            counts["states"] += 1
            return False

    goal = Count(si)
    pdef = ob.ProblemDefinition(si)
    start = si.allocState()
    start[0 : len(sim.lower)] = [0.0] * len(sim.lower)
    pdef.addStartState(start)
    pdef.setGoal(goal)
    planner = og.RRT(si)
    planner.setRange(float(settings.range))
    planner.setProblemDefinition(pdef)
    planner.setup()
    started = CLOCK()
    planner.solve(ob.PlannerTerminationCondition(lambda: counts["states"] >= states))
    seconds = CLOCK() - started
    del planner, pdef, goal, si, space
    return seconds, counts["checks"]


SCENE_NAMES = ("phone-5", "phone-9", "glasshouse")


def _scenes(workdir: Path) -> dict[str, Path]:
    nine = generate_phone(9, workdir / "phone-9")
    return {"phone-5": PHONE_SCENE, "phone-9": nine, "glasshouse": GLASSHOUSE_SCENE}


def measure(name: str, scene: Path, sampling: str, budget: int, repeats: int) -> dict:
    spec = load_scene(scene)
    sim = Simulator(spec)
    home = np.array(spec.home)
    seed = task_seed(1, "mode", spec.initial_mode)
    settings = ExploreSettings(budget=budget, sampling=sampling, seed=seed)
    rows = []
    for _ in range(repeats):
        seconds, in_ik, checks, size, _ = _grow(sim, home, settings, seed, recording=False)
        _, _, checks_again, _, states = _grow(sim, home, settings, seed, recording=True)
        if checks_again != checks or len(states) != checks:
            raise RuntimeError(f"{name}: the recording run checked {checks_again} states, the timed one {checks}")
        plain = _plain_loop(sim, states)
        alone_s, alone_checks = _ompl_alone(sim, settings, size)
        rows.append({"explorer_s": seconds, "ik_s": in_ik, "plain_s": plain, "checks": checks, "tree_states": size,
                     "ompl_us": 1e6 * alone_s / alone_checks})
    explorer = statistics.median(r["explorer_s"] for r in rows)
    plain = statistics.median(r["plain_s"] for r in rows)
    checks = rows[0]["checks"]
    return {
        "scene": name, "sampling": sampling, "joints": len(spec.joints), "tree_states": rows[0]["tree_states"],
        "validity_checks": checks, "repeats": repeats,
        "explorer_us_per_check": round(1e6 * explorer / checks, 3),
        "plain_us_per_check": round(1e6 * plain / checks, 3),
        "ik_seconds": round(statistics.median(r["ik_s"] for r in rows), 3),
        "ompl_alone_us_per_check": round(statistics.median(r["ompl_us"] for r in rows), 3),
        "ratio_to_mujoco_plus_ompl": round(statistics.median(
            r["explorer_s"] / (r["plain_s"] + r["ompl_us"] * 1e-6 * r["checks"]) for r in rows), 3),
        "ratio_median": round(statistics.median(r["explorer_s"] / r["plain_s"] for r in rows), 3),
        "ratio_max": round(max(r["explorer_s"] / r["plain_s"] for r in rows), 3),
        "ratio_without_ik_median": round(statistics.median((r["explorer_s"] - r["ik_s"]) / r["plain_s"] for r in rows), 3),
    }


def load_average() -> float:
    """The machine's load average over the last minute (the other jobs sharing its cores)."""
    return round(os.getloadavg()[0], 2)


def run_line(run: dict, budget: int, repeats: int, note: str = "") -> str:
    """The table's footnote: the revision, when, the load before and after, the clock and the repeats."""
    load = run["load_average_1min"]
    return (f"Revision {run['revision']}, {run['date']}, {run['machine']['cpus']} CPUs, load average (1 min) "
            f"{load['before']} before and {load['after']} after; budget {budget}, medians of {repeats} repeats; "
            f"per-check times are the process's CPU time{note}.\n")


def check_table(results: list[dict]) -> str:
    head = ("| scene | sampling | joints | tree states | validity checks | explorer µs/check | "
            "MuJoCo loop µs/check | ratio (median) | ratio (max) | IK goals (s) | ratio without IK | "
            "OMPL RRT alone µs/check | ratio to MuJoCo + OMPL alone |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {r['scene']} | {r['sampling']} | {r['joints']} | {r['tree_states']} | {r['validity_checks']} | "
        f"{r['explorer_us_per_check']} | {r['plain_us_per_check']} | {r['ratio_median']} | {r['ratio_max']} | "
        f"{r['ik_seconds']} | {r['ratio_without_ik_median']} | {r['ompl_alone_us_per_check']} | "
        f"{r['ratio_to_mujoco_plus_ompl']} |\n"
        for r in results)


def check_plot(results: list[dict], path: Path) -> None:
    plt = pyplot()
    labels = [f"{r['scene']}\n{r['sampling']}" for r in results]
    x = np.arange(len(results))
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.bar(x - 0.2, [r["explorer_us_per_check"] for r in results], 0.4, label="explorer (OMPL RRT + checker + recorder)")
    ax.bar(x + 0.2, [r["plain_us_per_check"] for r in results], 0.4, label="plain mj_kinematics + mj_collision loop")
    ax.bar(x + 0.2, [r["ompl_alone_us_per_check"] for r in results], 0.4,
           bottom=[r["plain_us_per_check"] for r in results], color="lightgrey", label="+ OMPL's RRT alone (no-op checker)")
    for i, r in enumerate(results):
        ax.text(i, r["explorer_us_per_check"], f"×{r['ratio_median']}", ha="center", va="bottom")
    ax.set_xticks(x, labels)
    ax.set_ylabel("µs per collision-checked state (median)")
    ax.set_title("Explorer cost per state vs MuJoCo's own (same states, same process)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--scenes", nargs="+", choices=SCENE_NAMES, help="only these scenes (default: all)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    load_before = load_average()
    with tempfile.TemporaryDirectory() as tmp:
        scenes = {name: path for name, path in _scenes(Path(tmp)).items() if not args.scenes or name in args.scenes}
        results = [measure(name, scene, sampling, args.budget, args.repeats)
                   for name, scene in scenes.items() for sampling in ("uniform", "adaptive")]
    run = {"revision": git_revision(), "date": utc_now(), "machine": machine(),
           "load_average_1min": {"before": load_before, "after": load_average()}}
    write_csv(args.out / "explore_cost.csv", results)
    write_json(args.out / "explore_cost.json", {"budget": args.budget, "repeats": args.repeats, **run,
                                                 "results": results})
    table = check_table(results) + "\n" + run_line(run, args.budget, args.repeats)
    write_text(args.out / "explore_cost.md", table)
    check_plot(results, args.out / "explore_cost.png")
    print(table)


if __name__ == "__main__":
    main()
