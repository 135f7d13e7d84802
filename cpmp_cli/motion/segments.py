"""Straight-line motions in joint space, sampled the same way everywhere.

Exploration certifies every graph edge at these sample points (no collision,
labels constant but for the last point), and replay re-checks exactly these
points, so the two agree by construction. The formula is OMPL's own
``RealVectorStateSpace::interpolate`` (``a + (b - a) * t`` with ``t = k / n``),
so the points are the ones OMPL's motion validator checked.
"""

from __future__ import annotations

import math

import numpy as np

# An edge no longer than one step is a single segment: without the slack a
# length that equals the step up to rounding would be split in two.
_SLACK = 1e-9


def segment_count(a: np.ndarray, b: np.ndarray, step: float) -> int:
    """How many segments of length at most ``step`` the motion a -> b is cut into."""
    distance = float(np.linalg.norm(b - a))
    return max(1, math.ceil(distance / step - _SLACK))


def interpolate(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    """Sample points of the motion a -> b, both ends included: shape ``(n + 1, len(a))``."""
    n = segment_count(a, b, step)
    t = np.arange(n + 1, dtype=np.float64) / n
    points = a[None, :] + (b - a)[None, :] * t[:, None]
    points[-1] = b  # exact end, as OMPL uses the target state itself
    return points


def interpolate_edge(q_from: np.ndarray, q_to: np.ndarray, from_id: int, to_id: int, step: float) -> np.ndarray:
    """Sample points of the graph edge between vertices ``from_id`` and ``to_id``, walked from the first.

    Points are always computed from the lower vertex id to the higher one and
    reversed when needed, so walking an edge either way visits the same points
    (bit for bit), the ones explore certified.
    """
    if from_id < to_id:
        return interpolate(q_from, q_to, step)
    return interpolate(q_to, q_from, step)[::-1]


def sweep_values(start: float, end: float, step: float) -> np.ndarray:
    """Joint values an articulated object passes through when it changes state (both ends)."""
    return interpolate(np.array([start]), np.array([end]), step)[:, 0]
