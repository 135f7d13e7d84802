"""The clearance (docs/collision.md, "Clearance"): obstacles kept apart by MuJoCo's margins, zones by a band.

Checked against definitions written independently of the code under test:
``mj_geomDistance`` between every robot-obstacle geom pair the collision rule
counts, and the zones' own sites (centre and radius) for touching and nearness.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from cpmp_cli.motion.scene import Simulator, load_scene, robot_bodies
from cpmp_cli.motion.validity import ValidityChecker
from conftest import GLASSHOUSE_SCENE, PHONE_SCENE, ROOT, cpmp_in_process

UR5_SCENE = ROOT / "scenes" / "ur5"


def _counted_obstacle_pairs(sim: Simulator) -> list[tuple[int, int]]:
    """Robot-obstacle geom pairs the collision rule counts, from its definition (docs/collision.md).

    A robot collision geom and a non-robot one, not on one rigid body, not a
    body and its (non-world) parent, not an ignored body pair. Shadow
    cylinders are left out: they lie inside their capsules.
    """
    from cpmp_cli.motion.scene import is_shadow

    m = sim.model
    moved = robot_bodies(m, sim.spec.joints)[m.geom_bodyid]
    collides = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    shadow = np.array([is_shadow(m, g) for g in range(m.ngeom)])
    ignored = {tuple(sorted((m.body(a).id, m.body(b).id))) for a, b in sim.spec.ignored_pairs}
    weld, parent = m.body_weldid, m.body_parentid
    pairs = []
    for g in np.flatnonzero(collides & moved & ~shadow):
        for h in np.flatnonzero(collides & ~moved & ~shadow):
            a, b = int(weld[m.geom_bodyid[g]]), int(weld[m.geom_bodyid[h]])
            if a == b or (a and b and (weld[parent[a]] == b or weld[parent[b]] == a)):
                continue
            if tuple(sorted((int(m.geom_bodyid[g]), int(m.geom_bodyid[h])))) in ignored:
                continue
            pairs.append((int(g), int(h)))
    return pairs


def _nearest_obstacle(sim: Simulator, pairs, reach: float) -> float:
    """The smallest mj_geomDistance over ``pairs`` at the configuration last set (``reach`` if none is closer)."""
    return min((mujoco.mj_geomDistance(sim.model, sim.data, g, h, reach, None) for g, h in pairs), default=reach)


@pytest.mark.parametrize("scene", [PHONE_SCENE, GLASSHOUSE_SCENE, UR5_SCENE], ids=["phone", "glasshouse", "ur5"])
def test_a_free_state_keeps_the_clearance_from_every_obstacle_by_geom_distance(scene):
    """Random states: free with clearance c <=> every counted robot-obstacle pair is c apart (or more).

    Free implies apart (the margin finds every close pair: the midphase culls
    multi-geom bodies with the bodies' margins, which must be raised too); a
    pair closer than c implies a collision. Robot-robot contacts may make a
    far state collide, so that direction is checked for the obstacles only.
    """
    spec = load_scene(scene)
    clearance = 0.01
    sim, plain = Simulator(spec, clearance=clearance), Simulator(spec)
    pairs = _counted_obstacle_pairs(sim)
    rng = np.random.default_rng(7)
    free = close = 0
    for _ in range(300):
        q = rng.uniform(sim.lower, sim.upper)
        collides = sim.collides(q)
        nearest = _nearest_obstacle(sim, pairs, 2 * clearance)
        if not collides:
            free += 1
            assert nearest >= clearance - 1e-9, f"free at {q.tolist()} but an obstacle is {nearest * 1000:.3f} mm away"
        if nearest < clearance - 1e-9:
            close += 1
            assert collides, f"an obstacle {nearest * 1000:.3f} mm away at {q.tolist()}, yet free"
        if plain.collides(q):
            assert collides, "the clearance model lost a contact of the plain one"
    assert free > 20 and close > 5  # both directions were exercised


def test_a_decoded_path_keeps_the_clearance_and_replay_reports_its_nearest_obstacle(phone_run):
    """The phone run (explored with the default clearance): every replayed sample keeps it from every
    obstacle by mj_geomDistance, and replay.json's minimum is the smallest such distance."""
    explored = json.loads((phone_run / "explore.json").read_text())["settings"]
    clearance = explored["clearance"]
    assert clearance > 0  # the default is not 0 (--help and docs say which)
    path = json.loads((phone_run / "call_all" / "path.json").read_text())
    report = json.loads((phone_run / "call_all" / "replay.json").read_text())["clearance"]
    spec = load_scene(PHONE_SCENE)
    sim = Simulator(spec, clearance=clearance)
    pairs = _counted_obstacle_pairs(sim)
    reach = report["obstacles"]["measured_up_to"]
    nearest = reach
    for sample in path["trajectory"]["samples"][::3]:
        sim.set_mode(tuple(path["mode_states"][sample["mode"]]))
        sim.set_configuration(np.array(sample["q"]))
        here = _nearest_obstacle(sim, pairs, reach)
        assert here >= clearance - 1e-9, f"step {sample['step']}: an obstacle {here * 1000:.3f} mm away"
        nearest = min(nearest, here)
    assert report["required"] == clearance
    assert report["obstacles"]["minimum"] is not None
    assert report["obstacles"]["minimum"] <= nearest + 1e-6  # every third sample checked here, all by replay
    assert report["obstacles"]["minimum"] >= clearance - 1e-9


def _zone_points(sim: Simulator, bit: int, distances) -> np.ndarray:
    """Points at the given signed distances from zone ``bit``'s surface, along one fixed direction."""
    direction = np.array([0.6, -0.48, 0.64])
    return sim.zone_center(bit)[None, :] + (sim.zone_radius(bit) + np.asarray(distances))[:, None] * direction


def test_a_state_inside_a_zone_by_less_than_the_margin_does_not_touch_it():
    """Touching needs the end-effector inside by the clearance; nearness reaches the clearance outside."""
    spec = load_scene(PHONE_SCENE)
    c = 0.005
    sim, plain = Simulator(spec, clearance=c), Simulator(spec)
    bit = spec.object_names.index("call")
    depths = [-2 * c, -1.01 * c, -0.99 * c, -0.5 * c, 0.5 * c, 0.99 * c, 1.01 * c, 2 * c]
    points = _zone_points(sim, bit, depths)
    touches = (sim.masks_of_points(points) >> bit) & 1
    near = (sim.near_masks_of_points(points) >> bit) & 1
    assert touches.tolist() == [1, 1, 0, 0, 0, 0, 0, 0]
    assert near.tolist() == [1, 1, 1, 1, 1, 1, 0, 0]
    assert ((plain.masks_of_points(points) >> bit) & 1).tolist() == [1, 1, 1, 1, 0, 0, 0, 0]
    assert np.allclose(sim.zone_boundary_distances(points)[:, bit], depths)


def test_a_box_zone_has_the_same_band(tmp_path):
    """A box zone: touched when inside every face by the clearance, near within the clearance of the box."""
    xml = (PHONE_SCENE / "scene.xml").read_text()
    old = '<site name="call_zone" type="sphere" pos="0.500 -0.3 0.55" size="0.06"'
    assert old in xml
    (tmp_path / "scene.xml").write_text(xml.replace(old, '<site name="call_zone" type="box" pos="0.500 -0.3 0.55" '
                                                         'size="0.06 0.04 0.05" euler="0 0 30"'))
    (tmp_path / "scene.yaml").write_text((PHONE_SCENE / "scene.yaml").read_text())
    spec = load_scene(tmp_path)
    c = 0.005
    sim = Simulator(spec, clearance=c)
    bit = spec.object_names.index("call")
    site = sim.model.site("call_zone")
    axis = sim.data.site_xmat[site.id].reshape(3, 3)[:, 1]  # the box's y axis: its half-size there is 0.04
    depths = np.array([-2 * c, -0.5 * c, 0.5 * c, 2 * c])
    points = sim.data.site_xpos[site.id][None, :] + (0.04 + depths)[:, None] * axis
    assert ((sim.masks_of_points(points) >> bit) & 1).tolist() == [1, 0, 0, 0]
    assert ((sim.near_masks_of_points(points) >> bit) & 1).tolist() == [1, 1, 1, 0]
    assert np.allclose(sim.zone_boundary_distances(points)[:, bit], depths)


def _configurations_near_zone(sim: Simulator, bit: int, rng, count: int) -> list[np.ndarray]:
    """Collision-free configurations whose end-effector is outside zone ``bit`` by less than the clearance."""
    from cpmp_cli.motion import ik

    found = []
    for _ in range(400):
        direction = rng.normal(size=3)
        target = sim.zone_center(bit) + (sim.zone_radius(bit) + 0.5 * sim.clearance) * direction / np.linalg.norm(direction)
        q = ik.solve(sim, rng.uniform(sim.lower, sim.upper), target, 1e-4)
        gap = sim.zone_boundary_distances(sim.end_effectors(q[None, :]))[0, bit]
        if 0 < gap < sim.clearance and not sim.collides(q):
            found.append(q)
            if len(found) == count:
                break
    return found


def _configurations_at_zone_distances(sim: Simulator, bit: int, rng, distances) -> list[np.ndarray]:
    """Configurations whose end-effector lies (within 5 um) at each distance from zone ``bit``'s centre."""
    from cpmp_cli.motion import ik

    found = []
    for distance in distances:
        direction = rng.normal(size=3)
        target = sim.zone_center(bit) + distance * direction / np.linalg.norm(direction)
        found.append(ik.solve(sim, rng.uniform(sim.lower, sim.upper), target, 5e-6))
    return found


@pytest.mark.parametrize("clearance", [0.005, 0.0])
def test_the_label_test_of_one_label_answers_as_label_keeping(clearance):
    """``Simulator.label_test`` (the checker's early-exit test, made per label) against ``label_keeping``
    (with clearance 0, ``label_mask``) on random states and states either side of every zone's touch and
    near boundaries, for labels with and without their zones allowed, and a label no zone has."""
    from cpmp_cli.motion import ik

    spec = load_scene(PHONE_SCENE)
    sim = Simulator(spec, clearance=clearance)
    rng = np.random.default_rng(11)
    states = list(rng.uniform(sim.lower, sim.upper, size=(300, len(sim.lower))))
    for bit in range(len(spec.object_names)):
        states += ik.zone_goals(sim, bit, rng, 30, wanted=3)  # touching it
        r, c = sim.zone_radius(bit), clearance
        boundaries = [d + e for d in (r - c, r + c) for e in (-2e-5, 2e-5)]  # 20 um either side of each
        states += _configurations_at_zone_distances(sim, bit, rng, boundaries)
    labels = sorted({sim.labels_at(q) for q in states})
    assert len(labels) > len(spec.object_names) / 2  # the states touch most zones
    answers = set()
    tests = {(label, allowed): sim.label_test(label, allowed) for label in labels + [1 << len(spec.object_names)]
             for allowed in {label, label | 1, label | 6, 255, 6}}
    for q in states:
        sim.set_configuration(q)
        for (label, allowed), keeps in tests.items():
            expected = (sim.label_keeping(allowed) if clearance else sim.label_mask()) == label
            assert keeps() is expected, (label, allowed, q.tolist())
            answers.add((label, expected))
    assert all((label, True) in answers and (label, False) in answers for label in labels)


def test_the_label_keeping_checker_refuses_a_state_near_a_zone_it_is_not_in():
    """A state within the clearance outside a zone: the label-keeping checker (closure, connector,
    smoothing) refuses it unless that zone is allowed (a motion's end is near it); without a clearance,
    or with the zone allowed, it accepts it when collision-free."""
    spec = load_scene(PHONE_SCENE)
    sim, plain = Simulator(spec, clearance=0.005), Simulator(spec)
    bit = spec.object_names.index("c")
    states = _configurations_near_zone(sim, bit, np.random.default_rng(3), 5)
    assert len(states) >= 3, "IK found too few states near the zone"
    checker, plain_checker = ValidityChecker(sim, keep_label=True), ValidityChecker(plain, keep_label=True)
    for q in states:
        label = sim.labels_at(q)
        assert not label & (1 << bit) and plain.labels_at(q) == label  # outside the zone, by either rule
        checker.keep(label)
        assert not checker.is_valid(q.tolist())
        checker.keep(label, near=1 << bit)
        assert checker.is_valid(q.tolist())
        plain_checker.keep(label)
        assert plain_checker.is_valid(q.tolist())
        assert sim.label_keeping(label) == -1 and sim.label_keeping(label | (1 << bit)) == label
    from cpmp_cli.motion import ik

    inside, _ = ik.zone_goal(sim, bit, np.random.default_rng(5), 200)  # touching by the clearance
    assert inside is not None
    label = sim.labels_at(inside)
    assert label & (1 << bit) and sim.label_keeping(label) == label
    checker.keep(label)
    assert checker.is_valid(inside.tolist())


@pytest.mark.parametrize("value", ["-0.001", "nan", "inf", "-inf"])
def test_a_bad_clearance_is_one_line_and_exit_2(value, capfd, tmp_path):
    for command in (["explore", PHONE_SCENE, "--out", tmp_path / "x"],
                    ["decode", tmp_path / "plan.txt", "--scene", PHONE_SCENE]):
        done = cpmp_in_process(*command, "--clearance", value, capfd=capfd)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "--clearance" in lines[0] and "metres" in lines[0], done.stderr
    assert not (tmp_path / "x").exists()


def test_decode_refuses_a_clearance_other_than_the_trees(phone_run, capfd, tmp_path):
    task = phone_run / "call_all"
    done = cpmp_in_process("decode", task / "plan.txt", "--scene", PHONE_SCENE, "--kb-m", phone_run / "kb_m.json",
                           "--out", tmp_path, "--clearance", "0", capfd=capfd)
    assert done.returncode == 3, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "tree.npz: explored with clearance 0.005 m" in lines[0], done.stderr
    assert not list(tmp_path.iterdir())


def test_explore_refuses_a_home_closer_than_the_clearance(capfd, tmp_path):
    """The phone's turret sits 1 cm above its pedestal: a clearance of 2 cm leaves no home to grow from."""
    done = cpmp_in_process("explore", PHONE_SCENE, "--out", tmp_path / "x", "--clearance", "0.02", capfd=capfd)
    assert done.returncode == 3, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "robot.home is closer than --clearance 0.02 m" in lines[0] and "turret" in lines[0]
    assert not (tmp_path / "x").exists()


def test_decode_takes_the_trees_clearance_or_the_same_one_given():
    from cpmp_cli.errors import InputError
    from cpmp_cli.replay.decode import DecodeInputs, _clearance

    def given(value):
        return DecodeInputs(*(ROOT / name for name in ("plan.txt", "merge.json", "kb_m.json", "tree.npz", "scene")),
                            clearance=value)

    assert _clearance(given(None), 0.005) == 0.005
    assert _clearance(given(0.005), 0.005) == 0.005
    assert _clearance(given(None), 0.0) == 0.0
    with pytest.raises(InputError, match="explored with clearance 0 m, not the --clearance 0.002 m"):
        _clearance(given(0.002), 0.0)
