#!/usr/bin/env python3
"""Generate the glasshouse scene of the paper's Figures 1, 2 and 6.

Top view (x to the right, y up), all walls 0.6 m high, the arm in the plane z = 0.3:

        +---------------------------+------------------+
        |                           |    small room    |
        |                         door3   shower_button|
        |       main room           +------door2-------+
        |   (arm base)              |    bean room     |
        |                         door1   light_button |
        +---------------------------+------------------+

door1 joins the main and the bean room, door3 the main and the small room,
door2 the bean and the small room. Each door is a hinged panel with states
closed (0 rad) and open; each has a handle zone, a fixed site on one side of
its doorway from which the arm operates it (door2's on the bean-room side).
The arm is planar: a rotating base and three more hinge joints about z. Its
links are long enough to reach through one doorway, or through door1 and door2
to the shower, but not through door3 and door2 to the light.

    python scenes/glasshouse/generate.py [--out DIR]

Writes scene.xml and scene.yaml. Output depends only on the constants below.
"""

from __future__ import annotations

import argparse
from pathlib import Path

ARM_Z = 0.3
WALL_H = 0.6
T = 0.1  # wall thickness
LINKS = [0.6, 0.55, 0.5, 0.45]  # base to tip, metres
LINK_RADIUS = 0.03
BASE = (0.3, 0.0)
MAIN = (-2.1, 0.8, -1.2, 1.2)  # x0, x1, y0, y1 (inner faces)
EAST_X = MAIN[1]  # the wall between the main room and the two others: x in [EAST_X, EAST_X + T]
FAR_X = 1.85  # inner face of the far east wall
SPLIT_Y = -0.05  # the wall between bean (south) and small (north) room: y in [SPLIT_Y, SPLIT_Y + T]
DOOR1 = (-0.7, -0.1)  # y span of door1's opening in the east wall
DOOR3 = (0.5, 1.1)  # y span of door3's opening in the east wall
DOOR2 = (1.0, 1.6)  # x span of door2's opening in the split wall
LIGHT_Y = -0.55  # the light button on the bean room's far wall
SHOWER_Y = 0.45  # the shower button on the small room's far wall
OPEN = 1.5  # radians: the open angle of every door
ZONE_R = 0.1

# Environment geoms collide with the robot but not with each other (a closed door
# touches its frame); robot geoms collide with the environment and each other.
ENV = 'contype="2" conaffinity="1"'
ROBOT = 'contype="1" conaffinity="3"'


def box(name: str, x0: float, x1: float, y0: float, y1: float, rgba: str = "0.8 0.8 0.75 1") -> str:
    cx, cy, sx, sy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    return (
        f'    <geom name="{name}" type="box" pos="{cx:.4f} {cy:.4f} {WALL_H / 2}" '
        f'size="{sx:.4f} {sy:.4f} {WALL_H / 2}" rgba="{rgba}" {ENV}/>'
    )


def walls() -> list[str]:
    x0, x1, y0, y1 = MAIN
    ex, fx, sy = EAST_X, FAR_X, SPLIT_Y
    return [
        box("wall_south", x0 - T, fx + T, y0 - T, y0),
        box("wall_north", x0 - T, fx + T, y1, y1 + T),
        box("wall_west", x0 - T, x0, y0, y1),
        box("wall_far_east", fx, fx + T, y0, y1),
        # the east wall of the main room, cut by door1 and door3
        box("wall_east_1", ex, ex + T, y0, DOOR1[0]),
        box("wall_east_2", ex, ex + T, DOOR1[1], DOOR3[0]),
        box("wall_east_3", ex, ex + T, DOOR3[1], y1),
        # the wall between the bean and the small room, cut by door2
        box("wall_split_1", ex + T, DOOR2[0], sy, sy + T),
        box("wall_split_2", DOOR2[1], fx, sy, sy + T),
    ]


def door(name: str, hinge: tuple[float, float], length: float, axis_angle: str, swing: float) -> list[str]:
    """A panel hinged at ``hinge``, lying along local +x when closed; opens by ``swing`` rad."""
    lo, hi = sorted((0.0, swing))
    gap = 0.01  # the closed panel stays clear of its frame
    return [
        f'    <body name="{name}" pos="{hinge[0]:.4f} {hinge[1]:.4f} 0" euler="0 0 {axis_angle}">',
        f'      <joint name="{name}_hinge" type="hinge" axis="0 0 1" range="{lo} {hi}"/>',
        f'      <geom name="{name}_panel" type="box" pos="{length / 2:.4f} 0 {WALL_H / 2}" '
        f'size="{length / 2 - gap:.4f} 0.02 {WALL_H / 2 - 0.01}" rgba="0.55 0.35 0.2 1" {ENV}/>',
        "    </body>",
    ]


def zone(name: str, x: float, y: float, rgba: str) -> str:
    return f'    <site name="{name}" type="sphere" pos="{x:.4f} {y:.4f} {ARM_Z}" size="{ZONE_R}" rgba="{rgba}"/>'


def arm() -> list[str]:
    lines = [
        f'    <body name="base" pos="{BASE[0]} {BASE[1]} 0">',
        f'      <geom name="pedestal" type="cylinder" pos="0 0 0.12" size="0.08 0.12" rgba="0.3 0.3 0.35 1" {ENV}/>',
    ]
    closers = ["    </body>"]
    pad = "      "
    for k, length in enumerate(LINKS, start=1):
        pos = f"0 0 {ARM_Z}" if k == 1 else f"{-LINKS[k - 2]:.4f} 0 0"
        limit = "-3.1416 3.1416" if k == 1 else "-2.6 2.6"
        lines += [
            f'{pad}<body name="link{k}" pos="{pos}">',
            f'{pad}  <joint name="j{k}" type="hinge" axis="0 0 1" range="{limit}"/>',
            f'{pad}  <geom name="link{k}_g" type="capsule" fromto="0 0 0 {-length:.4f} 0 0" '
            f'size="{LINK_RADIUS}" rgba="0.9 0.55 0.1 1" {ROBOT}/>',
        ]
        if k == len(LINKS):
            lines.append(f'{pad}  <site name="ee" pos="{-length:.4f} 0 0" size="0.02" rgba="1 0 0 1"/>')
        closers.insert(0, f"{pad}</body>")
        pad += "  "
    return lines + closers


def scene_xml() -> str:
    ex, fx, sy = EAST_X, FAR_X, SPLIT_Y
    parts = [
        '<mujoco model="glasshouse">',
        "  <!-- generated by scenes/glasshouse/generate.py; do not edit by hand -->",
        '  <compiler angle="radian"/>',
        '  <visual><global offwidth="1280" offheight="960"/></visual>',
        "  <worldbody>",
        '    <light pos="0 0 4" dir="0 0 -1"/>',
        '    <geom name="floor" type="plane" size="4 4 0.1" rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>',
        *walls(),
        # Each door swings away from its handle, so the arm at the handle is never in
        # its sweep, and lies clear of the routes through the rooms when open.
        *door("door1", (ex + T / 2, DOOR1[0]), DOOR1[1] - DOOR1[0], "1.5708", -OPEN),
        *door("door3", (ex + T / 2, DOOR3[1]), DOOR3[1] - DOOR3[0], "-1.5708", OPEN),
        *door("door2", (DOOR2[0], sy + T / 2), DOOR2[1] - DOOR2[0], "0", OPEN),
        f'    <geom name="light_button" type="box" pos="{fx - 0.01:.4f} {LIGHT_Y} {ARM_Z}" size="0.01 0.06 0.06" rgba="0.95 0.8 0.1 1" {ENV}/>',
        f'    <geom name="shower_button" type="box" pos="{fx - 0.01:.4f} {SHOWER_Y} {ARM_Z}" size="0.01 0.06 0.06" rgba="0.2 0.5 0.95 1" {ENV}/>',
        zone("light_zone", fx - 0.12, LIGHT_Y, "0.95 0.8 0.1 0.3"),
        zone("shower_zone", fx - 0.12, SHOWER_Y, "0.2 0.5 0.95 0.3"),
        zone("door1_handle", ex - 0.15, (DOOR1[0] + DOOR1[1]) / 2, "0.6 0.4 0.2 0.3"),
        zone("door3_handle", ex - 0.15, (DOOR3[0] + DOOR3[1]) / 2, "0.6 0.4 0.2 0.3"),
        zone("door2_handle", (DOOR2[0] + DOOR2[1]) / 2, sy - 0.15, "0.6 0.4 0.2 0.3"),
        *arm(),
        "  </worldbody>",
        "</mujoco>",
    ]
    return "\n".join(parts) + "\n"


def scene_yaml() -> str:
    joints = ", ".join(f"j{k}" for k in range(1, len(LINKS) + 1))
    home = ", ".join("0.0" for _ in LINKS)
    doors = []
    for name, opened in (("door1", -OPEN), ("door2", OPEN), ("door3", OPEN)):
        doors.append(
            f"  {name}:\n    kind: articulated\n    joint: {name}_hinge\n"
            f"    states: {{closed: 0.0, open: {opened}}}\n    initial: closed\n"
            f"    verbs: {{closed: close, open: open}}\n    zone: {name}_handle"
        )
    return f"""# generated by scenes/glasshouse/generate.py; do not edit by hand
name: glasshouse
mjcf: scene.xml
robot:
  joints: [{joints}]
  end_effector: ee
  home: [{home}]
objects:
  light_button: {{kind: switch, zone: light_zone}}
  shower_button: {{kind: switch, zone: shower_zone}}
{chr(10).join(doors)}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scene.xml").write_text(scene_xml())
    (args.out / "scene.yaml").write_text(scene_yaml())


if __name__ == "__main__":
    main()
