"""The phone scene generator and scene.yaml / MJCF validation (cpmp_cli.motion.scene)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from conftest import GLASSHOUSE_SCENE, PHONE_SCENE, cpmp_in_process, edit, run_cpmp
from cpmp_cli.errors import InputError
from cpmp_cli.motion.scene import Simulator, load_scene

GENERATOR = PHONE_SCENE / "generate.py"
PHONE_OBJECTS = {"key1", "key2", "unlock", "lock", "a", "b", "c", "call"}


def generate(out: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(GENERATOR), *args, "--out", str(out)], capture_output=True, text=True
    )


# --------------------------------------------------------------------------- generator


def test_generator_reproduces_the_committed_scene_byte_for_byte(tmp_path):
    done = generate(tmp_path, "--joints", "5")
    assert done.returncode == 0, done.stderr
    for name in ("scene.xml", "scene.yaml"):
        assert (tmp_path / name).read_bytes() == (PHONE_SCENE / name).read_bytes(), name


@pytest.mark.parametrize("joints", range(2, 10))
def test_generated_scene_loads_with_joints_in_radians(tmp_path, joints):
    done = generate(tmp_path, "--joints", str(joints))
    assert done.returncode == 0, done.stderr
    spec = load_scene(tmp_path)
    assert spec.joints == tuple(f"j{k}" for k in range(1, joints + 1))
    assert len(spec.objects) == 8
    assert set(spec.object_names) == PHONE_OBJECTS
    assert all(o.zone == f"{o.name}_zone" for o in spec.objects)
    assert spec.home == (0.0,) * joints
    sim = Simulator(spec)
    assert sim.model.njnt == joints
    assert not sim.collides(np.array(spec.home)), sim.contact_pairs(np.array(spec.home))
    # MJCF reads angles in degrees unless told otherwise: 2.2 "degrees" would be 0.04 rad.
    span = sim.upper - sim.lower
    assert span[0] == pytest.approx(np.pi, abs=1e-3)  # yaw: +-90 degrees
    assert np.all(span[1:] > 3.0), span
    for k in range(joints):
        j = sim.model.joint(f"j{k + 1}").id
        assert sim.model.jnt_limited[j]
        assert sim.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE


@pytest.mark.parametrize("joints", ["1", "10", "0", "-3"])
def test_generator_refuses_joint_counts_outside_2_to_9(tmp_path, joints):
    out = tmp_path / "scene"
    done = generate(out, "--joints", joints)
    assert done.returncode != 0
    assert "--joints" in done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()


# --------------------------------------------------------------------------- bad scenes


@pytest.fixture
def scene_copy(tmp_path) -> Path:
    """A fresh copy of the phone scene folder, for one test to break."""
    folder = tmp_path / "phone"
    shutil.copytree(PHONE_SCENE, folder, ignore=shutil.ignore_patterns("generate.py", "__pycache__"))
    return folder


def input_error(folder: Path) -> InputError:
    with pytest.raises(InputError) as caught:
        load_scene(folder)
    message = str(caught.value)
    assert "\n" not in message
    return caught.value


HOME = "home: [0.0, 0.0, 0.0, 0.0, 0.0]"

# (case id, old text in scene.yaml, new text, fragments the message must hold)
YAML_CASES = [
    ("unknown_top_level_key", "name: phone\n", "name: phone\ncolour: red\n",
     ["unknown key 'colour' in the scene", "allowed keys: name, mjcf, robot, objects, ignore_contacts"]),
    ("missing_robot",
     "robot:\n  joints: [j1, j2, j3, j4, j5]\n  end_effector: ee\n  " + HOME + "\n", "",
     ["missing key 'robot'"]),
    ("unknown_joint", "joints: [j1, j2, j3, j4, j5]", "joints: [j1, j2, j3_, j4, j5]",
     ["robot.joints", "'j3_'", "did you mean 'j3'", "['j1', 'j2', 'j3', 'j4', 'j5']"]),
    ("end_effector_typo", "end_effector: ee", "end_effector: eee",
     ["robot.end_effector", "'eee'", "did you mean 'ee'"]),
    ("zone_typo", "zone: key2_zone", "zone: key2_zon",
     ["objects.key2.zone", "'key2_zon'", "did you mean 'key2_zone'"]),
    ("kind_not_switch", "a: {kind: switch", "a: {kind: lever",
     ["objects.a.kind", "'lever'", "switch"]),
    ("home_too_short", HOME, "home: [0.0, 0.0, 0.0, 0.0]",
     ["robot.home", "5 numbers"]),
    ("home_too_long", HOME, "home: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
     ["robot.home", "5 numbers"]),
    ("home_outside_range", HOME, "home: [0.0, 0.0, 0.0, 2.5, 0.0]",
     ["robot.home", "'j4'", "outside its range"]),
    # j2 tips the arm forward into the wall
    ("home_hits_wall", HOME, "home: [0.0, 1.5, 0.0, 0.0, 0.0]",
     ["robot.home is in collision", "wall", "link5_g"]),
    # j2 back and j3 down: the fingertip link goes through the floor
    ("home_hits_floor", HOME, "home: [0.0, -2.0, -0.5, 0.0, 0.0]",
     ["robot.home is in collision", "floor-link5_g"]),
    ("malformed_yaml", "joints: [j1, j2, j3, j4, j5]", "joints: [j1, j2, j3, j4, j5]]",
     ["YAML syntax error", "line 5"]),
    ("mjcf_missing", "mjcf: scene.xml", "mjcf: missing.xml",
     ["mjcf", "'missing.xml'"]),
]


@pytest.mark.parametrize("old,new,fragments", [c[1:] for c in YAML_CASES], ids=[c[0] for c in YAML_CASES])
def test_bad_scene_yaml_names_file_and_item(scene_copy, old, new, fragments):
    yaml_path = scene_copy / "scene.yaml"
    edit(yaml_path, old, new)
    error = input_error(scene_copy)
    assert error.where == str(yaml_path)
    message = str(error)
    assert message.startswith(str(yaml_path))
    for fragment in fragments:
        assert fragment in message


def test_home_in_collision_names_exactly_the_touching_geoms(scene_copy):
    edit(scene_copy / "scene.yaml", HOME, "home: [0.0, 1.5, 0.0, 0.0, 0.0]")
    spec = load_scene(PHONE_SCENE)
    pairs = Simulator(spec).contact_pairs(np.array([0.0, 1.5, 0.0, 0.0, 0.0]))
    assert pairs and all("wall" in pair for pair in pairs)
    message = str(input_error(scene_copy))
    assert message.endswith(": geoms " + ", ".join(f"{a}-{b}" for a, b in pairs) + " touch")


def test_mjcf_rejected_by_mujoco_carries_its_message_and_path(scene_copy):
    xml = scene_copy / "scene.xml"
    edit(xml, '<geom name="link3_g" type="capsule"', '<geom name="link3_g" type="capsul"')
    error = input_error(scene_copy)
    assert Path(error.where) == xml.resolve()
    message = str(error)
    assert "MuJoCo rejected the model" in message
    assert "'capsul'" in message and "geom" in message  # MuJoCo's own words
    assert "line" in message


def test_unparsable_mjcf_xml_is_an_input_error(scene_copy):
    xml = scene_copy / "scene.xml"
    edit(xml, "  </worldbody>\n", "")
    error = input_error(scene_copy)
    assert Path(error.where) == xml.resolve()
    assert "MuJoCo rejected the model" in str(error)


def test_scene_folder_without_scene_yaml(scene_copy):
    (scene_copy / "scene.yaml").unlink()
    error = input_error(scene_copy)
    assert error.where == str(scene_copy / "scene.yaml")
    assert "no such scene file" in str(error)


def test_scene_path_that_does_not_exist(tmp_path):
    error = input_error(tmp_path / "nowhere")
    assert error.where == str(tmp_path / "nowhere")


def test_empty_scene_yaml(scene_copy):
    (scene_copy / "scene.yaml").write_text("")
    error = input_error(scene_copy)
    assert error.where == str(scene_copy / "scene.yaml")
    assert "mapping" in str(error)


# Inputs that once reached an unguarded Python error inside load_scene.
ROBUSTNESS_CASES = [
    pytest.param(
        "bytes", None, None, [], id="not_utf8",
    ),
    pytest.param(
        "text", "  call: {kind: switch, zone: call_zone}\n",
        "  call: {kind: switch, zone: call_zone}\n  7: {kind: switch, zone: a_zone}\n", ["objects.7"],
        id="numeric_object_name",
    ),
    pytest.param(
        "text", "a: {kind: switch", "a: {kind: [switch]", ["objects.a.kind"], id="kind_is_a_list",
    ),
]


@pytest.mark.parametrize("how,old,new,fragments", ROBUSTNESS_CASES)
def test_odd_scene_yaml_is_an_input_error_not_a_crash(scene_copy, tmp_path, capfd, how, old, new, fragments):
    yaml_path = scene_copy / "scene.yaml"
    if how == "bytes":
        yaml_path.write_bytes(yaml_path.read_bytes() + b"# caf\xe9 in latin-1\n")
    else:
        edit(yaml_path, old, new)
    out = tmp_path / "out"
    done = cpmp_in_process("explore", scene_copy, "--out", out, capfd=capfd)
    assert "Traceback" not in done.stderr
    assert done.returncode == 3, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert str(yaml_path) in lines[0]
    for fragment in fragments:
        assert fragment in lines[0]
    assert not out.exists()


# --------------------------------------------------------------------------- through the CLI

CLI_CASES = {
    "unknown_joint": ("scene.yaml", "joints: [j1, j2, j3, j4, j5]", "joints: [j1, j2, j3_, j4, j5]", "'j3_'"),
    "malformed_yaml": ("scene.yaml", "joints: [j1, j2, j3, j4, j5]", "joints: [j1, j2, j3, j4, j5]]", "line 5"),
    "home_in_collision": ("scene.yaml", HOME, "home: [0.0, 1.5, 0.0, 0.0, 0.0]", "wall"),
    "mjcf_rejected": ("scene.xml", 'name="link3_g" type="capsule"', 'name="link3_g" type="capsul"', "'capsul'"),
    "mjcf_missing": ("scene.yaml", "mjcf: scene.xml", "mjcf: missing.xml", "'missing.xml'"),
}


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_explore_on_a_bad_scene_exits_3_with_one_line(scene_copy, tmp_path, capfd, case):
    """In this process (conftest's cpmp_in_process); the next test runs the console script."""
    name, old, new, fragment = CLI_CASES[case]
    edit(scene_copy / name, old, new)
    out = tmp_path / "out"
    done = cpmp_in_process("explore", scene_copy, "--out", out, capfd=capfd)
    assert done.returncode == 3, done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("cpmp explore: error: ")
    assert str(scene_copy / name) in lines[0]
    assert fragment in lines[0]
    assert not out.exists()


def test_explore_on_a_folder_without_scene_yaml_exits_3(scene_copy, tmp_path):
    (scene_copy / "scene.yaml").unlink()
    out = tmp_path / "out"
    done = run_cpmp("explore", scene_copy, "--out", out, check=False)
    assert done.returncode == 3
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(scene_copy / "scene.yaml") in lines[0]
    assert "Traceback" not in done.stderr
    assert not out.exists()


# --------------------------------------------------------------------------- the YAML reader (issue 15)


@pytest.mark.parametrize("name", ["yes", "no", "on", "off", "y", "n"])
def test_yaml_1_1_booleans_stay_names(scene_copy, name):
    """An object named yes is the string 'yes', not True (PyYAML's YAML 1.1 default)."""
    edit(scene_copy / "scene.yaml", "  a: {kind: switch", f"  {name}: {{kind: switch")
    assert name in load_scene(scene_copy).object_names


def test_true_and_false_are_still_booleans(tmp_path):
    from cpmp_cli.artifacts.yaml_input import read_yaml

    path = tmp_path / "x.yaml"
    path.write_text("a: true\nb: False\nc: yes\nd: ~\n")
    assert read_yaml(path, "a test file") == {"a": True, "b": False, "c": "yes", "d": None}


def test_a_merge_key_may_be_overridden_but_a_key_not_repeated(tmp_path):
    from cpmp_cli.artifacts.yaml_input import read_yaml

    path = tmp_path / "x.yaml"
    path.write_text("base: &b {kind: switch, zone: z1}\nobj: {<<: *b, zone: z2}\n")
    assert read_yaml(path, "a test file")["obj"] == {"kind": "switch", "zone": "z2"}
    path.write_text("obj:\n  zone: z1\n  kind: switch\n  zone: z2\n")
    with pytest.raises(InputError, match=r"line 4, column 3: duplicate key 'zone' \(first at line 2\)"):
        read_yaml(path, "a test file")


def test_a_long_key_is_named_whatever_pyyaml_says(tmp_path):
    """PyYAML's message for a key over 1024 characters depends on where it is; ours names the key."""
    from cpmp_cli.artifacts.yaml_input import read_yaml

    long = "k" * 1100
    path = tmp_path / "x.yaml"
    for text in (f"{long}: 1\n", f"objects:\n  {long}: 1\n  b: 2\n", f"objects: {{{long}: 1}}\n", f"'{long}': 1\n"):
        path.write_text(text)
        with pytest.raises(InputError, match="a key of 1100 characters"):
            read_yaml(path, "a test file")


def test_settings_refuse_non_finite_numbers_and_too_many_workers():
    from cpmp_cli.cores import max_workers
    from cpmp_cli.motion.explore import ExploreSettings

    for settings, option in ((ExploreSettings(range=float("nan")), "--range"),
                             (ExploreSettings(range=float("inf")), "--range"),
                             (ExploreSettings(step=float("nan")), "--step"),
                             (ExploreSettings(resolution=float("inf")), "--resolution"),
                             (ExploreSettings(workers=max_workers() + 1), "--workers")):
        with pytest.raises(InputError) as caught:
            settings.check()
        assert caught.value.where == option
    ExploreSettings(workers=max_workers()).check()


# --------------------------------------------------------------------------- MJCF angles in degrees


def _without_radians(folder: Path) -> Path:
    edit(folder / "scene.xml", '<compiler angle="radian"/>', "")  # MuJoCo's default: degrees
    return folder


def test_explore_warns_of_ranges_that_look_like_radians_read_as_degrees(scene_copy, tmp_path):
    edit(scene_copy / "scene.xml", '<joint name="j3" type="hinge" axis="0 1 0" range="-2.2 2.2"/>',
         '<joint name="j3" type="hinge" axis="0 1 0" range="-170 170"/>')
    # the warning comes before the explorer starts: a second of exploring is enough
    done = run_cpmp("explore", _without_radians(scene_copy), "--out", tmp_path / "out", "--time-limit", 1, check=False)
    warned = [line for line in done.stderr.splitlines() if line.startswith("cpmp explore: warning")]
    # j2 keeps its -2.2 2.2 (+-2.2 degrees now) and is named; j3, written -170 170, is read as meant
    assert any("the range [-2.2, 2.2] of joint 'j2' in degrees" in line for line in warned)
    assert len(warned) == 4 and not any("'j3'" in line for line in warned)
    done = run_cpmp("explore", PHONE_SCENE, "--out", tmp_path / "radian", "--time-limit", 1, check=False)
    assert "cpmp explore: warning" not in done.stderr


def test_a_home_or_door_state_outside_a_degree_range_says_why(scene_copy, tmp_path):
    edit(scene_copy / "scene.yaml", HOME, "home: [0.0, 1.0, 0.0, 0.0, 0.0]")
    message = str(input_error(_without_radians(scene_copy)))
    assert "robot.home: joint 'j2' is outside its range; MuJoCo read the range [-2.2, 2.2] of joint 'j2' in degrees" in message
    glasshouse = tmp_path / "glasshouse"
    shutil.copytree(GLASSHOUSE_SCENE, glasshouse, ignore=shutil.ignore_patterns("generate.py", "__pycache__"))
    message = str(input_error(_without_radians(glasshouse)))
    assert "outside the range of joint 'door1_hinge'" in message and "the range [-1.5, 0] of joint 'door1_hinge'" in message
