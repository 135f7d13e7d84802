"""OMPL's RRT grown over the robot's joints with MuJoCo as its validity checker.

Uses the SpaceInformation -> ProblemDefinition -> planner route (the safe one
in OMPL 2.0's bindings, see shared notes) and copies every state to numpy as
soon as OMPL hands it over: states passed to callbacks are borrowed.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from cpmp_cli.motion.validity import ValidityChecker


def reseed(seed: int) -> None:
    """Seed OMPL's generator of seeds before a task creates its planners.

    Every OMPL object draws its own generator's seed from this one when it is
    made, so a task that builds its planners after ``reseed(s)`` samples the same
    states whatever ran in the process before it. OMPL warns that reseeding after
    the first use is not deterministic: that holds for objects made before the
    call, which no task keeps. Seed 0 asks OMPL for a random seed, so it is avoided.
    """
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) or 1)
    ou.setLogLevel(ou.LOG_WARN)


class _Growth:
    """The states RRT adds, in insertion order, kept in numpy arrays, and the saturation rule.

    RRT asks its goal about every new tree vertex exactly once, which gives the
    insertion order (and a count for the state budget) without touching OMPL.
    Each state is labelled on arrival, to know when the last new label appeared:
    growth stops once none has for ``window`` states. Rows live in arrays that
    double when full: Python lists of floats cost ~10x the memory at 1M states.
    """

    def __init__(self, sim, home: np.ndarray, budget: int, window: int, progress_every: int):
        self.sim = sim
        self.dimension = len(home)
        self.key_width = min(2, self.dimension)
        self.states = np.empty((min(budget, 4096), self.dimension))
        self.labels = np.empty(min(budget, 4096), dtype=np.int64)
        self.parent_keys = np.zeros((min(budget, 4096), self.key_width))
        self.pending_parent: tuple = (0.0,) * self.key_width  # set by _ParentSpy before each new vertex
        self.states[0] = home
        self.parent_keys[0] = home[: self.key_width]
        sim.set_configuration(home)
        self.labels[0] = sim.label_mask()
        self.size = 1
        self.budget, self.window, self.progress_every = budget, window, progress_every
        self.seen_labels = {int(self.labels[0])}
        self.last_new_label = 1  # tree size when a label was first seen
        self.window_from = 1  # tree size the window also counts from: the last zone search that ended (adaptive)
        self.searching = False  # a zone is still being sought (adaptive): the window waits
        self.stop = False  # read by OMPL's termination condition every iteration: a plain attribute is cheapest

    def _update_stop(self) -> None:
        quiet_since = max(self.last_new_label, self.window_from)
        self.stop = self.size >= self.budget or (not self.searching and self.size - quiet_since >= self.window)

    def add(self, state) -> int:
        """Record a new tree vertex; returns its label."""
        if self.size == len(self.states):
            grown = min(self.budget, 2 * len(self.states))
            self.states = np.resize(self.states, (grown, self.dimension))
            self.labels = np.resize(self.labels, grown)
            self.parent_keys = np.resize(self.parent_keys, (grown, self.key_width))
        values = state[0 : self.dimension]
        self.states[self.size] = values
        self.parent_keys[self.size] = self.pending_parent
        self.sim.set_configuration(values)
        label = self.sim.label_mask()
        self.labels[self.size] = label
        self.size += 1
        if label not in self.seen_labels:
            self.seen_labels.add(label)
            self.last_new_label = self.size
        self._update_stop()
        if self.progress_every and self.size % self.progress_every == 0:
            from cpmp_cli.motion import progress

            progress.tree_grew(self.size, self.budget, len(self.seen_labels))
        return label

    def done(self) -> bool:
        """The budget is spent, or no new label appeared for a window of states (and no zone is being sought)."""
        self._update_stop()
        return self.stop

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (n, d) in insertion order and the parent of each (n,)."""
        vertices = self.states[: self.size].copy()
        return vertices, _rows_matching(vertices[:, : self.key_width], self.parent_keys[: self.size])


def _rows_matching(keys: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """For each row of ``wanted``, the index of the row of ``keys`` equal to it, bit for bit.

    Rows are compared as 16-byte strings (a sort and a binary search), which
    costs 24 bytes a row where a dict of tuples would cost ~200.
    """
    as_bytes = np.dtype((np.void, keys.dtype.itemsize * keys.shape[1]))
    k = np.ascontiguousarray(keys).view(as_bytes).ravel()
    w = np.ascontiguousarray(wanted).view(as_bytes).ravel()
    order = np.argsort(k, kind="stable")
    ordered = k[order]
    if len(ordered) > 1 and np.any(ordered[1:] == ordered[:-1]):
        raise RuntimeError("two tree states share their first joint values; their parents cannot be told apart")
    found = np.minimum(np.searchsorted(ordered, w), len(ordered) - 1)
    if not np.all(ordered[found] == w):
        raise RuntimeError("a tree state's parent is not in the tree")
    return order[found]


class _ParentSpy(ob.MotionValidator):
    """OMPL's own motion validator, telling the recorder where each motion starts.

    RRT checks the motion from the nearest vertex to the new state and, when it
    is valid, adds the state and asks the goal about it: the start of the last
    valid motion is the new vertex's parent. Recording its first two joint
    values here (16 bytes) replaces OMPL's PlannerData, which costs ~450 bytes
    a vertex, so a million-state tree fits in memory.
    """

    def __init__(self, si, inner, growth: _Growth):
        super().__init__(si)
        self.inner, self.growth = inner, growth
        self.width = growth.key_width

    def checkMotion(self, start, end, *rest):
        valid = self.inner.checkMotion(start, end)
        if valid:
            self.growth.pending_parent = (start[0], start[1]) if self.width == 2 else (start[0],)
        return valid


class _UniformRecorder(ob.Goal):
    """A goal that is never satisfied: RRT grows uniformly and reports each new vertex to it."""

    def __init__(self, si, growth: _Growth):
        super().__init__(si)
        self.growth = growth

    def isSatisfied(self, state, *_):
        self.growth.add(state)
        return False


class _ZoneGoals(ob.GoalSampleableRegion):
    """A never-satisfied goal whose samples are IK configurations inside zones the tree has not touched.

    RRT draws a goal sample with probability ``zone_bias`` and extends its
    nearest vertex toward it, so growth leans toward the interaction zones and
    stays uniform otherwise. Zones take turns. A zone's goal is made when first
    needed (damped least squares, ``ik.zone_goal``, at most ``tries`` starts
    per zone over the whole growth); it is drawn at most ``patience`` times (an
    obstacle may hide it from the tree), then the zone's next goal is made, up
    to ``goals`` of them. A zone retires when any vertex touches it or its goals
    or tries run out; with none left, RRT is the uniform baseline again
    (``maxSampleCount`` 0). A zone given up makes the saturation window the
    uniform one: the targeted search failed there, so growth waits as long as
    the uniform explorer would.
    """

    def __init__(self, si, sim, growth: _Growth, settings, patience: int):
        super().__init__(si)
        self.sim, self.growth, self.patience = sim, growth, patience
        self.fallback_window, self.own_window = settings.uniform_window, growth.window
        self.rng = np.random.default_rng(settings.seed)
        self.goals_per_zone, self.tries = settings.probe_goals, settings.probe_tries
        home_label = int(growth.labels[0])  # made before growth: the tree is home alone
        self.order = [b for b in range(len(sim.spec.object_names))
                      if not home_label & (1 << b) and sim.zone_active(b)]  # a zone off in this mode labels nothing
        self.current: dict[int, np.ndarray | None] = {b: None for b in self.order}
        self.draws = {b: 0 for b in self.order}
        self.made = {b: 0 for b in self.order}
        self.tries_left = {b: self.tries for b in self.order}
        self.turn = 0
        self.drawn = 0
        self.reached: list[int] = []
        self.given_up: list[int] = []
        self.unresolved: set[int] = set()  # given up and not touched since: the uniform window holds for them
        growth.searching = bool(self.order)

    def distanceGoal(self, state):
        label = self.growth.add(state)
        for bit in [b for b in self.order if label & (1 << b)]:
            self.reached.append(bit)
            self._retire(bit)
        if self.unresolved and label & sum(1 << b for b in self.unresolved):
            # Growth found a zone the IK search gave up: the targeted window is enough again.
            self.unresolved -= {b for b in self.unresolved if label & (1 << b)}
            if not self.unresolved:
                self.growth.window = self.own_window
            self.growth.window_from = self.growth.size
            self.growth._update_stop()
        return float("inf")

    def _retire(self, bit: int) -> None:
        """Stop seeking a zone (touched or given up); the saturation window counts from here."""
        self.order.remove(bit)
        del self.current[bit], self.draws[bit], self.made[bit], self.tries_left[bit]
        self.growth.searching = bool(self.order)
        self.growth.window_from = self.growth.size
        self.growth._update_stop()

    def report(self) -> dict:
        """What explore.json says of the zone search: zones by name, the window in force at the end."""
        names = self.sim.spec.object_names
        return {
            "zone_goal_draws": int(self.drawn),
            "zones_reached": len(self.reached),
            "zones_reached_names": sorted(names[b] for b in self.reached),
            "zones_given_up": len(self.given_up),
            "zones_given_up_names": sorted(names[b] for b in self.given_up),
            "zones_given_up_touched_later": sorted(names[b] for b in set(self.given_up) - self.unresolved),
            "window": int(self.growth.window),
            "window_counted_from": int(max(self.growth.last_new_label, self.growth.window_from)),
        }

    def _goal(self, bit: int) -> np.ndarray | None:
        """The zone's goal to draw now, making the next one if the last had its chances; None: give the zone up."""
        from cpmp_cli.motion import ik

        if self.current[bit] is not None and self.draws[bit] < self.patience:
            return self.current[bit]
        self.current[bit], self.draws[bit] = None, 0
        if self.made[bit] >= self.goals_per_zone or self.tries_left[bit] <= 0:
            return None
        q, used = ik.zone_goal(self.sim, bit, self.rng, self.tries_left[bit])
        self.tries_left[bit] -= used
        if q is not None:
            self.made[bit] += 1
            self.current[bit] = q
        return q

    def sampleGoal(self, state):
        while self.order:
            bit = self.order[self.turn % len(self.order)]
            self.turn += 1
            goal = self._goal(bit)
            if goal is None:
                # Uniform growth may still reach what IK found no free goal in:
                # from now on the (longer) uniform window applies.
                self.given_up.append(bit)
                self.unresolved.add(bit)
                self.growth.window = max(self.growth.window, self.fallback_window)
                self._retire(bit)
                continue
            self.draws[bit] += 1
            self.drawn += 1
            state[0 : len(goal)] = goal.tolist()
            return
        # Every zone retired between RRT's check and this call: a uniform sample, as RRT would have drawn.
        state[0 : len(self.sim.lower)] = self.rng.uniform(self.sim.lower, self.sim.upper).tolist()

    def maxSampleCount(self):
        return len(self.order)


def joint_space_information(sim, step: float, is_valid):
    """OMPL's SpaceInformation over the robot's joint ranges with ``is_valid`` as its checker.

    ``is_valid`` must return a Python bool. Motions are checked every ``step``
    radians: OMPL's resolution is a fraction of the space's extent. OMPL's
    info lines are silenced here, where every OMPL object of cpmp starts (not on
    import: a program importing this module keeps its own log level).
    """
    ou.setLogLevel(ou.LOG_WARN)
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


def grow_tree(sim, home: np.ndarray, settings, window: int) -> tuple[np.ndarray, np.ndarray, bool, dict]:
    """Grow an RRT from ``home`` until no new label appeared for ``window`` states, or the budget is spent.

    The caller seeds OMPL (``reseed``) before. With ``settings.sampling ==
    "adaptive"`` growth is biased toward IK goals inside the zones not touched
    yet (``_ZoneGoals``); otherwise it is OMPL's uniform RRT.

    Returns vertices (n, d) in insertion order (vertex 0 is home), the parent
    of each vertex (n,) (parent[0] == 0), whether the saturation rule (not
    the budget) stopped the growth, and counts of the work done.
    """
    dimension = len(home)
    checker = ValidityChecker(sim)
    space, si = joint_space_information(sim, settings.step, checker.is_valid)
    show = settings.progress and sys.stderr.isatty()
    growth = _Growth(sim, home, settings.budget, window, max(1, settings.budget // 50) if show else 0)
    stats: dict = {"sampling": settings.sampling}
    if settings.sampling == "adaptive":
        recorder = _ZoneGoals(si, sim, growth, settings, ADAPTIVE_PATIENCE)
        stats["zones_sought"] = len(recorder.order)
    else:
        recorder = _UniformRecorder(si, growth)
    pdef = ob.ProblemDefinition(si)
    start = si.allocState()
    start[0:dimension] = [float(v) for v in home]
    pdef.addStartState(start)
    pdef.setGoal(recorder)
    planner = og.RRT(si)
    planner.setRange(float(settings.range))
    planner.setGoalBias(settings.zone_bias if settings.sampling == "adaptive" else 0.0)
    planner.setProblemDefinition(pdef)
    planner.setup()
    spy = _ParentSpy(si, si.getMotionValidator(), growth)
    si.setMotionValidator(spy)
    growth.done()
    if settings.deadline is None:
        planner.solve(ob.PlannerTerminationCondition(lambda: growth.stop))
    else:
        deadline = settings.deadline
        planner.solve(ob.PlannerTerminationCondition(lambda: growth.stop or time.time() >= deadline))
    if show:
        from cpmp_cli.motion import progress

        progress.tree_grew(growth.size, settings.budget, len(growth.seen_labels),
                           "saturated" if growth.size < settings.budget else "budget spent")
        progress.tree_done()
    del planner, pdef, spy  # OMPL's tree goes before the arrays are copied out
    _release_freed_memory()
    vertices, parents = growth.arrays()
    out_of_time = not growth.stop  # OMPL stopped for the deadline, not for the budget or the window
    saturated = len(vertices) < settings.budget and not out_of_time
    if out_of_time:
        stats["out_of_time"] = True
    stats["validity_checks"] = int(checker.checks)
    if settings.sampling == "adaptive":
        stats.update(recorder.report())
    else:
        stats["window"] = int(growth.window)
        stats["window_counted_from"] = int(growth.last_new_label)
    del growth, recorder, si, space
    return vertices, parents, saturated, stats


def _release_freed_memory() -> None:
    """Give the heap OMPL's tree lived in back to the system (glibc), so numpy's later arrays do not add to it."""
    import ctypes

    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass  # not glibc: the memory stays reusable by this process, only not returned


ADAPTIVE_PATIENCE = 40  # draws of one zone goal before the next (40 x range 0.3 rad crosses any joint range)


class LabelConnector:
    """OMPL's RRTConnect between two configurations, through states of one label only.

    Joins pieces of a region that straight motions cannot: two postures of the
    arm that both touch a button are often far apart in joint space, and the
    way between them must keep the fingertip in the zone. Each query is bounded
    by a number of validity checks (not by time), so results are deterministic.
    """

    def __init__(self, sim, step: float, max_checks: int, deadline: float | None = None):
        self.dimension = len(sim.lower)
        self.max_checks = max_checks
        self.deadline = deadline  # time.time() past which no query runs (explore --time-limit)
        self.sim = sim
        self.checker = ValidityChecker(sim, keep_label=True)
        self.space, self.si = joint_space_information(sim, step, self.checker.is_valid)

    def _state(self, q):
        s = self.si.allocState()
        s[0 : self.dimension] = [float(v) for v in q]
        return s

    def _done(self, checker: ValidityChecker):
        """The query's end for OMPL, asked once an iteration: its checks spent, or the deadline passed."""
        limit, deadline = self.max_checks, self.deadline
        if deadline is None:
            return lambda: checker.checks >= limit  # no clock read per iteration when there is no deadline
        return lambda: checker.checks >= limit or time.time() >= deadline

    def connect(self, start: np.ndarray, goal: np.ndarray, label: int | None) -> np.ndarray | None:
        """Waypoints (k, d) from start to goal, every one carrying ``label`` (any, if None); None if not found.

        With a clearance, the way keeps it from every zone neither the label
        nor its two ends are near already (``Simulator.label_keeping``).
        """
        if self.deadline is not None and time.time() >= self.deadline:
            return None
        checker = self.checker
        checker.keep(label, self.sim.near_any(np.array([start, goal])) if label is not None else 0)
        checker.checks = 0
        pdef = ob.ProblemDefinition(self.si)
        pdef.setStartAndGoalStates(self._state(start), self._state(goal), 1e-9)
        planner = og.RRTConnect(self.si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        planner.solve(ob.PlannerTerminationCondition(self._done(checker)))
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        waypoints = np.array([path.getState(i)[0 : self.dimension] for i in range(path.getStateCount())])
        del planner, pdef
        return waypoints
