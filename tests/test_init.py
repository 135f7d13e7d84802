"""``cpmp init``: a scene from a URDF or an MJCF (cpmp_cli/motion/robot_init.py, docs/robots.md).

Most tests use a small URDF written here, built so each class of the
self-collision matrix occurs for a known reason: a ``package://`` mesh, a
sphere on link2's joint axis that overlaps the base in every configuration
(always), link3 folding back onto the base (sometimes: checked), a base under
link1 (adjacent), mimic finger joints (made fixed). One test runs on the UR5 of
example-robot-data (a test extra).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from conftest import PHONE_SCENE, cpmp_in_process, run_cpmp
from cpmp_cli.motion.scene import Simulator, load_scene

CUBE_TRIANGLES = [
    [(0, 0, 0), (1, 0, 0), (1, 1, 0)], [(0, 0, 0), (1, 1, 0), (0, 1, 0)],
    [(0, 0, 1), (1, 1, 1), (1, 0, 1)], [(0, 0, 1), (0, 1, 1), (1, 1, 1)],
    [(0, 0, 0), (1, 0, 1), (1, 0, 0)], [(0, 0, 0), (0, 0, 1), (1, 0, 1)],
    [(0, 1, 0), (1, 1, 0), (1, 1, 1)], [(0, 1, 0), (1, 1, 1), (0, 1, 1)],
    [(0, 0, 0), (0, 1, 0), (0, 1, 1)], [(0, 0, 0), (0, 1, 1), (0, 0, 1)],
    [(1, 0, 0), (1, 1, 1), (1, 1, 0)], [(1, 0, 0), (1, 0, 1), (1, 1, 1)],
]


def cube_stl() -> bytes:
    """A unit cube as a binary STL (MuJoCo reads binary STL only)."""
    import struct

    body = b"".join(struct.pack("<12fH", 0, 0, 0, *[c for v in tri for c in v], 0) for tri in CUBE_TRIANGLES)
    return b"cube".ljust(80, b" ") + struct.pack("<I", len(CUBE_TRIANGLES)) + body


LINK = """  <link name="{name}">
    <inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://tinyarm/meshes/{name}.dae"/></geometry></visual>
{collisions}  </link>
"""
COLLISION = '    <collision><origin xyz="{xyz}"/><geometry>{shape}</geometry></collision>\n'


def _link(name: str, *shapes: tuple[str, str]) -> str:
    return LINK.format(name=name, collisions="".join(COLLISION.format(xyz=xyz, shape=s) for xyz, s in shapes))


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str = "0 1 0", rpy: str = "0 0 0",
           extra: str = "") -> str:
    limit = '<limit lower="-2.9" upper="2.9" effort="10" velocity="2.5"/>' if kind != "fixed" else ""
    if kind == "prismatic":
        limit = '<limit lower="0" upper="0.03" effort="10" velocity="0.1"/>'
    return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}{extra}</joint>\n')


def tiny_urdf(j2_rpy: str = "0 0 0", link1_mesh: str = "package://tinyarm/meshes/cube.stl") -> str:
    return (
        '<?xml version="1.0"?>\n<robot name="tinyarm">\n'
        + _link("base_link", ("0 0 0.05", '<box size="0.2 0.2 0.1"/>'))
        + _link("link1", ("0 0 0.05", '<cylinder radius="0.05" length="0.1"/>'),
                ("-0.02 -0.02 0.1", f'<mesh filename="{link1_mesh}" scale="0.04 0.04 0.04"/>'))
        # the sphere on j2's axis reaches below the base's top (z 0.1) whatever the joints: always in collision
        + _link("link2", ("0 0 0.15", '<box size="0.04 0.04 0.3"/>'), ("0 0 0", '<sphere radius="0.12"/>'))
        + _link("link3", ("0 0 0.225", '<box size="0.04 0.04 0.45"/>'))
        + _link("tool", ("0 0 0.01", '<box size="0.03 0.03 0.02"/>'))
        + _link("finger_left", ("0 0.01 0.02", '<box size="0.01 0.01 0.04"/>'))
        + _link("finger_right", ("0 -0.01 0.02", '<box size="0.01 0.01 0.04"/>'))
        + _joint("j1", "revolute", "base_link", "link1", "0 0 0.1", axis="0 0 1")
        + _joint("j2", "revolute", "link1", "link2", "0 0 0.1", rpy=j2_rpy)
        + _joint("j3", "revolute", "link2", "link3", "0 0 0.3")
        + _joint("tool_joint", "fixed", "link3", "tool", "0 0 0.45")
        + _joint("finger_joint", "prismatic", "tool", "finger_left", "0 0 0.02")
        + _joint("finger_joint2", "prismatic", "tool", "finger_right", "0 0 0.02", extra='<mimic joint="finger_joint"/>')
        + "</robot>\n"
    )


def write_package(root: Path, urdf_text: str) -> Path:
    """A ROS-like package folder: tinyarm/urdf/tinyarm.urdf and tinyarm/meshes/cube.stl."""
    (root / "tinyarm" / "urdf").mkdir(parents=True)
    (root / "tinyarm" / "meshes").mkdir()
    (root / "tinyarm" / "meshes" / "cube.stl").write_bytes(cube_stl())
    urdf = root / "tinyarm" / "urdf" / "tinyarm.urdf"
    urdf.write_text(urdf_text)
    return urdf


def ignored_reasons(scene: Path) -> dict[tuple[str, str], str]:
    """``ignore_contacts`` with each entry's comment (the reason cpmp init wrote)."""
    out = {}
    for line in (scene / "scene.yaml").read_text().splitlines():
        if line.startswith("  - [") and "#" in line:
            pair, why = line[4:].split("#", 1)
            a, b = yaml.safe_load(pair)
            out[(a, b)] = why.strip()
    return out


@pytest.fixture(scope="module")
def tiny_scene(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("pkg")
    urdf = write_package(root, tiny_urdf())
    out = tmp_path_factory.mktemp("scenes") / "tiny"
    run_cpmp("init", urdf, "--out", out, "--samples", "3000")
    return out


def test_init_writes_a_scene_cpmp_loads_with_the_arm_joints_and_a_free_home(tiny_scene):
    spec = load_scene(tiny_scene)  # validates everything, the home's freedom included
    assert spec.joints == ("j1", "j2", "j3")  # the fingers are not the arm's
    assert spec.home == (0.0, 0.0, 0.0)
    assert spec.max_velocity == (2.5, 2.5, 2.5)  # the URDF's <limit velocity>
    sim = Simulator(spec)
    assert sim.model.body(sim.model.site_bodyid[sim.ee_site]).name == "tool"  # the last link before the gripper
    joint_names = {sim.model.joint(j).name for j in range(sim.model.njnt)}
    assert joint_names == {"j1", "j2", "j3"}  # finger joints (one a mimic) made fixed
    assert sim.model.body("robot_mount").id == sim.model.body("base_link").parentid
    assert (tiny_scene / "meshes" / "cube.stl").is_file()


def test_the_scene_needs_nothing_outside_its_folder(tmp_path):
    urdf = write_package(tmp_path / "pkg", tiny_urdf())
    run_cpmp("init", urdf, "--out", tmp_path / "scene", "--samples", "200")
    shutil.rmtree(tmp_path / "pkg")
    moved = tmp_path / "elsewhere"
    shutil.move(tmp_path / "scene", moved)
    assert load_scene(moved).joints == ("j1", "j2", "j3")


def test_self_collision_matrix_classes_each_pair_for_its_reason(tiny_scene):
    reasons = ignored_reasons(tiny_scene)
    assert reasons[("base_link", "link1")] == "adjacent"  # the base is static: MuJoCo's parent filter skips it
    assert reasons[("base_link", "link2")] == "default"  # the sphere overlaps the base at zero (and always)
    assert ("base_link", "link3") not in reasons  # folds onto the base sometimes: must stay checked
    sim = Simulator(load_scene(tiny_scene))
    folded = np.array([0.0, 0.0, 2.9])
    assert ("base_link/geom0", "link3/geom0") in sim.contact_pairs(folded)  # unnamed URDF geoms: body and index
    # every pair called "never" really never touched in other random configurations
    never = [pair for pair, why in reasons.items() if why == "never"]
    raw = mujoco.MjModel.from_xml_path(str(tiny_scene / "scene.xml"))
    data = mujoco.MjData(raw)
    index = sim.qpos_index
    seen = set()
    for q in np.random.default_rng(11).uniform(sim.lower, sim.upper, size=(2000, 3)):
        data.qpos[index] = q
        mujoco.mj_kinematics(raw, data)
        mujoco.mj_collision(raw, data)
        seen |= {tuple(sorted(raw.body(raw.geom_bodyid[g]).name for g in c)) for c in data.contact.geom[: data.ncon]}
    assert not seen & set(never)
    assert ("base_link", "link3") in seen


def test_the_always_pair_is_what_keeps_home_free(tiny_scene, tmp_path):
    text = (tiny_scene / "scene.yaml").read_text()
    folder = tmp_path / "s"
    shutil.copytree(tiny_scene, folder)
    (folder / "scene.yaml").write_text(text.replace("  - [base_link, link2]", "  - [base_link, link1]  # dup"))
    done = run_cpmp("explore", folder, "--out", tmp_path / "x", "--budget", "10", check=False)
    assert done.returncode == 3 and "base_link/geom0-link2/geom1 touch" in done.stderr


def test_home_is_searched_when_the_zero_pose_collides(tmp_path):
    urdf = write_package(tmp_path / "pkg", tiny_urdf(j2_rpy="0 2.6 0"))  # link2 points into the floor at zero
    out = tmp_path / "scene"
    done = run_cpmp("init", urdf, "--out", out, "--samples", "500")
    assert "home searched" in done.stderr
    spec = load_scene(out)
    assert spec.home != (0.0, 0.0, 0.0)
    assert Simulator(spec).collides(np.zeros(3))


def test_srdf_pairs_are_ignored_and_replace_the_never_class(tmp_path):
    urdf = write_package(tmp_path / "pkg", tiny_urdf())
    srdf = tmp_path / "tiny.srdf"
    srdf.write_text('<robot name="tinyarm"><disable_collisions link1="link3" link2="base_link" reason="User"/></robot>')
    out = tmp_path / "scene"
    run_cpmp("init", urdf, "--out", out, "--srdf", srdf, "--samples", "500")
    reasons = ignored_reasons(out)
    assert reasons[("base_link", "link3")] == "srdf: User"
    assert "never" not in reasons.values()
    pairs = Simulator(load_scene(out)).contact_pairs(np.array([0.0, 0.0, 2.9]))
    assert pairs and all("link3/geom0" not in pair for pair in pairs)  # the tool still touches the base


def test_an_mjcf_robot_works_too(tmp_path):
    out = tmp_path / "scene"
    run_cpmp("init", PHONE_SCENE / "scene.xml", "--out", out, "--samples", "300")
    spec = load_scene(out)
    assert spec.joints == ("j1", "j2", "j3", "j4", "j5")


@pytest.mark.parametrize("case, fragment", [
    ("not_xml", "not valid XML"),
    ("missing_mesh", "link 'link1': collision mesh 'package://tinyarm/meshes/nope.stl' not found"),
    ("dae_mesh", "collision mesh 'package://tinyarm/meshes/cube.dae' is .dae; MuJoCo loads"),
    ("xacro", "is a xacro file"),
    ("bad_root", "root element <sdf>; expected <robot> (a URDF) or <mujoco> (an MJCF)"),
    ("ee_link", "--ee-link: no link 'tol' (did you mean 'tool'?)"),
    ("srdf", "not valid XML"),
    ("no_links", "the URDF has no <link>: nothing to import"),
])
def test_bad_robot_files_are_one_line_exit_3_and_write_nothing(tmp_path, capfd, case, fragment):
    """In this process (conftest's cpmp_in_process) but for not_xml, which runs the console script."""
    text = {
        "not_xml": "<robot name='x'><link>",
        "missing_mesh": tiny_urdf(link1_mesh="package://tinyarm/meshes/nope.stl"),
        "dae_mesh": tiny_urdf(link1_mesh="package://tinyarm/meshes/cube.dae"),
        "xacro": tiny_urdf().replace('<robot name="tinyarm">', '<robot name="tinyarm" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                                     '<xacro:property name="a" value="1"/>'),
        "bad_root": "<sdf version='1.6'/>",
        "no_links": '<robot name="x"></robot>',
    }.get(case, tiny_urdf())
    urdf = write_package(tmp_path / "pkg", text)
    (urdf.parent.parent / "meshes" / "cube.dae").write_text("<COLLADA>")
    extra = {"ee_link": ["--ee-link", "tol"], "srdf": ["--srdf", str(urdf.parent.parent / "meshes" / "cube.dae")]}
    out = tmp_path / "scene"
    args = ("init", urdf, "--out", out, *extra.get(case, []))
    done = run_cpmp(*args, check=False) if case == "not_xml" else cpmp_in_process(*args, capfd=capfd)
    assert done.returncode == 3, done.stderr
    assert "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and fragment in done.stderr, done.stderr
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".scene")]


EXAMPLE_ROBOTS = Path(mujoco.__file__).parents[1] / "cmeel.prefix" / "share" / "example-robot-data" / "robots"


@pytest.mark.skipif(not EXAMPLE_ROBOTS.is_dir(), reason="example-robot-data (a test extra) is not installed")
def test_ur5_of_example_robot_data(tmp_path):
    out = tmp_path / "ur5"
    run_cpmp("init", EXAMPLE_ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf", "--out", out, "--samples", "2000")
    spec = load_scene(out)
    assert len(spec.joints) == 6 and spec.joints[0] == "shoulder_pan_joint"
    sim = Simulator(spec)
    assert sim.model.body(sim.model.site_bodyid[sim.ee_site]).name == "tool0"
    assert ("base_link", "shoulder_link") in spec.ignored_pairs
    assert sorted(p.name for p in (out / "meshes").iterdir()) == [
        "base.stl", "forearm.stl", "shoulder.stl", "upperarm.stl", "wrist1.stl", "wrist2.stl", "wrist3.stl"]


def test_same_robot_and_seed_give_the_same_bytes(tmp_path):
    urdf = write_package(tmp_path / "pkg", tiny_urdf(j2_rpy="0 2.6 0"))  # a searched home: the seed matters
    for run in ("a", "b"):
        run_cpmp("init", urdf, "--out", tmp_path / run / "scene", "--samples", "300", "--seed", "4")
    for name in ("scene.xml", "scene.yaml", "meshes/cube.stl"):
        assert (tmp_path / "a" / "scene" / name).read_bytes() == (tmp_path / "b" / "scene" / name).read_bytes(), name


def _degree_copy(tmp_path: Path, ranges: str | None = None) -> Path:
    """The phone's MJCF without its <compiler angle="radian"/>: MuJoCo then reads its ranges in degrees."""
    xml = tmp_path / "arm.xml"
    text = (PHONE_SCENE / "scene.xml").read_text()
    assert text.count('<compiler angle="radian"/>') == 1
    text = text.replace('<compiler angle="radian"/>', "")
    if ranges is not None:  # every joint range written as ``ranges`` (degrees, as a user meaning them would)
        import re

        text = re.sub(r'range="[^"]*"', f'range="{ranges}"', text)
    xml.write_text(text)
    return xml


def test_an_mjcf_whose_ranges_look_like_radians_read_as_degrees_is_warned_about_joint_by_joint(tmp_path):
    done = run_cpmp("init", _degree_copy(tmp_path), "--out", tmp_path / "scene", "--samples", "200")
    warned = [line for line in done.stderr.splitlines() if line.startswith("init: warning")]
    assert len(warned) == 5 and all("in degrees (MJCF's default)" in line for line in warned)
    assert "the range [-1.5708, 1.5708] of joint 'j1' in degrees (MJCF's default): [-0.02742, 0.02742] rad" in warned[0]
    assert '<compiler angle="radian"/>' in warned[0]


def test_no_warning_for_ranges_in_radians_or_for_degrees_meant_as_degrees(tmp_path):
    radians = run_cpmp("init", PHONE_SCENE / "scene.xml", "--out", tmp_path / "radians", "--samples", "200")
    degrees = run_cpmp("init", _degree_copy(tmp_path, "-170 170"), "--out", tmp_path / "degrees", "--samples", "200")
    assert "init: warning" not in radians.stderr + degrees.stderr
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "degrees" / "scene.xml"))
    assert np.allclose(model.jnt_range[model.joint("j1").id], np.radians([-170, 170]))
