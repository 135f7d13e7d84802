"""The scene: what ``scene.yaml`` says about an MJCF model, checked against MuJoCo.

``load_scene`` validates the YAML and resolves every MuJoCo name it mentions;
``Simulator`` keeps one MjModel/MjData pair behind the three questions the
pipeline asks of a robot configuration: does it collide, where is the
end-effector, and which labels hold (the paper's mapping function).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from cpmp_cli.errors import InputError, did_you_mean
from cpmp_cli.artifacts.yaml_input import check_keys, read_yaml

# Optional: body pairs whose contacts never count (docs/collision.md); `cpmp init` writes the robot's own.
IGNORE_KEY = "ignore_contacts"
SCENE_KEYS = {"name": True, "mjcf": True, "robot": True, "objects": True, IGNORE_KEY: False}  # key -> required?
# Optional robot keys: the limits decode times the path with (cpmp_cli.replay.trajectory has the defaults).
ROBOT_LIMIT_KEYS = {
    "max_velocity": "rad/s, or m/s for a slide joint",
    "max_acceleration": "rad/s^2, or m/s^2 for a slide joint",
}
ROBOT_SPEED_KEY = "operate_speed"  # rad/s (m/s) of an articulated object's joint while the robot operates it
ROBOT_KEYS = {"joints": True, "end_effector": True, "home": True, **dict.fromkeys(ROBOT_LIMIT_KEYS, False),
              ROBOT_SPEED_KEY: False}
OBJECT_KINDS = {"switch", "articulated", "movable"}
OBJECT_KEYS = {  # allowed keys -> required?
    "switch": {"kind": True, "zone": True},
    "articulated": {"kind": True, "zone": True, "joint": True, "states": True, "initial": False, "verbs": False},
    "movable": {"kind": True, "zone": True, "body": True, "placements": True, "initial": False},
}
HELD = "held"  # the state of a movable object while the end-effector carries it (docs/movable.md)


@dataclass(frozen=True)
class SceneObject:
    """An object the robot interacts with through its zone (a site).

    ``touching(name)`` holds while the end-effector is in ``zone``. A *switch*
    (button, key) changes no geometry. An *articulated* object (door, drawer)
    has a joint and discrete states, each with a canonical joint value; the
    robot switches it between states from its zone (the handle), and its state
    is part of the mode.
    """

    name: str
    zone: str
    kind: str = "switch"
    joint: str | None = None
    states: tuple[tuple[str, float], ...] = ()  # (state, joint value), in file order
    initial: str | None = None
    verbs: tuple[tuple[str, str], ...] = ()  # (state, verb): the word for putting it in that state
    body: str | None = None  # a movable object's MJCF body (a free joint, or none: then made a mocap body)
    placements: tuple[tuple[str, str], ...] = ()  # a movable object's (placement, site), in file order

    @property
    def articulated(self) -> bool:
        return self.kind == "articulated"

    @property
    def movable(self) -> bool:
        return self.kind == "movable"

    @property
    def state_names(self) -> tuple[str, ...]:
        """An articulated object's states; a movable object's placements, then ``held``."""
        if self.movable:
            return tuple(name for name, _ in self.placements) + (HELD,)
        return tuple(name for name, _ in self.states)

    def placement_site(self, placement: str) -> str:
        return dict(self.placements)[placement]

    def sample_value(self, state: str) -> float:
        """The object's number in a trajectory sample in ``state``: an articulated object's joint value;
        a movable object's 0 while held, 1 at a placement (in between while picked or placed)."""
        if self.movable:
            return 0.0 if state == HELD else 1.0
        return self.value(state)

    def value(self, state: str) -> float:
        return dict(self.states)[state]


@dataclass(frozen=True)
class SceneSpec:
    """A validated ``scene.yaml`` with the paths it refers to."""

    name: str
    yaml_path: Path
    mjcf_path: Path
    joints: tuple[str, ...]
    end_effector: str
    home: tuple[float, ...]
    objects: tuple[SceneObject, ...]  # sorted by name: the bit order of label masks
    max_velocity: tuple[float, ...] | None = None  # per robot joint, as declared (None: the default)
    max_acceleration: tuple[float, ...] | None = None
    operate_speed: float | None = None
    ignored_pairs: tuple[tuple[str, str], ...] = ()  # body pairs whose contacts never count, each sorted

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    @property
    def articulated(self) -> tuple[SceneObject, ...]:
        """The articulated objects, sorted by name: their states make the mode."""
        return tuple(o for o in self.objects if o.articulated)

    @property
    def movable(self) -> tuple[SceneObject, ...]:
        """The movable objects, sorted by name (docs/movable.md)."""
        return tuple(o for o in self.objects if o.movable)

    @property
    def mode_objects(self) -> tuple[SceneObject, ...]:
        """The objects whose states make a mode, sorted by name: articulated and movable ones."""
        return tuple(o for o in self.objects if o.articulated or o.movable)

    @property
    def initial_mode(self) -> tuple[str, ...]:
        return tuple(o.initial for o in self.mode_objects)

    @property
    def input_files(self) -> dict[str, Path]:
        """The files the scene is made of, by name: scene.yaml, scene.xml and the mesh files it loads."""
        return {"scene.yaml": self.yaml_path, "scene.xml": self.mjcf_path, **mesh_files(self.mjcf_path)}


def mesh_files(mjcf_path: Path) -> dict[str, Path]:
    """The mesh files an MJCF loads (its meshdir applied), by their path relative to it.

    Their hashes join the artifacts' ``inputs``: a changed mesh changes every
    collision certificate, as a changed scene.xml does. MuJoCo's own parser
    reads the file (includes and all), without compiling it.
    """
    try:
        mj_spec = mujoco.MjSpec.from_file(str(mjcf_path))
    except ValueError:
        return {}  # load_scene has refused such a file already
    folder = Path(mj_spec.meshdir or "")
    found = {(folder / m.file).as_posix(): mjcf_path.parent / folder / m.file
             for m in mj_spec.meshes if m.file and not Path(m.file).is_absolute()}
    return dict(sorted(found.items()))


def _closest(name: str, valid: list[str]) -> str:
    return f"{did_you_mean(name, valid)} Valid names: {sorted(valid)}"


def _require_mapping(value, where: Path, item: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(where, f"'{item}' must be a mapping, found {type(value).__name__}")
    return value


def _read_yaml(path: Path) -> dict:
    return _require_mapping(read_yaml(path, "a YAML scene file"), path, "the document")


def resolve_scene_path(path: Path) -> Path:
    """Accept a scene folder (holding scene.yaml) or the YAML file itself."""
    path = Path(path)
    if path.is_dir():
        path = path / "scene.yaml"
    if not path.is_file():
        raise InputError(path, "no such scene file (expected a folder with scene.yaml, or a scene .yaml)")
    return path


def load_model(mjcf_path: Path) -> mujoco.MjModel:
    """The compiled MJCF; a model with a non-finite number is refused, naming the element."""
    warnings: list[str] = []
    previous = mujoco.get_mju_user_warning()
    # MuJoCo prints its warnings (e.g. "XML contains a 'NaN'") on stderr and into MUJOCO_LOG.TXT in
    # the working folder; caught here, a NaN becomes one line naming the element instead.
    mujoco.set_mju_user_warning(warnings.append)
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    except ValueError as exc:  # MuJoCo's own message names the element and line
        message = " ".join(str(exc).split())
        raise InputError(mjcf_path, f"MuJoCo rejected the model: {message}") from None
    finally:
        mujoco.set_mju_user_warning(previous)
    _check_finite(model, mjcf_path)
    for text in warnings:
        if "nan" in text.lower():
            raise InputError(mjcf_path, f"MuJoCo warns: {' '.join(text.split())}; expected finite numbers")
        sys.stderr.write(f"WARNING: {text}\n")
    return model


# Numbers of the compiled model that must be finite: (array, kind of element, what the array is).
_FINITE_ARRAYS = (
    ("body_pos", mujoco.mjtObj.mjOBJ_BODY, "pos"), ("body_quat", mujoco.mjtObj.mjOBJ_BODY, "orientation"),
    ("jnt_pos", mujoco.mjtObj.mjOBJ_JOINT, "pos"), ("jnt_axis", mujoco.mjtObj.mjOBJ_JOINT, "axis"),
    ("geom_pos", mujoco.mjtObj.mjOBJ_GEOM, "pos"), ("geom_quat", mujoco.mjtObj.mjOBJ_GEOM, "orientation"),
    ("geom_size", mujoco.mjtObj.mjOBJ_GEOM, "size"),
    ("site_pos", mujoco.mjtObj.mjOBJ_SITE, "pos"), ("site_quat", mujoco.mjtObj.mjOBJ_SITE, "orientation"),
    ("site_size", mujoco.mjtObj.mjOBJ_SITE, "size"),
)
_KIND_WORD = {mujoco.mjtObj.mjOBJ_BODY: "body", mujoco.mjtObj.mjOBJ_JOINT: "joint",
              mujoco.mjtObj.mjOBJ_GEOM: "geom", mujoco.mjtObj.mjOBJ_SITE: "site"}


def _check_finite(model: mujoco.MjModel, mjcf_path: Path) -> None:
    """Refuse NaN or infinite positions, sizes, axes and joint limits (MuJoCo compiles them silently)."""
    for array, kind, what in _FINITE_ARRAYS:
        values = getattr(model, array)
        bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
        if len(bad):
            name = mujoco.mj_id2name(model, kind, int(bad[0])) or f"#{int(bad[0])}"
            raise InputError(mjcf_path, f"{_KIND_WORD[kind]} '{name}' has {what} {values[bad[0]].tolist()}; "
                             "expected finite numbers")
    for j in range(model.njnt):
        lo, hi = model.jnt_range[j]
        if model.jnt_limited[j] and not (np.isfinite(lo) and np.isfinite(hi)):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
            raise InputError(mjcf_path, f"joint '{name}' has range [{lo}, {hi}]; expected finite limits "
                             "(a hinge without limits: limited=\"false\")")


# The name of a capsule's shadow cylinder ends with this (see ``_add_capsule_shadows``).
SHADOW_SUFFIX = "~cylinder"
_SHADOW_GROUP = 5  # a geom group MuJoCo's renderer hides by default


FREE_SUFFIX = "~free"  # the name of the free joint given to a movable body that has none


def _compile_spec(mjcf_path: Path, ignored_pairs, movable_bodies=(), end_effector: str | None = None) -> mujoco.MjModel:
    """The MJCF compiled with one ``<exclude>`` per ignored body pair (MuJoCo then never generates their
    contacts) and a shadow cylinder in every collision capsule (``_add_capsule_shadows``).

    A movable body gets a free joint if it has none (cpmp sets its pose through it: a body welded to
    the world never collides with the world) and an ``<exclude>`` with the end-effector's body, which
    the Simulator switches on only while the object is held (``Simulator._set_held_excludes``).
    """
    try:
        mj_spec = mujoco.MjSpec.from_file(str(mjcf_path))
        for a, b in ignored_pairs:
            mj_spec.add_exclude(bodyname1=a, bodyname2=b)
        if movable_bodies:
            gripper = mj_spec.site(end_effector).parent.name
            for body in movable_bodies:
                if not list(mj_spec.body(body).joints):
                    mj_spec.body(body).add_freejoint().name = body + FREE_SUFFIX
                mj_spec.add_exclude(bodyname1=body, bodyname2=gripper)
        _add_capsule_shadows(mj_spec)
        return mj_spec.compile()
    except ValueError as exc:
        message = " ".join(str(exc).split())
        raise InputError(mjcf_path, f"MuJoCo rejected the model: {message}") from None


def _add_capsule_shadows(mj_spec: mujoco.MjSpec) -> None:
    """Give every collision capsule a cylinder of its radius and length, in its frame, invisible.

    MuJoCo's capsule-box collider (mjc_CapsuleBox, 3.3 and 4.0 alike) reports no
    contact when the capsule's axis passes through a box with both ends outside
    it: a link straight through a 10 cm wall is "free" in 30 of 63 poses tried,
    through a 2 cm panel in 47 (docs/collision.md). Cylinder-box goes through
    MuJoCo's convex collision (CCD), which finds those; the cylinder lies inside
    the capsule, so it adds no contact the capsule's true shape would not have.
    It inherits the capsule's body, so the collision rule and the excludes hold
    for it as for the capsule; ``geom_label`` names its contacts after the capsule.
    """
    capsules = [g for g in mj_spec.geoms
                if g.type == mujoco.mjtGeom.mjGEOM_CAPSULE and (g.contype != 0 or g.conaffinity != 0)]
    for k, geom in enumerate(capsules):
        shadow = geom.parent.add_geom()
        shadow.name = (geom.name or f"cpmp_capsule{k}") + SHADOW_SUFFIX  # unique, as geom names must be
        shadow.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        # the same frame and size, and the same contact generation (bitmasks, margin, gap)
        for attribute in ("size", "pos", "quat", "fromto", "contype", "conaffinity", "margin", "gap"):
            setattr(shadow, attribute, getattr(geom, attribute))
        shadow.density = 0.0  # no mass: the body's inertia stays the scene's own
        shadow.rgba = [0.0, 0.0, 0.0, 0.0]
        shadow.group = _SHADOW_GROUP


def is_shadow(model: mujoco.MjModel, geom: int) -> bool:
    """True for a capsule's shadow cylinder (``_add_capsule_shadows``): not a geom of the user's scene."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    return bool(name) and name.endswith(SHADOW_SUFFIX)


def _shadowed_capsule(model: mujoco.MjModel, shadow: int) -> int | None:
    """The capsule a shadow cylinder was made from: in its body, with its frame and size."""
    body = int(model.geom_bodyid[shadow])
    for g in range(int(model.body_geomadr[body]), int(model.body_geomadr[body] + model.body_geomnum[body])):
        if (model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
                and np.array_equal(model.geom_pos[g], model.geom_pos[shadow])
                and np.array_equal(model.geom_quat[g], model.geom_quat[shadow])
                and np.array_equal(model.geom_size[g][:2], model.geom_size[shadow][:2])):
            return g
    return None


def robot_bodies(model: mujoco.MjModel, joints) -> np.ndarray:
    """Per body, True when a robot joint moves it: the body of a robot joint and every body below it."""
    moved = np.zeros(model.nbody, dtype=bool)
    moved[[int(model.jnt_bodyid[model.joint(j).id]) for j in joints]] = True
    for body in range(1, model.nbody):  # parents come before their children in MuJoCo's body order
        moved[body] |= moved[model.body_parentid[body]]
    return moved


# Contact bits: every collision geom has _ANY; boxes also _BOX, robot boxes also _ROBOT_BOX.
_ANY, _BOX, _ROBOT_BOX = 1, 2, 4


def _pair_shadows_with_boxes(model: mujoco.MjModel, moved: np.ndarray, collides: np.ndarray) -> None:
    """A shadow cylinder is only there for capsule-box pairs: it meets boxes and nothing else.

    A robot capsule's shadow pairs with every box; a non-robot capsule's only with
    the robot's boxes (two non-robot geoms never count). Its capsule still meets
    everything, so the shadow only adds the contacts MuJoCo's capsule-box misses.
    """
    boxes = collides & (model.geom_type == mujoco.mjtGeom.mjGEOM_BOX)
    model.geom_contype[boxes] |= _BOX
    model.geom_contype[boxes & moved] |= _ROBOT_BOX
    shadows = np.array([is_shadow(model, g) for g in range(model.ngeom)], dtype=bool)
    model.geom_contype[shadows] = 0
    model.geom_conaffinity[shadows] = np.where(moved[shadows], _BOX, _ROBOT_BOX)


def collision_model(spec: "SceneSpec", model: mujoco.MjModel | None = None, clearance: float = 0.0) -> mujoco.MjModel:
    """The scene's model with cpmp's collision rule built in (docs/collision.md), so ``ncon > 0`` is the rule.

    A geom with contype = conaffinity = 0 is visual and never collides. Every
    other geom is a collision geom and gets new bitmasks: robot geoms (moved by
    a robot joint) and movable objects' geoms ``1/1``, the others ``1/0`` (plus the bits that pair the
    capsules' shadow cylinders with boxes only: ``_pair_shadows_with_boxes``). MuJoCo then generates a contact
    for robot-robot and robot-other pairs and never for two non-robot geoms
    (world, fixed bodies, articulated objects), whatever bitmasks the file had.
    The ignored body pairs become ``<exclude>`` elements; MuJoCo already drops
    geoms of one rigid body and of a body and its (non-world) parent.
    The rule thus costs nothing per check: explore's checker, smoothing and
    replay all test ``data.ncon`` on this model.

    A ``clearance`` (metres) becomes the margin of every non-robot collision
    geom (``_keep_clear``): MuJoCo then reports a robot-obstacle pair as a
    contact once the two are closer than it, so ``ncon > 0`` also means "too close".
    """
    movable_bodies = tuple(o.body for o in spec.movable)
    if spec.ignored_pairs or model is None or _collision_capsules(model) or movable_bodies:
        model = _compile_spec(spec.mjcf_path, spec.ignored_pairs, movable_bodies, spec.end_effector)
    moving = robot_bodies(model, spec.joints)
    moving[[model.body(b).id for b in movable_bodies]] = True  # a movable object collides like a robot link
    moved = moving[model.geom_bodyid]
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    model.geom_contype[:] = np.where(collides, _ANY, 0)
    model.geom_conaffinity[:] = np.where(collides & moved, _ANY, 0)
    _pair_shadows_with_boxes(model, moved, collides)
    if clearance > 0:
        _keep_clear(model, collides & ~moved, clearance)
    return refresh_body_masks(model)


def _keep_clear(model: mujoco.MjModel, obstacles: np.ndarray, clearance: float) -> None:
    """Give the obstacles (non-robot collision geoms, shadow cylinders included) a margin of ``clearance``.

    MuJoCo uses the larger margin of a geom pair and generates a contact when
    the pair's distance is below it, so every robot-obstacle pair is a contact
    within ``clearance`` (its broadphase grows the bounding volumes by the
    margin too). Robot geoms keep their own margin: pairs of robot links are
    still contacts only when they touch (the self-collision matrix was
    sampled that way). A larger margin the file gives a geom stays. The gap
    is left alone: a contact within the margin counts in ``ncon`` whatever
    the gap (the gap only keeps it out of the solver, which cpmp never runs).
    """
    model.geom_margin[obstacles] = np.maximum(model.geom_margin[obstacles], clearance)
    # The midphase culls a body pair's bounding-volume tree with the bodies' own margin, the largest of
    # their geoms', computed when compiling: without this, pairs of multi-geom bodies would be culled unmargined.
    np.maximum.at(model.body_margin, model.geom_bodyid, model.geom_margin)


def refresh_body_masks(model: mujoco.MjModel) -> mujoco.MjModel:
    """Recompute the bodies' contact bitmasks after the geoms' were changed in a compiled model.

    MuJoCo's broadphase first pairs bodies by the union of their geoms' bitmasks,
    computed when compiling: without this, geoms made to collide would be skipped.
    """
    model.body_contype[:] = 0
    model.body_conaffinity[:] = 0
    np.bitwise_or.at(model.body_contype, model.geom_bodyid, model.geom_contype)
    np.bitwise_or.at(model.body_conaffinity, model.geom_bodyid, model.geom_conaffinity)
    return model


def _collision_capsules(model: mujoco.MjModel) -> bool:
    """True when the model has a capsule that collides (it then needs a shadow: ``_add_capsule_shadows``)."""
    capsules = model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE
    return bool(np.any(capsules & ((model.geom_contype != 0) | (model.geom_conaffinity != 0))))


def geom_label(model: mujoco.MjModel, geom: int) -> str:
    """A geom's name, or for an unnamed one ``body/geomK`` (its K-th geom; an unnamed body is ``bodyN``).

    A capsule's shadow cylinder is named after its capsule, so its contacts are too.
    """
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    if name and name.endswith(SHADOW_SUFFIX):
        capsule = _shadowed_capsule(model, geom)
        return geom_label(model, capsule) if capsule is not None else name.removesuffix(SHADOW_SUFFIX)
    if name:
        return name
    body = int(model.geom_bodyid[geom])
    body_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
    return f"{body_name}/geom{geom - int(model.body_geomadr[body])}"


def _names(model: mujoco.MjModel, kind: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(count)]


def _parse_robot(robot: dict, model: mujoco.MjModel, where: Path) -> tuple[tuple[str, ...], str, tuple[float, ...]]:
    check_keys(robot, ROBOT_KEYS, where, "'robot'")
    joints = robot["joints"]
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise InputError(where, "robot.joints must be a non-empty list of MuJoCo joint names")
    joint_names = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    for j in joints:
        if j not in joint_names:
            raise InputError(where, f"robot.joints: no joint '{j}' in the MJCF.{_closest(j, joint_names)}")
        jtype = int(model.jnt_type[model.joint(j).id])
        if jtype not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise InputError(where, f"robot.joints: '{j}' is not a hinge or slide joint")
    if len(set(joints)) != len(joints):
        raise InputError(where, "robot.joints lists a joint twice")
    site_names = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    ee = robot["end_effector"]
    if ee not in site_names:
        raise InputError(where, f"robot.end_effector: no site '{ee}' in the MJCF.{_closest(str(ee), site_names)}")
    home = robot["home"]
    if not isinstance(home, list) or len(home) != len(joints) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in home
    ):
        raise InputError(where, f"robot.home must be a list of {len(joints)} numbers, one per joint")
    for k, v in enumerate(home):
        if not math.isfinite(v):
            raise InputError(where, f"robot.home[{k}] is {v}; expected a finite joint value")
    return tuple(joints), ee, tuple(float(v) for v in home)


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and 0 < value < float("inf")


def _parse_limits(robot: dict, joints: int, where: Path) -> dict:
    """The optional limits under ``robot:``: a positive number per joint, and one positive operate speed."""
    out = {}
    for key, unit in ROBOT_LIMIT_KEYS.items():
        if key not in robot:
            continue
        value = robot[key]
        if not isinstance(value, list) or len(value) != joints or not all(_positive(v) for v in value):
            raise InputError(
                where, f"robot.{key} must be a list of {joints} positive numbers ({unit}), one per joint of "
                f"robot.joints; found {value!r}"
            )
        out[key] = tuple(float(v) for v in value)
    if ROBOT_SPEED_KEY in robot:
        value = robot[ROBOT_SPEED_KEY]
        if not _positive(value):
            raise InputError(where, f"robot.{ROBOT_SPEED_KEY} must be a positive number (rad/s, or m/s for a slide "
                             f"joint, of an object's joint while the robot operates it); found {value!r}")
        out[ROBOT_SPEED_KEY] = float(value)
    return out


def _parse_objects(objects: dict, model: mujoco.MjModel, where: Path, robot_joints, mjcf_path: Path) -> tuple[SceneObject, ...]:
    site_names = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    parsed = []
    for name, spec in sorted(objects.items(), key=lambda item: str(item[0])):
        item = f"objects.{name}"
        if not isinstance(name, str) or not name.replace("_", "").isalnum() or not name[0].isalpha():
            raise InputError(where, f"{item}: object names must be letters, digits and '_' starting with a letter")
        spec = _require_mapping(spec, where, item)
        kind = spec.get("kind")
        if not isinstance(kind, str) or kind not in OBJECT_KINDS:
            raise InputError(where, f"{item}.kind is {kind!r}; expected one of {sorted(OBJECT_KINDS)}")
        check_keys(spec, OBJECT_KEYS[kind], where, item)
        zone = spec["zone"]
        if zone not in site_names:
            raise InputError(where, f"{item}.zone: no site '{zone}' in the MJCF.{_closest(str(zone), site_names)}")
        site_type = int(model.site_type[model.site(zone).id])
        if site_type not in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX):
            raise InputError(where, f"{item}.zone: site '{zone}' must be a sphere or a box")
        if kind == "switch":
            parsed.append(SceneObject(name=name, zone=zone))
        elif kind == "movable":
            parsed.append(_parse_movable(name, zone, spec, model, where, robot_joints))
        else:
            parsed.append(_parse_articulated(name, zone, spec, model, where, robot_joints, mjcf_path))
    movable = [o for o in parsed if o.movable]
    if movable:
        parsed += _placement_objects(movable, {o.name for o in parsed}, where)
        bodies = {model.body(o.body).id: o.name for o in movable}
        for obj in movable:
            for placement, site in obj.placements:
                carrier = bodies.get(int(model.site_bodyid[model.site(site).id]))
                if carrier is not None:
                    raise InputError(where, f"objects.{obj.name}.placements.{placement}: site '{site}' is on "
                                     f"movable object '{carrier}'; expected a site in the world or on a fixed body")
    return tuple(sorted(parsed, key=lambda o: o.name))


def _parse_movable(name: str, zone: str, spec: dict, model, where: Path, robot_joints) -> SceneObject:
    """A movable object: a body at the top of the worldbody (a free joint, or none), a grasp site on it,
    named placements (sites on fixed bodies) and the initial one (docs/movable.md)."""
    item = f"objects.{name}"
    body_names = [n for n in _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody) if n]
    body = spec["body"]
    if body not in body_names:
        raise InputError(where, f"{item}.body: no body '{body}' in the MJCF.{_closest(str(body), body_names)}")
    bid = model.body(body).id
    if robot_bodies(model, robot_joints)[bid]:
        raise InputError(where, f"{item}.body: '{body}' is moved by the robot's joints; expected a body of its own")
    if model.body_parentid[bid] != 0:
        parent = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.body_parentid[bid]))
        raise InputError(where, f"{item}.body: '{body}' is inside body '{parent}'; expected a body directly "
                         "in the worldbody")
    joints = range(int(model.body_jntadr[bid]), int(model.body_jntadr[bid] + model.body_jntnum[bid]))
    not_free = any(model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE for j in joints)
    if len(joints) > 1 or not_free or model.body_mocapid[bid] >= 0:
        raise InputError(where, f"{item}.body: '{body}' must have one free joint or none (and not be a mocap "
                         "body): cpmp sets its pose")
    if int(model.site_bodyid[model.site(zone).id]) != bid:
        raise InputError(where, f"{item}.zone: site '{zone}' is not on body '{body}'; expected the grasp site "
                         "on the object's body")
    placements = spec["placements"]
    if not isinstance(placements, dict) or not placements:
        raise InputError(where, f"{item}.placements must map placement names to sites, e.g. {{shelf: shelf_spot}}")
    site_names = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    for placement, site in placements.items():
        if not isinstance(placement, str) or not placement.isidentifier() or not placement.islower() \
                or placement == HELD:
            raise InputError(where, f"{item}.placements: placement names must be lowercase identifiers other "
                             f"than '{HELD}', found {placement!r}")
        if site not in site_names:
            raise InputError(where, f"{item}.placements.{placement}: no site '{site}' in the MJCF."
                             f"{_closest(str(site), site_names)}")
        _check_placement_site(f"{item}.placements.{placement}", site, model, where)
    initial = spec.get("initial", next(iter(placements)))
    if initial not in placements:
        raise InputError(where, f"{item}.initial is {initial!r}; expected one of its placements "
                         f"{list(placements)}.{did_you_mean(str(initial), list(placements))}".rstrip("."))
    return SceneObject(name=name, zone=zone, kind="movable", body=body, initial=initial,
                       placements=tuple((str(k), str(v)) for k, v in placements.items()))


def _check_placement_site(item: str, site: str, model, where: Path) -> None:
    """A placement is a sphere or box site on a body that nothing moves (the world or bodies without joints)."""
    sid = model.site(site).id
    if int(model.site_type[sid]) not in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX):
        raise InputError(where, f"{item}: site '{site}' must be a sphere or a box")
    body = int(model.site_bodyid[sid])
    while body != 0:
        if model.body_jntnum[body] or model.body_mocapid[body] >= 0:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)
            raise InputError(where, f"{item}: site '{site}' moves with body '{name}'; expected a site in the "
                             "world or on a fixed body")
        body = int(model.body_parentid[body])


def _placement_objects(movable: list[SceneObject], names: set[str], where: Path) -> list[SceneObject]:
    """One label per placement (``touching(<placement>)``: the carried object's grasp site is at it).

    Objects may share a placement (the same name for the same site); a placement's name must differ
    from every object's, and a site is one placement. Two objects never start at one placement, and
    two objects are never the same body.
    """
    sites: dict[str, tuple[str, str]] = {}  # placement -> (site, first object naming it)
    for obj in movable:
        for placement, site in obj.placements:
            item = f"objects.{obj.name}.placements.{placement}"
            if placement in names:
                raise InputError(where, f"{item}: '{placement}' is also an object's name; expected distinct names")
            known = sites.setdefault(placement, (site, obj.name))
            if known[0] != site:
                raise InputError(where, f"{item} is site '{site}' but objects.{known[1]}.placements.{placement} "
                                 f"is site '{known[0]}'; expected one site per placement name")
            other = next((p for p, (s, _) in sites.items() if s == site and p != placement), None)
            if other is not None:
                raise InputError(where, f"{item}: site '{site}' is already placement '{other}'; expected one "
                                 "placement name per site")
    for k, obj in enumerate(movable):
        for before in movable[:k]:
            if before.body == obj.body:
                raise InputError(where, f"objects.{obj.name}.body is '{obj.body}', the body of objects.{before.name}")
            if before.initial == obj.initial:
                raise InputError(where, f"objects.{obj.name}.initial is '{obj.initial}', where objects."
                                 f"{before.name} starts; expected a free placement")
    return [SceneObject(name=p, zone=site, kind="placement") for p, (site, _) in sites.items()]


def _parse_articulated(name: str, zone: str, spec: dict, model, where: Path, robot_joints, mjcf_path: Path) -> SceneObject:
    item = f"objects.{name}"
    joint_names = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    joint = spec["joint"]
    if joint not in joint_names:
        raise InputError(where, f"{item}.joint: no joint '{joint}' in the MJCF.{_closest(str(joint), joint_names)}")
    if joint in robot_joints:
        raise InputError(where, f"{item}.joint: '{joint}' is one of the robot's joints")
    states = spec["states"]
    if not isinstance(states, dict) or len(states) < 2:
        raise InputError(where, f"{item}.states must map at least two state names to joint values")
    for state, value in states.items():
        if not isinstance(state, str) or not state.isidentifier() or not state.islower():
            raise InputError(where, f"{item}.states: state names must be lowercase identifiers, found {state!r}")
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise InputError(where, f"{item}.states.{state} must be a joint value (a number)")
    _check_state_values(item, states, model, joint, where, mjcf_path)
    initial = spec.get("initial", next(iter(states)))
    if initial not in states:
        raise InputError(where, f"{item}.initial is {initial!r}; expected one of {list(states)}")
    verbs = spec.get("verbs", {})
    if not isinstance(verbs, dict) or any(k not in states for k in verbs) or not all(
        isinstance(v, str) and v.isidentifier() and v.islower() for v in verbs.values()
    ):
        raise InputError(where, f"{item}.verbs must map states {list(states)} to lowercase words, e.g. {{closed: close}}")
    return SceneObject(
        name=name, zone=zone, kind="articulated", joint=joint,
        states=tuple((str(k), float(v)) for k, v in states.items()), initial=initial,
        verbs=tuple(sorted(verbs.items())),
    )


def _parse_ignored_pairs(pairs, model: mujoco.MjModel, where: Path) -> tuple[tuple[str, str], ...]:
    """``ignore_contacts: [[body, body], ...]``: MuJoCo body (URDF link) names, sorted pairs, no duplicates."""
    if not isinstance(pairs, list):
        raise InputError(where, f"{IGNORE_KEY} must be a list of [body, body] pairs, found {type(pairs).__name__}")
    body_names = [n for n in _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody) if n]
    parsed = set()
    for k, pair in enumerate(pairs):
        item = f"{IGNORE_KEY}[{k}]"
        if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(b, str) for b in pair):
            raise InputError(where, f"{item} must be a pair of body names [a, b], found {pair!r}")
        for body in pair:
            if body not in body_names:
                raise InputError(where, f"{item}: no body '{body}' in the MJCF.{_closest(body, body_names)}")
        if pair[0] == pair[1]:
            raise InputError(where, f"{item} names body '{pair[0]}' twice (a body never collides with itself)")
        parsed.add(tuple(sorted(pair)))
    return tuple(sorted(parsed))


# MJCF reads angles in degrees unless <compiler angle="radian"/> says otherwise (URDF is always in
# radians). A hinge range written in radians and read in degrees is 57 times too narrow: -3 3 becomes
# +-3 degrees, and the robot barely moves. Written bounds all within +-2 pi are taken as that mistake.
RADIAN_LOOKING_BOUND = 2 * math.pi + 1e-6


def degrees_hint(model: mujoco.MjModel, joint: str) -> str:
    """For a model compiled from an MJCF that reads degrees (``reads_degrees``): a hint when the joint is a
    limited hinge whose range reads like radians taken as degrees; "" otherwise."""
    jid = model.joint(joint).id
    if int(model.jnt_type[jid]) != mujoco.mjtJoint.mjJNT_HINGE or not model.jnt_limited[jid]:
        return ""
    written = np.degrees(model.jnt_range[jid])
    if np.max(np.abs(written)) > RADIAN_LOOKING_BOUND:
        return ""
    return (f"MuJoCo read the range [{written[0]:g}, {written[1]:g}] of joint '{joint}' in degrees (MJCF's "
            f"default): [{model.jnt_range[jid][0]:.4g}, {model.jnt_range[jid][1]:.4g}] rad; add "
            "<compiler angle=\"radian\"/> to the MJCF if you meant radians")


def reads_degrees(mjcf_path: Path) -> bool:
    """Whether MuJoCo reads this MJCF's angles in degrees (no ``<compiler angle="radian"/>``)."""
    try:
        return bool(mujoco.MjSpec.from_file(str(mjcf_path)).compiler.degree)
    except ValueError:  # compiled already, so not expected: no hint rather than a second error
        return False


def _degrees_suffix(mjcf_path: Path, model: mujoco.MjModel, joint: str) -> str:
    """``degrees_hint`` for an out-of-range error's end ("; MuJoCo read ..."), or "" (radians, or no hint)."""
    hint = degrees_hint(model, joint) if reads_degrees(mjcf_path) else ""
    return f"; {hint}" if hint else ""


def degree_range_warnings(spec: "SceneSpec") -> list[str]:
    """One line per robot joint whose range looks like radians read as degrees (see degrees_hint)."""
    if not reads_degrees(spec.mjcf_path):
        return []
    model = load_model(spec.mjcf_path)  # compiled again only for an MJCF in degrees
    return [f"{spec.mjcf_path}: {hint}" for j in spec.joints if (hint := degrees_hint(model, j))]


def _check_state_values(item: str, states: dict, model: mujoco.MjModel, joint: str, where: Path, mjcf_path: Path) -> None:
    """Each state's joint value is finite, inside the joint's range (if limited), and no two are equal."""
    jid = model.joint(joint).id
    lo, hi = (float(v) for v in model.jnt_range[jid])
    seen: dict[float, str] = {}
    for state, value in states.items():
        if not math.isfinite(value):
            raise InputError(where, f"{item}.states.{state} is {value}; expected a finite joint value")
        if model.jnt_limited[jid] and not lo <= value <= hi:
            raise InputError(where, f"{item}.states.{state} is {value}, outside the range of joint '{joint}' "
                             f"[{lo:g}, {hi:g}] in the MJCF{_degrees_suffix(mjcf_path, model, joint)}")
        if float(value) in seen:
            raise InputError(where, f"{item}.states.{state} has the value {value} of state '{seen[float(value)]}'; "
                             "expected a different joint value per state")
        seen[float(value)] = state


def load_scene(path: Path) -> SceneSpec:
    """Read and validate ``scene.yaml`` (or a folder holding it) and its MJCF."""
    yaml_path = resolve_scene_path(path)
    data = _read_yaml(yaml_path)
    check_keys(data, SCENE_KEYS, yaml_path, "the scene")
    mjcf_path = (yaml_path.parent / str(data["mjcf"])).resolve()
    if not mjcf_path.is_file():
        raise InputError(yaml_path, f"mjcf: no such file '{data['mjcf']}' beside the scene file")
    model = load_model(mjcf_path)
    robot = _require_mapping(data["robot"], yaml_path, "robot")
    joints, ee, home = _parse_robot(robot, model, yaml_path)
    limits = _parse_limits(robot, len(joints), yaml_path)
    objects = _parse_objects(_require_mapping(data["objects"], yaml_path, "objects"), model, yaml_path, joints, mjcf_path)
    spec = SceneSpec(
        name=str(data["name"]),
        yaml_path=yaml_path,
        mjcf_path=mjcf_path,
        joints=joints,
        end_effector=ee,
        home=home,
        objects=objects,
        **limits,
        ignored_pairs=_parse_ignored_pairs(data.get(IGNORE_KEY, []), model, yaml_path),
    )
    sim = Simulator(spec, model)
    _check_placements(spec, sim)
    _check_home(spec, sim)
    return spec


def _check_placements(spec: SceneSpec, sim: "Simulator") -> None:
    """Every movable object at each of its placements touches nothing that stays put: the world, fixed
    bodies and articulated objects in their initial states (the robot and the other movable objects
    are left out: they move)."""
    model, data = sim.model, sim.data
    others = robot_bodies(model, spec.joints)
    others[[model.body(o.body).id for o in spec.movable]] = True
    for obj in spec.movable:
        body = model.body(obj.body).id
        for placement, site in obj.placements:
            sim.set_mode(spec.initial_mode)
            sim.set_object_pose(obj.name, *sim.placement_frames[placement])
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            for contact in data.contact[: data.ncon]:
                bodies = [int(model.geom_bodyid[g]) for g in (contact.geom1, contact.geom2)]
                if body in bodies and not others[bodies[1] if bodies[0] == body else bodies[0]]:
                    touched = contact.geom2 if bodies[0] == body else contact.geom1
                    raise InputError(spec.yaml_path, f"objects.{obj.name}.placements.{placement}: the object at "
                                     f"site '{site}' touches geom '{geom_label(model, touched)}'; expected a "
                                     "collision-free placement (leave a gap below the object)")
    sim.set_mode(spec.initial_mode)


def _check_home(spec: SceneSpec, sim: "Simulator") -> None:
    home = np.array(spec.home)
    outside = [j for j, v, lo, hi in zip(spec.joints, home, sim.lower, sim.upper) if not lo <= v <= hi]
    if outside:
        raise InputError(spec.yaml_path, f"robot.home: joint '{outside[0]}' is outside its range"
                         f"{_degrees_suffix(spec.mjcf_path, sim.model, outside[0])}")
    touching = sim.contact_pairs(home)
    if touching:
        pairs = ", ".join(f"{a}-{b}" for a, b in touching)
        raise InputError(spec.yaml_path, f"robot.home is in collision: geoms {pairs} touch")


class Simulator:
    """One MuJoCo model and data, queried at robot configurations ``q`` (shape ``(n_joints,)``).

    ``clearance`` (metres, docs/collision.md "Clearance") is the one margin of
    every stage: a configuration closer than it to an obstacle collides
    (``collision_model``), a zone is touched only when the end-effector is
    inside it by the clearance (``label_mask``), and a label-keeping motion
    must stay the clearance away from the boundaries of the zones it is not in
    (``near_mask``, ``label_keeping``). With 0 every answer is the plain one.
    """

    def __init__(self, spec: SceneSpec, model: mujoco.MjModel | None = None, clearance: float = 0.0):
        self.spec = spec
        self.clearance = float(clearance)
        # the collision rule lives in this model's bitmasks and excludes, the clearance in its margins
        self.model = collision_model(spec, model, self.clearance)
        self.data = mujoco.MjData(self.model)
        joint_ids = [self.model.joint(j).id for j in spec.joints]
        self.qpos_index = np.array([self.model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp)
        first = int(self.qpos_index[0]) if len(self.qpos_index) else 0
        contiguous = np.array_equal(self.qpos_index, np.arange(first, first + len(self.qpos_index)))
        # a slice assignment costs ~0.5 us, fancy indexing ~1.9 us: this runs for every labelled state
        self._qpos_at = slice(first, first + len(self.qpos_index)) if contiguous else self.qpos_index
        self.lower, self.upper = self._bounds(joint_ids)
        self.ee_site = self.model.site(spec.end_effector).id
        self._ee_dofs = self.model.jnt_dofadr[joint_ids]  # the Jacobian's columns of the robot's joints
        self._jacp = np.zeros((3, self.model.nv))  # mj_jacSite's output, reused (IK calls it ~50k times a mode)
        self.zone_sites = np.array([self.model.site(o.zone).id for o in spec.objects], dtype=np.intp)
        self.object_qpos = {o.name: int(self.model.jnt_qposadr[self.model.joint(o.joint).id]) for o in spec.articulated}
        self.held: str | None = None  # the movable object the end-effector carries in this mode
        self._zone_active = np.ones(len(spec.objects), dtype=bool)
        if spec.movable:
            self._init_movable()
        self.mode = spec.initial_mode
        self.set_mode(self.mode)

    def _init_movable(self) -> None:
        """Per movable object: its free joint's qpos address and the body's frame in its grasp site's frame;
        the placements' frames (their sites are fixed); the gripper excludes (``_compile_spec``)."""
        model, data = self.model, self.data
        mujoco.mj_kinematics(model, data)
        self.movable_qpos, self._body_in_grasp = {}, {}
        for obj in self.spec.movable:
            body = model.body(obj.body).id
            self.movable_qpos[obj.name] = int(model.jnt_qposadr[model.body_jntadr[body]])
            site = model.site(obj.zone).id
            rotation = np.empty(9)
            mujoco.mju_quat2Mat(rotation, model.site_quat[site])
            rotation = rotation.reshape(3, 3)
            self._body_in_grasp[obj.name] = (rotation.T.copy(), -rotation.T @ model.site_pos[site])
        self.placement_frames = {}
        for obj in self.spec.movable:
            for placement, site in obj.placements:
                sid = model.site(site).id
                self.placement_frames[placement] = (data.site_xpos[sid].copy(), data.site_xmat[sid].reshape(3, 3).copy())
        gripper = int(model.site_bodyid[self.ee_site])
        self._gripper_signatures = {}
        for obj in self.spec.movable:
            a, b = sorted((model.body(obj.body).id, gripper))
            self._gripper_signatures[obj.name] = (a << 16) + b
        held_signatures = set(self._gripper_signatures.values())
        self._other_signatures = [int(x) for x in model.exclude_signature if int(x) not in held_signatures]
        self._quat = np.empty(4)

    def set_mode(self, mode: tuple[str, ...]) -> None:
        """Put every articulated object at its state's canonical joint value and every movable object at
        its placement, or on the end-effector if held (objects sorted by name)."""
        self.held = None
        for obj, state in zip(self.spec.mode_objects, mode):
            if obj.articulated:
                self.data.qpos[self.object_qpos[obj.name]] = obj.value(state)
            elif state == HELD:
                self.held = obj.name
            else:
                self.set_object_pose(obj.name, *self.placement_frames[state])
        self.mode = tuple(mode)
        if self.spec.movable:
            self._set_held_excludes()
            self._set_active_zones()
        self.refresh_zones()
        if self.held is not None:
            self.attach_held()

    def _set_held_excludes(self) -> None:
        """Contacts of the held object with the gripper never count; of any other object with it, they do.

        MuJoCo keeps the excluded body pairs as sorted signatures (body1 << 16 | body2) and looks them up
        while generating contacts, so a pair is switched off by replacing its signature with 0 (the
        world with itself, never a contact) and sorting again.
        """
        signatures = self._other_signatures + [
            sig if name == self.held else 0 for name, sig in self._gripper_signatures.items()]
        self.model.exclude_signature[:] = sorted(signatures)

    def _set_active_zones(self) -> None:
        """A held object's grasp zone never labels (it moves with the end-effector); a placement's zone
        labels only while an object that has that placement is held."""
        held = next((o for o in self.spec.movable if o.name == self.held), None)
        usable = set(dict(held.placements)) if held is not None else set()
        self._zone_active = np.array([
            (o.name != self.held) if o.movable else (o.name in usable) if o.kind == "placement" else True
            for o in self.spec.objects], dtype=bool)

    def set_object_pose(self, name: str, position: np.ndarray, rotation: np.ndarray) -> None:
        """Put movable object ``name`` with its grasp site at a frame (position (3,), rotation (3, 3))."""
        body_rotation, body_offset = self._body_in_grasp[name]
        at = self.movable_qpos[name]
        mujoco.mju_mat2Quat(self._quat, (rotation @ body_rotation).ravel())
        self.data.qpos[at:at + 3] = position + rotation @ body_offset
        self.data.qpos[at + 3:at + 7] = self._quat

    def attach_held(self) -> None:
        """Move the held object onto the end-effector (its grasp site at the end-effector's frame) and
        recompute positions; the robot's configuration is the one last set."""
        site = self.ee_site
        self.set_object_pose(self.held, self.data.site_xpos[site], self.data.site_xmat[site].reshape(3, 3))
        mujoco.mj_kinematics(self.model, self.data)

    def object_collides(self, name: str, position: np.ndarray, rotation: np.ndarray) -> bool:
        """True when a contact counts with movable object ``name``'s grasp site at the frame given (the
        robot where it was last set; the gripper excluded only if the object is the one held)."""
        self.set_object_pose(name, position, rotation)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        return self.data.ncon > 0

    def set_object_qpos(self, name: str, pose) -> None:
        """Put movable object ``name``'s body at a pose (x, y, z, qw, qx, qy, qz), as path.json records it."""
        at = self.movable_qpos[name]
        self.data.qpos[at:at + 7] = pose

    def object_pose(self, name: str) -> np.ndarray:
        """A movable object's free-joint pose (7,): position and quaternion, as last set."""
        at = self.movable_qpos[name]
        return self.data.qpos[at:at + 7].copy()

    def set_object_value(self, name: str, value: float) -> None:
        """Move one articulated object's joint (e.g. along a door's swing); zones follow."""
        self.data.qpos[self.object_qpos[name]] = value
        self.refresh_zones()

    def _bounds(self, joint_ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
        lower, upper = [], []
        for j in joint_ids:
            lo, hi = self.model.jnt_range[j]
            if lo > hi:  # MuJoCo quietly drops an inverted range's limit; we refuse it
                name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)
                raise InputError(self.spec.mjcf_path, f"joint '{name}' has range [{lo}, {hi}]; expected lower < upper")
            if not self.model.jnt_limited[j]:  # an unlimited hinge turns freely; one turn covers its C-space
                lo, hi = -np.pi, np.pi
            if not lo < hi:
                name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)
                raise InputError(self.spec.mjcf_path, f"joint '{name}' has range [{lo}, {hi}]; expected lower < upper")
            lower.append(lo)
            upper.append(hi)
        return np.array(lower), np.array(upper)

    def set_configuration(self, q) -> None:
        """Place the robot at ``q`` and compute positions (no dynamics)."""
        self.data.qpos[self._qpos_at] = q
        mujoco.mj_kinematics(self.model, self.data)
        if self.held is not None:
            self.attach_held()

    def collides(self, q) -> bool:
        """True when a contact counts at ``q`` (docs/collision.md; ``collision_model`` builds the rule in)."""
        self.set_configuration(q)
        mujoco.mj_collision(self.model, self.data)
        return self.data.ncon > 0

    def contact_pairs(self, q) -> list[tuple[str, str]]:
        """Sorted labels (``geom_label``) of the geom pairs whose contact counts at ``q``."""
        self.collides(q)
        return self.last_contact_pairs()

    def last_contact_pairs(self) -> list[tuple[str, str]]:
        """Sorted labels of the geom pairs whose contact counted in the last collision test."""
        pairs = set()
        for contact in self.data.contact[: self.data.ncon]:
            names = sorted(geom_label(self.model, g) for g in (contact.geom1, contact.geom2))
            pairs.add((names[0], names[1]))
        return sorted(pairs)

    def end_effector(self) -> np.ndarray:
        """End-effector position (3,) for the configuration last set."""
        return self.data.site_xpos[self.ee_site].copy()

    def end_effector_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position (3,) and rotation (3, 3), new arrays, for the configuration last set."""
        return self.data.site_xpos[self.ee_site].copy(), self.data.site_xmat[self.ee_site].reshape(3, 3).copy()

    def end_effector_jacobian(self) -> np.ndarray:
        """d(end-effector position)/d(robot joints), a new (3, joints) array, at the configuration last set."""
        mujoco.mj_comPos(self.model, self.data)  # mj_jacSite reads the joint frames mj_comPos computes
        mujoco.mj_jacSite(self.model, self.data, self._jacp, None, self.ee_site)
        return self._jacp[:, self._ee_dofs]

    def refresh_zones(self) -> None:
        """Cache the zones' frames: they do not move with the robot, only with objects."""
        mujoco.mj_kinematics(self.model, self.data)
        sites = self.zone_sites
        self._zone_centers = self.data.site_xpos[sites].copy()
        self._zone_rotations = self.data.site_xmat[sites].reshape(-1, 3, 3).copy()
        self._zone_sizes = self.model.site_size[sites].copy()
        self._zone_spheres = self.model.site_type[sites] == mujoco.mjtGeom.mjGEOM_SPHERE
        margin = self.clearance
        radii = self._zone_sizes[:, 0]
        # Touching a sphere zone: inside the sphere shrunk by the clearance (never, if that leaves nothing).
        # With clearance 0 these are the radii squared, the very numbers of the plain rule.
        self._zone_radii2 = np.where(radii > margin, (radii - margin) ** 2, -1.0)
        self._zone_near_radii2 = (radii + margin) ** 2  # near a sphere zone: inside it grown by the clearance
        self._zone_bits = np.int64(1) << np.arange(len(sites), dtype=np.int64)
        self._active_bits = [int(b) for b in np.flatnonzero(self._zone_active)]  # the zones that label in this mode
        self._sphere_zones = None
        if np.all(self._zone_spheres):
            self._sphere_zones = [
                (*center.tolist(), float(r2), float(near2), 1 << bit)
                for bit, (center, r2, near2) in enumerate(zip(self._zone_centers, self._zone_radii2,
                                                              self._zone_near_radii2))
                if self._zone_active[bit]
            ]

    def label_mask(self) -> int:
        """Bit i set when the end-effector is inside object i's zone by the clearance (configuration last set)."""
        if self._sphere_zones is None:
            return int(self.masks_of_points(self.data.site_xpos[self.ee_site][None, :])[0])
        # Plain floats: this runs inside OMPL's validity checker, where numpy's
        # per-call overhead on 8 tiny zones cost 8 us against MuJoCo's 3 us.
        x, y, z = self.data.site_xpos[self.ee_site].tolist()
        mask = 0
        for cx, cy, cz, r2, _, bit in self._sphere_zones:
            dx, dy, dz = x - cx, y - cy, z - cz
            if dx * dx + dy * dy + dz * dz <= r2:
                mask |= bit
        return mask

    def near_mask(self) -> int:
        """Bit i set when the end-effector is closer than the clearance to object i's zone, or in it (last set)."""
        if self._sphere_zones is None:
            return int(self.near_masks_of_points(self.data.site_xpos[self.ee_site][None, :])[0])
        x, y, z = self.data.site_xpos[self.ee_site].tolist()
        mask = 0
        for cx, cy, cz, _, near2, bit in self._sphere_zones:
            dx, dy, dz = x - cx, y - cy, z - cz
            if dx * dx + dy * dy + dz * dz <= near2:
                mask |= bit
        return mask

    def label_keeping(self, allowed: int) -> int:
        """The label mask, or -1 (no label) when the end-effector is near a zone outside ``allowed`` (last set).

        The label-keeping test of every region-internal motion (closure, the
        label connector, smoothing): a state keeps label L when it touches
        exactly L and is near no zone but L's and ``allowed``'s (the zones its
        motion's ends are near already). With clearance 0, near is touching.
        """
        if self._sphere_zones is None or self.clearance <= 0:
            label = self.label_mask()
            return -1 if self.clearance > 0 and self.near_mask() & ~allowed else label
        # One pass over the zones, plain floats (it runs inside OMPL's checker: see label_mask).
        x, y, z = self.data.site_xpos[self.ee_site].tolist()
        mask = 0
        for cx, cy, cz, r2, near2, bit in self._sphere_zones:
            dx, dy, dz = x - cx, y - cy, z - cz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 <= near2:
                if not allowed & bit:
                    return -1
                if d2 <= r2:
                    mask |= bit
        return mask

    def label_test(self, label: int, allowed: int):
        """A function of no arguments: does the configuration last set keep ``label`` (``label_keeping(allowed)
        == label``, with clearance 0 ``label_mask() == label``)?

        Made for one label in the zones of the mode as set (make it again after ``set_mode``): the label
        connector's and the simplifier's checker calls it on every state OMPL asks about, most of them
        outside the label's zone. With sphere zones it tests the label's own zones first and stops at the
        first zone that decides, with the very operations of ``label_mask`` (equal answers at a boundary).
        Timed with timeit on one machine: 0.3 us (outside the label's zone) to 0.5 us (label 0) a call on
        the UR5, 0.4-1.3 us on the phone's 8 zones, against 1.0 and 1.7 us for ``label_keeping(...) == label``.
        """
        if self._sphere_zones is None:
            if self.clearance > 0:
                return lambda: self.label_keeping(allowed) == label
            return lambda: self.label_mask() == label
        zones, clearance = self._sphere_zones, self.clearance > 0
        if label & ~sum(bit for *_, bit in zones) or (clearance and label & ~allowed):
            return lambda: False  # a zone that labels nothing in this mode, or one it may not even be near
        inside = tuple((cx, cy, cz, r2) for cx, cy, cz, r2, _, bit in zones if label & bit)
        # Outside the label's zones: not in those it may be near, and farther than the clearance from the others.
        apart = tuple((cx, cy, cz, near2 if clearance and not allowed & bit else r2)
                      for cx, cy, cz, r2, near2, bit in zones if not label & bit)
        site_xpos, site = self.data.site_xpos, self.ee_site

        def keeps() -> bool:
            x, y, z = site_xpos[site].tolist()
            for cx, cy, cz, r2 in inside:
                dx, dy, dz = x - cx, y - cy, z - cz
                if not dx * dx + dy * dy + dz * dz <= r2:
                    return False
            for cx, cy, cz, bound in apart:
                dx, dy, dz = x - cx, y - cy, z - cz
                if dx * dx + dy * dy + dz * dz <= bound:
                    return False
            return True

        return keeps

    def labels_keeping(self, configurations: np.ndarray, allowed: int) -> np.ndarray:
        """``label_keeping`` (k,) of configurations (k, joints)."""
        points = self.end_effectors(configurations)
        masks = self.masks_of_points(points)
        if self.clearance > 0:
            masks[(self.near_masks_of_points(points) & ~np.int64(allowed)) != 0] = -1
        return masks

    def near_any(self, configurations: np.ndarray) -> int:
        """The zones any of the configurations (k, joints) is near (0 with clearance 0: nothing to allow)."""
        if self.clearance <= 0 or not len(configurations):
            return 0
        return int(np.bitwise_or.reduce(self.near_masks_of_points(self.end_effectors(configurations))))

    def labels_at(self, q) -> int:
        self.set_configuration(q)
        return self.label_mask()

    def end_effectors(self, configurations: np.ndarray) -> np.ndarray:
        """End-effector positions (k, 3) of configurations (k, joints)."""
        model, data, index, site = self.model, self.data, self.qpos_index, self.ee_site
        out = np.empty((len(configurations), 3))
        for i, q in enumerate(configurations):
            data.qpos[index] = q
            mujoco.mj_kinematics(model, data)
            out[i] = data.site_xpos[site]
        return out

    def label_masks(self, configurations: np.ndarray) -> np.ndarray:
        """Label bitmasks (k,) of configurations (k, joints)."""
        return self.masks_of_points(self.end_effectors(configurations))

    def masks_of_points(self, points: np.ndarray) -> np.ndarray:
        """Label bitmasks (k,) of end-effector positions (k, 3): inside each zone by the clearance."""
        masks = np.zeros(len(points), dtype=np.int64)
        for bit in self._active_bits:
            gap = points - self._zone_centers[bit]
            if self._zone_spheres[bit]:
                # the same operations in the same order as label_mask: equal bits at the boundary
                x, y, z = gap[:, 0], gap[:, 1], gap[:, 2]
                inside = x * x + y * y + z * z <= self._zone_radii2[bit]
            else:
                local = gap @ self._zone_rotations[bit]  # world -> zone frame
                inside = np.all(np.abs(local) <= self._zone_sizes[bit][None, :] - self.clearance, axis=1)
            masks[inside] |= self._zone_bits[bit]
        return masks

    def near_masks_of_points(self, points: np.ndarray) -> np.ndarray:
        """Bitmasks (k,) of the zones each end-effector position (k, 3) is in or closer than the clearance to
        (the zones that label in this mode, as ``masks_of_points``)."""
        masks = np.zeros(len(points), dtype=np.int64)
        for bit in self._active_bits:
            gap = points - self._zone_centers[bit]
            if self._zone_spheres[bit]:
                x, y, z = gap[:, 0], gap[:, 1], gap[:, 2]
                near = x * x + y * y + z * z <= self._zone_near_radii2[bit]
            else:
                outside = np.maximum(np.abs(gap @ self._zone_rotations[bit]) - self._zone_sizes[bit][None, :], 0.0)
                near = np.einsum("ij,ij->i", outside, outside) <= self.clearance ** 2
            masks[near] |= self._zone_bits[bit]
        return masks

    def zone_boundary_distances(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (k, zones) from each end-effector position (k, 3) to each zone's surface (negative inside)."""
        out = np.empty((len(points), len(self.zone_sites)))
        for bit in range(len(self.zone_sites)):
            gap = points - self._zone_centers[bit]
            if self._zone_spheres[bit]:
                out[:, bit] = np.linalg.norm(gap, axis=1) - self._zone_sizes[bit][0]
                continue
            excess = np.abs(gap @ self._zone_rotations[bit]) - self._zone_sizes[bit][None, :]
            outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
            out[:, bit] = np.where(outside > 0, outside, np.max(excess, axis=1))
        return out

    def lever_arms(self) -> np.ndarray:
        """Per robot joint, a bound on how far the end-effector moves per unit of that joint.

        For a hinge it bounds the distance from the joint's axis to the
        end-effector (the chain's offsets added up); for a slide it is 1. So an
        end-effector moves at most ``|dq| @ lever_arms()`` along a joint motion dq.
        """
        model = self.model
        arms = np.zeros(len(self.spec.joints))
        site_body = model.site_bodyid[self.ee_site]
        for k, name in enumerate(self.spec.joints):
            j = model.joint(name).id
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                arms[k] = 1.0
                continue
            body = site_body
            length = float(np.linalg.norm(model.site_pos[self.ee_site]))
            while body != model.jnt_bodyid[j] and body != 0:
                length += float(np.linalg.norm(model.body_pos[body]))
                body = model.body_parentid[body]
            if body == model.jnt_bodyid[j]:  # the joint moves the end-effector
                arms[k] = length + float(np.linalg.norm(model.jnt_pos[j]))
        return arms

    def zone_active(self, bit: int) -> bool:
        """False for a zone that labels nothing in this mode (``_set_active_zones``)."""
        return bool(self._zone_active[bit])

    def zone_center(self, bit: int) -> np.ndarray:
        return self._zone_centers[bit].copy()

    def zone_radius(self, bit: int) -> float:
        """The radius of the zone's bounding sphere."""
        size = self._zone_sizes[bit]
        return float(size[0] if self._zone_spheres[bit] else np.linalg.norm(size))

    def touch_radius(self, bit: int) -> float:
        """The radius of the bounding sphere of where the end-effector touches the zone: the zone shrunk
        by the clearance (``masks_of_points``); negative when it shrinks to nothing (no touch anywhere)."""
        size = self._zone_sizes[bit] - self.clearance
        if self._zone_spheres[bit]:
            return float(size[0])
        return float(np.linalg.norm(size)) if np.all(size >= 0) else -1.0

    def zone_distances(self, points: np.ndarray) -> np.ndarray:
        """Distance (n,) from each point (n, 3) to the nearest zone's bounding sphere (negative inside)."""
        if not len(self.zone_sites):
            return np.full(len(points), np.inf)
        radii = np.where(self._zone_spheres, self._zone_sizes[:, 0], np.linalg.norm(self._zone_sizes, axis=1))
        nearest = np.full(len(points), np.inf)
        for center, radius in zip(self._zone_centers[self._zone_active], radii[self._zone_active]):  # (n,) temporaries
            np.minimum(nearest, np.linalg.norm(points - center, axis=1) - radius, out=nearest)
        return nearest


class ObstacleProbe:
    """How far the robot is from the nearest obstacle, from MuJoCo's own contacts within a reach.

    A second model of the scene whose obstacles have a margin of ``reach``
    (``collision_model``): every robot-obstacle pair closer than that is a
    contact, and MuJoCo's contact distance is the pair's distance (negative
    when they overlap). Robot-robot pairs keep margin 0 and are left out: the
    clearance is to obstacles. Replay measures its path with it.
    """

    def __init__(self, spec: SceneSpec, reach: float):
        self.reach = float(reach)
        self.model = collision_model(spec, None, self.reach)
        self.data = mujoco.MjData(self.model)
        self.robot_geom = robot_bodies(self.model, spec.joints)[self.model.geom_bodyid]

    def nearest(self, qpos: np.ndarray) -> tuple[float, tuple[int, int] | None]:
        """The smallest robot-obstacle distance at the whole ``qpos`` (robot and objects) and its geom pair.

        ``(reach, None)`` when no obstacle is within the reach.
        """
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        best, pair = self.reach, None
        for contact in self.data.contact[: self.data.ncon]:
            g1, g2 = int(contact.geom1), int(contact.geom2)
            if self.robot_geom[g1] and self.robot_geom[g2]:
                continue
            if contact.dist < best:
                best, pair = float(contact.dist), (g1, g2)
        return best, pair

    def label(self, pair: tuple[int, int]) -> list[str]:
        return sorted(geom_label(self.model, g) for g in pair)
