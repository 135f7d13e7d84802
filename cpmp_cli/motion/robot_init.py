"""``cpmp init``: a scene folder from a robot's URDF or MJCF (docs/robots.md).

MuJoCo compiles the robot (a URDF gets a ``<mujoco><compiler .../></mujoco>``
element: collision geometry only, static links kept as bodies so the
end-effector link survives). cpmp resolves ``package://``, ``file://`` and
relative mesh paths itself and copies the meshes into the scene folder, so the
scene depends on nothing outside it. Joints off the chain from the root to the
end-effector link (fingers, mimic joints) are made fixed. The robot is put on a
fixed mount body above a floor, with a site at the end-effector link.

``scene.yaml`` gets the arm's joints, the site, a home configuration that is
collision-free (the zero pose, or the nearest free one of random samples), the
URDF's velocity limits, and the self-collision matrix computed the way the
MoveIt Setup Assistant does it: link pairs that are adjacent, in collision at
the zero pose, (nearly) always in collision or never in collision over many
random configurations are ignored (``ignore_contacts``, docs/collision.md).
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from cpmp_cli.errors import InputError, did_you_mean
from cpmp_cli.motion.scene import refresh_body_masks

MESH_SUFFIXES = {".stl", ".obj", ".msh"}  # what MuJoCo loads (not .dae, the usual visual format)
DEFAULT_SAMPLES = 10000  # random configurations of the self-collision matrix (the Setup Assistant's default)
ALWAYS_FRACTION = 0.95  # a pair in collision in at least this share of samples counts as always in collision
HOME_SAMPLES = 4000  # random configurations searched for a free home when the zero pose collides
MOUNT = "robot_mount"


@dataclass
class InitResult:
    """What ``cpmp init`` wrote and found."""

    scene_dir: Path
    joints: list[str]
    ee_link: str
    home: list[float]
    home_searched: bool  # the zero pose collided: home is the nearest free random configuration
    robot_pairs: int  # link pairs MuJoCo tests (the matrix's size)
    ignored: dict[str, int] = field(default_factory=dict)  # reason -> pairs
    meshes: int = 0
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)  # joint ranges that look like radians read as degrees


# --------------------------------------------------------------------------- reading the robot


def _read_xml(path: Path) -> tuple[str, ET.Element]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, "no such robot file (expected a URDF or an MJCF)") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text (byte {exc.start}); expected a URDF or an MJCF") from None
    except IsADirectoryError:
        raise InputError(path, "is a folder; expected a URDF or an MJCF file") from None
    try:
        return text, ET.fromstring(text)
    except ET.ParseError as exc:
        if re.match(r"\s*(<\?xml[^>]*>\s*)?(<!--.*?-->\s*)*<mujoco\b", text, re.S):
            return text, ET.Element("mujoco")  # MuJoCo's parser is more lenient ('--' inside comments): let it judge
        raise InputError(path, f"not valid XML ({exc}); expected a URDF or an MJCF") from None


def _package_roots(name: str, start: Path) -> list[Path]:
    """Folders ``package://name/`` may mean: ancestors called ``name`` or holding ``name/`` (or ``share/name``), ROS_PACKAGE_PATH."""
    roots = []
    for folder in [start, *start.parents]:
        if folder.name == name:
            roots.append(folder)
        roots += [folder / name, folder / "share" / name]
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            roots += [Path(entry) / name, Path(entry)]
    return roots


def _resolve_mesh(filename: str, urdf: Path, link: str) -> Path:
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://"):].partition("/")
        candidates = [root / rest for root in _package_roots(name, urdf.parent)]
        # a package folder laid out differently: the rest of the path below any ancestor
        candidates += [folder / rest for folder in urdf.parent.parents]
    elif filename.startswith("file://"):
        candidates = [Path(filename[len("file://"):])]
    else:
        candidates = [urdf.parent / filename]
    found = next((c for c in candidates if c.is_file()), None)
    if found is None:
        raise InputError(urdf, f"link '{link}': collision mesh '{filename}' not found (looked beside and above "
                               f"{urdf.parent} and in ROS_PACKAGE_PATH)")
    if found.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(urdf, f"link '{link}': collision mesh '{filename}' is {found.suffix}; MuJoCo loads "
                               f"{'/'.join(sorted(s[1:].upper() for s in MESH_SUFFIXES))} (convert it, or give the "
                               "link a primitive collision shape)")
    return found.resolve()


def _urdf_for_mujoco(path: Path, root: ET.Element) -> str:
    """The URDF with visuals dropped, mesh paths absolute, and MuJoCo's compiler options inserted."""
    if root.find("link") is None:
        raise InputError(path, "the URDF has no <link>: nothing to import")
    if any(tag.tag.startswith("{") and "xacro" in tag.tag for tag in root.iter()):
        raise InputError(path, "is a xacro file: expand it first (xacro FILE > robot.urdf)")
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for mesh in link.findall("collision/geometry/mesh"):
            mesh.set("filename", str(_resolve_mesh(mesh.get("filename", ""), path, link.get("name", "?"))))
    for old in root.findall("mujoco"):
        root.remove(old)
    extension = ET.Element("mujoco")
    # balanceinertia/boundmass: URDF inertias are often invalid or zero, and cpmp never simulates dynamics
    ET.SubElement(extension, "compiler", {"discardvisual": "true", "fusestatic": "false", "strippath": "false",
                                          "balanceinertia": "true", "boundmass": "1e-6", "boundinertia": "1e-9"})
    root.insert(0, extension)
    return ET.tostring(root, encoding="unicode")


def _compile(spec: mujoco.MjSpec, where: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise InputError(where, f"MuJoCo rejected the robot: {' '.join(str(exc).split())}") from None


def read_robot(path: Path) -> tuple[mujoco.MjSpec, mujoco.MjModel, dict[str, float]]:
    """The robot as an MjSpec (meshes at absolute paths), compiled, and the URDF's velocity limits (name -> rad/s)."""
    path = Path(path)
    text, root = _read_xml(path)
    velocities = {}
    try:
        if root.tag == "robot":
            for joint in root.findall("joint"):
                limit = joint.find("limit")
                if limit is not None and float(limit.get("velocity", 0) or 0) > 0:
                    velocities[joint.get("name")] = float(limit.get("velocity"))
            spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(path, root))
        elif root.tag == "mujoco":
            spec = mujoco.MjSpec.from_file(str(path))
            _absolute_assets(spec, path)
        else:
            raise InputError(path, f"root element <{root.tag}>; expected <robot> (a URDF) or <mujoco> (an MJCF)")
    except ValueError as exc:
        raise InputError(path, f"MuJoCo rejected the robot: {' '.join(str(exc).split())}") from None
    return spec, _compile(spec, path), velocities


def _absolute_assets(spec: mujoco.MjSpec, path: Path) -> None:
    """An MJCF's mesh and texture files as absolute paths (its meshdir/texturedir resolved), to be copied."""
    base = path.parent.resolve()
    for items, folder in ((spec.meshes, spec.meshdir), (spec.textures, spec.texturedir), (spec.hfields, spec.meshdir)):
        for item in items:
            if item.file and not Path(item.file).is_absolute():
                item.file = str(base / (folder or "") / item.file)
    spec.meshdir = spec.texturedir = ""


# --------------------------------------------------------------------------- shaping the scene


GRIPPER_WORDS = ("finger", "gripper", "jaw")  # joints named so move a hand, not the arm: the default chain stops there


def _default_ee_body(model: mujoco.MjModel) -> str:
    """The deepest link reached from the root without passing a gripper joint (ties: the last in the file)."""
    depth = np.zeros(model.nbody, dtype=int)
    blocked = np.zeros(model.nbody, dtype=bool)
    for body in range(1, model.nbody):
        parent = model.body_parentid[body]
        names = [model.joint(j).name.lower() for j in range(model.body_jntadr[body],
                                                          model.body_jntadr[body] + model.body_jntnum[body])]
        blocked[body] = blocked[parent] or any(word in n for n in names for word in GRIPPER_WORDS)
        depth[body] = depth[parent] + 1
    if (depth[~blocked] > 0).any() and _chain_joints(model, int(np.flatnonzero(depth == depth[~blocked].max())[-1])):
        depth[blocked] = -1  # a robot whose every joint is a "finger" (a finger robot) keeps them
    return model.body(int(np.flatnonzero(depth == depth.max())[-1])).name


def _chain_joints(model: mujoco.MjModel, ee_body: int) -> list[str]:
    """Hinge and slide joints from the root down to ``ee_body``, root first."""
    joints, body = [], ee_body
    while body != 0:
        for j in reversed(range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body])):
            if int(model.jnt_type[j]) in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                joints.append(model.joint(j).name)
        body = model.body_parentid[body]
    return joints[::-1]


def _fix_other_joints(spec: mujoco.MjSpec, keep: set[str]) -> None:
    """Every joint off the arm's chain becomes fixed; what referred to joints (actuators, mimic equalities) goes."""
    for kind in (spec.actuators, spec.tendons, spec.equalities, spec.sensors, spec.keys):
        for item in list(kind):
            spec.delete(item)
    for joint in list(spec.joints):
        if joint.name not in keep:
            spec.delete(joint)


def _copy_assets(spec: mujoco.MjSpec, folder: Path) -> int:
    """Copy every mesh/texture file into ``folder/meshes`` (names made unique) and point the spec there."""
    target = folder / "meshes"
    used: dict[str, Path] = {}
    for item in [*spec.meshes, *spec.textures, *spec.hfields]:
        if not item.file:
            continue
        source = Path(item.file)
        name = source.name
        stem, suffix, k = source.stem, source.suffix, 1
        while name in used and used[name] != source:
            name, k = f"{stem}_{k}{suffix}", k + 1
        if name not in used:
            target.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target / name)
            used[name] = source
        item.file = name
    spec.meshdir = spec.texturedir = str(target)  # absolute while compiling here; scene.xml says "meshes"
    return len(used)


def _add_scene(spec: mujoco.MjSpec, ee_body: str, site: str, floor_z: float) -> None:
    spec.body(ee_body).add_site(name=site, size=[0.01, 0, 0], rgba=[1, 0, 0, 1])
    world = spec.worldbody
    names = {g.name for g in spec.geoms}
    if not any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.geoms):
        world.add_geom(name="floor" if "floor" not in names else "cpmp_floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                       size=[3, 3, 0.1], pos=[0, 0, floor_z], rgba=[0.85, 0.85, 0.85, 1])
    world.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 960  # cpmp render's frame size


def _floor_height(model: mujoco.MjModel) -> float:
    """The floor's height: 1 mm below the lowest point of the robot's base (its fixed links and first moving ones).

    A floor at z = 0 may cut the collision shape of a first link that turns on
    its base (spheres or a hull reaching below the base's bottom): every
    configuration would then collide. The base stands on the floor. Read on
    the robot as compiled (the zero pose): compiling meshes is init's costliest step.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    weld, parent = model.body_weldid, model.body_parentid
    base = [(weld[b] == 0 or weld[parent[b]] == 0) and b != 0 for b in range(model.nbody)]
    lowest = []
    for g in range(model.ngeom):
        if not base[model.geom_bodyid[g]] or model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        center, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        rotation = data.geom_xmat[g].reshape(3, 3)
        lowest.append((data.geom_xpos[g] + rotation @ center)[2] - np.abs(rotation[2]) @ half)
    return round(float(min(lowest)) - 0.001, 4) if lowest else 0.0


def _mounted_xml(xml: str, source: Path) -> str:
    """The MJCF with the robot's top bodies moved into one fixed ``robot_mount`` body (move the robot there)."""
    root = ET.fromstring(re.sub(r"<!--.*?-->", "", xml, flags=re.S))  # a source's comments may hold '--'
    compiler = root.find("compiler")
    for key in ("meshdir", "texturedir"):
        if compiler is not None and compiler.get(key):
            compiler.set(key, "meshes")
    world = root.find("worldbody")
    mount = ET.Element("body", {"name": MOUNT, "pos": "0 0 0"})
    for child in [c for c in world if c.tag == "body"]:
        world.remove(child)
        mount.append(child)
    world.append(mount)
    ET.indent(root)
    note = (f"<!-- written by cpmp init from {source.name}: the robot on {MOUNT} (move it with its pos), a floor;"
            " add your obstacles, buttons (sites) and doors to worldbody (docs/robots.md) -->\n")
    return note + ET.tostring(root, encoding="unicode") + "\n"


# --------------------------------------------------------------------------- the self-collision matrix


@dataclass
class CollisionMatrix:
    """The robot's link pairs MuJoCo tests, each with why it is ignored (or ``None``: checked)."""

    pairs: dict[tuple[str, str], str | None]
    samples: int

    def ignored(self) -> dict[tuple[str, str], str]:
        return {pair: why for pair, why in sorted(self.pairs.items()) if why}


def _robot_links(model: mujoco.MjModel) -> np.ndarray:
    mount = model.body(MOUNT).id
    return np.array([model.body_rootid[b] == mount and b != mount for b in range(model.nbody)])


def _collision_geoms(model: mujoco.MjModel) -> np.ndarray:
    return (model.geom_contype != 0) | (model.geom_conaffinity != 0)


def _tested_pairs(model: mujoco.MjModel, links: np.ndarray) -> list[tuple[int, int]]:
    """Body pairs of robot links with collision geoms that MuJoCo tests (not one rigid body, not body and parent)."""
    has_geoms = np.zeros(model.nbody, dtype=bool)
    has_geoms[model.geom_bodyid[_collision_geoms(model)]] = True
    bodies = np.flatnonzero(links & has_geoms)
    weld, parent = model.body_weldid, model.body_parentid
    pairs = []
    for i, a in enumerate(bodies):
        for b in bodies[i + 1:]:
            wa, wb = weld[a], weld[b]
            if wa == wb:
                continue
            if wa and wb and (weld[parent[wa]] == wb or weld[parent[wb]] == wa):
                continue  # MuJoCo's parent filter (not for the world's bodies)
            pairs.append((int(a), int(b)))
    return pairs


def _adjacent(model: mujoco.MjModel, a: int, b: int, has_geoms: np.ndarray) -> bool:
    """Links joined by one joint, looking through links without collision geometry (as MoveIt does).

    A link's geometric parent is its nearest ancestor with collision geoms on
    another rigid body; links welded together (fixed joints) count as one.
    """
    weld = model.body_weldid

    def geom_parent(body: int) -> int:
        up = model.body_parentid[body]
        while up != 0 and ((weld[up] == weld[body] and weld[up] != 0) or not has_geoms[up]):
            up = model.body_parentid[up]
        return up

    def same_rigid_body(x: int, y: int) -> bool:
        return x == y or (weld[x] == weld[y] != 0)

    return same_rigid_body(geom_parent(a), b) or same_rigid_body(geom_parent(b), a)


def collision_matrix(model: mujoco.MjModel, joints: list[str], samples: int, seed: int,
                     srdf_pairs: dict[tuple[str, str], str]) -> CollisionMatrix:
    """Sample ``samples`` random configurations of ``joints`` and classify every tested robot link pair."""
    model = _matrix_model(model)
    data = mujoco.MjData(model)
    links = _robot_links(model)
    tested = _tested_pairs(model, links)
    has_geoms = np.zeros(model.nbody, dtype=bool)
    has_geoms[model.geom_bodyid[_collision_geoms(model)]] = True
    index = np.array([model.jnt_qposadr[model.joint(j).id] for j in joints])
    lower, upper = joint_bounds(model, joints)
    at_zero = _contact_codes(model, data, index, np.clip(np.zeros(len(joints)), lower, upper))
    counts = np.zeros(model.nbody * model.nbody, dtype=np.int64)
    for q in np.random.default_rng(seed).uniform(lower, upper, size=(samples, len(joints))):
        counts[_contact_codes(model, data, index, q)] += 1
    pairs: dict[tuple[str, str], str | None] = {}
    for a, b in tested:
        names = tuple(sorted((model.body(a).name, model.body(b).name)))
        code, fraction = a * model.nbody + b, counts[a * model.nbody + b] / samples
        if _adjacent(model, a, b, has_geoms):
            why = "adjacent"
        elif names in srdf_pairs:
            why = f"srdf: {srdf_pairs[names]}"
        elif code in at_zero:
            why = "default"  # in collision at the zero pose
        elif fraction >= ALWAYS_FRACTION:
            why = "always"
        elif fraction == 0 and not srdf_pairs:
            why = "never"
        else:
            why = None
        pairs[names] = why
    return CollisionMatrix(pairs, samples)


def _matrix_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy where only the robot's links collide, with each other (the floor and objects left out)."""
    model = model.__copy__()
    links = _robot_links(model)[model.geom_bodyid] & _collision_geoms(model)
    model.geom_contype[:] = links
    model.geom_conaffinity[:] = links
    return refresh_body_masks(model)


def _contact_codes(model, data, index, q) -> np.ndarray:
    """Codes ``a * nbody + b`` (a < b) of the body pairs in contact at ``q``."""
    data.qpos[index] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_collision(model, data)
    if not data.ncon:
        return np.empty(0, dtype=np.int64)
    bodies = np.sort(model.geom_bodyid[data.contact.geom[: data.ncon]], axis=1)
    return np.unique(bodies[:, 0] * model.nbody + bodies[:, 1])


def joint_bounds(model: mujoco.MjModel, joints: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Joint ranges, an unlimited hinge as one turn (as the Simulator does)."""
    lower, upper = [], []
    for name in joints:
        j = model.joint(name).id
        lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-np.pi, np.pi)
        lower.append(lo)
        upper.append(hi)
    return np.array(lower), np.array(upper)


def read_srdf(path: Path) -> dict[tuple[str, str], str]:
    """An SRDF's ``<disable_collisions link1= link2= reason=/>`` as sorted link pairs -> reason."""
    _, root = _read_xml(Path(path))
    pairs = {}
    for item in root.iter("disable_collisions"):
        a, b = item.get("link1"), item.get("link2")
        if not a or not b:
            raise InputError(path, "disable_collisions needs link1 and link2")
        pairs[tuple(sorted((a, b)))] = item.get("reason", "disabled")
    return pairs


# --------------------------------------------------------------------------- home and scene.yaml


def _find_home(sim, seed: int) -> tuple[np.ndarray, bool]:
    """The zero pose (clipped into the ranges) when free, else the free random configuration nearest to it."""
    zero = np.clip(np.zeros(len(sim.lower)), sim.lower, sim.upper)
    if not sim.collides(zero):
        return zero, False
    rng = np.random.default_rng(seed + 1)
    # rounded (scene.yaml holds them as written), then kept inside the ranges the rounding may have left
    candidates = np.clip(np.round(rng.uniform(sim.lower, sim.upper, size=(HOME_SAMPLES, len(zero))), 4),
                         sim.lower, sim.upper)
    for q in candidates[np.argsort(np.linalg.norm(candidates - zero, axis=1), kind="stable")]:
        if not sim.collides(q):
            return q, True
    raise InputError(sim.spec.mjcf_path, f"no collision-free configuration in {HOME_SAMPLES} random samples "
                                         "(the robot touches itself or the floor everywhere?)")


def _yaml_text(name: str, source: Path, joints, lows, highs, site: str, home, velocities, matrix, ee_link) -> str:
    lines = [f"# written by cpmp init from {source.name} (end-effector link {ee_link}); add objects (docs/robots.md)",
             f"name: {name}", "mjcf: scene.xml", "robot:", "  joints:"]
    lines += [f"    - {j}  # [{lo:.4f}, {hi:.4f}]" for j, lo, hi in zip(joints, lows, highs)]
    lines += [f"  end_effector: {site}", f"  home: [{', '.join(repr(float(v)) for v in home)}]"]
    if all(j in velocities for j in joints):
        lines.append(f"  max_velocity: [{', '.join(repr(velocities[j]) for j in joints)}]  # the URDF's <limit velocity>")
    lines += ["objects: {}  # e.g. button: {kind: switch, zone: button_zone} (a sphere or box site in scene.xml)"]
    ignored = matrix.ignored()
    checked = len(matrix.pairs) - len(ignored)
    lines.append(f"# self-collision matrix: {len(matrix.pairs)} link pairs MuJoCo tests, {checked} checked, "
                 f"{len(ignored)} ignored ({matrix.samples} random configurations; docs/robots.md)")
    lines.append("ignore_contacts:" + ("" if ignored else " []"))
    lines += [f"  - [{a}, {b}]  # {why}" for (a, b), why in ignored.items()]
    return "\n".join(lines) + "\n"


def _site_name(model: mujoco.MjModel) -> str:
    taken = {model.site(i).name for i in range(model.nsite)}
    return next(n for n in ("ee", "ee_site", "cpmp_ee") if n not in taken)


def _ee_body(model: mujoco.MjModel, ee_link: str | None, where: Path) -> str:
    names = [model.body(i).name for i in range(1, model.nbody)]
    if ee_link is None:
        return _default_ee_body(model)
    if ee_link not in names:
        raise InputError(where, f"--ee-link: no link '{ee_link}'{did_you_mean(ee_link, names)}. Links: {names}")
    return ee_link


def run_init(robot_file: Path, out: Path, ee_link: str | None = None, srdf: Path | None = None, seed: int = 1,
             samples: int = DEFAULT_SAMPLES) -> InitResult:
    """Write ``out/scene.xml``, ``out/scene.yaml`` and ``out/meshes/`` for the robot (nothing on an error)."""
    from cpmp_cli.motion.scene import SceneSpec, Simulator, degrees_hint, load_scene, reads_degrees

    started = time.perf_counter()
    robot_file = Path(robot_file)
    srdf_pairs = read_srdf(srdf) if srdf else {}
    spec, model, velocities = read_robot(robot_file)
    ee_body = _ee_body(model, ee_link, robot_file)
    joints = _chain_joints(model, model.body(ee_body).id)
    if not joints:
        raise InputError(robot_file, f"no hinge or slide joint between the root and link '{ee_body}'")
    # a URDF's angles are radians, always; an MJCF's are degrees unless it says otherwise
    in_degrees = _read_xml(robot_file)[1].tag == "mujoco" and reads_degrees(robot_file)
    warnings = [f"{robot_file}: {hint}" for j in joints if in_degrees and (hint := degrees_hint(model, j))]
    _fix_other_joints(spec, set(joints))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.") as tmp:
        work = Path(tmp)
        meshes = _copy_assets(spec, work)
        site = _site_name(model)
        _add_scene(spec, ee_body, site, _floor_height(model))
        (work / "scene.xml").write_text(_mounted_xml(spec.to_xml(), robot_file), encoding="utf-8")
        scene_model = mujoco.MjModel.from_xml_path(str(work / "scene.xml"))
        matrix = collision_matrix(scene_model, joints, samples, seed, srdf_pairs)
        lows, highs = joint_bounds(scene_model, joints)
        draft = SceneSpec(name=robot_name(out.name), yaml_path=work / "scene.yaml", mjcf_path=work / "scene.xml",
                          joints=tuple(joints), end_effector=site, home=(0.0,) * len(joints), objects=(),
                          ignored_pairs=tuple(matrix.ignored()))
        home, searched = _find_home(Simulator(draft), seed)
        (work / "scene.yaml").write_text(_yaml_text(robot_name(out.name), robot_file, joints, lows, highs, site, home, velocities,
                                                    matrix, ee_body), encoding="utf-8")
        load_scene(work)  # the scene cpmp will read: valid, and its home free
        _move_into(work, out)
    ignored: dict[str, int] = {}
    for why in matrix.ignored().values():
        ignored[why.split(":")[0]] = ignored.get(why.split(":")[0], 0) + 1
    return InitResult(out, joints, ee_body, [float(v) for v in home], searched, len(matrix.pairs), ignored, meshes,
                      time.perf_counter() - started, warnings)


def _move_into(work: Path, out: Path) -> None:
    """Replace out's scene.xml, scene.yaml and meshes/ by the finished ones (other files stay)."""
    out.mkdir(parents=True, exist_ok=True)
    if (out / "meshes").is_dir():
        shutil.rmtree(out / "meshes")
    for item in work.iterdir():
        os.replace(item, out / item.name)


def robot_name(text: str) -> str:
    """A scene name from a file or folder name: letters, digits and '_'."""
    return re.sub(r"[^A-Za-z0-9_]", "_", text) or "robot"
