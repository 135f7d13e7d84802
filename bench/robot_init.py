"""``cpmp init`` on every arm of example-robot-data whose collision meshes MuJoCo loads (STL or OBJ).

For each arm URDF of the package (fixed-base manipulators; legged, flying and
humanoid robots left out), the collision meshes it names are read first: a URDF
with a DAE collision mesh is listed as skipped (MuJoCo cannot load DAE). The
others go through ``robot_init.run_init`` (the ``cpmp init`` code) into a
temporary folder with the default 10000 samples, and the scene is loaded back
with ``load_scene`` (so the home is validated collision-free). Recorded: did it
compile, joints, end-effector link, was the home searched, the self-collision
matrix's size and its ignored pairs by reason, seconds (wall, one run each).

    .venv/bin/python -m bench.robot_init
    .venv/bin/python -m bench.robot_init --samples 2000

Writes bench/results/robot_init.{csv,json,md,png}. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from bench.common import RESULTS, pyplot, save_figure, write_csv, write_json, write_text
from cpmp_cli.errors import CpmpError
from cpmp_cli.motion.robot_init import DEFAULT_SAMPLES, run_init
from cpmp_cli.motion.scene import Simulator, load_scene

DEFAULT_OUT = RESULTS
ARMS = {  # folder of example-robot-data's robots/ -> the arm URDFs in it
    "ur_description": "urdf/ur*.urdf",
    "z1_description": "urdf/z1.urdf",
    "so_arm_description": "urdf/so10*.urdf",
    "xarm_description": "urdf/xarm*.urdf",
    "panda_description": "urdf/panda*.urdf",
    "kinova_description": "robots/kinova.urdf",
    "finger_edu_description": "robots/finger_edu.urdf",
    "talos_data": "robots/talos_left_arm.urdf",
    "baxter_description": "urdf/baxter.urdf",
}


def robots_folder() -> Path:
    import mujoco

    return Path(mujoco.__file__).parents[1] / "cmeel.prefix" / "share" / "example-robot-data" / "robots"


def collision_mesh_kinds(urdf: Path) -> set[str]:
    root = ET.parse(urdf).getroot()
    return {Path(m.get("filename", "")).suffix.lower() for m in root.iter("mesh")
            if m in {e for c in root.iter("collision") for e in c.iter("mesh")}}


def measure(urdf: Path, samples: int) -> dict:
    row = {"robot": urdf.stem, "folder": urdf.parent.parent.name, "meshes": " ".join(sorted(collision_mesh_kinds(urdf)))}
    if not set(row["meshes"].split()) <= {".stl", ".obj"}:
        return {**row, "status": "skipped: collision meshes MuJoCo cannot load"}
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        try:
            result = run_init(urdf, Path(tmp) / urdf.stem, samples=samples)
        except CpmpError as error:
            return {**row, "status": f"failed: {str(error).split(': ', 1)[-1][:160]}",
                    "seconds": round(time.perf_counter() - started, 2)}
        spec = load_scene(Path(tmp) / urdf.stem)
        free = not Simulator(spec).collides(np.array(spec.home))
    return {
        **row, "status": "ok", "joints": len(result.joints), "ee_link": result.ee_link,
        "home": "searched" if result.home_searched else "zero pose", "home_free": free,
        "link_pairs": result.robot_pairs, "ignored": sum(result.ignored.values()),
        **{f"ignored_{why}": result.ignored.get(why, 0) for why in ("adjacent", "default", "always", "never")},
        "mesh_files": result.meshes, "seconds": round(result.seconds, 2),
    }


def _table(rows: list[dict]) -> str:
    head = ("| robot | collision meshes | status | joints | end-effector link | home | free | link pairs | ignored "
            "(adjacent/default/always/never) | seconds |\n|---|---|---|---|---|---|---|---|---|---|\n")
    out = []
    for r in rows:
        if r["status"] != "ok":
            out.append(f"| {r['robot']} | {r['meshes']} | {r['status']} | | | | | | | {r.get('seconds', '')} |\n")
            continue
        out.append(f"| {r['robot']} | {r['meshes']} | ok | {r['joints']} | {r['ee_link']} | {r['home']} | "
                   f"{r['home_free']} | {r['link_pairs']} | {r['ignored']} ({r['ignored_adjacent']}/"
                   f"{r['ignored_default']}/{r['ignored_always']}/{r['ignored_never']}) | {r['seconds']} |\n")
    return head + "".join(out)


def _plot(rows: list[dict], path: Path) -> None:
    plt = pyplot()
    done = [r for r in rows if r["status"] == "ok"]
    x = np.arange(len(done))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    top.bar(x, [r["seconds"] for r in done], color="tab:blue")
    top.set_ylabel("cpmp init, s")
    bottom.bar(x - 0.2, [r["link_pairs"] for r in done], 0.4, label="link pairs MuJoCo tests")
    bottom.bar(x + 0.2, [r["ignored"] for r in done], 0.4, label="ignored (adjacent, default, always, never)")
    bottom.set_xticks(x, [r["robot"] for r in done], rotation=45, ha="right")
    bottom.set_ylabel("pairs")
    bottom.legend(fontsize=8)
    top.set_title("cpmp init on example-robot-data's arms (STL/OBJ collision meshes)")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    folder = robots_folder()
    urdfs = sorted(u for name, pattern in ARMS.items() for u in (folder / name).glob(pattern))
    rows = [measure(urdf, args.samples) for urdf in urdfs]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    write_csv(args.out / "robot_init.csv", rows, keys)
    write_json(args.out / "robot_init.json", {"samples": args.samples, "results": rows})
    table = _table(rows)
    write_text(args.out / "robot_init.md", table)
    _plot(rows, args.out / "robot_init.png")
    print(table)


if __name__ == "__main__":
    main()
