"""The EF-Space explorer (paper section 5): a graph over end-effector cells instead of C-space samples.

The paper maps each configuration p to a point f(p) of a smaller space, here
the cell of a workspace grid that holds the end-effector. When the preimage
of every cell is connected (condition 1) and neighbouring cells have
neighbouring preimages (condition 2), a graph with one configuration per cell
answers motion planning in O(|EF-Space|) times the largest preimage ball
(Theorem 5), and the workspace does not grow with the number of joints.

The graph grows breadth-first from home over cells. From each kept
configuration v, every face-neighbouring cell is visited:

- if one of the cell's EF points is a short (one RRT range) collision-free
  straight motion from v, that motion is an edge and nothing else is needed
  (condition 2 holding, without IK);
- otherwise the cell is sought by damped least squares on MuJoCo's site
  Jacobian with short steps from v (``ik.NearSolver``); the configuration
  found is kept only if it and the straight motion from v to it are
  collision-free at the explorer's step. An empty cell gets it as its first
  *EF point* and the search goes on from it. In a cell that has EF points
  already it is the test of condition 1: if a straight collision-free motion
  joins it to one of them, it is the same EF point (and v gets an edge to
  that point when one short motion joins them); if none does (the arm on the
  other side of an obstacle), it becomes another EF point of the cell, the
  paper's homotopy refinement, and the search goes on from it too.

The result has the RRT's contract: vertices are configurations (vertex 0 is
home), edges are straight motions whose sample points were checked, handed
to ``mode_graph.finish_mode_graph`` for labels, certification and closure.
It is deterministic: cells are visited in FIFO order and their neighbours in
a fixed order; the only random numbers (perturbed IK starts after a
collision) come from a generator seeded by the settings.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from cpmp_cli.motion import ik
from cpmp_cli.motion.mode_graph import ModeGraph, finish_mode_graph
from cpmp_cli.motion.segments import interpolate
from cpmp_cli.motion.scene import Simulator

IK_ITERATIONS = 16  # a neighbour is one cell away: DLS gets there in a few steps or not at all
IK_MAX_STEP = 0.1  # radians per DLS step: short steps keep the posture branch of the current configuration
# Where DLS from the current configuration lands in the cell in collision, or
# the motion there collides (a doorway, a wall), it is tried again from a few
# starts perturbed by this spread: other postures of a redundant arm reach the
# same cell, and that is where the EF-Space explorer is weakest.
BLOCKED_RETRIES = 3
RETRY_SPREAD = 0.3  # radians, per joint (standard deviation)
TOLERANCE_FRACTION = 0.2  # IK aims within this fraction of a cell of its target (then it must be in the cell)
# Whether a new configuration of a cell is the same EF point as one kept
# there is decided by a straight motion between them that never becomes an
# edge (edges are the short joins, checked at the step). Between postures of
# one cell reached along different paths it is often several radians long,
# so it is sampled this many steps apart: a classification, not a certificate.
CLASSIFY_STEPS = 4
MAX_POINTS_PER_CELL = 4  # homotopy classes kept per cell: where condition 1 fails, EF-Space would grow without end
FIXED_AXIS_PROBES = 32  # random configurations whose Jacobians tell which workspace axes the end-effector never moves along
AXES = "xyz"


@dataclass(frozen=True)
class Grid:
    """Cubic workspace cells of edge ``resolution``; the home end-effector is the centre of cell (0, 0, 0).

    ``free_axes`` are the axes the end-effector moves along (a planar arm has
    two); on a fixed axis every cell has index 0, so neighbours lie in the plane.
    """

    origin: np.ndarray  # (3,) corner of cell (0, 0, 0)
    resolution: float
    free_axes: tuple[int, ...]

    def cell_of(self, point: np.ndarray) -> tuple[int, int, int]:
        index = np.floor((point - self.origin) / self.resolution).astype(np.int64)
        for axis in range(3):
            if axis not in self.free_axes:
                index[axis] = 0  # rounding on a fixed axis must not move the point to another plane
        return int(index[0]), int(index[1]), int(index[2])

    def box(self, cell: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
        low = self.origin + np.array(cell, dtype=np.float64) * self.resolution
        return low, low + self.resolution

    def neighbours(self, cell: tuple[int, int, int]) -> list[tuple[int, int, int]]:
        """The face neighbours along the free axes, in a fixed order (-x, +x, -y, +y, -z, +z)."""
        out = []
        for axis in self.free_axes:
            for delta in (-1, 1):
                moved = list(cell)
                moved[axis] += delta
                out.append((moved[0], moved[1], moved[2]))
        return out


def make_grid(sim: Simulator, home: np.ndarray, resolution: float, seed: int) -> Grid:
    """The grid of a mode's workspace, its free axes found from MuJoCo's Jacobians.

    An axis is fixed when no joint moves the end-effector along it at home or
    at any of a few random configurations (the glasshouse arm is planar).
    """
    rng = np.random.default_rng(seed)
    probes = np.vstack([home[None, :], rng.uniform(sim.lower, sim.upper, (FIXED_AXIS_PROBES, len(home)))])
    reach = np.zeros(3)
    for q in probes:
        reach = np.maximum(reach, np.abs(_jacobian(sim, q)).max(axis=1))
    free = tuple(axis for axis in range(3) if reach[axis] > 1e-9)
    sim.set_configuration(home)
    ee = sim.end_effector()
    return Grid(origin=ee - resolution / 2, resolution=float(resolution), free_axes=free)


def _jacobian(sim: Simulator, q: np.ndarray) -> np.ndarray:
    """d(end-effector)/d(robot joints) (3, joints) at q."""
    sim.set_configuration(q)
    return sim.end_effector_jacobian()


class _Counts:
    """What the explorer did, for explore.json: attempts, outcomes and the paper's two conditions."""

    def __init__(self):
        self.ik_attempts = 0
        self.ik_failures = 0  # DLS did not put the end-effector in the cell
        self.blocked = 0  # it did, in a configuration that collides
        self.retries = 0  # DLS runs from perturbed starts after a collision
        self.direct_joins = 0  # visits answered by a short free motion to an EF point of the cell, without IK
        self.condition1_tested = 0  # a second configuration reached a cell that has EF points
        self.condition1_held = 0  # ... and a straight collision-free motion joins it to one of them
        self.condition2_tested = 0  # a collision-free configuration in a neighbouring cell was found
        self.condition2_held = 0  # ... joined to the current one by a collision-free motion of at most one RRT range
        self.homotopy_splits = 0
        self.split_cap_hits = 0  # a split refused: the cell had MAX_POINTS_PER_CELL EF points
        self.motion_checks = 0  # collision tests of sample points along motions


class _EFGraph:
    """The growing graph: configurations, edges, and the EF points of each cell."""

    def __init__(self, sim: Simulator, home: np.ndarray, grid: Grid, settings):
        self.sim, self.grid, self.settings = sim, grid, settings
        self.budget = int(settings.budget)
        self.vertices = [np.array(home, dtype=np.float64)]
        self.edges: list[tuple[int, int]] = []
        self.adjacent: set[tuple[int, int]] = set()
        self.cell_of_vertex = [grid.cell_of(sim.end_effectors(home[None, :])[0])]
        self.points = {self.cell_of_vertex[0]: [0]}  # cell -> its EF points (vertex ids), in order of discovery
        self.neighbour_cells: dict[int, set] = {0: set()}  # vertex -> cells it has an edge into
        self.ball = {self.cell_of_vertex[0]: 0.0}  # cell -> radius of the ball about its first point holding its preimage seen
        self.queue = deque([0])
        self.rng = np.random.default_rng(settings.seed)
        self.counts = _Counts()
        self.tolerance = TOLERANCE_FRACTION * grid.resolution
        zones = range(len(sim.spec.object_names))
        self.zone_centers = np.array([sim.zone_center(bit) for bit in zones]).reshape(-1, 3)
        self.zone_radii2 = np.array([sim.zone_radius(bit) ** 2 for bit in zones])
        self.fixed_axes = np.array([a for a in range(3) if a not in grid.free_axes], dtype=np.intp)
        self.solver = ik.NearSolver(sim)

    @property
    def full(self) -> bool:
        return len(self.vertices) >= self.budget

    def grow(self) -> bool:
        """Breadth-first over EF points until none is left (True: saturated) or the budget is spent (False)."""
        while self.queue:
            v = self.queue.popleft()
            for cell in self.grid.neighbours(self.cell_of_vertex[v]):
                if self.full or self.settings.out_of_time():
                    return False
                if cell not in self.neighbour_cells[v]:  # a motion into that cell is known already
                    self._visit(v, cell)
        return True

    def _visit(self, v: int, cell: tuple[int, int, int]) -> None:
        """Seek ``cell`` from vertex v; keep what is found as an EF point, an edge, or nothing."""
        if self._join_directly(v, cell):
            return
        found = self._seek(v, cell)
        if found is None:
            return
        q, cell = found
        counts = self.counts
        points = self.points.get(cell)
        if not points:
            self._add_point(v, q, cell)
            return
        self.ball[cell] = max(self.ball[cell], _distance(q, self.vertices[points[0]]))
        counts.condition1_tested += 1
        for u in sorted(points, key=lambda u: _distance(self.vertices[u], q)):
            if self._motion_free(self.vertices[u], q, CLASSIFY_STEPS * self.settings.step):
                counts.condition1_held += 1
                self._join(v, u)
                return
        if len(points) >= MAX_POINTS_PER_CELL:
            counts.split_cap_hits += 1
            return
        counts.homotopy_splits += 1  # reached, but not joined to the cell's EF points: another EF point
        self._add_point(v, q, cell)

    def _join_directly(self, v: int, cell) -> bool:
        """An edge from v to an EF point of ``cell`` one short free motion away, if there is one.

        This is the common case (a neighbour of the same posture family), and
        it needs no IK: v already reaches a configuration of the neighbouring
        cell with a small motion, which is condition 2 holding. Condition 1 is
        then tested only where it can fail: a new configuration of the cell
        that is not near its EF points.
        """
        qv = self.vertices[v]
        near = sorted((_distance(self.vertices[u], qv), u) for u in self.points.get(cell, ()))
        for distance, u in near:
            if distance > self.settings.range:
                break
            a, b = min(u, v), max(u, v)
            if self._motion_free(self.vertices[a], self.vertices[b]):
                self._add_edge(a, b)
                self.counts.direct_joins += 1
                self.counts.condition2_tested += 1
                self.counts.condition2_held += 1
                return True
        return False

    def _seek(self, v: int, cell: tuple[int, int, int]):
        """A collision-free configuration in ``cell`` joined to v by a free straight motion: (q, cell), or None.

        DLS starts at v, then (when what it finds collides, or the motion to it
        does) at up to BLOCKED_RETRIES perturbed starts. The cell may be
        replaced by the one DLS lands in next to v's: an arm whose
        end-effector moves on a surface (two joints) cannot reach most cell
        centres, and a landed neighbour is as good, if no motion into it is
        known yet. Condition 2 is tested on the first collision-free
        configuration found: it holds when v reaches it by a free motion of at
        most one RRT range (a longer one, near a singularity where f is
        ill-conditioned, is still an edge).
        """
        counts, sim, qv = self.counts, self.sim, self.vertices[v]
        target = self._target(cell)
        tested = False
        tries = 1 + (BLOCKED_RETRIES if cell not in self.points else 0)  # retries open new cells, not more splits
        for attempt in range(tries):
            start = qv
            if attempt:
                counts.retries += 1
                start = np.clip(qv + self.rng.normal(0.0, RETRY_SPREAD, len(qv)), sim.lower, sim.upper)
            counts.ik_attempts += 1
            q = self.solver.solve(start, target, self.tolerance, IK_MAX_STEP, IK_ITERATIONS)
            landed = self.grid.cell_of(sim.end_effector())
            if landed != cell and (not self._adjacent(landed, self.cell_of_vertex[v])
                                   or landed in self.neighbour_cells[v]):
                counts.ik_failures += 1
                if attempt == 0:
                    return None  # out of reach from here: perturbing will not bring it closer
                continue
            if landed != cell:  # aim again, at where the landed cell's target lies (its zone side)
                counts.ik_attempts += 1
                q = self.solver.solve(q, self._target(landed), self.tolerance, IK_MAX_STEP, IK_ITERATIONS)
                if self.grid.cell_of(sim.end_effector()) != landed:
                    counts.ik_failures += 1
                    continue
            if sim.collides(q):
                counts.blocked += 1
                continue
            free = self._motion_free(qv, q)
            if not tested:
                tested = True
                counts.condition2_tested += 1
                counts.condition2_held += int(free and _distance(q, qv) <= self.settings.range)
            if free:
                return q, landed
        return None

    @staticmethod
    def _adjacent(a, b) -> bool:
        """Cells that share a face, an edge or a corner."""
        return a != b and max(abs(i - j) for i, j in zip(a, b)) <= 1

    def _target(self, cell) -> np.ndarray:
        """Where IK aims in ``cell``: its centre, or the point of it nearest a zone that overlaps it.

        Aiming at the zone side of a cell makes a zone smaller than the grid's
        spacing hard to miss; on a fixed axis the target keeps the current
        coordinate, which no joint can change.
        """
        low, high = self.grid.box(cell)
        target = (low + high) / 2
        if len(self.zone_centers):
            gaps = np.minimum(np.maximum(self.zone_centers, low), high) - self.zone_centers
            overlapping = np.flatnonzero(np.einsum("ij,ij->i", gaps, gaps) < self.zone_radii2)
            if len(overlapping):
                center = self.zone_centers[overlapping[0]]
                target = np.minimum(np.maximum(center, low + self.tolerance), high - self.tolerance)
        target[self.fixed_axes] = self.grid.origin[self.fixed_axes] + self.grid.resolution / 2  # home's coordinate
        return target

    def _motion_free(self, a: np.ndarray, b: np.ndarray, step: float | None = None) -> bool:
        """True when the inner sample points of a -> b collide with nothing (the ends are checked already).

        At the explorer's step unless told otherwise: callers that may keep
        the motion as an edge pass the lower vertex id first, because decode
        and replay walk an edge at ``interpolate`` of its lower id to its
        higher, so these are the points they see.
        """
        for point in interpolate(a, b, step or self.settings.step)[1:-1]:
            self.counts.motion_checks += 1
            if self.sim.collides(point):
                return False
        return True

    def _add_vertex(self, q: np.ndarray, cell) -> int:
        self.vertices.append(q)
        self.cell_of_vertex.append(cell)
        self.neighbour_cells[len(self.vertices) - 1] = set()
        return len(self.vertices) - 1

    def _add_edge(self, a: int, b: int) -> None:
        a, b = min(a, b), max(a, b)
        if (a, b) in self.adjacent:
            return
        self.adjacent.add((a, b))
        self.edges.append((a, b))
        self.neighbour_cells[a].add(self.cell_of_vertex[b])
        self.neighbour_cells[b].add(self.cell_of_vertex[a])

    def _add_point(self, v: int, q: np.ndarray, cell) -> None:
        """A new EF point of ``cell``, reached from v; the search goes on from it."""
        new = self._add_vertex(q, cell)
        self.points.setdefault(cell, []).append(new)
        self.ball.setdefault(cell, 0.0)
        self._add_edge(v, new)
        self.queue.append(new)

    def _join(self, v: int, u: int) -> None:
        """An edge from v to the EF point u of the cell it reached, when that motion is short and free.

        Not needed for connectivity (v and u are in the graph already), but it
        closes cycles, which shortens decoded paths and joins the pieces of a
        label. A longer join is left out: a swing through zones would only be
        cut into a chain of sample points by certification.
        """
        a, b = min(v, u), max(v, u)
        if (a, b) in self.adjacent or _distance(self.vertices[a], self.vertices[b]) > self.settings.range:
            return
        if self._motion_free(self.vertices[a], self.vertices[b]):
            self._add_edge(a, b)

    def stats(self, seconds: float) -> dict:
        counts = self.counts
        per_cell = [len(p) for p in self.points.values()]
        balls = list(self.ball.values())
        return {
            "space": "ef",
            "resolution": self.grid.resolution,
            "free_axes": "".join(AXES[a] for a in self.grid.free_axes),
            "cells_visited": len(self.points),
            "ef_points": int(sum(per_cell)),
            "configurations_kept": len(self.vertices),
            "max_points_per_cell": int(max(per_cell)),
            "cells_with_several_points": int(sum(1 for n in per_cell if n > 1)),
            "ik_attempts": counts.ik_attempts,
            "ik_failures": counts.ik_failures,
            "blocked": counts.blocked,
            "retries": counts.retries,
            "direct_joins": counts.direct_joins,
            "homotopy_splits": counts.homotopy_splits,
            "split_cap_hits": counts.split_cap_hits,
            "condition1_tested": counts.condition1_tested,
            "condition1_held": counts.condition1_held,
            "condition2_tested": counts.condition2_tested,
            "condition2_held": counts.condition2_held,
            "preimage_ball_max": round(float(max(balls)), 6),
            "preimage_ball_mean": round(float(np.mean(balls)), 6),
            "motion_checks": counts.motion_checks,
            "grow_seconds": round(seconds, 3),
        }


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance in joint space (np.linalg.norm's overhead is most of the cost at this size)."""
    d = a - b
    return float(np.sqrt(d @ d))


def explore_mode_ef(sim: Simulator, home: np.ndarray, settings) -> ModeGraph:
    """Grow the EF-Space graph of the mode ``sim`` is in, then label, certify and close it like the RRT's."""
    started = time.perf_counter()
    home = np.asarray(home, dtype=np.float64)
    grid = make_grid(sim, home, settings.resolution, settings.seed)
    graph = _EFGraph(sim, home, grid, settings)
    saturated = graph.grow()
    grow_seconds = time.perf_counter() - started
    stats = graph.stats(grow_seconds)
    if not saturated and not graph.full:
        stats["out_of_time"] = True  # explore --time-limit stopped the search
    vertices = np.array(graph.vertices, dtype=np.float64).reshape(-1, len(home))
    edges = np.array(graph.edges, dtype=np.int64).reshape(-1, 2)
    return finish_mode_graph(sim, vertices, edges, tree_states=len(vertices), saturated=saturated,
                             settings=settings, seconds={"grow": grow_seconds}, stats=stats)
