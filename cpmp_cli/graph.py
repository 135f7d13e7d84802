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
EDGE_SWITCH = 3  # the robot holds still while an articulated object changes state (a mode switch)
EDGE_GRAFT = 4  # a path OMPL planned to a zone that another mode's graph touched

ARRAYS = ("vertices", "edges", "edge_kind", "labels", "modes", "growth")


@dataclass(frozen=True)
class Tree:
    vertices: np.ndarray  # (n, joints) float64
    edges: np.ndarray  # (m, 2) int64, vertex ids
    edge_kind: np.ndarray  # (m,) uint8, EDGE_*
    labels: np.ndarray  # (n,) int64 bitmask over objects
    modes: np.ndarray  # (n,) int64 index into ``mode_states``
    growth: np.ndarray  # (n,) int64: how many tree states its mode's tree had when the vertex appeared
    joints: tuple[str, ...]
    objects: tuple[str, ...]
    step: float
    scene: str
    articulated: tuple[str, ...] = ()  # the objects whose states make a mode, sorted
    mode_states: tuple[tuple[str, ...], ...] = ((),)  # per mode, the state of each articulated object
    initial_mode: tuple[str, ...] = ()
    verbs: tuple[tuple[str, str, str], ...] = ()  # (object, state, verb): "open_door1" sets door1 open
    state_names: tuple[tuple[str, ...], ...] = ()  # per articulated object, its declared states

    def verb(self, obj: str, state: str) -> str:
        """The word naming the operation that puts ``obj`` in ``state`` (the state's name by default)."""
        return next((v for o, s, v in self.verbs if (o, s) == (obj, state)), state)

    @property
    def keys(self) -> np.ndarray:
        """(n,) one integer per (mode, labels) pair: what regions are made of."""
        return self.modes * (1 << len(self.objects)) + self.labels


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
        "articulated": list(tree.articulated),
        "mode_states": [list(m) for m in tree.mode_states],
        "initial_mode": list(tree.initial_mode),
        "verbs": [list(v) for v in tree.verbs],
        "state_names": [list(v) for v in tree.state_names],
    }
    arrays = {name: getattr(tree, name) for name in ARRAYS}
    artifacts.write_npz(path, arrays, meta)


def read_tree(path: Path) -> tuple[Tree, dict]:
    arrays, meta = artifacts.read_npz(path, "tree", ARRAYS)
    n = len(arrays["vertices"])
    edges = arrays["edges"]
    if arrays["vertices"].ndim != 2 or not np.issubdtype(arrays["vertices"].dtype, np.floating):
        raise InputError(path, "'vertices' must be an (n, joints) array of floats")
    if edges.ndim != 2 or edges.shape[1:] != (2,) or (len(edges) and (edges.min() < 0 or edges.max() >= n)):
        raise InputError(path, f"'edges' must be (m, 2) vertex ids below {n}")
    if any(arrays[a].shape != (n,) for a in ("labels", "modes", "growth")) or arrays["edge_kind"].shape != (len(edges),):
        raise InputError(path, "array shapes disagree: labels, modes and growth need one entry per vertex")
    try:
        tree = Tree(
            vertices=arrays["vertices"],
            edges=edges,
            edge_kind=arrays["edge_kind"],
            labels=arrays["labels"],
            modes=arrays["modes"],
            growth=arrays["growth"],
            joints=tuple(str(j) for j in meta["joints"]),
            objects=tuple(str(o) for o in meta["objects"]),
            step=float(meta["step"]),
            scene=str(meta["scene"]),
            articulated=tuple(meta["articulated"]),
            mode_states=tuple(tuple(m) for m in meta["mode_states"]),
            initial_mode=tuple(meta["initial_mode"]),
            verbs=tuple(tuple(v) for v in meta["verbs"]),
            state_names=tuple(tuple(v) for v in meta["state_names"]),
        )
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise InputError(path, f"its 'meta' member is malformed ({type(exc).__name__}: {exc}); explore it again") from None
    if len(tree.joints) != tree.vertices.shape[1]:
        raise InputError(path, f"{len(tree.joints)} joints in 'meta' but vertices have {tree.vertices.shape[1]} columns")
    if n and (tree.modes.min() < 0 or tree.modes.max() >= len(tree.mode_states)):
        raise InputError(path, f"'modes' must be mode ids below {len(tree.mode_states)}")
    if any(len(m) != len(tree.articulated) for m in tree.mode_states):
        raise InputError(path, "'meta.mode_states' must give one state per articulated object")
    return tree, meta
