"""Stage 1, explore: OMPL graphs of the robot's C-space, one per mode, in the MuJoCo scene.

A *mode* holds every articulated object (door, drawer) at one of its states
and every movable object at one of its placements or ``held``
(docs/movable.md). Explore starts in the scene's initial mode and moves
breadth-first to every mode the robot can reach by operating an object from
its zone (``_operations``: a door from its handle, a pick, a place), growing one
graph per mode (``explorers.explore_mode``: OMPL's RRT, labels, certification,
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

from cpmp_cli.artifacts import files
from cpmp_cli.motion import audit
from cpmp_cli import processes
from cpmp_cli.artifacts.graph import EDGE_CLOSURE, EDGE_GRAFT, EDGE_SPLIT, EDGE_SWITCH, EDGE_TREE, Tree, key_pieces, mode_name, write_tree
from cpmp_cli.motion.explorers import ExploreSettings  # beside the explorers: the command line reads them cheaply
from cpmp_cli.motion.segments import POSE_STEP, sweep_values


@dataclass(frozen=True)
class ExploreResult:
    tree_path: Path
    report_path: Path
    report: dict


def run_explore(scene_path: Path, out_dir: Path, settings: ExploreSettings) -> ExploreResult:
    """Explore a scene and write ``tree.npz`` and ``explore.json`` into ``out_dir``.

    The explorer's process writes the artifacts itself and hands back only the
    report: a million-state graph is never copied between processes. It only
    stages them; this process, the one the user started, commits them as one
    set (``files.OutputSet``), so a killed stage writes nothing.
    """
    from cpmp_cli.motion.scene import degree_range_warnings, load_scene

    settings.check()
    if settings.executor == "ray":
        from cpmp_cli.cluster import preflight

        preflight(settings.address)  # one line here, before a child is spawned: no Ray, or no cluster there
    # A bad scene fails here, in the process the user started, before a child is spawned (a spawn
    # costs a second or more: numpy, MuJoCo and OMPL imported afresh). The child reads the scene again:
    # a SceneSpec is cheap to rebuild, and the workers of --workers read it the same way.
    spec = load_scene(Path(scene_path))
    _check_home_clearance(spec, settings.clearance)
    for warning in degree_range_warnings(spec):
        print(f"cpmp explore: warning: {warning}", file=sys.stderr)
    if settings.time_limit is not None:
        settings = replace(settings, deadline=time.time() + settings.time_limit)
    with files.OutputSet(out_dir, "explore") as outputs:
        report = processes.run_in_fresh_process("the explorer", Path(scene_path), _explore_and_write,
                                                str(scene_path), settings, outputs)
    return ExploreResult(Path(out_dir) / "tree.npz", Path(out_dir) / "explore.json", report)


def _check_home_clearance(spec: SceneSpec, clearance: float) -> None:
    """Refuse a home closer than the clearance to an obstacle: every mode's graph grows from it (exit 3)."""
    from cpmp_cli.errors import InputError
    from cpmp_cli.motion.scene import Simulator

    if clearance <= 0:
        return  # load_scene checked the home at contact already
    close = Simulator(spec, clearance=clearance).contact_pairs(np.array(spec.home))
    if close:
        pairs = ", ".join(f"{a}-{b}" for a, b in close)
        raise InputError(spec.yaml_path, f"robot.home is closer than --clearance {clearance:g} m to an obstacle "
                         f"(geoms {pairs}); move the home or lower --clearance")


def _explore_and_write(scene_yaml: str, settings: ExploreSettings, outputs: files.OutputSet) -> dict:
    """The explorer's own process: grow the graph of every mode, write the artifacts, return the report."""
    from cpmp_cli.motion.scene import load_scene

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
        articulated=tuple(o.name for o in spec.mode_objects),
        mode_states=tuple(tuple(m["objects"].values()) for m in grown["modes_explored"]),
        initial_mode=spec.initial_mode,
        verbs=tuple((o.name, state, verb) for o in spec.mode_objects for state, verb in _verbs(o)),
        state_names=tuple(o.state_names for o in spec.mode_objects),
    )
    inputs = spec.input_files
    with outputs.staging():  # staged only: the stage's own process commits them
        write_tree(outputs.folder / "tree.npz", tree, files.artifact_header("tree", inputs), _settings_record(settings),
                   grown["audit"])
        report = _report(spec, settings, tree, grown, time.perf_counter() - started)
        files.write_json(outputs.folder / "explore.json", {**files.artifact_header("explore", inputs), **report})
    return report


def _verbs(obj) -> tuple[tuple[str, str], ...]:
    """(state, verb) of an object's operations: an articulated object's own; ``pick`` and ``place_<p>``
    for a movable one (``pick_cup``, ``place_shelf_cup`` in KB_M)."""
    if obj.movable:
        from cpmp_cli.motion.scene import HELD

        return ((HELD, "pick"),) + tuple((p, f"place_{p}") for p, _ in obj.placements)
    return obj.verbs


def _saturation_rule(settings: ExploreSettings) -> str:
    """The rule that stopped each mode's growth, in words (explore.json ``saturation_rule``)."""
    rule = (f"each mode's tree grows until no new label has appeared for {settings.saturation_window} of its "
            f"states (or {settings.budget} states, the budget per mode, are spent)")
    if settings.sampling == "adaptive":
        rule += (f"; the window counts from the last new label or the last zone search that ended (a zone touched "
                 f"or given up), and while a zone given up stays untouched it is the uniform "
                 f"{settings.uniform_window} states")
    return rule + "; saturated when every explored mode's tree stopped that way and no reachable mode was left"


def _settings_record(settings: ExploreSettings) -> dict:
    record = asdict(settings)
    record.pop("progress")
    record.pop("workers")  # how many processes explored does not change what they found
    record.pop("executor")  # nor where they ran (the local pool or a Ray cluster) ...
    record.pop("address")  # ... nor which cluster
    record.pop("deadline")  # a moment, not a setting: time_limit says it
    if not settings.clearance:
        record.pop("clearance")  # absent means 0, as in the artifacts made before the option: those bytes stay
    record["window"] = settings.saturation_window  # the window in force, not None for "the default"
    return record


def _report(spec: SceneSpec, settings: ExploreSettings, tree: Tree, grown: dict, seconds: float) -> dict:
    first = grown["first_touch"]
    touched = sorted(o for bit, o in enumerate(spec.object_names) if np.any(tree.labels & (1 << bit)))
    modes = grown["modes_explored"]
    out_of_time = grown["out_of_time"] or any(m["stopped_by"] == "time" for m in modes)
    saturated = all(m["saturated"] for m in modes) and not grown["modes_left"] and not out_of_time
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
        "first_touch": first,
        "modes": modes,
        "modes_left": grown["modes_left"],
        "modes_blocked": grown["modes_blocked"],
        "switches": grown["switches"],
        "switch_attempts": grown["switch_attempts"],
        "saturated": bool(saturated),
        "stopped_by": "time" if out_of_time else "saturation" if saturated else "budget",
        "saturation_rule": _saturation_rule(settings),
        "grafts": grown["grafts"],
        "audit": grown["audit"],
        "seconds": round(seconds, 3),
        "seconds_by_phase": {k: round(v, 3) for k, v in grown["seconds"].items()},
    }


# ---------------------------------------------------------------- processes and tasks


def _worker_context(scene_yaml: str, clearance: float = 0.0) -> tuple:
    """What every exploration task works with in a worker: the scene and a simulator of it (with the clearance)."""
    from cpmp_cli.motion.scene import Simulator, load_scene

    spec = load_scene(Path(scene_yaml))
    return spec, Simulator(spec, clearance=clearance)


def _shipped_worker_context(scene_files: dict[str, bytes], yaml_name: str, clearance: float = 0.0) -> tuple:
    """``_worker_context`` in a Ray worker, which may be on another machine: the scene's files come along."""
    from cpmp_cli import cluster

    return _worker_context(str(cluster.unpack_files(scene_files) / yaml_name), clearance)


def _task_pool(spec: SceneSpec, settings: ExploreSettings, sim):
    """The pool the modes and zone searches run on: the local processes of --workers, or a Ray cluster.

    Both take the same tasks and hand results back in the order they are asked for, so the
    artifacts do not depend on the choice. A Ray worker gets the scene's files (scene.yaml,
    the MJCF, its meshes) from the object store, put there once; a task still running
    ``ray_grace`` seconds past the --time-limit is cancelled.
    """
    if settings.executor != "ray":
        return processes.TaskPool(settings.workers, _worker_context, (str(spec.yaml_path), settings.clearance),
                                  (spec, sim), "the explorer", spec.yaml_path)
    from cpmp_cli import cluster

    scene_files, base = cluster.pack_files(spec.input_files.values())
    yaml_name = spec.yaml_path.resolve().relative_to(base).as_posix()
    return cluster.RayPool(settings.address, _shipped_worker_context, (scene_files, yaml_name, settings.clearance),
                           "the explorer", spec.yaml_path, deadline=settings.deadline,
                           grace=ray_grace(settings.time_limit))


def ray_grace(time_limit: float | None) -> float:
    """Seconds past the --time-limit a Ray task may take to hand back what it found (each phase stops at
    the deadline; labelling what was grown takes a moment): half the limit, within 2..30 s."""
    return 10.0 if time_limit is None else min(30.0, max(2.0, time_limit / 2))


def task_seed(seed: int, *key) -> int:
    """The seed of one task (a mode's exploration, a zone search), from the run's seed and the task's key.

    Tasks seeded by their keys give the same graphs whichever worker runs them
    and in whatever order, which is what makes ``--workers`` safe.
    """
    digest = hashlib.sha256(repr((int(seed), *key)).encode()).digest()
    return int.from_bytes(digest[:4], "big") % (2**31 - 2) + 1


def _explore_mode_task(context: tuple, mode: tuple[str, ...], settings: ExploreSettings, start=None):
    """One mode's graph (``explorers.explore_mode``) grown from home, or from ``start`` when given.

    None when the start collides there (a door that opens into the arm's home
    pose): the breadth-first search then starts the mode from a configuration
    that operated the object (``_switch_start``).
    """
    from cpmp_cli.motion import rrt
    from cpmp_cli.motion.explorers import explore_mode

    spec, sim = context
    origin = np.array(spec.home if start is None else start, dtype=np.float64)
    sim.set_mode(mode)
    if sim.collides(origin):
        return None
    seed = task_seed(settings.seed, "mode", mode)
    rrt.reseed(seed)
    graph = explore_mode(sim, origin, replace(settings, seed=seed))
    graph.stats["start"] = "home" if start is None else "a configuration that operated an object (home collides)"
    return graph


def grow_graph(spec: SceneSpec, settings: ExploreSettings) -> dict:
    """Explore every reachable mode breadth-first, then connect the switches.

    After the modes known so far are explored, a zone touched in one mode but
    not in another is sought there too (``_graft_missing_zones``): a path to it
    can open the way to further modes, so the two alternate until neither finds
    anything new. Modes and zone searches are tasks of a ``TaskPool``.
    """
    from cpmp_cli.motion import rrt
    from cpmp_cli.motion.rrt import LabelConnector
    from cpmp_cli.motion.scene import Simulator

    sim = Simulator(spec, clearance=settings.clearance)
    graphs, queue, seconds, grafts, tried, blocked = {}, [spec.initial_mode], {}, [], {}, []
    task_settings = replace(settings, progress=settings.progress and settings.workers == 1
                            and settings.executor == "local")
    with _task_pool(spec, settings, sim) as pool:
        tasks = _ModeTasks(pool, spec, task_settings)
        for round_ in range(settings.max_modes + 1):
            _explore_queued(sim, spec, settings, graphs, queue, seconds, tasks, blocked)
            if settings.out_of_time():
                break
            started = time.perf_counter()
            found = _graft_missing_zones(pool, sim, spec, graphs, task_settings, tried, round_)
            grafts += found
            seconds["graft"] = seconds.get("graft", 0.0) + time.perf_counter() - started
            for mode in graphs:
                queue += [m for m in _operable_modes(spec, mode, graphs[mode]) if m not in graphs and m not in queue]
            # A zone found by this round is a donor for the modes that sought it in vain: one more round
            # tries them (a jar's grasp zone reached while holding a cup, sought again with the hand empty).
            if (not queue and not found) or len(graphs) >= settings.max_modes:
                break
    started = time.perf_counter()
    rrt.reseed(task_seed(settings.seed, "switches"))
    connector = LabelConnector(sim, settings.step, settings.connect_checks, settings.deadline)
    assembled = _assemble(sim, spec, graphs, settings, connector)
    seconds["switch"] = time.perf_counter() - started
    assembled["modes_left"] = [_mode_record(spec, m) for m in queue]
    assembled["modes_blocked"] = [_mode_record(spec, m) for m in blocked]
    assembled["seconds"] = seconds
    assembled["grafts"] = grafts
    started = time.perf_counter()
    assembled["audit"] = _audit(sim, spec, assembled.pop("graphs"), assembled, queue, blocked, settings)
    seconds["audit"] = time.perf_counter() - started
    assembled["out_of_time"] = settings.out_of_time()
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

    def graph_from(self, mode: tuple[str, ...], start: np.ndarray):
        """The mode's graph grown from ``start`` instead of home (home collides there)."""
        return self.pool.result(self.pool.submit(_explore_mode_task, mode, self.settings, start))


def _operations(spec: SceneSpec, mode: tuple[str, ...]) -> list[tuple[int, str, int]]:
    """The ways of changing one object's state in ``mode``: (index in the mode, new state, zone's label bit).

    An articulated object goes to any other state from its zone (its handle).
    A movable object (docs/movable.md) is picked from its grasp zone when the
    gripper is empty (its placement -> ``held``), and a held one is placed at
    any of its free placements from that placement's zone (``held`` -> the
    placement). The robot operates an articulated object with an empty gripper
    only. The order is the mode's object order, then the object's states.
    """
    from cpmp_cli.motion.scene import HELD

    objects = spec.mode_objects
    holding = any(obj.movable and state == HELD for obj, state in zip(objects, mode))
    occupied = {state for obj, state in zip(objects, mode) if obj.movable and state != HELD}
    operations = []
    for k, obj in enumerate(objects):
        if obj.articulated and not holding:
            bit = spec.object_names.index(obj.name)
            operations += [(k, state, bit) for state in obj.state_names if state != mode[k]]
        elif obj.movable and mode[k] == HELD:
            operations += [(k, p, spec.object_names.index(p)) for p, _ in obj.placements if p not in occupied]
        elif obj.movable and not holding:
            operations.append((k, HELD, spec.object_names.index(obj.name)))
    return operations


def _operated(mode: tuple[str, ...], k: int, state: str) -> tuple[str, ...]:
    return mode[:k] + (state,) + mode[k + 1 :]


def _neighbour_modes(spec: SceneSpec, mode: tuple[str, ...], reached: int | None = None) -> list[tuple[str, ...]]:
    """Modes one operation away from ``mode`` (from zones in the label mask ``reached``, if given)."""
    return [_operated(mode, k, state) for k, state, bit in _operations(spec, mode)
            if reached is None or reached & (1 << bit)]


def _explore_queued(sim, spec: SceneSpec, settings: ExploreSettings, graphs: dict, queue: list, seconds: dict,
                    tasks: _ModeTasks, blocked: list) -> None:
    """Breadth-first over modes: take each queued mode's graph, queue the modes it can operate into.

    A mode whose home configuration collides is grown from a configuration
    of a known mode that operates an object into it; with none, it goes to
    ``blocked``, which the audit reports.
    """
    while queue and len(graphs) < settings.max_modes and not settings.out_of_time():
        tasks.keep_workers_busy(queue)
        mode = queue.pop(0)
        if settings.progress and sys.stderr.isatty():
            from cpmp_cli.motion import progress

            progress.mode_started(_mode_name(spec, mode), len(queue))
        graph = tasks.graph(mode)
        if graph is None:
            start = _switch_start(sim, spec, graphs, mode, settings.step)
            graph = tasks.graph_from(mode, start) if start is not None else None
        if graph is None:
            blocked.append(mode)
            continue
        graphs[mode] = graph
        for phase, spent in graph.seconds.items():
            seconds[phase] = seconds.get(phase, 0.0) + spent
        queue += [m for m in _operable_modes(spec, mode, graph) if m not in graphs and m not in queue]


def _switch_start(sim, spec: SceneSpec, graphs: dict, mode, step: float, tries: int = 2000):
    """A configuration from which some explored mode operates an object into ``mode`` (clear sweep), or None.

    Explored modes are taken in exploration order, their vertices in the
    object's zone in id order: the choice is deterministic.
    """
    for known, graph in graphs.items():
        differ = [k for k in range(len(mode)) if known[k] != mode[k]]
        if len(differ) != 1:
            continue
        k = differ[0]
        ways = [bit for j, state, bit in _operations(spec, known) if (j, state) == (k, mode[k])]
        if not ways:
            continue  # one state apart, but no single operation (a movable object between two placements)
        for v in np.flatnonzero(graph.labels & (1 << ways[0]))[:tries]:
            if _sweep_is_clear(sim, spec, graph.vertices[v], known, k, mode[k], step):
                return graph.vertices[v].copy()
    return None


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
            if np.any(graphs[mode].labels & (1 << bit)) or not sim.zone_active(bit):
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
    from cpmp_cli.motion import ik
    from cpmp_cli.motion import rrt
    from cpmp_cli.motion.mode_graph import graft
    from cpmp_cli.motion.rrt import LabelConnector

    spec, sim = context
    sim.set_mode(mode)
    seed = task_seed(settings.seed, "graft", mode, round_)
    rrt.reseed(seed)
    rng = np.random.default_rng(seed)
    connector = LabelConnector(sim, settings.step, settings.connect_checks, settings.deadline)
    # A goal every query missed may lie behind a narrow passage (a button in a niche): one last query
    # to the first goal gets --graft-patience times the budget before the zone is left to the audit.
    # Made when first needed: making it earlier would move OMPL's seeds under every other query.
    patient = None
    records = []
    for bit, donors in sorted(wanted.items()):
        if settings.out_of_time():
            break
        goals = donors[:1] + ik.zone_goals(sim, bit, rng, settings.probe_tries, wanted=settings.probe_goals)
        sources = ["donor"] * len(donors[:1]) + ["ik"] * len(goals)
        tries = [(goal, source, False) for goal, source in zip(goals, sources)]
        tries += [(goals[0], sources[0] + " (patient)", True)] if goals and settings.graft_patience > 1 else []
        for goal, source, escalated in tries:
            query = connector
            if escalated:
                if patient is None:
                    patient = LabelConnector(sim, settings.step, settings.connect_checks * settings.graft_patience,
                                             settings.deadline)
                query = patient
            start = int(np.argmin(np.linalg.norm(graph.vertices - goal, axis=1)))
            waypoints = query.connect(graph.vertices[start], goal, None)
            grown = graft(sim, graph, start, waypoints, settings) if waypoints is not None else None
            if grown is not None and np.any(grown.labels & (1 << bit)):
                records.append({"mode": _mode_name(spec, mode), "object": spec.object_names[bit],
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


def _mode_name(spec: SceneSpec, mode: tuple[str, ...]) -> str:
    """The mode's name in explore.json and kb_m.json (graph.mode_name)."""
    return mode_name(tuple(o.name for o in spec.mode_objects), mode, spec.initial_mode)


def _mode_record(spec: SceneSpec, mode: tuple[str, ...]) -> dict:
    return {"name": _mode_name(spec, mode), "objects": dict(zip((o.name for o in spec.mode_objects), mode))}


def _operable_modes(spec: SceneSpec, mode: tuple[str, ...], graph) -> list[tuple[str, ...]]:
    """Modes one operation away from zones the graph touches (``_operations``)."""
    reached = int(np.bitwise_or.reduce(graph.labels)) if len(graph.labels) else 0
    return _neighbour_modes(spec, mode, reached)



def _sweep_is_clear(sim: Simulator, spec: SceneSpec, q: np.ndarray, mode, k: int, state: str, step: float) -> bool:
    """True when the robot at ``q`` collides with nothing while object k goes to ``state``.

    An articulated object swings through its joint's values; a movable object
    goes between its placement and the end-effector (``_transfer_is_clear``).
    """
    obj = spec.mode_objects[k]
    if obj.movable:
        return _transfer_is_clear(sim, mode, _operated(mode, k, state), k, obj, q, step)
    sim.set_mode(mode)
    sim.set_configuration(q)
    for value in sweep_values(obj.value(mode[k]), obj.value(state), step):
        sim.set_object_value(obj.name, value)
        if sim.collides(q):
            return False
    return True


def _transfer_is_clear(sim: Simulator, mode, target, k: int, obj, q: np.ndarray, step: float) -> bool:
    """A pick or a place: the object moves between its placement's frame and the end-effector's frame
    (its grasp site from one to the other) while the robot holds ``q``; every pose on the way, in the
    mode where the object is held (its contacts with the gripper do not count), must be collision-free."""
    from cpmp_cli.motion.scene import HELD
    from cpmp_cli.motion.segments import frames_between

    held_mode, placement = (mode, target[k]) if mode[k] == HELD else (target, mode[k])
    sim.set_mode(held_mode)
    sim.set_configuration(q)
    grasp = (sim.data.site_xpos[sim.ee_site].copy(), sim.data.site_xmat[sim.ee_site].reshape(3, 3).copy())
    for position, rotation in frames_between(grasp, sim.placement_frames[placement], POSE_STEP, step):
        if sim.object_collides(obj.name, position, rotation):
            return False
    return True


def _assemble(sim: Simulator, spec: SceneSpec, graphs: dict, settings: ExploreSettings, connector) -> dict:
    """One graph over all modes: the mode graphs side by side, joined by switch edges.

    Each way of operating an object (mode, object, new state) is sought by
    ``_find_switch``; every attempt is recorded. A switch's join adds vertices
    to the new mode's graph, so the labels it passed through are closed again
    afterwards (closure holds for the final graph).
    """
    from cpmp_cli.motion.mode_graph import close_again

    order = list(graphs)
    graphs = dict(graphs)
    switches, attempts, changed = [], [], {}
    for mode in order:
        for k, state, bit in _operations(spec, mode):
            obj = spec.mode_objects[k]
            target = _operated(mode, k, state)
            if target not in graphs:
                continue
            if settings.out_of_time():
                attempts.append({"object": obj.name, "from": _mode_name(spec, mode), "to": _mode_name(spec, target),
                                 "candidates": 0, "sweep_blocked": 0, "blocked_in_new_mode": 0,
                                 "label_joins_tried": 0, "free_joins_tried": 0, "result": "time limit"})
                continue
            for found, attempt in _find_switches(sim, spec, graphs, mode, target, k, bit, settings, connector):
                attempts.append(attempt)
                if found is None:
                    continue
                graphs[target], source_local, target_local, labels = found
                changed.setdefault(target, set()).update(labels)
                switches.append({"object": obj.name, "from": _mode_name(spec, mode),
                                 "to": _mode_name(spec, target), "vertex": (mode, source_local),
                                 "target_vertex": (target, target_local), "join": attempt["result"]})
    for target in order:
        if target in changed:
            sim.set_mode(target)
            graphs[target] = close_again(sim, graphs[target], settings, changed[target])
    merged = _concatenate(graphs, order, switches)
    merged["tree_states"] = int(sum(g.tree_states for g in graphs.values()))
    merged["first_touch"] = _first_touch_over_modes(spec, graphs)
    merged["modes_explored"] = [_mode_summary(spec, m, graphs[m], settings) for m in order]
    merged["switches"] = switches
    merged["switch_attempts"] = attempts
    merged["graphs"] = graphs
    return merged


def _concatenate(graphs: dict, order: list, switches: list[dict]) -> dict:
    """The mode graphs' arrays end to end (vertex ids offset per mode) and the switch edges between them.

    Each switch record's (mode, local id) vertices become global ids here.
    """
    offsets = dict(zip(order, np.cumsum([0] + [len(graphs[m].vertices) for m in order]).tolist()))
    switch_edges = np.array([[offsets[s["vertex"][0]] + s["vertex"][1],
                              offsets[s["target_vertex"][0]] + s["target_vertex"][1]] for s in switches],
                            dtype=np.int64).reshape(-1, 2)
    for record, (a, _) in zip(switches, switch_edges):
        del record["target_vertex"]
        record["vertex"] = int(a)
    merged = {
        "vertices": np.concatenate([graphs[m].vertices for m in order]),
        "edges": np.concatenate([graphs[m].edges + offsets[m] for m in order] + [switch_edges]).astype(np.int64),
        "edge_kind": np.concatenate([graphs[m].edge_kind for m in order]
                                    + [np.full(len(switch_edges), EDGE_SWITCH, dtype=np.uint8)]),
        "labels": np.concatenate([graphs[m].labels for m in order]),
        "modes": np.concatenate([np.full(len(graphs[m].vertices), i, dtype=np.int64) for i, m in enumerate(order)]),
        "growth": np.concatenate([graphs[m].growth for m in order]),
    }
    return merged


def _find_switches(sim, spec: SceneSpec, graphs: dict, mode, target, k: int, bit: int, settings: ExploreSettings,
                   connector):
    """Per piece of the object's zone in ``mode``'s graph, the first way to operate it into ``target``.

    Yields (found, record) per piece, ``found`` being (new target graph,
    source local id, target local id, labels the join added) or None. Every
    piece gets its own switch when one exists, so pieces of a handle reached
    in different postures offer the same action and KB_M's quotient makes
    them one region. A candidate needs a collision-free sweep of the object
    and a join into the new mode's graph (``_join_into_mode``). ``bit`` is the
    zone the operation starts from (``_operations``).
    """
    obj = spec.mode_objects[k]
    for piece_candidates in _switch_candidates(graphs[mode], bit, settings.switch_tries):
        record = {"object": obj.name, "from": _mode_name(spec, mode), "to": _mode_name(spec, target),
                  "piece_vertex": int(piece_candidates[0]), "candidates": 0, "sweep_blocked": 0,
                  "blocked_in_new_mode": 0, "label_joins_tried": 0, "free_joins_tried": 0, "result": "none"}
        if settings.self_motion:
            record["self_motion_joins_tried"] = 0
        found = None
        for q_local in piece_candidates:
            record["candidates"] += 1
            q = graphs[mode].vertices[q_local]
            if not _sweep_is_clear(sim, spec, q, mode, k, target[k], settings.step):
                record["sweep_blocked"] += 1
                continue
            sim.set_mode(target)
            if sim.collides(q):
                record["blocked_in_new_mode"] += 1
                continue
            joined = _join_into_mode(sim, connector, graphs[target], q, settings, record)
            if joined is not None:
                grown, target_local = joined
                labels = set(np.unique(grown.labels[len(graphs[target].vertices):]).tolist())
                found = (grown, int(q_local), target_local, labels)
                break
        yield found, record


def _switch_candidates(graph, bit: int, per_piece: int) -> list[list[int]]:
    """Per piece of the graph touching zone ``bit``, up to ``per_piece`` of its vertices, spread over it.

    Vertices of one piece are taken in id order, at evenly spaced positions
    (first, middle, last...), so a piece that winds through several postures
    offers several of them; pieces come in order of their first vertex.
    """
    touching = np.flatnonzero(graph.labels & (1 << bit))
    if not len(touching):
        return []
    piece = key_pieces(graph.labels, graph.edges)[touching]  # one mode: labels are the keys
    chosen = []
    for p in sorted(set(piece.tolist()), key=lambda p: int(touching[piece == p][0])):
        members = touching[piece == p]
        picks = np.unique(np.linspace(0, len(members) - 1, min(per_piece, len(members))).round().astype(int))
        chosen.append([int(members[i]) for i in picks])
    return chosen


def _join_into_mode(sim, connector, graph, q: np.ndarray, settings: ExploreSettings, record: dict):
    """Join ``q`` into another mode's graph (``sim`` in that mode): (new graph, q's local id) or None.

    First by label-keeping RRTConnect queries to the nearest vertex of each
    piece that carries q's labels (nearest pieces first, up to
    ``switch_tries``): the switch then lands in an existing region. With
    ``settings.self_motion``, then by an IK self-motion to the same vertices
    (``ik.self_motion``: the end-effector kept in the zone while the posture
    changes, which a query inside a small zone rarely finds). Failing
    those, by queries that may cross labels, to the nearest vertices of the
    graph's pieces of any label: the join's chain is split into region
    pieces like any edge, so the switch still lands in a region the planner
    can leave. Every query is bounded by ``connect_checks`` validity checks.
    """
    from cpmp_cli.motion import ik
    from cpmp_cli.motion.mode_graph import attach

    label = sim.labels_at(q)
    pieces = key_pieces(graph.labels, graph.edges)
    for tier in _JOIN_TIERS:
        if tier == "self_motion" and not settings.self_motion:
            continue
        candidates = np.arange(len(graph.vertices)) if tier == "free" else np.flatnonzero(graph.labels == label)
        for target in _nearest_per_piece(graph.vertices, candidates, pieces, q, settings.switch_tries):
            record[_JOIN_TIERS[tier][0]] += 1
            if tier == "self_motion":
                waypoints = ik.self_motion(sim, q, graph.vertices[target], label, settings.step)
            else:
                waypoints = connector.connect(q, graph.vertices[target], label if tier == "label" else None)
            attached = attach(sim, graph, waypoints, int(target), settings.step) if waypoints is not None else None
            if attached is not None:
                record["result"] = _JOIN_TIERS[tier][1]
                return attached
    return None


# The kinds of join into the new mode's graph, in the order tried: (the attempt's counter, its result).
_JOIN_TIERS = {
    "label": ("label_joins_tried", "label-keeping join"),
    "self_motion": ("self_motion_joins_tried", "self-motion join"),  # only when self-motion is on (the default)
    "free": ("free_joins_tried", "join across labels"),
}


def _nearest_per_piece(vertices: np.ndarray, candidates: np.ndarray, pieces: np.ndarray, q: np.ndarray,
                       count: int) -> list[int]:
    """Of ``candidates``, the nearest to ``q`` in each piece, for the ``count`` nearest pieces."""
    if not len(candidates):
        return []
    order = candidates[np.argsort(np.linalg.norm(vertices[candidates] - q, axis=1), kind="stable")]
    _, first = np.unique(pieces[order], return_index=True)  # each piece's nearest candidate, by rank
    return [int(v) for v in order[np.sort(first)[:count]]]


def _first_touch_over_modes(spec: SceneSpec, graphs: dict) -> dict[str, dict]:
    """Per object, the mode whose growth touched it after the fewest of its own tree states, and that count.

    Counts are per mode (each mode's tree counts from its own home), so the
    mode is named with the count; zone searches' paths do not count.
    """
    first: dict[str, dict] = {}
    for mode, graph in graphs.items():
        for name, at in sorted(graph.first_touch.items()):
            if name not in first or at < first[name]["states"]:
                first[name] = {"mode": _mode_name(spec, mode), "states": int(at)}
    return dict(sorted(first.items()))


def _audit(sim, spec: SceneSpec, graphs: dict, assembled: dict, left: list, blocked: list, settings) -> dict:
    """explore.json's ``audit`` (``cpmp_cli.motion.audit``) over the final graphs.

    Zones left untouched are examined last: proven out of reach by the arm's
    link lengths (``reach.py``), or sought by bounded IK in each explored mode
    (``settings.probe_tries`` starts, the zone search's bound), with a random
    stream of their own (``task_seed``): the graph is not changed by it.
    """
    from cpmp_cli.motion import reach

    names = {mode: _mode_name(spec, mode) for mode in graphs}
    findings = audit.unjoined_pieces(assembled["labels"], assembled["modes"], assembled["edges"],
                                     [names[m] for m in graphs], spec.object_names)
    touched_in = {mode: {bit for bit in range(len(spec.object_names)) if np.any(graph.labels & (1 << bit))}
                  for mode, graph in graphs.items()}
    touched_anywhere = set().union(*touched_in.values())
    shells = reach.shells(sim)
    for mode, graph in graphs.items():
        findings += audit.graft_only(names[mode], graph.grafted)
        given_up = set(graph.stats.get("zones_given_up_names", []))
        for bit, obj in enumerate(spec.object_names):
            if bit in touched_in[mode] or bit not in touched_anywhere:
                continue  # touched here; or touched nowhere: an untouched finding below says it all
            tries = settings.probe_tries if obj in given_up else _missed_zone_tries(settings)
            evidence = audit.zone_evidence(sim, mode, bit, shells, tries, _audit_rng(settings, mode, bit),
                                           settings.out_of_time)
            if obj in given_up:
                findings.append(audit.zone_given_up(names[mode], obj, evidence, tries))
            elif evidence.pose is not None:
                findings.append(audit.zone_missed(names[mode], obj, evidence, tries))
    for bit, obj in enumerate(spec.object_names):
        if bit not in touched_anywhere:
            findings.append(_untouched_finding(sim, spec, graphs, names, bit, shells, settings))
    operations = {(mode, _operated(mode, k, state)): (spec.mode_objects[k].name, bit)
                  for mode in graphs for k, state, bit in _operations(spec, mode)}
    findings += audit.missing_switches(graphs, names, operations, assembled["switches"])
    findings += [audit.mode_not_reached(_mode_name(spec, m), "its home configuration collides and no operation "
                                        "of an object into it has a clear sweep") for m in blocked]
    why = "the time limit stopped the search first" if settings.out_of_time() else "--max-modes stopped the search first"
    findings += [audit.mode_not_reached(_mode_name(spec, m), why) for m in left]
    return audit.record(findings)


def _missed_zone_tries(settings: ExploreSettings) -> int:
    """IK starts for a zone one mode missed and another touched: a quarter of the zone search's bound.

    Such pairs are many where doors hide buttons (10 on the glasshouse, every
    one without a free pose), and a start that fails costs the most (all of
    the solver's iterations). Only a pose found is reported (``zone_missed``),
    so fewer starts can only miss a finding, never make a false one.
    """
    return max(1, settings.probe_tries // 4)


def _audit_rng(settings: ExploreSettings, mode: tuple[str, ...], bit: int) -> np.random.Generator:
    return np.random.default_rng(task_seed(settings.seed, "audit", mode, bit))


def _untouched_finding(sim, spec: SceneSpec, graphs: dict, names: dict, bit: int, shells: list,
                       settings: ExploreSettings) -> dict:
    """The finding of an object no graph touched: out of reach everywhere, a pose found by IK, or neither."""
    obj = spec.object_names[bit]
    given_up_in = [names[m] for m, g in graphs.items() if obj in g.stats.get("zones_given_up_names", [])]
    proof = _out_of_reach_in_every_mode(sim, spec, bit, shells)
    evidence = {}
    if proof is None:
        for mode in graphs:
            evidence[names[mode]] = audit.zone_evidence(sim, mode, bit, shells, settings.probe_tries,
                                                        _audit_rng(settings, mode, bit), settings.out_of_time)
            if evidence[names[mode]].pose is not None:
                break  # one collision-free pose is the evidence of a gap
    return audit.untouched(obj, evidence, proof, settings.probe_tries, given_up_in)


MODES_PROVEN_AT_MOST = 4096  # beyond this many modes (12 two-state doors), no zone is proven out of reach in all


def _out_of_reach_in_every_mode(sim, spec: SceneSpec, bit: int, shells: list) -> str | None:
    """The proof (in the initial mode's words) that zone ``bit`` is out of reach in every mode of the scene, or None.

    Every mode, explored or not: a zone on a door moves with it, and a mode
    that was not explored could hold it within reach.
    """
    from itertools import islice, product

    from cpmp_cli.motion import reach

    if not shells:
        return None
    modes = [spec.initial_mode] + list(islice(product(*(o.state_names for o in spec.articulated)),
                                              MODES_PROVEN_AT_MOST + 1))
    if len(modes) > MODES_PROVEN_AT_MOST + 1:
        return None
    proofs = []
    for mode in modes:
        sim.set_mode(mode)
        proofs.append(reach.out_of_reach(shells, sim.zone_center(bit), sim.touch_radius(bit)))
        if proofs[-1] is None:
            return None
    return proofs[0]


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
        "grafted": list(graph.grafted),
        "saturated": bool(graph.saturated),
        "stopped_by": "time" if graph.stats.get("out_of_time") else "saturation" if graph.saturated else "budget",
        "explorer": graph.stats,
    }
