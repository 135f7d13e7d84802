"""The one validity checker OMPL calls: a robot configuration is collision-free (and, optionally, keeps a label).

Three users: explore's RRT (``rrt.grow_tree``: collision only), the label
connector (``rrt.LabelConnector``: collision-free *and* carrying the region's
label mask) and the path simplifier (``replay.smooth.RegionSimplifier``: the
same label-keeping test). All of them ask ``ValidityChecker.is_valid``.

Why the function is generated (``exec``): it runs for every state OMPL checks
(millions in one explore), so it is written with one assignment per joint,
``qpos[7] = state[2]``. bench/validity_checker.py measured the ways without
generated code on the same OMPL states in one process
(bench/results/validity_checker.md, medians of per-chunk ratios to this
checker): the state-to-qpos assignment alone costs 1.19-1.21x with a Python
loop over the joints, 1.31-1.42x with ``qpos[a:b] = itemgetter(0, .., d-1)(state)``,
2.3-2.6x with ``qpos[a:b] = state[0:d]`` and 2.5-2.9x with ``qpos[index] =
state[0:d]`` (what the connector and the simplifier used before); a whole
check 1.02-1.03x, 1.01-1.03x, 1.08-1.15x and 1.08-1.20x (phone, glasshouse,
UR5; 5-11 us a check). The margin over the loop is small (~0.07 us a check) but
it showed in all six comparisons, and no way without generated code was as
fast, so the technique stays, in this one place. The source is four fixed
lines plus one line per joint built from integers (no user text enters it).

The Simulator's model has cpmp's collision rule built in (``scene.collision_model``,
docs/collision.md), so ``data.ncon == 0`` answers exactly ``not sim.collides(q)``
(tests/test_collision.py checks that on random states). Its clearance is in the
model too (the obstacles' margins), so a collision-only check costs nothing more
for it. A label-keeping check calls the test ``keep`` made for its label
(``Simulator.label_test``: the label's own zones first, then nearness to the
others with a clearance), which answers as ``label_keeping`` does at a third to a
half of its cost; most states a label connector asks about are outside the
label's zone, and the test stops at the first zone that decides.
"""

from __future__ import annotations

import mujoco


class ValidityChecker:
    """``is_valid(state)`` for OMPL over a Simulator's robot joints, counting its calls in ``checks``.

    With ``keep_label`` a state is valid only when the end-effector's label
    mask (``sim.label_mask``, the mode as set on the Simulator) equals
    ``label`` and, with a clearance, the end-effector is near no zone outside
    ``allowed`` (``keep``, which makes the test); ``label`` None accepts any.
    The label is tested first: it needs only the kinematics, MuJoCo's
    collision test costs more.

    It holds no OMPL object, so an OMPL SpaceInformation holding ``is_valid``
    makes no reference cycle through OMPL (shared notes: such cycles crash or
    leak at exit). ``sim`` needs only ``model``, ``data`` and ``qpos_index``
    (and ``label_test`` with ``keep_label``; ``held`` and ``attach_held`` when its
    scene has movable objects).
    """

    def __init__(self, sim, keep_label: bool = False):
        self.checks = 0
        self.label: int | None = None
        self.allowed = 0  # zones a state may be near (within the clearance): the label's and the motion's ends'
        self.keep_label = keep_label
        self.label_test = None  # keep()'s test of the configuration last set (``Simulator.label_test``); None: any
        self._sim = sim
        self.is_valid = _generate(sim, self, keep_label)

    def keep(self, label: int | None, near: int = 0) -> None:
        """Accept only states of ``label`` (any, if None) near no zone but the label's and ``near``'s.

        Call it with the Simulator in the mode of the states to check: the test is made for that
        mode's zones.
        """
        self.label = None if label is None else int(label)
        self.allowed = (0 if label is None else int(label)) | int(near)
        self.label_test = None if label is None else self._sim.label_test(self.label, self.allowed)


def _generate(sim, checker: ValidityChecker, keep_label: bool):
    """The checker's function, one ``qpos[k] = state[i]`` line per robot joint."""
    assignments = "".join(f"    qpos[{int(at)}] = state[{i}]\n" for i, at in enumerate(sim.qpos_index))
    label_test = (
        "    keeps = checker.label_test\n"
        "    if keeps is not None and not keeps():\n"
        "        return False\n"
    ) if keep_label else ""
    # A scene with movable objects: in a mode where one is held, it is moved onto the end-effector
    # (``Simulator.attach_held``) before the collision test. Scenes without any keep the source unchanged.
    carry = ("    if sim.held is not None:\n"
             "        sim.attach_held()\n") if getattr(sim, "spec", None) is not None and sim.spec.movable else ""
    source = (
        "def is_valid(state):\n"
        "    checker.checks += 1\n"
        + assignments
        + "    kinematics(model, data)\n"
        + label_test
        + carry
        + "    collision(model, data)\n"
        "    return data.ncon == 0\n"  # a Python int compared: a Python bool, as OMPL needs
    )
    scope = {"checker": checker, "sim": sim, "qpos": sim.data.qpos, "model": sim.model, "data": sim.data,
             "kinematics": mujoco.mj_kinematics, "collision": mujoco.mj_collision}
    exec(compile(source, "<cpmp validity checker>", "exec"), scope)  # fixed source: see the module doc
    return scope["is_valid"]
