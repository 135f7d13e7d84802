"""Configurations that put the end-effector in a zone: damped least squares on MuJoCo's site Jacobian.

Used to give OMPL a goal inside a zone that uniform growth has not reached yet
(``explore``'s zone probes, and the audit's search for a pose in a zone no
graph touched): each try starts from a uniformly random configuration and
follows ``dq = J^T (J J^T + lambda^2 I)^-1 (target - ee)``; what lands in the
zone collision-free is a candidate goal. ``self_motion`` moves the arm between
two postures with the end-effector kept in a zone (mode switches; ``--no-self-motion`` skips them).
"""

from __future__ import annotations

import numpy as np

from cpmp_cli.motion.scene import Simulator

DAMPING = 0.05
ITERATIONS = 60
TARGET_TOLERANCE = 0.2  # of the zone's radius: close enough to the target point inside the zone
_DAMPED_IDENTITY = DAMPING**2 * np.eye(3)  # made once: ~3 us a step when made in the loop


def solve(sim: Simulator, q: np.ndarray, target: np.ndarray, tolerance: float) -> np.ndarray:
    """Move ``q`` so the end-effector approaches ``target``; joints stay within their ranges."""
    q = q.copy()
    for _ in range(ITERATIONS):
        sim.set_configuration(q)
        error = target - sim.data.site_xpos[sim.ee_site]
        if error @ error <= tolerance * tolerance:
            break
        jac = sim.end_effector_jacobian()
        step = jac.T @ np.linalg.solve(jac @ jac.T + _DAMPED_IDENTITY, error)
        # np.clip's equivalent, at half its per-call cost (the zone search runs this inside RRT's growth)
        q = np.minimum(np.maximum(q + step, sim.lower), sim.upper)
    return q


def zone_goal(sim: Simulator, bit: int, rng: np.random.Generator, tries: int) -> tuple[np.ndarray | None, int]:
    """One collision-free configuration with the end-effector in zone ``bit`` (mode as set), and the tries it took.

    None (after ``tries`` tries) when no start led into the zone.
    """
    center, radius = sim.zone_center(bit), sim.zone_radius(bit)
    for used in range(1, tries + 1):
        # A random point of the zone, not its centre: where the centre lies inside a
        # button's geometry, only the zone's free side gives collision-free goals.
        offset = rng.normal(size=3)
        offset *= radius * rng.random() ** (1 / 3) / np.linalg.norm(offset)
        q = solve(sim, rng.uniform(sim.lower, sim.upper), center + offset, TARGET_TOLERANCE * radius)
        if not sim.collides(q) and sim.label_mask() & (1 << bit):
            return q, used
    return None, tries


def zone_goals(sim: Simulator, bit: int, rng: np.random.Generator, tries: int, wanted: int | None = None) -> list[np.ndarray]:
    """Collision-free configurations with the end-effector in zone ``bit`` (mode as set), from ``tries`` starts.

    Stops early once ``wanted`` are found.
    """
    found = []
    while tries > 0 and (wanted is None or len(found) < wanted):
        q, used = zone_goal(sim, bit, rng, tries)
        tries -= used
        if q is not None:
            found.append(q)
    return found


SELF_MOTION_STEPS = 2000  # joint steps of at most ``step`` radians: 40 rad of travel at the default step
SELF_MOTION_STALL = 100  # steps without getting closer to the goal: the goal is not on this self-motion


def self_motion(sim: Simulator, start: np.ndarray, goal: np.ndarray, label: int, step: float) -> np.ndarray | None:
    """Waypoints from ``start`` to ``goal`` that keep the end-effector's labels ``label`` (mode as set), or None.

    For switches whose two modes reach a handle in different posture families:
    a label-keeping RRTConnect query must find the narrow set of postures with
    the end-effector in a small zone; here the arm moves there directly. Each
    step moves the joints toward ``goal`` in the null space of the
    end-effector's Jacobian (damped, as ``solve``), plus the joint motion that
    keeps the end-effector on the straight line from ``start``'s tip to
    ``goal``'s (inside a zone when both tips are: zones are convex). Steps are
    at most ``step`` radians; every waypoint must be collision-free and carry
    ``label``, and the caller certifies the chain's sample points again
    (``mode_graph.attach``). None when a waypoint fails, the arm stalls (a
    joint limit, or ``goal`` on another self-motion manifold), or after
    ``SELF_MOTION_STEPS`` steps.
    """
    q, goal = np.array(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    sim.set_configuration(goal)
    tip_goal = sim.end_effector()
    sim.set_configuration(q)
    tip_start = sim.end_effector()
    total = float(np.linalg.norm(goal - q)) or 1.0
    waypoints, best, since_best = [q.copy()], total, 0
    for _ in range(SELF_MOTION_STEPS):
        remaining = float(np.linalg.norm(goal - q))
        if remaining <= step:
            return np.array(waypoints + [goal.copy()])
        if remaining < best - 1e-9:
            best, since_best = remaining, 0
        else:
            since_best += 1
            if since_best > SELF_MOTION_STALL:
                return None
        sim.set_configuration(q)
        jac = sim.end_effector_jacobian()
        pseudo = jac.T @ np.linalg.inv(jac @ jac.T + DAMPING**2 * np.eye(3))
        along = tip_start + (1.0 - remaining / total) * (tip_goal - tip_start)
        dq = (np.eye(len(q)) - pseudo @ jac) @ (goal - q) + pseudo @ (along - sim.end_effector())
        norm = float(np.linalg.norm(dq))
        if norm < 1e-9:
            return None
        q = np.clip(q + dq * min(1.0, step / norm), sim.lower, sim.upper)
        if sim.collides(q) or sim.label_mask() != label:
            return None
        waypoints.append(q.copy())
    return None


class NearSolver:
    """Damped least squares in short steps, bound to one simulator (~50k calls a mode in EF-Space)."""

    def __init__(self, sim: Simulator):
        self.sim = sim

    def solve(self, q: np.ndarray, target: np.ndarray, tolerance: float, max_step: float,
              iterations: int) -> np.ndarray:
        """A configuration near ``q`` whose end-effector approaches ``target``.

        Unlike :func:`solve` (which starts anywhere and may jump), each step is at
        most ``max_step`` radians (its norm), so the result stays on the posture
        branch of ``q``: the EF-Space explorer reaches a neighbouring cell with a
        small joint motion, which is what the paper's neighbourhood condition asks.
        DLS gives the least-norm joint motion for a redundant arm. Stops within
        ``tolerance`` of the target, when a step stalls (the target is out of
        reach, the closest reachable point found), or after ``iterations`` steps.
        On return the simulator holds the returned configuration.
        """
        sim = self.sim
        data, site = sim.data, sim.ee_site
        lower, upper = sim.lower, sim.upper
        damping = DAMPING**2
        q = np.array(q, dtype=np.float64)
        sim.set_configuration(q)
        for _ in range(iterations):
            error = target - data.site_xpos[site]
            if error @ error <= tolerance * tolerance:
                break
            jac = sim.end_effector_jacobian()
            gram = jac @ jac.T
            gram[0, 0] += damping
            gram[1, 1] += damping
            gram[2, 2] += damping
            step = jac.T @ _solve3(gram, error)
            norm = float(np.sqrt(step @ step))
            if norm > max_step:
                step *= max_step / norm
            moved = np.minimum(np.maximum(q + step, lower), upper)
            if np.max(np.abs(moved - q)) < 1e-7:
                break  # no progress: a joint limit or the edge of the reachable workspace
            q = moved
            sim.set_configuration(q)
        return q


def _solve3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x = b`` for a symmetric positive definite 3 x 3 ``a`` (damped, so never singular), by cofactors.

    np.linalg.solve costs ~20 us a call at this size, mostly overhead; this ~3 us.
    """
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a.tolist()
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    b0, b1, b2 = b.tolist()
    return np.array([c00 * b0 + c01 * b1 + c02 * b2,
                     c01 * b0 + c11 * b1 + c12 * b2,
                     c02 * b0 + c12 * b1 + c22 * b2]) / det
