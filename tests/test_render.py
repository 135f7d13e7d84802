"""cpmp render and cpmp picture (exploration, partition) on real runs: images that show something, change when the robot moves,
one key frame per plan step, one exploration panel per mode, doors along their sweeps, same bytes twice.

Renders are small (160x120, a few dozen frames) and go through the ``cpmp``
console script, which chooses MuJoCo's GL back-end before importing it (this
process has MuJoCo imported already, without one).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from PIL import Image

from conftest import GLASSHOUSE_SCENE, PHONE_SCENE, ROOT, run_cpmp
from cpmp_cli.pictures import figures
from cpmp_cli.artifacts.plan_file import read_plan
from cpmp_cli.pictures.render import frame_indices
from cpmp_cli.artifacts.records import read_path
from cpmp_cli.pictures.view import Poses, auto_camera, heights_matter, path_poses, scene_plane
from cpmp_cli.motion.scene import Simulator, load_scene

SMALL = ("--width", "160", "--height", "120", "--fps", "10", "--rate", "8", "--hold", "0.2")
FIXTURE_PARTITION = ROOT / "tests" / "fixtures" / "pictures" / "partition.json"


def _panels(png: Path) -> list[dict]:
    return json.loads(Image.open(png).text["cpmp"])["panels"]


def _crops(png: Path) -> list[np.ndarray]:
    image = np.asarray(Image.open(png).convert("RGB")).astype(np.int16)
    return [image[top:bottom, left:right] for left, top, right, bottom in (p["box"] for p in _panels(png))]


def _one_error_line(done, *names: str) -> None:
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    for name in names:
        assert name in lines[0]


@pytest.fixture(scope="module")
def glasshouse_render(glasshouse, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("glasshouse_render")
    run_cpmp("render", glasshouse / "water_and_light" / "path.json", "--scene", GLASSHOUSE_SCENE, "--out", out, *SMALL)
    return out


def test_the_video_shows_the_scene_and_the_robot_moving(glasshouse_render):
    frames = imageio.mimread(glasshouse_render / "replay.mp4")
    assert len(frames) > 20
    assert frames[0].shape == (120, 160, 3)
    assert all(frame.std() > 10 for frame in frames[::4]), "a blank frame"
    changes = [np.abs(a.astype(np.int16) - b).mean() for a, b in zip(frames, frames[1:])]
    assert sum(change > 0.3 for change in changes) > len(frames) // 3, "the frames hardly change"


def test_one_key_frame_per_plan_step_and_each_differs_from_the_last(glasshouse_render, glasshouse):
    plan = read_plan(glasshouse / "water_and_light" / "plan.txt")
    keyframes = glasshouse_render / "keyframes.png"
    panels = _panels(keyframes)
    assert [p["title"] for p in panels] == [f"{n}. {action}" for n, action in enumerate(plan, start=1)]
    crops = _crops(keyframes)
    assert all(crop.std() > 10 for crop in crops), "a blank key frame"
    changes = [np.abs(a - b).mean() for a, b in zip(crops, crops[1:])]
    assert all(change > 0 for change in changes), "a step changed nothing on screen"
    # a release can be a tiny motion out of the zone; most steps move the arm visibly
    assert sum(change > 0.5 for change in changes) >= len(changes) - 2, changes


def test_doors_pass_through_their_joint_values_while_the_robot_holds(glasshouse):
    spec = load_scene(GLASSHOUSE_SCENE)
    path = read_path(glasshouse / "water_and_light" / "path.json")
    poses = path_poses(path, spec)
    door1 = [o.name for o in spec.articulated].index("door1")
    opening = next(s.step for s in path.steps if s.action.startswith("open_door1"))
    values = poses.objects[poses.step == opening, door1]
    closed, open_ = spec.articulated[door1].value("closed"), spec.articulated[door1].value("open")
    between = values[(values - closed) * (values - open_) < 0]
    assert len(between) >= 10, "door1 jumps instead of sweeping"
    assert np.all(np.diff(values) * np.sign(open_ - closed) >= -1e-12), "door1 does not move monotonically"
    sweeping = (poses.step == opening) & ((poses.objects[:, door1] - closed) * (poses.objects[:, door1] - open_) < 0)
    assert np.ptp(poses.q[sweeping], axis=0).max() < 1e-9, "the robot moves during the sweep"
    assert np.isclose(poses.objects[poses.step_ends[opening - 1], door1], open_)


def test_the_same_path_gives_the_same_key_frames_and_the_camera_can_be_moved(glasshouse, glasshouse_render, tmp_path):
    path = glasshouse / "water_and_light" / "path.json"
    run_cpmp("render", path, "--scene", GLASSHOUSE_SCENE, "--out", tmp_path / "again", *SMALL)
    assert (tmp_path / "again" / "keyframes.png").read_bytes() == (glasshouse_render / "keyframes.png").read_bytes()
    done = run_cpmp("render", path, "--scene", GLASSHOUSE_SCENE, "--out", tmp_path / "moved", *SMALL,
                    "--azimuth", "30", "--elevation", "-35", "--distance", "3.5", "--lookat", "0.5,0,0.3")
    assert "azimuth 30, elevation -35, distance 3.50" in done.stderr
    moved, default = _crops(tmp_path / "moved" / "keyframes.png"), _crops(glasshouse_render / "keyframes.png")
    assert np.abs(moved[0] - default[0]).mean() > 5


def test_the_phone_is_seen_obliquely_from_the_robots_side(phone_run, tmp_path):
    task = phone_run / "call_all"
    done = run_cpmp("render", task / "path.json", "--scene", PHONE_SCENE, "--out", tmp_path, *SMALL)
    assert "elevation -20" in done.stderr
    assert len(_panels(tmp_path / "keyframes.png")) == len(read_plan(task / "plan.txt"))
    assert imageio.mimread(tmp_path / "replay.mp4")[0].std() > 10


def test_the_planes_come_from_the_zones():
    glasshouse = scene_plane(Simulator(load_scene(GLASSHOUSE_SCENE)))
    phone = scene_plane(Simulator(load_scene(PHONE_SCENE)))
    assert (glasshouse.name, glasshouse.across_sign) == ("xy", 1)
    # the keypad wall faces the robot along +x: seen from the robot, +y points left
    assert (phone.name, phone.normal, phone.facing, phone.across_sign) == ("yz", 0, 1, -1)
    assert scene_plane(Simulator(load_scene(PHONE_SCENE)), "xz").name == "xz"


def test_heights_matter_unless_the_workspace_is_flat_and_level():
    rng = np.random.default_rng(2)
    table = np.c_[rng.uniform(-1, 1, (300, 2)), rng.uniform(0.3, 0.35, 300)]  # 5 cm of height over 2 m
    assert not heights_matter(table)
    assert heights_matter(table[:, [0, 2, 1]])  # the same points on a wall: thin along y, tall
    assert heights_matter(rng.uniform(-1, 1, (300, 3)))  # a 3D cloud
    tilted = table @ np.array([[1, 0, 0], [0, np.cos(1.0), -np.sin(1.0)], [0, np.sin(1.0), np.cos(1.0)]])
    assert heights_matter(tilted)  # flat but 57 degrees off level: a top view would squash it


def test_a_3d_workspace_is_not_seen_from_above():
    """The UR5's zones are nearly level (what the zones alone say: top-down); its arm works in 3D."""
    sim = Simulator(load_scene(ROOT / "scenes" / "ur5"))
    reach = sim.end_effectors(np.random.default_rng(0).uniform(sim.lower, sim.upper, (400, len(sim.lower))))
    assert scene_plane(sim).name == "xy"
    plane = scene_plane(sim, None, reach)
    assert plane.name == "yz"  # across the zones: the lamp and the fan differ in y, not in x
    assert auto_camera(sim, reach, 4 / 3, plane).elevation == -20.0
    assert scene_plane(sim, "xy", reach).name == "xy"  # an option still overrides
    glasshouse = Simulator(load_scene(GLASSHOUSE_SCENE))  # a planar arm: its workspace is flat and level
    flat = glasshouse.end_effectors(np.random.default_rng(0).uniform(glasshouse.lower, glasshouse.upper, (400, 4)))
    assert scene_plane(glasshouse, None, flat).name == "xy"


def test_frames_are_evenly_spaced_in_time_and_step_ends_are_held():
    clock = np.linspace(0.0, 2.0, 201)  # 201 poses over 2 s
    poses = Poses(np.zeros((201, 1)), np.zeros((201, 0)), np.zeros(201, int), np.zeros(201, int), clock, clock, (100, 200))
    frames = frame_indices(poses, clock, fps=10, hold=0.3)
    assert frames[0] == 0 and frames[-1] == 200
    assert list(frames).count(100) == 1 + 3 and list(frames).count(200) == 1 + 3
    assert np.all(np.diff(frames) >= 0)
    moving = np.diff(clock[np.unique(frames)])
    assert np.allclose(moving, 0.1, atol=0.011)


def test_render_refuses_bad_input_with_one_line(phone_run, tmp_path):
    task = phone_run / "call_all"
    done = run_cpmp("render", phone_run / "kb_m.json", "--scene", PHONE_SCENE, "--out", tmp_path, check=False)
    assert done.returncode == 3
    _one_error_line(done, "kb_m.json", "cpmp.path")
    done = run_cpmp("render", task / "path.json", "--scene", GLASSHOUSE_SCENE, "--out", tmp_path, check=False)
    assert done.returncode == 3
    _one_error_line(done, "path.json", "joints")
    truncated = tmp_path / "path.json"
    truncated.write_text((task / "path.json").read_text()[:5000])
    done = run_cpmp("render", truncated, "--scene", PHONE_SCENE, "--out", tmp_path, check=False)
    assert done.returncode == 3
    _one_error_line(done, str(truncated), "truncated")
    record = json.loads((task / "path.json").read_text())
    record["steps"][1]["configurations"][0] = [0.0]
    (tmp_path / "short.json").write_text(json.dumps(record))
    done = run_cpmp("render", tmp_path / "short.json", "--scene", PHONE_SCENE, "--out", tmp_path, check=False)
    assert done.returncode == 3
    _one_error_line(done, "short.json", "steps[1].configurations")
    done = run_cpmp("render", task / "path.json", "--scene", PHONE_SCENE, "--width", "15", check=False)
    assert done.returncode == 2
    assert not list(tmp_path.glob("*.mp4"))


# --------------------------------------------------------------------------- cpmp picture


def test_the_exploration_has_one_panel_per_mode_with_the_path_on_top(glasshouse, tmp_path):
    target = tmp_path / "exploration.png"
    run_cpmp("picture", "exploration", glasshouse / "tree.npz", "--scene", GLASSHOUSE_SCENE,
             "--path", glasshouse / "water_and_light" / "path.json", "--out", target)
    explore = json.loads((glasshouse / "explore.json").read_text())
    panels = _panels(target)
    assert len(panels) == len(explore["modes"]) == 8
    titles = [p["title"] for p in panels]
    assert "initial" in titles and "door1 open" in titles and "door1, door2, door3 open" in titles
    assert sum(p["states"] for p in panels) == explore["vertices"]
    assert all(crop.std() > 10 for crop in _crops(target))
    again = tmp_path / "again.png"
    run_cpmp("picture", "exploration", glasshouse / "tree.npz", "--scene", GLASSHOUSE_SCENE,
             "--path", glasshouse / "water_and_light" / "path.json", "--out", again)
    assert again.read_bytes() == target.read_bytes()


def test_the_phone_exploration_is_one_panel_on_the_wall_plane(phone_run, tmp_path):
    done = run_cpmp("picture", "exploration", phone_run / "tree.npz", "--scene", PHONE_SCENE, "--out", tmp_path / "e.png")
    assert [p["title"] for p in _panels(tmp_path / "e.png")] == ["initial"]
    assert "1 mode panel" in done.stderr


def test_picture_refuses_bad_input_with_one_line(phone_run, glasshouse, tmp_path):
    done = run_cpmp("picture", "exploration", glasshouse / "tree.npz", "--scene", GLASSHOUSE_SCENE,
                    "--path", phone_run / "call_all" / "path.json", "--out", tmp_path / "x.png", check=False)
    assert done.returncode == 3
    _one_error_line(done, "path.json", "another tree.npz")
    done = run_cpmp("picture", "exploration", phone_run / "tree.npz", "--scene", GLASSHOUSE_SCENE, "--out", tmp_path / "x.png", check=False)
    assert done.returncode == 3
    _one_error_line(done, "scene.yaml")
    done = run_cpmp("picture", "exploration", phone_run / "tree.npz", "--out", tmp_path / "x.png", check=False)
    assert done.returncode == 2 and "--scene" in done.stderr
    broken = json.loads(FIXTURE_PARTITION.read_text())
    broken["edges"].append({"child": "n1", "parent": "n3", "shared": []})
    (tmp_path / "partition.json").write_text(json.dumps(broken))
    done = run_cpmp("picture", "partition", tmp_path / "partition.json", check=False)
    assert done.returncode == 3
    _one_error_line(done, "partition.json", "edges", "not a tree")
    assert not list(tmp_path.glob("*.png"))


def test_the_decomposition_is_drawn_without_graphviz_too(tmp_path):
    target = tmp_path / "decomposition.png"
    assert figures.partition_picture(FIXTURE_PARTITION, target, "matplotlib") == "matplotlib"
    [panel] = _panels(target)
    assert panel["nodes"] == 4
    assert _crops(target)[0].std() > 2  # a few nodes on white
    done = run_cpmp("picture", "partition", FIXTURE_PARTITION, "--out", tmp_path / "auto.png")
    drawer = "graphviz dot" if shutil.which("dot") else "matplotlib"
    assert f"drawn with {drawer}" in done.stderr
    assert Image.open(tmp_path / "auto.png").size[0] > 100


@pytest.mark.skipif(shutil.which("dot") is None, reason="graphviz's dot is not installed")
def test_picture_with_dot_draws_the_same_png_as_the_partition_stage(tmp_path):
    from cpmp_cli.planning.partition import run_partition

    run_partition(ROOT / "tests" / "fixtures" / "pddl" / "corridor" / "domain.pddl", tmp_path)
    assert figures.partition_picture(tmp_path / "partition.json", tmp_path / "decomposition.png", "dot") == "graphviz dot"
    assert (tmp_path / "decomposition.png").read_bytes() == (tmp_path / "partition.png").read_bytes()


def test_the_phone_partition_is_drawn(phone_run, tmp_path):
    run_cpmp("partition", phone_run / "call_all" / "domain.pddl", "--out", tmp_path)
    run_cpmp("picture", "partition", tmp_path / "partition.json", "--drawer", "matplotlib")
    nodes = json.loads((tmp_path / "partition.json").read_text())["counts"]["nodes"]
    assert _panels(tmp_path / "decomposition.png")[0]["nodes"] == nodes
