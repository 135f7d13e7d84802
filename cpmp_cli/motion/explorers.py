"""The explorers: what grows one mode's graph, looked up by ``--space``.

Each explorer grows a graph from home in the mode the simulator is in (OMPL
seeded already) and hands it to ``mode_graph.finish_mode_graph``, which labels,
certifies and closes it: whoever grew a graph, it obeys one contract. This
module imports neither OMPL nor MuJoCo, so the command line can list the
explorers at no cost; each explorer imports what it runs on.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Callable

import numpy as np

if TYPE_CHECKING:
    from cpmp_cli.motion.mode_graph import ModeGraph
    from cpmp_cli.motion.scene import Simulator


def explore_mode_c(sim: Simulator, home: np.ndarray, settings) -> ModeGraph:
    """C-space: OMPL's RRT (uniform or IK-guided goals) grown until saturated or out of budget."""
    from cpmp_cli.motion import rrt
    from cpmp_cli.motion.mode_graph import finish_mode_graph

    started = time.perf_counter()
    vertices, parents, saturated, stats = rrt.grow_tree(sim, home, settings, settings.saturation_window)
    seconds = {"grow": time.perf_counter() - started}
    edges = np.stack([parents[1:], np.arange(1, len(vertices))], axis=1)
    return finish_mode_graph(sim, vertices, edges, len(vertices), saturated, settings, seconds, stats)


def explore_mode_ef(sim: Simulator, home: np.ndarray, settings) -> ModeGraph:
    """EF-Space: a lattice over the end-effector's workspace, joined by IK (``ef_space``)."""
    from cpmp_cli.motion import ef_space

    return ef_space.explore_mode_ef(sim, home, settings)


# --space NAME -> explorer; ExploreSettings and the command line take their choices from the keys.
EXPLORERS: dict[str, Callable[[Simulator, np.ndarray, object], ModeGraph]] = {
    "c": explore_mode_c,
    "ef": explore_mode_ef,
}


def explore_mode(sim: Simulator, home: np.ndarray, settings) -> ModeGraph:
    """Grow, label, certify and close the graph of the mode ``sim`` is in, with ``settings.space``'s explorer."""
    return EXPLORERS[settings.space](sim, home, settings)
