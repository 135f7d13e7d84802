"""OMPL's RRT grown over the robot's joints with MuJoCo as its validity checker.

Uses the SpaceInformation -> ProblemDefinition -> planner route (the safe one
in OMPL 2.0's bindings, see shared notes) and copies every state to numpy as
soon as OMPL hands it over: states passed to callbacks are borrowed.
"""

from __future__ import annotations

import sys

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

ou.setLogLevel(ou.LOG_WARN)


class _GrowthRecorder(ob.Goal):
    """A goal that is never satisfied and records each state RRT adds, in order.

    RRT asks the goal about every new tree vertex exactly once, which gives the
    insertion order (and a count for the state budget) without touching OMPL.
    It also labels each state, to know when the last new label appeared: the
    saturation rule stops growth once none has for ``window`` states.
    """

    def __init__(self, si, sim, dimension: int, progress_every: int, budget: int):
        super().__init__(si)
        self.sim = sim
        self.dimension = dimension
        self.states: list[list[float]] = []
        self.progress_every = progress_every
        self.budget = budget
        self.seen_labels = {sim.label_mask()}  # the label at home (sim was placed there)
        self.last_new_label = 1  # tree size when a label was first seen

    def isSatisfied(self, state, *_):
        values = state[0 : self.dimension]
        self.states.append(values)
        self.sim.set_configuration(values)
        label = self.sim.label_mask()
        if label not in self.seen_labels:
            self.seen_labels.add(label)
            self.last_new_label = len(self.states) + 1
        if self.progress_every and len(self.states) % self.progress_every == 0:
            from cpmp_cli import progress

            progress.tree_grew(len(self.states) + 1, self.budget, len(self.seen_labels))
        return False

    def done(self, window: int) -> bool:
        size = len(self.states) + 1
        return size >= self.budget or size - self.last_new_label >= window


def joint_space_information(sim, step: float, is_valid):
    """OMPL's SpaceInformation over the robot's joint ranges with ``is_valid`` as its checker.

    ``is_valid`` must return a Python bool. Motions are checked every ``step``
    radians: OMPL's resolution is a fraction of the space's extent.
    """
    dimension = len(sim.lower)
    space = ob.RealVectorStateSpace(dimension)
    bounds = ob.RealVectorBounds(dimension)
    for i, (lo, hi) in enumerate(zip(sim.lower, sim.upper)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(is_valid)
    si.setStateValidityCheckingResolution(step / space.getMaximumExtent())
    si.setup()
    return space, si


def _space_information(sim, step: float):
    import mujoco

    dimension = len(sim.lower)
    model, data, index = sim.model, sim.data, sim.qpos_index

    def is_valid(state) -> bool:
        data.qpos[index] = state[0:dimension]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return bool(data.ncon == 0)  # OMPL needs a Python bool, not numpy's

    return joint_space_information(sim, step, is_valid)


def grow_tree(sim, home: np.ndarray, settings, window: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Grow an RRT from ``home`` until no new label appeared for ``window`` states, or the budget is spent.

    The caller seeds OMPL's generator (``ou.RNG.setSeed``) once, before the first tree.

    Returns vertices (n, d) in insertion order (vertex 0 is home), the parent
    of each vertex (n,) (parent[0] == 0), and whether the saturation rule (not
    the budget) stopped the growth.
    """
    dimension = len(home)
    space, si = _space_information(sim, settings.step)
    show = settings.progress and sys.stderr.isatty()
    sim.set_configuration(home)
    recorder = _GrowthRecorder(si, sim, dimension, max(1, settings.budget // 50) if show else 0, settings.budget)
    pdef = ob.ProblemDefinition(si)
    start = si.allocState()
    start[0:dimension] = [float(v) for v in home]
    pdef.addStartState(start)
    pdef.setGoal(recorder)
    planner = og.RRT(si)
    planner.setRange(float(settings.range))
    planner.setGoalBias(0.0)  # the goal is never satisfied: sampling it would be wasted
    planner.setProblemDefinition(pdef)
    planner.setup()
    planner.solve(ob.PlannerTerminationCondition(lambda: recorder.done(window)))
    if show:
        from cpmp_cli import progress

        grown = len(recorder.states) + 1
        progress.tree_grew(grown, settings.budget, len(recorder.seen_labels),
                           "saturated" if grown < settings.budget else "budget spent")
        progress.tree_done()
    vertices = np.array([list(home), *recorder.states], dtype=np.float64)
    saturated = len(vertices) < settings.budget
    parents = _parents_in_insertion_order(si, planner, vertices, dimension)
    del planner, pdef, recorder, si, space
    return vertices, parents, saturated


def _parents_in_insertion_order(si, planner, vertices: np.ndarray, dimension: int) -> np.ndarray:
    """Map OMPL's PlannerData (its own vertex order) onto insertion order."""
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    position = {v.tobytes(): i for i, v in enumerate(vertices)}
    ompl_to_ours = np.empty(data.numVertices(), dtype=np.int64)
    for k in range(data.numVertices()):
        state = np.array(data.getVertex(k).getState()[0:dimension], dtype=np.float64)
        ompl_to_ours[k] = position[state.tobytes()]
    parents = np.zeros(len(vertices), dtype=np.int64)
    for k in range(data.numVertices()):
        for child in data.getEdges(k):
            parents[ompl_to_ours[child]] = ompl_to_ours[k]
    return parents


class LabelConnector:
    """OMPL's RRTConnect between two configurations, through states of one label only.

    Joins pieces of a region that straight motions cannot: two postures of the
    arm that both touch a button are often far apart in joint space, and the
    way between them must keep the fingertip in the zone. Each query is bounded
    by a number of validity checks (not by time), so results are deterministic.
    """

    def __init__(self, sim, step: float, max_checks: int):
        import mujoco

        self.dimension = len(sim.lower)
        self.max_checks = max_checks
        self.label = 0
        self.checks = 0
        model, data, index, d = sim.model, sim.data, sim.qpos_index, self.dimension

        def is_valid(state) -> bool:
            self.checks += 1
            data.qpos[index] = state[0:d]
            mujoco.mj_kinematics(model, data)
            if self.label is not None and sim.label_mask() != self.label:
                return False
            mujoco.mj_collision(model, data)
            return bool(data.ncon == 0)

        self.space, self.si = joint_space_information(sim, step, is_valid)

    def _state(self, q):
        s = self.si.allocState()
        s[0 : self.dimension] = [float(v) for v in q]
        return s

    def connect(self, start: np.ndarray, goal: np.ndarray, label: int | None) -> np.ndarray | None:
        """Waypoints (k, d) from start to goal, every one carrying ``label`` (any, if None); None if not found."""
        self.label = None if label is None else int(label)
        self.checks = 0
        pdef = ob.ProblemDefinition(self.si)
        pdef.setStartAndGoalStates(self._state(start), self._state(goal), 1e-9)
        planner = og.RRTConnect(self.si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        planner.solve(ob.PlannerTerminationCondition(lambda: self.checks >= self.max_checks))
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        waypoints = np.array([path.getState(i)[0 : self.dimension] for i in range(path.getStateCount())])
        del planner, pdef
        return waypoints
