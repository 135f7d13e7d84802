"""Configurations that put the end-effector in a zone: damped least squares on MuJoCo's site Jacobian.

Used to give OMPL a goal inside a zone that uniform growth has not reached yet
(``explore``'s zone probes): each try starts from a uniformly random
configuration and follows ``dq = J^T (J J^T + lambda^2 I)^-1 (target - ee)``;
what lands in the zone collision-free is a candidate goal.
"""

from __future__ import annotations

import mujoco
import numpy as np

from cpmp_cli.scene import Simulator

DAMPING = 0.05
ITERATIONS = 60


def _site_jacobian(sim: Simulator) -> np.ndarray:
    """d(end-effector position)/d(robot joints), shape (3, joints), at the configuration last set."""
    jacp = np.zeros((3, sim.model.nv))
    mujoco.mj_comPos(sim.model, sim.data)  # mj_jacSite reads the joint frames mj_comPos computes
    mujoco.mj_jacSite(sim.model, sim.data, jacp, None, sim.ee_site)
    dof = sim.model.jnt_dofadr[[sim.model.joint(j).id for j in sim.spec.joints]]
    return jacp[:, dof]


def solve(sim: Simulator, q: np.ndarray, target: np.ndarray, tolerance: float) -> np.ndarray:
    """Move ``q`` so the end-effector approaches ``target``; joints stay within their ranges."""
    q = q.copy()
    for _ in range(ITERATIONS):
        sim.set_configuration(q)
        error = target - sim.data.site_xpos[sim.ee_site]
        if error @ error <= tolerance * tolerance:
            break
        jac = _site_jacobian(sim)
        step = jac.T @ np.linalg.solve(jac @ jac.T + DAMPING**2 * np.eye(3), error)
        q = np.clip(q + step, sim.lower, sim.upper)
    return q


def zone_goals(sim: Simulator, bit: int, rng: np.random.Generator, tries: int, wanted: int | None = None) -> list[np.ndarray]:
    """Collision-free configurations with the end-effector in zone ``bit`` (mode as set), from ``tries`` starts.

    Stops early once ``wanted`` are found.
    """
    target = sim.zone_center(bit)
    tolerance = 0.5 * sim.zone_radius(bit)
    found = []
    for _ in range(tries):
        q = solve(sim, rng.uniform(sim.lower, sim.upper), target, tolerance)
        if not sim.collides(q) and sim.label_mask() & (1 << bit):
            found.append(q)
            if wanted is not None and len(found) >= wanted:
                break
    return found
