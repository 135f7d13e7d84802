"""cpmp's collision rule (docs/collision.md) on a small scene built to break it.

The scene has every case the rule separates: a planar three-link arm on a
pedestal whose first link's geom is unnamed; a table with the bitmasks that
once let an arm pass through it (contype = conaffinity = 2, which MuJoCo's own
filter never pairs with a default 1/1 arm geom); a cabinet whose door panel
always overlaps it (two non-robot geoms: never counts); and a link pair that
folds onto itself, ignored in scene.yaml. The rule is checked against a
reference written from its definition on the raw model's contacts, and OMPL's
generated checker (validity.ValidityChecker) against the Simulator, on random states.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from cpmp_cli.errors import InputError
from cpmp_cli.motion.scene import Simulator, geom_label, load_scene, robot_bodies
from cpmp_cli.motion.validity import ValidityChecker

SCENE_XML = """<mujoco model="collision_rule">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <geom name="table" type="box" pos="0 -0.75 0.15" size="0.4 0.2 0.2" contype="2" conaffinity="2"/>
    <geom name="cabinet" type="box" pos="0 0.95 0.3" size="0.3 0.05 0.3"/>
    <body name="door" pos="-0.3 0.88 0.3">
      <joint name="door_hinge" type="hinge" axis="0 0 1" range="0 1.5"/>
      <geom name="door_panel" type="box" pos="0.3 0 0" size="0.3 0.03 0.25"/>
      <site name="handle" type="sphere" pos="0.5 -0.05 0" size="0.05"/>
    </body>
    <site name="spot" type="sphere" pos="0.9 0 0.3" size="0.05"/>
    <body name="base">
      <geom name="pedestal" type="cylinder" pos="0 0 0.12" size="0.05 0.12"/>
      <body name="link1" pos="0 0 0.3">
        <joint name="j1" type="hinge" axis="0 0 1" range="-3.1 3.1"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
        <body name="link2" pos="0.3 0 0">
          <joint name="j2" type="hinge" axis="0 0 1" range="-2.9 2.9"/>
          <geom name="link2_g" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
          <body name="link3" pos="0.3 0 0">
            <joint name="j3" type="hinge" axis="0 0 1" range="-2.9 2.9"/>
            <geom name="link3_g" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
            <geom name="link3_visual" type="sphere" pos="0.3 0 0" size="0.25" contype="0" conaffinity="0"/>
            <body name="tool" pos="0.3 0 0">
              <geom name="tool_g" type="box" size="0.02 0.02 0.02"/>
              <site name="ee" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

SCENE_YAML = """name: collision_rule
mjcf: scene.xml
robot:
  joints: [j1, j2, j3]
  end_effector: ee
  home: [0.0, 0.0, 0.0]
objects:
  spot: {kind: switch, zone: spot}
  door: {kind: articulated, zone: handle, joint: door_hinge, states: {closed: 0.0, open: 1.4}}
ignore_contacts:
  - [link3, link1]
"""
NO_IGNORED = SCENE_YAML.replace("ignore_contacts:\n  - [link3, link1]\n", "")


def write_scene(folder: Path, yaml_text: str = SCENE_YAML) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.xml").write_text(SCENE_XML)
    (folder / "scene.yaml").write_text(yaml_text)
    return folder


@pytest.fixture
def sim(tmp_path) -> Simulator:
    return Simulator(load_scene(write_scene(tmp_path / "scene")))


def reference_collides(raw: mujoco.MjModel, data: mujoco.MjData, moved: np.ndarray, ignored, q, qpos_index) -> bool:
    """The rule as written, applied to every contact of the raw model with every geom made collidable."""
    data.qpos[qpos_index] = q
    mujoco.mj_kinematics(raw, data)
    mujoco.mj_collision(raw, data)
    for contact in data.contact[: data.ncon]:
        bodies = [int(raw.geom_bodyid[g]) for g in (contact.geom1, contact.geom2)]
        names = tuple(sorted(raw.body(b).name for b in bodies))
        if (moved[bodies[0]] or moved[bodies[1]]) and names not in ignored:
            return True
    return False


def moved_bodies(model: mujoco.MjModel, joints) -> np.ndarray:
    """Per body: does a robot joint sit on it or on one of its ancestors (walked up to the world)."""
    joint_bodies = {int(model.jnt_bodyid[model.joint(j).id]) for j in joints}
    moved = []
    for body in range(model.nbody):
        chain = [body]
        while chain[-1] != 0:
            chain.append(int(model.body_parentid[chain[-1]]))
        moved.append(bool(joint_bodies & set(chain)))
    return np.array(moved)


def raw_model(xml: str = SCENE_XML) -> mujoco.MjModel:
    """The scene compiled with the table's bitmasks made default: every collision geom pairs with every other."""
    return mujoco.MjModel.from_xml_string(xml.replace(' contype="2" conaffinity="2"', ""))


def random_states(sim: Simulator, count: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(sim.lower, sim.upper, size=(count, len(sim.lower)))


def test_the_rule_matches_its_definition_and_omples_checker_matches_the_rule(sim):
    raw = raw_model()
    data = mujoco.MjData(raw)
    door = raw.jnt_qposadr[raw.joint("door_hinge").id]
    moved = moved_bodies(raw, sim.spec.joints)
    assert np.array_equal(moved, robot_bodies(raw, sim.spec.joints))
    checker = ValidityChecker(sim)
    outcomes = []
    for mode in (("closed",), ("open",)):
        sim.set_mode(mode)
        data.qpos[door] = sim.data.qpos[sim.object_qpos["door"]]
        for q in random_states(sim, 1500):
            expected = reference_collides(raw, data, moved, set(sim.spec.ignored_pairs), q, sim.qpos_index)
            assert sim.collides(q) == expected, (mode, q.tolist(), sim.contact_pairs(q))
            assert checker.is_valid(q.tolist()) is (not expected), (mode, q.tolist())
            outcomes.append(expected)
    # both outcomes occur, so neither side can pass by answering always the same
    assert 0.05 < np.mean(outcomes) < 0.95


def test_the_label_keeping_checker_is_collision_free_and_the_label(sim):
    """The connector's and the simplifier's checker: valid = no contact counts and the label is the one asked."""
    checker = ValidityChecker(sim, keep_label=True)
    rng = np.random.default_rng(5)
    # home has the end-effector in the spot zone: states around it carry either label
    states = np.vstack([rng.normal(0.0, 0.15, size=(600, 3)), random_states(sim, 600)])
    states = np.clip(states, sim.lower, sim.upper)
    seen = set()
    for mode in (("closed",), ("open",)):
        sim.set_mode(mode)
        for label in (None, 0, 1, 2):
            checker.keep(label)
            checker.checks = 0
            for q in states:
                valid = checker.is_valid(q.tolist())  # first: the Simulator's own answer must not prepare its data
                free = not sim.collides(q)
                mask = sim.label_mask()
                seen.add((free, mask))
                assert valid is (free and (label is None or mask == label)), (mode, label, q.tolist())
            assert checker.checks == len(states)
    # free and blocked states, in and out of the zone: neither test can pass by always answering the same
    assert {(True, 0), (True, 2), (False, 0)} <= seen  # bit 1: spot (objects sorted by name)


def test_the_label_connector_goes_round_a_zone_its_label_does_not_have(sim):
    """The straight way between two free postures sweeps the end-effector through the spot zone: kept out of it."""
    from cpmp_cli.motion.rrt import LabelConnector
    from cpmp_cli.motion.segments import interpolate

    start, goal = np.array([0.3, 0.0, 0.0]), np.array([-0.3, 0.0, 0.0])  # q = 0 (between them) is in the zone
    assert sim.labels_at(start) == sim.labels_at(goal) == 0 and sim.labels_at(np.zeros(3)) == 2
    step = 0.02
    connector = LabelConnector(sim, step, 20000)
    waypoints = connector.connect(start, goal, 0)
    assert waypoints is not None
    # the query's SpaceInformation refuses the zone's posture, free as it is, and takes the ends
    for q, valid in ((np.zeros(3), False), (start, True), (goal, True)):
        state = connector.si.allocState()
        state[0:3] = q.tolist()
        assert connector.si.isValid(state) is valid, q
    assert np.array_equal(waypoints[0], start) and np.array_equal(waypoints[-1], goal)
    points = np.vstack([interpolate(a, b, step) for a, b in zip(waypoints[:-1], waypoints[1:])])
    spot = sim.zone_center(1)
    # OMPL checks motions at the step, so the path may graze the zone between two checks, never cross it
    assert np.min(np.linalg.norm(sim.end_effectors(points) - spot, axis=1)) > 0.5 * sim.zone_radius(1)


def test_a_label_connector_query_ends_at_its_checks_or_at_the_deadline(sim):
    """OMPL's termination condition of a query: its validity checks spent, or explore's deadline passed
    (none given: the checks alone)."""
    import time

    from cpmp_cli.motion.rrt import LabelConnector

    for deadline, passed in ((None, False), (time.time() + 3600, False), (time.time() - 1, True)):
        connector = LabelConnector(sim, 0.02, 100, deadline)
        done = connector._done(connector.checker)
        connector.checker.checks = 99
        assert done() is passed, deadline
        connector.checker.checks = 100
        assert done() is True, deadline


def test_the_path_simplifier_never_shortcuts_through_a_zone_its_region_lacks(sim):
    """A walk round the spot zone (wrist folded): the straight shortcut would sweep through the zone, so it is refused."""
    from cpmp_cli.motion.segments import interpolate
    from cpmp_cli.replay.smooth import RegionSimplifier, Walk

    step = 0.02
    waypoints = np.array([[0.3, 0.0, 0.0], [0.3, 0.0, 1.5], [-0.3, 0.0, 1.5], [-0.3, 0.0, 0.0]])
    walk = Walk(waypoints, (0, 1, 2, 3), ("closed",), 0)
    sim.set_mode(walk.mode)
    along = np.vstack([interpolate(a, b, step) for a, b in zip(waypoints[:-1], waypoints[1:])])
    assert not np.any(sim.label_masks(along)) and not any(sim.collides(q) for q in along)  # the walk is in its region
    short = RegionSimplifier(sim, step).simplify(walk)
    assert np.array_equal(short[0], waypoints[0]) and np.array_equal(short[-1], waypoints[-1])
    points = np.vstack([interpolate(a, b, step) for a, b in zip(short[:-1], short[1:])])
    length = lambda path: float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))  # noqa: E731
    assert length(short) <= length(waypoints) + 1e-9
    spot = sim.zone_center(1)
    assert np.min(np.linalg.norm(sim.end_effectors(points) - spot, axis=1)) > 0.5 * sim.zone_radius(1)


def test_door_touching_its_cabinet_never_counts_but_the_arm_touching_the_door_does(sim):
    raw = raw_model()
    data = mujoco.MjData(raw)
    mujoco.mj_kinematics(raw, data)
    mujoco.mj_collision(raw, data)
    touching = {tuple(sorted(geom_label(raw, g) for g in (c.geom1, c.geom2))) for c in data.contact[: data.ncon]}
    assert ("cabinet", "door_panel") in touching  # the raw model has the contact...
    assert not sim.collides(np.zeros(3))  # ...the rule does not count it
    # the arm swung onto the closed door's panel: robot vs articulated object counts
    toward_door = np.array([1.45, 0.0, 0.0])
    assert sim.collides(toward_door)
    assert ("door_panel", "link3_g") in sim.contact_pairs(toward_door)


def test_a_table_with_foreign_bitmasks_still_stops_the_arm(sim):
    """contype = conaffinity = 2 never pairs with a 1/1 geom in MuJoCo's own filter: the rule ignores bitmasks."""
    down = np.array([-np.pi / 2, 0.0, 0.0])  # the arm points at the table
    assert sim.collides(down)
    assert all("table" in pair for pair in sim.contact_pairs(down))
    assert ("table", "tool_g") in sim.contact_pairs(down)  # a body below the last joint is the robot's too


def test_visual_geoms_never_collide(sim):
    """link3_visual (contype = conaffinity = 0) is a 0.25 m sphere at the fingertip: here it overlaps the door."""
    near_door = np.array([1.0, 0.0, 0.0])
    assert not sim.collides(near_door), sim.contact_pairs(near_door)
    raw = raw_model(SCENE_XML.replace(' contype="0" conaffinity="0"', ""))
    data = mujoco.MjData(raw)
    data.qpos[sim.qpos_index] = near_door
    mujoco.mj_forward(raw, data)
    assert any(raw.geom("link3_visual").id in (c.geom1, c.geom2) for c in data.contact[: data.ncon])  # it would


def test_ignored_pair_only_ignores_that_pair(tmp_path):
    folded = np.array([0.0, 2.8, 2.8])  # link3 folds back onto link1
    with_ignore = Simulator(load_scene(write_scene(tmp_path / "a")))
    assert not with_ignore.collides(folded)
    without = Simulator(load_scene(write_scene(tmp_path / "b", NO_IGNORED)))
    assert without.collides(folded)
    assert without.contact_pairs(folded) == [("link1/geom0", "link3_g")]  # the unnamed geom: body and index


def test_home_in_collision_names_an_unnamed_geom_by_body_and_index(tmp_path):
    text = NO_IGNORED.replace("home: [0.0, 0.0, 0.0]", "home: [0.0, 2.8, 2.8]")
    folder = write_scene(tmp_path / "s", text)
    with pytest.raises(InputError) as caught:
        load_scene(folder)
    assert str(caught.value).endswith("geoms link1/geom0-link3_g touch")


@pytest.mark.parametrize("entry, fragment", [
    ("  - [link3, lnk1]\n", "ignore_contacts[0]: no body 'lnk1' in the MJCF. (did you mean 'link1'?)"),
    ("  - [link3]\n", "ignore_contacts[0] must be a pair of body names [a, b], found ['link3']"),
    ("  - [link3, link3]\n", "ignore_contacts[0] names body 'link3' twice"),
])
def test_bad_ignored_pairs_are_one_line_naming_the_entry(tmp_path, entry, fragment):
    folder = write_scene(tmp_path / "s", SCENE_YAML.replace("  - [link3, link1]\n", entry))
    with pytest.raises(InputError) as caught:
        load_scene(folder)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)


def test_pictures_see_the_scenes_boxes_where_the_mode_puts_them_and_not_the_robots(sim):
    """pictures.view.scene_boxes: every box geom no robot joint moves, its 8 corners on the box, doors as the mode has them."""
    from cpmp_cli.pictures.view import scene_boxes

    centres = {}
    for mode in (("closed",), ("open",)):
        sim.set_mode(mode)
        found = scene_boxes(sim)
        # table, cabinet, door panel, in MuJoCo's geom order; the tool's box moves with the arm: left out
        assert len(found) == 3
        for name, (corners, rgba) in zip(("table", "cabinet", "door_panel"), found):
            geom = sim.model.geom(name)
            local = (corners - sim.data.geom_xpos[geom.id]) @ sim.data.geom_xmat[geom.id].reshape(3, 3)
            assert np.allclose(np.abs(local), geom.size), name  # every corner is a corner of that box
            assert rgba == tuple(float(c) for c in geom.rgba)
            centres[mode[0], name] = corners.mean(axis=0)
    assert np.allclose(centres["closed", "table"], centres["open", "table"])
    assert not np.allclose(centres["closed", "door_panel"], centres["open", "door_panel"])  # the door swung open


# --------------------------------------------------------------------------- a capsule through a thin panel

PANEL_XML = """<mujoco model="thin_panel">
  <worldbody>
    <geom name="panel" type="box" pos="0.3 0.5 0" size="0.01 0.3 0.2"/>
    <site name="spot" type="sphere" pos="-0.5 0 0" size="0.05"/>
    <body name="link">
      <joint name="j" type="hinge" axis="0 0 1" range="-3.14159 3.14159"/>
      <geom name="link_g" type="capsule" fromto="0 0 0 0.6 0 0" size="0.03"/>
      <site name="ee" pos="0.6 0 0" size="0.01"/>
    </body>
  </worldbody>
</mujoco>
"""
PANEL_YAML = """name: thin_panel
mjcf: scene.xml
robot: {joints: [j], end_effector: ee, home: [0.0]}
objects:
  spot: {kind: switch, zone: spot}
"""


def _segment_box_distance(a: np.ndarray, b: np.ndarray, centre: np.ndarray, half: np.ndarray) -> float:
    """Distance from the segment a-b to an axis-aligned box, on 4001 points of the segment (the reference)."""
    points = a + np.linspace(0.0, 1.0, 4001)[:, None] * (b - a)
    outside = np.maximum(np.abs(points - centre) - half, 0.0)
    return float(np.min(np.linalg.norm(outside, axis=1)))


def test_a_capsule_link_through_a_thin_panel_collides_at_every_angle(tmp_path):
    """MuJoCo's capsule-box collider misses a capsule whose axis passes through a box with both ends
    outside it (docs/collision.md): the shadow cylinder must catch every such pose, and add no contact
    where the capsule's true shape keeps clear of the panel."""
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "scene.xml").write_text(PANEL_XML)
    (folder / "scene.yaml").write_text(PANEL_YAML)
    sim = Simulator(load_scene(folder))
    centre, half, radius = np.array([0.3, 0.5, 0.0]), np.array([0.01, 0.3, 0.2]), 0.03
    through = 0
    for angle in np.linspace(-np.pi, np.pi, 1441):
        tip = 0.6 * np.array([np.cos(angle), np.sin(angle), 0.0])
        gap = _segment_box_distance(np.zeros(3), tip, centre, half) - radius
        if abs(gap) < 1e-3:
            continue  # grazing: either answer is right to within the reference's resolution
        assert sim.collides(np.array([angle])) == (gap < 0), (angle, gap)
        ends_outside = min(_segment_box_distance(p, p, centre, half) for p in (np.zeros(3), tip)) > 0
        through += gap < 0 and ends_outside
    assert through > 20  # the poses MuJoCo's capsule-box collider alone calls free were tried
    assert sim.contact_pairs(np.array([np.arctan2(0.5, 0.3)])) == [("link_g", "panel")]  # named after the capsule
