"""The EF-Space explorer (paper section 5): a graph over end-effector cells instead of C-space samples.

The paper maps each configuration p to a point f(p) of a smaller space, here
the cell of a workspace grid that holds the end-effector. When the preimage
of every cell is connected (condition 1) and neighbouring cells have
neighbouring preimages (condition 2), a graph with one configuration per cell
answers motion planning in O(|EF-Space|) times the largest preimage ball
(Theorem 5), and the workspace does not grow with the number of joints.

The graph grows breadth-first from home over cells. From each kept
configuration v, every face-neighbouring cell is sought by damped least
squares on MuJoCo's site Jacobian with short steps from v (``ik.solve_near``),
and the configuration found is kept only if it and the straight joint motion
to it are collision-free at the explorer's step:

- an empty cell gets it as its first *EF point* and the search goes on from it;
- a cell that has EF points already is the test of condition 1: if a straight
  collision-free motion joins the new configuration to one of them, it is the
  same EF point and only an edge is added (v joined to that point directly, or
  through the new configuration when the direct motion collides); if none
  does (the arm on the other side of an obstacle), it becomes another EF point
  of the cell, the paper's homotopy refinement, and the search goes on from it.

The result is the same contract as the RRT's: vertices are configurations
(vertex 0 is home), edges are straight motions whose sample points were
checked, handed to ``mode_graph.finish_mode_graph`` for labels, certification
and closure. Everything is deterministic: cells are visited in FIFO order and
their neighbours in a fixed order; no random sampling drives the growth.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from cpmp_cli import ik
from cpmp_cli.mode_graph import ModeGraph, finish_mode_graph
from cpmp_cli.motion import interpolate
from cpmp_cli.scene import Simulator

IK_ITERATIONS = 16  # a neighbour is one cell away: DLS gets there in a few steps or not at all
IK_MAX_STEP = 0.1  # radians per DLS step: short steps keep the posture branch of the current configuration
TOLERANCE_FRACTION = 0.2  # IK aims within this fraction of a cell of its target (then it must be in the cell)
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

    def cells_of(self, points: np.ndarray) -> np.ndarray:
        """Cell indices (k, 3) of points (k, 3)."""
        return np.array([self.cell_of(p) for p in points], dtype=np.int64).reshape(-1, 3)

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
    jacp = np.zeros((3, sim.model.nv))
    mujoco.mj_comPos(sim.model, sim.data)
    mujoco.mj_jacSite(sim.model, sim.data, jacp, None, sim.ee_site)
    return jacp[:, sim.model.jnt_dofadr[[sim.model.joint(j).id for j in sim.spec.joints]]]


class _Counts:
    """What the explorer did, for explore.json: attempts, outcomes and the paper's two conditions."""

    def __init__(self):
        self.ik_attempts = 0
        self.ik_failures = 0  # DLS did not put the end-effector in the cell
        self.blocked = 0  # it did, in a configuration that collides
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
        self.counts = _Counts()
        self.tolerance = TOLERANCE_FRACTION * grid.resolution
        self.zones = [(sim.zone_center(bit), sim.zone_radius(bit)) for bit in range(len(sim.spec.object_names))]

    @property
    def full(self) -> bool:
        return len(self.vertices) >= self.budget

    def grow(self) -> bool:
        """Breadth-first over EF points until none is left (True: saturated) or the budget is spent (False)."""
        while self.queue:
            v = self.queue.popleft()
            for cell in self.grid.neighbours(self.cell_of_vertex[v]):
                if self.full:
                    return False
                if cell not in self.neighbour_cells[v]:  # a motion into that cell is known already
                    self._visit(v, cell)
        return True

    def _visit(self, v: int, cell: tuple[int, int, int]) -> None:
        """Seek ``cell`` from vertex v; keep what is found as an EF point, an edge, or nothing."""
        counts = self.counts
        counts.ik_attempts += 1
        qv = self.vertices[v]
        q = ik.solve_near(self.sim, qv, self._target(cell), self.tolerance, IK_MAX_STEP, IK_ITERATIONS)
        if self.grid.cell_of(self.sim.end_effector()) != cell:
            counts.ik_failures += 1
            return
        if self.sim.collides(q):
            counts.blocked += 1
            return
        # The cell is in the free EF-Space; condition 2 holds here when v reaches
        # it by a small (at most one RRT range) collision-free motion. A longer
        # one (near a singularity, where f is ill-conditioned) is still an edge.
        counts.condition2_tested += 1
        if not self._motion_free(qv, q):
            return
        if np.linalg.norm(q - qv) <= self.settings.range:
            counts.condition2_held += 1
        points = self.points.get(cell)
        if not points:
            self._add_point(v, q, cell)
            return
        self.ball[cell] = max(self.ball[cell], float(np.linalg.norm(q - self.vertices[points[0]])))
        counts.condition1_tested += 1
        for u in sorted(points, key=lambda u: float(np.linalg.norm(self.vertices[u] - q))):
            if self._motion_free(self.vertices[u], q):  # u < the id q would get: the canonical direction
                counts.condition1_held += 1
                self._join(v, u)
                return
        if len(points) >= MAX_POINTS_PER_CELL:
            counts.split_cap_hits += 1
            return
        counts.homotopy_splits += 1  # reached, but not joined to the cell's EF points: another EF point
        self._add_point(v, q, cell)

    def _target(self, cell) -> np.ndarray:
        """Where IK aims in ``cell``: its centre, or the point of it nearest a zone that overlaps it.

        Aiming at the zone side of a cell makes a zone smaller than the grid's
        spacing hard to miss; on a fixed axis the target keeps the current
        coordinate, which no joint can change.
        """
        low, high = self.grid.box(cell)
        target = (low + high) / 2
        inner_low, inner_high = low + self.tolerance, high - self.tolerance
        for center, radius in self.zones:
            nearest = np.clip(center, low, high)
            if np.linalg.norm(nearest - center) < radius:
                target = np.clip(center, inner_low, inner_high)
                break
        for axis in range(3):
            if axis not in self.grid.free_axes:
                target[axis] = self.grid.origin[axis] + self.grid.resolution / 2  # home's coordinate
        return target

    def _motion_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the inner sample points of a -> b collide with nothing (the ends are checked already).

        Callers pass the lower vertex id first: decode and replay walk an edge
        at ``interpolate`` of its lower id to its higher, so these are the
        points they see.
        """
        for point in interpolate(a, b, self.settings.step)[1:-1]:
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
        if (a, b) in self.adjacent or np.linalg.norm(self.vertices[a] - self.vertices[b]) > self.settings.range:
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


def explore_mode_ef(sim: Simulator, home: np.ndarray, settings) -> ModeGraph:
    """Grow the EF-Space graph of the mode ``sim`` is in, then label, certify and close it like the RRT's."""
    started = time.perf_counter()
    home = np.asarray(home, dtype=np.float64)
    grid = make_grid(sim, home, settings.resolution, settings.seed)
    graph = _EFGraph(sim, home, grid, settings)
    saturated = graph.grow()
    grow_seconds = time.perf_counter() - started
    vertices = np.array(graph.vertices, dtype=np.float64).reshape(-1, len(home))
    edges = np.array(graph.edges, dtype=np.int64).reshape(-1, 2)
    return finish_mode_graph(sim, vertices, edges, tree_states=len(vertices), saturated=saturated,
                             settings=settings, seconds={"grow": grow_seconds}, stats=graph.stats(grow_seconds))
