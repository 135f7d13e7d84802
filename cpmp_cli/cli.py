"""The ``cpmp`` command line: parses options, calls one stage, prints a summary line.

Every stage lives in its own module; this one only maps options to calls and
exceptions to exit codes (``errors.ExitCode``). Nothing below it exits.
"""

from __future__ import annotations

import functools
import traceback
from pathlib import Path
from typing import Callable, Optional

import typer

from cpmp_cli.errors import CpmpError, ExitCode, UnsolvableError

EXIT_CODES_HELP = (
    "Exit codes: 0 ok; 2 bad command line; 3 input error (a file is malformed, "
    "inconsistent or names something unknown); 4 unsolvable (proven); 5 no plan "
    "within the limits; 6 replay failed; 7 an external planner failed or gave an "
    "invalid plan; 70 internal error (rerun with --debug)."
)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help=(
        "Combining Planning and Motion Planning: extract PDDL actions from an OMPL "
        "tree in a MuJoCo scene, merge them with a knowledge base, plan, and replay.\n\n"
        + EXIT_CODES_HELP
    ),
    context_settings={"help_option_names": ["-h", "--help"]},
)

_state = {"debug": False}


@app.callback()
def _options(
    debug: bool = typer.Option(False, "--debug", help="Show the traceback of an error."),
) -> None:
    _state["debug"] = debug


def _say(text: str) -> None:
    typer.echo(text, err=True)


def _stage(command: Callable) -> Callable:
    """Run a stage command, turning cpmp's exceptions into one line and an exit code."""

    @functools.wraps(command)
    def guarded(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except CpmpError as error:
            if _state["debug"]:
                traceback.print_exc()
            _say(f"cpmp {command.__name__}: error: {error}")
            raise typer.Exit(int(error.exit_code)) from None
        except (typer.Exit, typer.Abort, typer.TyperException):
            raise
        except Exception as error:  # noqa: BLE001 - the one place a bug becomes a line
            if _state["debug"]:
                traceback.print_exc()
            _say(
                f"cpmp {command.__name__}: internal error: {type(error).__name__}: {error} "
                "(rerun with --debug for the traceback)"
            )
            raise typer.Exit(int(ExitCode.INTERNAL_ERROR)) from None

    return guarded


@app.command()
@_stage
def explore(
    scene: Path = typer.Argument(..., help="Scene folder (with scene.yaml) or a scene .yaml file."),
    out: Path = typer.Option(Path("build"), "--out", "-o", help="Folder for tree.npz and explore.json."),
    budget: Optional[int] = typer.Option(None, help="Tree states OMPL's RRT grows (default 20000; the paper used 80000)."),
    seed: int = typer.Option(1, help="Seed of OMPL's random generator."),
    range_: Optional[float] = typer.Option(None, "--range", help="RRT's maximum extension in joint space, rad (default 0.3)."),
    step: Optional[float] = typer.Option(None, help="Collision and label sampling step along motions, rad (default 0.02)."),
    sampling: str = typer.Option(
        "uniform", help="uniform: OMPL's RRT as it is; adaptive: RRT biased toward IK goals in zones not touched yet."
    ),
    window: Optional[int] = typer.Option(
        None, help="States without a new label that end a mode's growth (default: budget/4 uniform, budget/10 adaptive)."
    ),
    space: str = typer.Option("c", help="c: grow a tree in C-space; ef: grow a graph over end-effector cells (paper §5)."),
    resolution: Optional[float] = typer.Option(None, help="--space ef: edge of a workspace cell, m (default 0.05)."),
    workers: int = typer.Option(1, help="Processes exploring modes side by side; the artifacts do not depend on it."),
) -> None:
    """Explore the scene's C-space (OMPL's RRT) or EF-Space with MuJoCo collision checking; label every vertex."""
    from cpmp_cli.explore import ExploreSettings, run_explore

    given = {"budget": budget, "range": range_, "step": step, "sampling": sampling, "window": window,
             "space": space, "resolution": resolution, "workers": workers}
    settings = ExploreSettings(seed=seed, progress=True, **{k: v for k, v in given.items() if v is not None})
    result = run_explore(scene, out, settings)
    report = result.report
    _say(
        f"explore: {report['states']} states, {report['edges']} edges "
        f"({report['label_changing_edges']} change labels) in {report['seconds']:.1f} s; "
        f"touched {len(report['touched'])}/{len(report['touched']) + len(report['unreachable'])} objects"
        + ("" if report["saturated"] else " (not saturated: raise --budget)")
    )
    if report["unreachable"]:
        _say(f"explore: never touched (out of reach?): {', '.join(report['unreachable'])}")


@app.command()
@_stage
def extract(
    tree: Path = typer.Argument(..., help="tree.npz written by explore."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for kb_m.json and kb_m.pddl (default: the tree's)."),
) -> None:
    """Algorithm 3: regions and the actions between them (KB_M) from the explored graph."""
    from cpmp_cli.extract import run_extract

    record = run_extract(tree, out or tree.parent)
    _say(
        f"extract: {len(record['regions'])} regions, {len(record['actions'])} actions "
        f"from {record['label_changing_edges']} label-changing edges"
    )


@app.command()
@_stage
def merge(
    kb_m: Path = typer.Argument(..., help="kb_m.json written by extract."),
    kb: Path = typer.Option(..., "--kb", help="Knowledge base of objects (KB_O), e.g. kb/phone.yaml."),
    task: str = typer.Option(..., "--task", help="Task name in the tasks file."),
    tasks: Optional[Path] = typer.Option(None, "--tasks", help="Tasks file (default: KB path with .tasks.yaml)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for domain.pddl, problem.pddl, merge.json."),
    flavour: str = typer.Option("strips", help="strips (every planner reads it) or adl (:derived, negative preconditions)."),
    naive: bool = typer.Option(
        False, "--naive", help="The naive hierarchical encoding: KB_O alone, every object assumed reachable (no KB_M motions)."
    ),
    prune: bool = typer.Option(
        False, "--prune", help="Drop actions no reachable state can use (exact search when small, else delete relaxation)."
    ),
) -> None:
    """Γ(KB_M, KB_O): compile KB_M and the knowledge base into PDDL for one task."""
    from cpmp_cli.merge import run_merge
    from cpmp_cli.pddl import FLAVOURS

    if flavour not in FLAVOURS:
        raise typer.BadParameter(f"unknown flavour {flavour!r}; choose one of {list(FLAVOURS)}", param_hint="--flavour")
    tasks_path = tasks or kb.with_name(kb.name.removesuffix(".yaml") + ".tasks.yaml")
    result = run_merge(kb_m, kb, tasks_path, task, out or kb_m.parent, flavour=flavour, naive=naive, prune=prune)
    _say(result.summary())
    for rule, reason in result.dropped:
        _say(f"merge: dropped rule {rule}: {reason}")


@app.command()
@_stage
def partition(
    domain: Path = typer.Argument(..., help="domain.pddl written by merge."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for partition.json, partition.dot, partition.png (default: the domain's)."),
    heuristic: str = typer.Option("min-fill", help="Elimination heuristic (networkx): min-fill or min-degree."),
    places: Optional[Path] = typer.Option(
        None, "--places",
        help="Geometry-guided: kb_m.json or a cpmp.places file; eliminates region by region (Fig. 2's rooms).",
    ),
    problem: Optional[Path] = typer.Option(
        None, "--problem", help="For STRIPS PDDL beyond cpmp's own (types, parameters): the problem to ground it with."
    ),
) -> None:
    """PartitionKBtoTree: tree-decompose the domain's interaction graph; assign each action to a node."""
    from cpmp_cli.partition import HEURISTICS, run_partition

    if heuristic not in HEURISTICS:
        raise typer.BadParameter(f"unknown heuristic {heuristic!r}; choose one of {list(HEURISTICS)}", param_hint="--heuristic")
    result = run_partition(domain, out or domain.parent, heuristic, places, problem=problem)
    _say(result.summary())
    if result.png_skipped:
        _say(f"partition: no picture ({result.png_skipped}); partition.dot is written")


@app.command()
@_stage
def plan(
    domain: Path = typer.Argument(..., help="domain.pddl written by merge."),
    problem: Optional[Path] = typer.Argument(None, help="problem.pddl (default: beside the domain)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for plan.txt (default: the domain's)."),
    planner: str = typer.Option("fd", help="fd (Fast Downward), factored (Algorithm 4) or external (see --command)."),
    command: Optional[str] = typer.Option(
        None, help="External planner command with {domain} {problem} {plan} placeholders."
    ),
    time_limit: float = typer.Option(300.0, help="Wall-clock limit for the planner (s)."),
    fd_alias: str = typer.Option("lama-first", help="Fast Downward alias."),
    partition_file: Optional[Path] = typer.Option(
        None, "--partition",
        help="factored: partition.json (default: beside the domain if there, else computed with min-fill).",
    ),
    depth: Optional[int] = typer.Option(None, help="factored: segments per node and parent (default 8)."),
) -> None:
    """Solve the merged task with Fast Downward, the factored planner or any PDDL planner; validate; write plan.txt."""
    from cpmp_cli.plan import PLANNERS, run_plan

    if planner not in PLANNERS:
        raise typer.BadParameter(f"unknown planner {planner!r}; choose one of {sorted(PLANNERS)}", param_hint="--planner")
    if planner != "factored" and (partition_file is not None or depth is not None):
        raise typer.BadParameter("--partition and --depth are options of --planner factored", param_hint="--planner")
    if planner == "fd" and fd_alias != "lama-first":
        from cpmp_cli.plan import fd_aliases

        if fd_alias not in fd_aliases():
            raise typer.BadParameter(f"unknown alias {fd_alias!r}; Fast Downward's are {', '.join(fd_aliases())}", param_hint="--fd-alias")
    if depth is not None and depth < 1:
        raise typer.BadParameter(f"expected a positive depth, got {depth}", param_hint="--depth")
    problem = problem or domain.with_name("problem.pddl")
    if planner == "factored" and partition_file is None and domain.with_name("partition.json").is_file():
        partition_file = domain.with_name("partition.json")
    try:
        result = run_plan(
            domain, problem, out or domain.parent, planner=planner, command=command,
            time_limit=time_limit, fd_alias=fd_alias, partition=partition_file, depth=depth,
        )
    except UnsolvableError:
        from cpmp_cli.whynot import explain

        for line in explain(domain, problem):  # the reasons, in terms of the scene
            _say(f"cpmp plan: why: {line}")
        raise
    _say(f"plan: {len(result.steps)} steps from {result.planner} in {result.seconds:.2f} s, validated")


@app.command()
@_stage
def decode(
    plan_file: Path = typer.Argument(..., metavar="PLAN", help="plan.txt written by plan."),
    scene: Path = typer.Option(..., "--scene", help="The scene folder explore was run on."),
    merge_json: Optional[Path] = typer.Option(None, "--merge", help="merge.json (default: beside the plan)."),
    kb_m: Optional[Path] = typer.Option(None, "--kb-m", help="kb_m.json (default: beside merge.json)."),
    tree: Optional[Path] = typer.Option(None, "--tree", help="tree.npz (default: beside kb_m.json)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for path.json and replay.json (default: the plan's)."),
) -> None:
    """Turn the plan into a joint-space path on the graph, smooth and time it, and replay it in MuJoCo."""
    from cpmp_cli.decode import DecodeInputs, run_decode

    merge_json = merge_json or plan_file.with_name("merge.json")
    kb_m = kb_m or merge_json.with_name("kb_m.json")
    tree = tree or kb_m.with_name("tree.npz")
    inputs = DecodeInputs(plan=plan_file, merge=merge_json, kb_m=kb_m, tree=tree, scene=scene)
    result = run_decode(inputs, out or plan_file.parent)
    replay, before, after = result.replay, result.smoothing["before"], result.smoothing["after"]
    _say(
        f"decode: {replay['steps']} steps, {replay['states_checked']} states replayed, "
        f"{replay['collisions']} collisions, {len(replay['events'])} events, ok={str(replay['ok']).lower()}; "
        f"smoothed {before['length']:.2f} -> {after['length']:.2f} rad, "
        f"timed {before['duration']:.1f} -> {after['duration']:.1f} s"
    )


def _even_pixels(value: int, name: str) -> int:
    if value < 16 or value % 2:
        raise typer.BadParameter(f"expected an even number of pixels, at least 16; got {value}", param_hint=name)
    return value


def _lookat(text: Optional[str]) -> Optional[tuple[float, float, float]]:
    if text is None:
        return None
    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise typer.BadParameter(f"expected x,y,z in metres, got {text!r}", param_hint="--lookat") from None
    return (x, y, z)


@app.command()
@_stage
def render(
    path_file: Path = typer.Argument(..., metavar="PATH", help="path.json written by decode."),
    scene: Path = typer.Option(..., "--scene", help="The scene folder explore was run on."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for replay.mp4 and keyframes.png (default: the path's)."),
    width: int = typer.Option(640, help="Frame width in pixels (even)."),
    height: int = typer.Option(480, help="Frame height in pixels (even)."),
    fps: float = typer.Option(30.0, min=1.0, max=120.0, help="Frames per second of the video."),
    rate: float = typer.Option(1.0, min=0.01, help="Playback rate of the path's timed trajectory (2: twice as fast)."),
    speed: float = typer.Option(3.0, min=0.01, help="A path without a timed trajectory: joint-space speed, rad/s (door joints included)."),
    hold: float = typer.Option(0.5, min=0.0, help="Seconds the video holds the pose at each step's end."),
    plane: Optional[str] = typer.Option(None, help="The scene's main plane: xy (seen top-down), yz or xz (default: from the zones)."),
    azimuth: Optional[float] = typer.Option(None, help="Camera azimuth, degrees (default: chosen from the scene)."),
    elevation: Optional[float] = typer.Option(None, help="Camera elevation, degrees (negative looks down)."),
    distance: Optional[float] = typer.Option(None, min=0.01, help="Camera distance from the point it looks at, m."),
    lookat: Optional[str] = typer.Option(None, help="The point the camera looks at, x,y,z in m."),
) -> None:
    """Render the decoded path in MuJoCo (offscreen, EGL or OSMesa): replay.mp4 and keyframes.png."""
    from cpmp_cli import gl

    if plane is not None and plane not in ("xy", "yz", "xz"):
        raise typer.BadParameter(f"unknown plane {plane!r}; choose one of ['xy', 'yz', 'xz']", param_hint="--plane")
    settings_args = dict(
        width=_even_pixels(width, "--width"), height=_even_pixels(height, "--height"), fps=fps, speed=speed,
        rate=rate, hold=hold, plane=plane, azimuth=azimuth, elevation=elevation, distance=distance, lookat=_lookat(lookat),
    )
    backend = gl.choose_backend()  # before anything imports MuJoCo
    from cpmp_cli.render import RenderSettings, run_render

    result = run_render(path_file, scene, out or path_file.parent, RenderSettings(**settings_args))
    cam = result.camera
    _say(
        f"render: {result.frames} frames ({result.frames / fps:.1f} s at {fps:g} fps, "
        + (f"the timed trajectory at rate {rate:g}" if result.timed else f"untimed path at {speed:g} rad/s")
        + f") and {result.keyframe_count} key frames "
        f"in {result.seconds:.1f} s ({1000 * result.seconds_per_frame:.1f} ms a frame, {backend}); camera azimuth "
        f"{cam.azimuth:g}, elevation {cam.elevation:g}, distance {cam.distance:.2f}; wrote {result.video} and {result.keyframes}"
    )


@app.command()
@_stage
def picture(
    artifact: Path = typer.Argument(..., help="tree.npz (the exploration) or partition.json (the decomposition)."),
    scene: Optional[Path] = typer.Option(None, "--scene", help="tree.npz: the scene folder explore was run on."),
    path_file: Optional[Path] = typer.Option(None, "--path", help="tree.npz: a decoded path.json to draw on top."),
    kb_m: Optional[Path] = typer.Option(None, "--kb-m", help="tree.npz: kb_m.json to check regions against (default: beside the tree, if there)."),
    plane: Optional[str] = typer.Option(None, help="tree.npz: the plane to project onto, xy, yz or xz (default: from the zones)."),
    drawer: str = typer.Option("auto", help="partition.json: dot, matplotlib, or auto (dot for small trees when installed)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="The PNG to write (default: exploration.png or decomposition.png beside the artifact)."),
) -> None:
    """Draw an artifact as a PNG: the exploration, one panel per mode, or the partition's tree."""
    from cpmp_cli import pictures

    if artifact.suffix == ".npz":
        if scene is None:
            raise typer.BadParameter("drawing tree.npz needs the scene", param_hint="--scene")
        if plane is not None and plane not in ("xy", "yz", "xz"):
            raise typer.BadParameter(f"unknown plane {plane!r}; choose one of ['xy', 'yz', 'xz']", param_hint="--plane")
        beside = artifact.with_name("kb_m.json")
        inputs = pictures.ExplorationInputs(
            tree=artifact, scene=scene, kb_m=kb_m or (beside if beside.is_file() else None), path=path_file, plane=plane,
        )
        target = out or artifact.with_name(pictures.EXPLORATION_FILE)
        panels = pictures.exploration_picture(inputs, target)
        _say(f"picture: {len(panels)} mode panel(s) of the exploration" + (" with the path" if path_file else "") + f" in {target}")
        return
    if drawer not in pictures.DRAWERS:
        raise typer.BadParameter(f"unknown drawer {drawer!r}; choose one of {list(pictures.DRAWERS)}", param_hint="--drawer")
    if artifact.suffix != ".json":
        raise typer.BadParameter(f"{artifact}: expected tree.npz or partition.json", param_hint="ARTIFACT")
    target = out or artifact.with_name(pictures.DECOMPOSITION_FILE)
    how = pictures.partition_picture(artifact, target, drawer)
    _say(f"picture: the decomposition drawn with {how} in {target}")


@app.command()
@_stage
def show(
    artifact: Path = typer.Argument(..., help="Any artifact: tree.npz, explore.json, kb_m.json, domain.pddl, problem.pddl, merge.json, partition.json, plan.txt, path.json, replay.json."),
) -> None:
    """Summarise an artifact: its counts, and its regions, actions, rules or steps as tables (rich on a terminal)."""
    import sys

    from cpmp_cli.show import describe, plain_text, print_rich

    report = describe(artifact)
    if sys.stdout.isatty():
        print_rich(report)
    else:
        typer.echo(plain_text(report), nl=False)


def main() -> None:
    """Entry point of the ``cpmp`` console script."""
    app()
