"""Stage 1, explore: OMPL graphs of the robot's C-space, one per mode, in the MuJoCo scene.

A *mode* holds every articulated object (door, drawer) at one of its states.
Explore starts in the scene's initial mode and moves breadth-first to every
mode the robot can reach by operating an object from its zone, growing one
graph per mode (``mode_graph.explore_mode``: OMPL's RRT, labels, certification,
closure). Then each way of operating an object becomes a *switch* edge: the
robot holds a configuration in the object's zone while the object sweeps from
one state to the other; the sweep must be collision-free, and the
configuration is connected into the new mode's graph by an OMPL RRTConnect
query that keeps its labels.

Each mode's exploration and each zone search is a task seeded from the run's
seed and the task's own key (``task_seed``; ``rrt.reseed``), so a task's
graph does not depend on which process ran it or what ran before:
``--workers N`` explores modes side by side (``processes.TaskPool``) and
writes the same bytes as one worker. The work runs in a fresh child process
(``processes.run_in_fresh_process``), so OMPL or MuJoCo crashing is an error
line, not a dead command.
"""

from __future__ import annotations

import hashlib
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from cpmp_cli import artifacts, processes
from cpmp_cli.errors import InputError
from cpmp_cli.graph import EDGE_CLOSURE, EDGE_GRAFT, EDGE_SPLIT, EDGE_SWITCH, EDGE_TREE, Tree, write_tree
from cpmp_cli.motion import interpolate

# The saturation rule: a mode's tree stops growing once no new label has
# appeared for a window of states (by default a quarter of the budget); the
# exploration is saturated when every mode's tree stopped that way and no
# reachable mode was left unexplored.
SATURATION_WINDOW_FRACTION = 0.25
# Adaptive growth seeks every zone with IK goals first and only then counts the
# window, so a shorter one suffices: the zones were sought, not waited for.
ADAPTIVE_WINDOW_FRACTION = 0.1
SAMPLINGS = ("uniform", "adaptive")
SPACES = ("c", "ef")


@dataclass(frozen=True)
class ExploreSettings:
    """What the user may set for one exploration."""

    budget: int = 20000  # tree states OMPL grows in each mode (the paper used 80000)
    seed: int = 1
    range: float = 0.3  # RRT's maximum extension, radians in joint space
    step: float = 0.02  # collision/label sampling step along motions, radians
    closure_neighbors: int = 8  # near vertices tried when joining pieces of a label
    connect_checks: int = 20000  # validity checks per RRTConnect query that joins pieces
    max_modes: int = 64  # modes explored at most
    window: int | None = None  # states without a new label that end a mode's growth (None: budget / 4)
    probe_tries: int = 200  # random starts of the IK search for goals in a zone a mode has not touched
    probe_goals: int = 3  # IK goals tried with OMPL per such zone
    sampling: str = "uniform"  # uniform: OMPL's RRT as it is; adaptive: RRT biased toward IK goals in untouched zones
    zone_bias: float = 0.2  # adaptive: the share of RRT's samples that are zone goals
    space: str = "c"  # c: grow in C-space (RRT); ef: grow over end-effector cells (paper section 5)
    resolution: float = 0.05  # ef: edge of a workspace cell, metres
    workers: int = 1  # processes that explore modes side by side (artifacts do not depend on it)
    progress: bool = False

    @property
    def uniform_window(self) -> int:
        """The uniform explorer's window (adaptive growth falls back to it for a zone it gave up)."""
        return self.window if self.window is not None else max(1, int(self.budget * SATURATION_WINDOW_FRACTION))

    @property
    def saturation_window(self) -> int:
        if self.window is not None:
            return self.window
        fraction = ADAPTIVE_WINDOW_FRACTION if self.sampling == "adaptive" else SATURATION_WINDOW_FRACTION
        return max(1, int(self.budget * fraction))

    def check(self) -> None:
        """Refuse settings the explorer cannot use, naming the option (NaN fails every comparison)."""
        import math

        from cpmp_cli.cores import WORKERS_PER_CORE, max_workers, usable_cores

        if self.budget < 2:
            raise InputError("--budget", f"must be at least 2 states, got {self.budget}")
        if not 0 < self.range < math.inf:  # first: --step is checked against it
            raise InputError("--range", f"must be a positive finite angle in radians, got {self.range}")
        if not 0 < self.step <= self.range:
            raise InputError("--step", f"must be in (0, range={self.range}], got {self.step}")
        if self.seed < 0:
            raise InputError("--seed", f"must be a non-negative integer, got {self.seed}")
        if self.max_modes < 1:
            raise InputError("--max-modes", f"must be at least 1, got {self.max_modes}")
        if self.window is not None and self.window < 1:
            raise InputError("--window", f"must be at least 1 state, got {self.window}")
        if self.sampling not in SAMPLINGS:
            raise InputError("--sampling", f"must be one of {', '.join(SAMPLINGS)}, got {self.sampling!r}")
        if not 0 < self.zone_bias < 1:
            raise InputError("--zone-bias", f"must be in (0, 1), got {self.zone_bias}")
        if self.space not in SPACES:
            raise InputError("--space", f"must be one of {', '.join(SPACES)}, got {self.space!r}")
        if not 0 < self.resolution < math.inf:
            raise InputError("--resolution", f"must be a positive finite length in metres, got {self.resolution}")
        if self.workers < 1:
            raise InputError("--workers", f"must be at least 1, got {self.workers}")
        if self.workers > max_workers():
            raise InputError("--workers", f"must be at most {max_workers()} ({WORKERS_PER_CORE} per core of the "
                             f"{usable_cores()} this process may use), got {self.workers}")


@dataclass(frozen=True)
class ExploreResult:
    tree_path: Path
    report_path: Path
    report: dict


def run_explore(scene_path: Path, out_dir: Path, settings: ExploreSettings) -> ExploreResult:
    """Explore a scene and write ``tree.npz`` and ``explore.json`` into ``out_dir``.

    The explorer's process writes the artifacts itself and hands back only the
    report: a million-state graph is never copied between processes.
    """
    settings.check()
    # The scene is read in the explorer's process only: this one stays small (no MuJoCo) while it waits.
    report = processes.run_in_fresh_process("the explorer", Path(scene_path), _explore_and_write,
                                            str(scene_path), settings, str(out_dir))
    return ExploreResult(Path(out_dir) / "tree.npz", Path(out_dir) / "explore.json", report)


def _explore_and_write(scene_yaml: str, settings: ExploreSettings, out_dir: str) -> dict:
    """The explorer's own process: grow the graph of every mode, write the artifacts, return the report."""
    from cpmp_cli.scene import load_scene

    spec = load_scene(Path(scene_yaml))
    started = time.perf_counter()
    grown = grow_graph(spec, settings)
    tree = Tree(
        vertices=grown.pop("vertices"),
        edges=grown.pop("edges"),
        edge_kind=grown.pop("edge_kind"),
        labels=grown.pop("labels"),
        modes=grown.pop("modes"),
        growth=grown.pop("growth"),
        joints=spec.joints,
        objects=spec.object_names,
        step=settings.step,
        scene=spec.name,
        articulated=tuple(o.name for o in spec.articulated),
        mode_states=tuple(tuple(m["objects"].values()) for m in grown["modes_explored"]),
        initial_mode=spec.initial_mode,
        verbs=tuple((o.name, state, verb) for o in spec.articulated for state, verb in o.verbs),
        state_names=tuple(o.state_names for o in spec.articulated),
    )
    inputs = spec.input_files
    write_tree(Path(out_dir) / "tree.npz", tree, artifacts.artifact_header("tree", inputs), _settings_record(settings))
    report = _report(spec, settings, tree, grown, time.perf_counter() - started)
    artifacts.write_json(Path(out_dir) / "explore.json", {**artifacts.artifact_header("explore", inputs), **report})
    return report


def _settings_record(settings: ExploreSettings) -> dict:
    record = asdict(settings)
    record.pop("progress")
    record.pop("workers")  # how many processes explored does not change what they found
    return record


def _report(spec: SceneSpec, settings: ExploreSettings, tree: Tree, grown: dict, seconds: float) -> dict:
    first = grown["first_touch"]
    touched = sorted(first)
    modes = grown["modes_explored"]
    saturated = all(m["saturated"] for m in modes) and not grown["modes_left"]
    keys = tree.keys
    return {
        "scene": spec.name,
        "settings": _settings_record(settings),
        "seed": settings.seed,
        "states": int(sum(m["states"] for m in modes)),
        "vertices": int(len(tree.vertices)),
        "edges": int(len(tree.edges)),
        "edges_by_kind": {
            name: int(np.sum(tree.edge_kind == kind))
            for name, kind in (("tree", EDGE_TREE), ("split", EDGE_SPLIT), ("closure", EDGE_CLOSURE),
                               ("switch", EDGE_SWITCH), ("graft", EDGE_GRAFT))
        },
        "label_changing_edges": int(np.sum(keys[tree.edges[:, 0]] != keys[tree.edges[:, 1]])),
        "touched": touched,
        "unreachable": sorted(set(spec.object_names) - set(touched)),
        "first_touch_state": {name: int(first[name]) for name in touched},
        "modes": modes,
        "modes_left": grown["modes_left"],
        "switches": grown["switches"],
        "saturated": bool(saturated),
        "stopped_by": "saturation" if saturated else "budget",
        "saturation_rule": (
            f"each mode's tree grows until no new label has appeared for {settings.saturation_window} "
            f"states (or {settings.budget} states are spent); saturated when every reachable mode's "
            "tree stopped that way"
        ),
        "grafts": grown["grafts"],
        "seconds": round(seconds, 3),
        "seconds_by_phase": {k: round(v, 3) for k, v in grown["seconds"].items()},
    }


# ---------------------------------------------------------------- processes and tasks


def _worker_context(scene_yaml: str) -> tuple:
    """What every exploration task works with in a worker: the scene and a simulator of it."""
    from cpmp_cli.scene import Simulator, load_scene

    spec = load_scene(Path(scene_yaml))
    return spec, Simulator(spec)


def task_seed(seed: int, *key) -> int:
    """The seed of one task (a mode's exploration, a zone search), from the run's seed and the task's key.

    Tasks seeded by their keys give the same graphs whichever worker runs them
    and in whatever order, which is what makes ``--workers`` safe.
    """
    digest = hashlib.sha256(repr((int(seed), *key)).encode()).digest()
    return int.from_bytes(digest[:4], "big") % (2**31 - 2) + 1


def _explore_mode_task(context: tuple, mode: tuple[str, ...], settings: ExploreSettings):
    """One mode's graph (``mode_graph.explore_mode``), or None when the home configuration collides there."""
    from cpmp_cli import rrt
    from cpmp_cli.mode_graph import explore_mode

    spec, sim = context
    home = np.array(spec.home)
    sim.set_mode(mode)
    if sim.collides(home):
        return None  # the home configuration is blocked in this mode: its graph cannot start
    seed = task_seed(settings.seed, "mode", mode)
    rrt.reseed(seed)
    return explore_mode(sim, home, replace(settings, seed=seed))


def grow_graph(spec: SceneSpec, settings: ExploreSettings) -> dict:
    """Explore every reachable mode breadth-first, then connect the switches.

    After the modes known so far are explored, a zone touched in one mode but
    not in another is sought there too (``_graft_missing_zones``): a path to it
    can open the way to further modes, so the two alternate until neither finds
    anything new. Modes and zone searches are tasks of a ``TaskPool``.
    """
    from cpmp_cli import rrt
    from cpmp_cli.rrt import LabelConnector
    from cpmp_cli.scene import Simulator

    sim = Simulator(spec)
    graphs, queue, seconds, grafts, tried = {}, [spec.initial_mode], {}, [], {}
    task_settings = replace(settings, progress=settings.progress and settings.workers == 1)
    with processes.TaskPool(settings.workers, _worker_context, (str(spec.yaml_path),), (spec, sim),
                            "the explorer", spec.yaml_path) as pool:
        tasks = _ModeTasks(pool, spec, task_settings)
        for round_ in range(settings.max_modes + 1):
            _explore_queued(spec, settings, graphs, queue, seconds, tasks)
            started = time.perf_counter()
            grafts += _graft_missing_zones(pool, sim, spec, graphs, task_settings, tried, round_)
            seconds["graft"] = seconds.get("graft", 0.0) + time.perf_counter() - started
            for mode in graphs:
                queue += [m for m in _operable_modes(spec, mode, graphs[mode]) if m not in graphs and m not in queue]
            if not queue or len(graphs) >= settings.max_modes:
                break
    started = time.perf_counter()
    rrt.reseed(task_seed(settings.seed, "switches"))
    connector = LabelConnector(sim, settings.step, settings.connect_checks)
    assembled = _assemble(sim, spec, graphs, settings, connector)
    seconds["switch"] = time.perf_counter() - started
    assembled["modes_left"] = [_mode_record(spec, m) for m in queue]
    assembled["seconds"] = seconds
    assembled["grafts"] = grafts
    return assembled


class _ModeTasks:
    """Each mode's exploration as a pool task, asked for in breadth-first order.

    With more than one worker, workers left idle by the breadth-first queue
    explore modes one operation away from the known ones ahead of time
    (speculatively): a mode's graph depends only on the mode and the seed, so
    a graph made early is the one the queue would have made, and one never
    reached is dropped.
    """

    def __init__(self, pool: processes.TaskPool, spec: SceneSpec, settings: ExploreSettings):
        self.pool, self.spec, self.settings = pool, spec, settings
        self.ids: dict[tuple, int] = {}

    def request(self, mode: tuple[str, ...]) -> None:
        if mode not in self.ids and len(self.ids) < self.settings.max_modes * 2:
            self.ids[mode] = self.pool.submit(_explore_mode_task, mode, self.settings)

    def keep_workers_busy(self, known: list[tuple[str, ...]]) -> None:
        for mode in known:
            self.request(mode)
        if self.pool.workers < 2:
            return
        for mode in list(self.ids):
            for neighbour in _neighbour_modes(self.spec, mode):
                if self.pool.outstanding() > self.pool.workers:  # one more than the workers: none waits for the BFS
                    return
                self.request(neighbour)

    def graph(self, mode: tuple[str, ...]):
        self.request(mode)
        return self.pool.result(self.ids[mode])


def _neighbour_modes(spec: SceneSpec, mode: tuple[str, ...], objects=None) -> list[tuple[str, ...]]:
    """Modes that differ from ``mode`` in one articulated object's state (of ``objects``' indices, if given)."""
    return [mode[:k] + (state,) + mode[k + 1 :] for k, obj in enumerate(spec.articulated)
            if objects is None or k in objects for state in obj.state_names if state != mode[k]]


def _explore_queued(spec: SceneSpec, settings: ExploreSettings, graphs: dict, queue: list, seconds: dict,
                    tasks: _ModeTasks) -> None:
    """Breadth-first over modes: take each queued mode's graph, queue the modes it can operate into."""
    while queue and len(graphs) < settings.max_modes:
        tasks.keep_workers_busy(queue)
        mode = queue.pop(0)
        if settings.progress and sys.stderr.isatty():
            from cpmp_cli import progress

            progress.mode_started(_mode_tag(spec, mode) or "initial", len(queue))
        graph = tasks.graph(mode)
        if graph is None:
            continue
        graphs[mode] = graph
        for phase, spent in graph.seconds.items():
            seconds[phase] = seconds.get(phase, 0.0) + spent
        queue += [m for m in _operable_modes(spec, mode, graph) if m not in graphs and m not in queue]


def _graft_missing_zones(pool, sim, spec: SceneSpec, graphs: dict, settings: ExploreSettings, tried: dict,
                         round_: int) -> list[dict]:
    """Seek in each mode the zones its graph has not touched, one pool task per mode.

    A (mode, zone) pair is sought once, and again only when a donor (below)
    has appeared since. Donors are taken from the graphs as they were before
    this round, so the tasks are independent of each other.
    """
    jobs = []
    for mode in list(graphs):
        sim.set_mode(mode)
        wanted = {}
        for bit in range(len(spec.object_names)):
            if np.any(graphs[mode].labels & (1 << bit)):
                continue
            donors = _valid_donors(sim, graphs, mode, bit)
            if (mode, bit) in tried and (tried[(mode, bit)] or not donors):
                continue  # sought before, with nothing new to start from
            tried[(mode, bit)] = bool(donors)
            wanted[bit] = donors
        if wanted:
            jobs.append((mode, pool.submit(_graft_task, mode, graphs[mode], wanted, settings, round_)))
    added = []
    for mode, job in jobs:
        graphs[mode], records = pool.result(job)
        added += records
    return added


def _graft_task(context: tuple, mode: tuple[str, ...], graph, wanted: dict, settings: ExploreSettings, round_: int):
    """Graft onto one mode's graph a path into each zone of ``wanted`` ({bit: donors}) that OMPL finds.

    Goals are configurations that touched the zone in another mode and are
    valid in this one (a door elsewhere changed state), then, failing those,
    configurations found by damped least squares on MuJoCo's Jacobian
    (``ik.zone_goals``). Each goal is tried with an RRTConnect query from the
    nearest vertex of the mode's graph; the first path found is grafted on.
    """
    from cpmp_cli import ik, rrt
    from cpmp_cli.mode_graph import graft
    from cpmp_cli.rrt import LabelConnector

    spec, sim = context
    sim.set_mode(mode)
    seed = task_seed(settings.seed, "graft", mode, round_)
    rrt.reseed(seed)
    rng = np.random.default_rng(seed)
    connector = LabelConnector(sim, settings.step, settings.connect_checks)
    records = []
    for bit, donors in sorted(wanted.items()):
        goals = donors[:1] + ik.zone_goals(sim, bit, rng, settings.probe_tries, wanted=settings.probe_goals)
        for goal, source in zip(goals, ["donor"] * len(donors[:1]) + ["ik"] * len(goals)):
            start = int(np.argmin(np.linalg.norm(graph.vertices - goal, axis=1)))
            waypoints = connector.connect(graph.vertices[start], goal, None)
            grown = graft(sim, graph, start, waypoints, settings.step) if waypoints is not None else None
            if grown is not None and np.any(grown.labels & (1 << bit)):
                records.append({"mode": _mode_tag(spec, mode) or "initial", "object": spec.object_names[bit],
                                "goal": source, "vertices": int(len(grown.vertices) - len(graph.vertices))})
                graph = grown
                break
    return graph, records


def _valid_donors(sim: Simulator, graphs: dict, mode, bit: int, tries: int = 5000) -> list[np.ndarray]:
    """Configurations touching zone ``bit`` in other modes' graphs that are collision-free here (at most one)."""
    for other, graph in graphs.items():
        if other == mode:
            continue
        for v in np.flatnonzero(graph.labels & (1 << bit))[:tries]:
            q = graph.vertices[v]
            if not sim.collides(q) and sim.label_mask() & (1 << bit):
                return [q]
    return []


def _mode_tag(spec: SceneSpec, mode: tuple[str, ...]) -> str:
    """``door1_open_door3_open``: the objects not in their initial state ('' for the initial mode)."""
    return "_".join(f"{o.name}_{s}" for o, s in zip(spec.articulated, mode) if s != o.initial)


def _mode_record(spec: SceneSpec, mode: tuple[str, ...]) -> dict:
    return {"name": _mode_tag(spec, mode) or "initial", "objects": dict(zip((o.name for o in spec.articulated), mode))}


def _operable_modes(spec: SceneSpec, mode: tuple[str, ...], graph) -> list[tuple[str, ...]]:
    """Modes one operation away: an articulated object whose zone the graph touches, set to another state."""
    touched = {k for k, obj in enumerate(spec.articulated)
               if np.any(graph.labels & (1 << spec.object_names.index(obj.name)))}
    return _neighbour_modes(spec, mode, touched)


def sweep_values(start: float, end: float, step: float) -> np.ndarray:
    """Joint values an articulated object passes through when it changes state (both ends)."""
    return interpolate(np.array([start]), np.array([end]), step)[:, 0]


def _sweep_is_clear(sim: Simulator, spec: SceneSpec, q: np.ndarray, mode, k: int, state: str, step: float) -> bool:
    """True when the robot at ``q`` collides with nothing while object k swings to ``state``."""
    obj = spec.articulated[k]
    sim.set_mode(mode)
    sim.set_configuration(q)
    for value in sweep_values(obj.value(mode[k]), obj.value(state), step):
        sim.set_object_value(obj.name, value)
        if sim.collides(q):
            return False
    return True


def _assemble(sim: Simulator, spec: SceneSpec, graphs: dict, settings: ExploreSettings, connector) -> dict:
    """One graph over all modes: the mode graphs side by side, joined by switch edges."""
    order = list(graphs)
    offsets = np.cumsum([0] + [len(graphs[m].vertices) for m in order])
    parts = {
        "vertices": [graphs[m].vertices for m in order],
        "edges": [graphs[m].edges + offsets[i] for i, m in enumerate(order)],
        "edge_kind": [graphs[m].edge_kind for m in order],
        "labels": [graphs[m].labels for m in order],
        "modes": [np.full(len(graphs[m].vertices), i, dtype=np.int64) for i, m in enumerate(order)],
        "growth": [graphs[m].growth for m in order],
    }
    next_id = int(offsets[-1])
    switches = []
    for i, mode in enumerate(order):
        for k, obj in enumerate(spec.articulated):
            for state in obj.state_names:
                target = mode[:k] + (state,) + mode[k + 1 :]
                if state == mode[k] or target not in graphs:
                    continue
                # One switch per (mode, object, state): the first piece of the zone from
                # which the sweep is clear and the new mode's graph can be joined.
                for q_local in _switch_candidates(spec, graphs[mode], obj.name):
                    q = graphs[mode].vertices[q_local]
                    if not _sweep_is_clear(sim, spec, q, mode, k, state, settings.step):
                        continue
                    joined = _join_into_mode(sim, connector, graphs[target], q, settings.step)
                    if joined is None:
                        continue
                    waypoints, target_local = joined
                    j = order.index(target)
                    ids = list(range(next_id, next_id + len(waypoints))) + [int(offsets[j] + target_local)]
                    next_id += len(waypoints)
                    _append_join(parts, waypoints, ids, j, sim, graphs[target].tree_states)
                    parts["edges"].append(np.array([[int(offsets[i] + q_local), ids[0]]], dtype=np.int64))
                    parts["edge_kind"].append(np.array([EDGE_SWITCH], dtype=np.uint8))
                    switches.append({"object": obj.name, "from": _mode_record(spec, mode)["name"],
                                     "to": _mode_record(spec, target)["name"], "vertex": int(offsets[i] + q_local)})
                    break
    merged = {name: np.concatenate(chunks) for name, chunks in parts.items()}
    merged["edges"] = merged["edges"].astype(np.int64)
    merged["tree_states"] = int(sum(g.tree_states for g in graphs.values()))
    merged["first_touch"] = _first_touch_over_modes(graphs)
    merged["modes_explored"] = [_mode_summary(spec, m, graphs[m], settings) for m in order]
    merged["switches"] = switches
    return merged


def _switch_candidates(spec: SceneSpec, graph, obj_name: str) -> list[int]:
    """One configuration per piece of each label that touches the object's zone: its first vertex."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    bit = spec.object_names.index(obj_name)
    touching = np.flatnonzero(graph.labels & (1 << bit))
    if not len(touching):
        return []
    n = len(graph.vertices)
    e = graph.edges
    same = graph.labels[e[:, 0]] == graph.labels[e[:, 1]]
    matrix = coo_matrix((np.ones(int(same.sum())), (e[same, 0], e[same, 1])), shape=(n, n))
    _, piece = connected_components(matrix, directed=False)
    first = {}
    for v in touching:  # ascending: the first vertex of each piece
        first.setdefault(int(piece[v]), int(v))
    return sorted(first.values())


def _join_into_mode(sim, connector, graph, q: np.ndarray, step: float):
    """A label-keeping path from ``q`` into another mode's graph, or None.

    ``sim`` must be in that mode. Returns the new waypoints (q first, the graph's
    vertex excluded) and the local id of the graph vertex it reaches.
    """
    if sim.collides(q):
        return None
    label = sim.label_mask()
    same = np.flatnonzero(graph.labels == label)
    if not len(same):
        return None
    nearest = int(same[np.argmin(np.linalg.norm(graph.vertices[same] - q, axis=1))])
    waypoints = connector.connect(q, graph.vertices[nearest], label)
    if waypoints is None:
        return None
    return waypoints[:-1], nearest


def _append_join(parts: dict, waypoints: np.ndarray, ids: list[int], mode_index: int, sim, growth: int) -> None:
    """Add the joining waypoints as vertices of their mode, and the chain of edges through them."""
    parts["vertices"].append(waypoints)
    parts["labels"].append(sim.label_masks(waypoints))
    parts["modes"].append(np.full(len(waypoints), mode_index, dtype=np.int64))
    parts["growth"].append(np.full(len(waypoints), growth, dtype=np.int64))
    chain = np.array([(min(a, b), max(a, b)) for a, b in zip(ids, ids[1:])], dtype=np.int64).reshape(-1, 2)
    parts["edges"].append(chain)
    parts["edge_kind"].append(np.full(len(chain), EDGE_CLOSURE, dtype=np.uint8))


def _first_touch_over_modes(graphs: dict) -> dict[str, int]:
    """Per object, the fewest tree states after which some mode's graph first touched it."""
    first: dict[str, int] = {}
    for graph in graphs.values():
        for name, at in graph.first_touch.items():
            first[name] = min(first.get(name, at), at)
    return first


def _mode_summary(spec: SceneSpec, mode, graph, settings: ExploreSettings) -> dict:
    """Fig. 6's reachable set: the objects touched by the mode's graph around home."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = len(graph.vertices)
    matrix = coo_matrix((np.ones(len(graph.edges)), (graph.edges[:, 0], graph.edges[:, 1])), shape=(n, n))
    around_home = breadth_first_order(matrix, 0, directed=False, return_predecessors=False)
    reached = np.bitwise_or.reduce(graph.labels[around_home]) if len(around_home) else 0
    return {
        **_mode_record(spec, mode),
        "states": int(graph.tree_states),
        "reachable": [o for bit, o in enumerate(spec.object_names) if reached & (1 << bit)],
        "first_touch_state": dict(sorted(graph.first_touch.items())),
        "saturated": bool(graph.saturated),
        "stopped_by": "saturation" if graph.saturated else "budget",
        "explorer": graph.stats,
    }
