"""The exploration graph (``tree.npz``): vertices, edges and labels, as numpy arrays.

Vertex 0 is the home configuration. Labels are bitmasks over the scene's
objects (bit i set: the end-effector is in object i's zone). Every edge is
certified by explore: its sample points (``motion.interpolate_edge``) are
collision-free and carry the first vertex's labels, but for the last point.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpmp_cli import artifacts
from cpmp_cli.errors import InputError

EDGE_TREE = 0  # an edge of OMPL's RRT
EDGE_SPLIT = 1  # a piece of an RRT edge cut at its sample points
EDGE_CLOSURE = 2  # a motion that joins two pieces of one label

ARRAYS = ("vertices", "edges", "edge_kind", "labels", "growth")


@dataclass(frozen=True)
class Tree:
    vertices: np.ndarray  # (n, joints) float64
    edges: np.ndarray  # (m, 2) int64, vertex ids
    edge_kind: np.ndarray  # (m,) uint8, EDGE_*
    labels: np.ndarray  # (n,) int64 bitmask over objects
    growth: np.ndarray  # (n,) int64: how many tree states existed when the vertex appeared
    joints: tuple[str, ...]
    objects: tuple[str, ...]
    step: float
    scene: str


def label_names(mask: int, objects: tuple[str, ...]) -> list[str]:
    """The labels a bitmask stands for, e.g. ``['touching(key1)']``, sorted."""
    return sorted(f"touching({name})" for bit, name in enumerate(objects) if mask & (1 << bit))


def touched_objects(mask: int, objects: tuple[str, ...]) -> list[str]:
    return sorted(name for bit, name in enumerate(objects) if mask & (1 << bit))


def write_tree(path: Path, tree: Tree, header: dict, settings: dict) -> None:
    meta = {
        **header,
        "joints": list(tree.joints),
        "objects": list(tree.objects),
        "step": tree.step,
        "scene": tree.scene,
        "settings": settings,
    }
    arrays = {name: getattr(tree, name) for name in ARRAYS}
    artifacts.write_npz(path, arrays, meta)


def read_tree(path: Path) -> tuple[Tree, dict]:
    arrays, meta = artifacts.read_npz(path, "tree", ARRAYS)
    n = len(arrays["vertices"])
    edges = arrays["edges"]
    if edges.ndim != 2 or edges.shape[1:] != (2,) or (len(edges) and (edges.min() < 0 or edges.max() >= n)):
        raise InputError(path, f"'edges' must be (m, 2) vertex ids below {n}")
    if arrays["labels"].shape != (n,) or arrays["growth"].shape != (n,) or arrays["edge_kind"].shape != (len(edges),):
        raise InputError(path, "array shapes disagree: labels and growth need one entry per vertex")
    tree = Tree(
        vertices=arrays["vertices"],
        edges=edges,
        edge_kind=arrays["edge_kind"],
        labels=arrays["labels"],
        growth=arrays["growth"],
        joints=tuple(meta["joints"]),
        objects=tuple(meta["objects"]),
        step=float(meta["step"]),
        scene=str(meta["scene"]),
    )
    return tree, meta
