"""The UR5 workcell (scenes/ur5, made by ``cpmp init`` from example-robot-data's UR5): end to end.

A mesh arm imported from a URDF, two wall buttons and a drawer: explore (adaptive
sampling, a small budget), extract, merge, plan and decode must give a replay
that reaches the goal with no collision, with the KB's invariant kept (the fan
goes off before the drawer opens). The scene is only usable under cpmp's
collision rule: the drawer's tray sits inside its cabinet (two non-robot
geoms) in every configuration.
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest

from conftest import ROOT, run_cpmp
from cpmp_cli.motion.scene import Simulator, load_scene

SCENE = ROOT / "scenes" / "ur5"
KB = ROOT / "kb" / "ur5.yaml"
BUDGET = 3000  # adaptive sampling saturates well below it (~900 states for seed 1)


@pytest.fixture(scope="module")
def ur5_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ur5")
    run_cpmp("explore", SCENE, "--out", out, "--budget", BUDGET, "--seed", 1, "--sampling", "adaptive")
    run_cpmp("extract", out / "tree.npz")
    run_cpmp("merge", out / "kb_m.json", "--kb", KB, "--task", "read_papers", "--out", out / "read_papers")
    run_cpmp("plan", out / "read_papers" / "domain.pddl")
    run_cpmp("decode", out / "read_papers" / "plan.txt", "--scene", SCENE, "--kb-m", out / "kb_m.json")
    return out


def test_the_replay_reaches_the_goal_with_no_collision(ur5_run):
    replay = json.loads((ur5_run / "read_papers" / "replay.json").read_text())
    assert replay["ok"] is True and replay["collisions"] == 0 and replay["goal_reached"] is True
    assert replay["invariants_broken"] == []
    events = replay["events"]
    # the invariant (fan off or drawer closed) orders the plan: the fan is switched off before the drawer opens
    assert events.index("touching(fan)") < events.index("open(drawer)")
    assert "touching(lamp)" in events
    assert set(replay["final_state"]) == {"drawer_open", "lamp_on"}


def test_every_object_is_touched_in_both_drawer_modes(ur5_run):
    report = json.loads((ur5_run / "explore.json").read_text())
    assert sorted(report["touched"]) == ["drawer", "fan", "lamp"]
    assert len(report["modes"]) == 2


def test_the_drawer_inside_its_cabinet_never_counts(ur5_run):
    spec = load_scene(SCENE)
    raw = mujoco.MjModel.from_xml_path(str(spec.mjcf_path))
    data = mujoco.MjData(raw)
    sim = Simulator(spec)
    data.qpos[sim.qpos_index] = spec.home
    mujoco.mj_kinematics(raw, data)
    mujoco.mj_collision(raw, data)
    names = {tuple(sorted(raw.geom(g).name for g in pair)) for pair in data.contact.geom[: data.ncon]}
    assert ("cabinet", "drawer_tray") in names  # the file's own bitmasks: a contact in every state
    assert not sim.collides(np.array(spec.home))


def test_the_decoded_path_is_free_under_an_independent_check(ur5_run):
    """Every path sample, re-checked on a fresh Simulator with the drawer where the path has it."""
    path = json.loads((ur5_run / "read_papers" / "path.json").read_text())
    sim = Simulator(load_scene(SCENE))
    samples = path["trajectory"]["samples"]
    assert len(samples) > 100
    for sample in samples[:: max(1, len(samples) // 400)]:
        for name, value in zip(path["articulated"], sample["objects"]):
            sim.set_object_value(name, value)
        q = np.array(sample["q"])
        assert not sim.collides(q), sim.contact_pairs(q)


def test_a_mesh_changed_since_exploration_is_refused(ur5_run, tmp_path):
    explored = json.loads((ur5_run / "explore.json").read_text())["inputs"]
    assert "meshes/wrist3.stl" in explored  # the meshes are inputs, as scene.xml is
    scene = tmp_path / "ur5"
    shutil.copytree(SCENE, scene)
    task = ur5_run / "read_papers"
    run_cpmp("decode", task / "plan.txt", "--scene", scene, "--kb-m", ur5_run / "kb_m.json", "--out", tmp_path / "same")
    mesh = scene / "meshes" / "wrist3.stl"
    data = bytearray(mesh.read_bytes())
    x = struct.unpack_from("<f", data, 84 + 12)[0]  # binary STL: the first triangle's first vertex
    struct.pack_into("<f", data, 84 + 12, x + 0.01)  # moved by 1 cm
    mesh.write_bytes(bytes(data))
    done = run_cpmp("decode", task / "plan.txt", "--scene", scene, "--kb-m", ur5_run / "kb_m.json",
                    "--out", tmp_path / "changed", check=False)
    assert done.returncode == 3
    assert "meshes/wrist3.stl: changed since" in done.stderr and done.stderr.count("\n") == 1
