"""The ``cpmp`` command line: parses options, calls one stage, prints a summary line.

Every stage lives in its own module; this one only maps options to calls and
exceptions to exit codes (``errors.ExitCode``). Nothing below it exits.

Every option with a fixed set of values is an enum built from the registry the
stage looks names up in (``EXPLORERS``, ``SAMPLINGS``, ``FLAVOURS``, ...), so
Typer lists the values in ``--help`` and refuses any other one as a usage error
(exit 2) before a stage starts. Those registries import nothing heavy (no OMPL,
MuJoCo, matplotlib or unified-planning): building the command line stays cheap.
Importing this module changes nothing in the process (no signal handler, no
environment variable): ``main`` and the stages do that when they run.
"""

from __future__ import annotations

import enum
import functools
import math
import signal
import threading
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, NoReturn, Optional

import typer

from cpmp_cli.cluster import EXECUTORS
from cpmp_cli.errors import CpmpError, ExitCode, StageInterrupted, TimeLimitReached, UnsolvableError
from cpmp_cli.motion.explorers import EXPLORERS, SAMPLINGS, ExploreSettings, clearance_is_valid
from cpmp_cli.pddl import FLAVOURS
from cpmp_cli.pictures import DRAWERS, PLANE_NORMALS
from cpmp_cli.planning import DEFAULT_DEPTH, HEURISTICS, VALIDATORS

EXIT_CODES_HELP = (
    "Exit codes: 0 ok; 2 bad command line; 3 input error (a file is malformed, "
    "inconsistent or names something unknown, or an output folder cannot be written); "
    "4 unsolvable (proven); 5 no plan "
    "within the limits; 6 replay failed; 7 an external tool failed (a planner crashed or gave an "
    "invalid plan, no offscreen OpenGL, no Ray or Ray cluster); 70 internal error (rerun with --debug); 130 interrupted by SIGINT, 143 by SIGTERM."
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

picture_app = typer.Typer(
    no_args_is_help=True,
    help="Draw an artifact as a PNG: the exploration (one panel per mode) or the partition's tree.",
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _choices(name: str, names: Iterable[str]) -> type[enum.StrEnum]:
    """An enum of a registry's names: Typer shows them in --help and refuses any other value (exit 2)."""
    return enum.StrEnum(name, [(n, n) for n in names])


Space = _choices("Space", EXPLORERS)
Sampling = _choices("Sampling", SAMPLINGS)
Executor = _choices("Executor", EXECUTORS)
Flavour = _choices("Flavour", FLAVOURS)
Heuristic = _choices("Heuristic", HEURISTICS)
Validator = _choices("Validator", VALIDATORS)
Plane = _choices("Plane", PLANE_NORMALS)
Drawer = _choices("Drawer", DRAWERS)

EXPLORE = ExploreSettings()  # explore's defaults, shown by --help and passed on as given


def _planner(value: str) -> str:
    """--planner: a name in plan.PLANNERS, or up:NAME (a unified-planning engine, which plan looks up).

    Not an enum: up:NAME is open-ended. The planners' module is imported only
    when ``cpmp plan`` parses its options, which runs it anyway.
    """
    from cpmp_cli.planning.plan import PLANNERS, UP_PREFIX

    if value in PLANNERS or (value.startswith(UP_PREFIX) and len(value) > len(UP_PREFIX)):
        return value
    raise typer.BadParameter(f"unknown planner {value!r}; choose one of {', '.join(sorted(PLANNERS))} or {UP_PREFIX}NAME")


def _clearance(ctx: typer.Context, value: Optional[float]) -> Optional[float]:
    """--clearance: a non-negative finite length; anything else is one line and exit 2, before the stage starts."""
    if value is not None and not clearance_is_valid(value):
        _say(f"cpmp {_stage_name(ctx)}: error: --clearance: expected a non-negative finite length in metres "
             f"(e.g. 0.005), got {value}")
        raise typer.Exit(int(ExitCode.USAGE))
    return value


CLEARANCE_HELP = (
    "Metres every motion keeps from obstacles and from the zones it is not meant to touch; a zone counts as "
    "touched only when the end-effector is inside it by this much (docs/collision.md, Clearance). 0: contact only."
)


@dataclass(frozen=True)
class Session:
    """What the options before the command set for every stage (Typer's ``ctx.obj``)."""

    debug: bool = False


@app.callback()
def _options(
    ctx: typer.Context,
    debug: bool = typer.Option(False, "--debug", help="Show the traceback of an error."),
) -> None:
    ctx.obj = Session(debug=debug)


def _stage_name(ctx: typer.Context) -> str:
    """The command's words after ``cpmp`` ("explore", "picture partition"), for its one line."""
    words = []
    while ctx.parent is not None:
        words.append(ctx.info_name or "")
        ctx = ctx.parent
    return " ".join(reversed(words))


def _given(ctx: typer.Context, name: str) -> bool:
    """True when the user gave option ``name`` (a parameter name), even with its default value."""
    source = ctx.get_parameter_source(name)
    return source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP")


def _say(text: str) -> None:
    typer.echo(text, err=True)


def _interrupted_line(stage: str, interruption: KeyboardInterrupt) -> str:
    """One line for Ctrl-C or SIGTERM: which signal, and whether the stage's files were written before it."""
    from cpmp_cli.artifacts.files import COMMITTED

    name = interruption.signal_name if isinstance(interruption, StageInterrupted) else "SIGINT"
    done = [f"{s.stage}'s files in {s.folder}" for s in COMMITTED]
    after = f"after writing {', '.join(done)}" if done else "nothing written (the previous files are intact)"
    return f"cpmp {stage}: interrupted by {name}; {after}"


def _interruption_code(interruption: KeyboardInterrupt) -> ExitCode:
    """130 for Ctrl-C (SIGINT), 143 for SIGTERM: 128 + the signal's number, as shells report them."""
    name = getattr(interruption, "signal_name", "SIGINT")
    return ExitCode.TERMINATED if name == "SIGTERM" else ExitCode.INTERRUPTED


_RENDERING_STAGES = {"render"}


@contextmanager
def _no_rendering(headless: bool):
    """``processes.without_rendering`` for a stage that never renders; nothing for one that does."""
    if not headless:
        yield
        return
    from cpmp_cli.processes import without_rendering

    with without_rendering():
        yield


def _end_by_signal(stage: str, signalled: BaseException, debug: bool) -> NoReturn:
    """The one line and exit code of a stage ended by Ctrl-C or SIGTERM (130, 143) or by its --time-limit (5)."""
    if isinstance(signalled, TimeLimitReached):
        _say(f"cpmp {stage}: error: {signalled}; nothing written")
        raise typer.Exit(int(signalled.exit_code)) from None
    if debug:
        traceback.print_exc()
    _say(_interrupted_line(stage, signalled))
    raise typer.Exit(int(_interruption_code(signalled))) from None


def _signal_behind(error: BaseException) -> BaseException | None:
    """The interruption or time limit an error was raised from or while handling, if any.

    Python wraps some exceptions in others: in 3.11 one raised in a descriptor's ``__set_name__``,
    as a signal's handler can be while an import creates a class, becomes a RuntimeError whose
    cause it is (found by bench/soak.py: SIGTERM while partition imported networkx, exit 70).
    """
    seen = set()
    cause = error.__cause__ or error.__context__
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, (KeyboardInterrupt, TimeLimitReached)):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None


def _stage(command: Callable) -> Callable:
    """Run a stage command, turning cpmp's exceptions into one line and an exit code.

    Ctrl-C and SIGTERM (``main`` makes it raise like Ctrl-C) end the stage
    with one line and exit 130 (SIGINT) or 143 (SIGTERM); a ``--time-limit`` running out with one line
    and exit 5. Either way no file of the stage is half-written: the stage's
    children die with it and its outputs are committed as one set or not at
    all (``artifacts.OutputSet``). Every stage takes Typer's context first
    (``ctx``): its ``obj`` says whether ``--debug`` asked for tracebacks.
    """

    # Only render draws with MuJoCo's OpenGL, on the back-end it chooses (gl.choose_backend); the other
    # stages import MuJoCo with rendering off, so that no glfw version probe outlives a killed stage.
    headless = command.__name__ not in _RENDERING_STAGES

    @functools.wraps(command)
    def guarded(ctx: typer.Context, **kwargs):
        stage, debug = _stage_name(ctx), isinstance(ctx.obj, Session) and ctx.obj.debug
        try:
            with _signals_end_the_stage(), _no_rendering(headless):
                return command(ctx, **kwargs)
        except (KeyboardInterrupt, TimeLimitReached) as signalled:
            _end_by_signal(stage, signalled, debug)
        except CpmpError as error:
            if debug:
                traceback.print_exc()
            _say(f"cpmp {stage}: error: {error}")
            raise typer.Exit(int(error.exit_code)) from None
        except (typer.Exit, typer.Abort, typer.TyperException):
            raise
        except Exception as error:  # noqa: BLE001 - the one place a bug becomes a line
            signalled = _signal_behind(error)
            if signalled is not None:
                _end_by_signal(stage, signalled, debug)
            if debug:
                traceback.print_exc()
            _say(
                f"cpmp {stage}: internal error: {type(error).__name__}: {error} "
                "(rerun with --debug for the traceback)"
            )
            raise typer.Exit(int(ExitCode.INTERNAL_ERROR)) from None

    return guarded


@app.command()
@_stage
def init(
    ctx: typer.Context,
    robot_file: Path = typer.Argument(..., help="The robot: a URDF (.urdf) or an MJCF (.xml)."),
    out: Path = typer.Option(..., "--out", "-o", help="Scene folder to write scene.xml, scene.yaml and meshes/ into."),
    ee_link: Optional[str] = typer.Option(None, "--ee-link", help="Link (body) the end-effector site goes on (default: the last link)."),
    srdf: Optional[Path] = typer.Option(None, "--srdf", help="An SRDF whose disable_collisions pairs are ignored too."),
    seed: int = typer.Option(1, help="Seed of the random configurations (self-collision matrix, home search)."),
    samples: int = typer.Option(10000, help="Random configurations the self-collision matrix samples."),
) -> None:
    """A scene folder from a robot: MuJoCo compiles it; joints, end-effector site, free home, self-collision matrix."""
    from cpmp_cli.motion.robot_init import run_init

    if samples < 1:
        raise typer.BadParameter("must be at least 1", param_hint="--samples")
    result = run_init(robot_file, out, ee_link=ee_link, srdf=srdf, seed=seed, samples=samples)
    ignored = ", ".join(f"{n} {why}" for why, n in sorted(result.ignored.items())) or "none"
    _say(
        f"init: {len(result.joints)} joints ({', '.join(result.joints)}), end-effector on {result.ee_link}, home "
        + ("searched (the zero pose collides)" if result.home_searched else "the zero pose")
        + f"; {result.robot_pairs} link pairs, ignored: {ignored}; {result.meshes} mesh files; "
        f"{result.seconds:.1f} s; wrote {result.scene_dir}/scene.xml and scene.yaml"
    )
    for warning in result.warnings:
        _say(f"init: warning: {warning}")


@app.command()
@_stage
def explore(
    ctx: typer.Context,
    scene: Path = typer.Argument(..., help="Scene folder (with scene.yaml) or a scene .yaml file."),
    out: Path = typer.Option(Path("build"), "--out", "-o", help="Folder for tree.npz and explore.json."),
    budget: int = typer.Option(EXPLORE.budget, help="Tree states OMPL's RRT grows in each mode (the paper used 80000)."),
    seed: int = typer.Option(EXPLORE.seed, help="Seed of OMPL's random generator."),
    range_: float = typer.Option(EXPLORE.range, "--range", help="RRT's maximum extension in joint space, rad."),
    step: float = typer.Option(EXPLORE.step, help="Collision and label sampling step along motions, rad."),
    sampling: Sampling = typer.Option(
        Sampling(EXPLORE.sampling), help="uniform: OMPL's RRT as it is; adaptive: RRT biased toward IK goals in zones not touched yet."
    ),
    window: Optional[int] = typer.Option(
        None, help="States without a new label that end a mode's growth (default: derived from --budget and "
                   "--sampling, budget/4 uniform, budget/10 adaptive)."
    ),
    space: Space = typer.Option(Space(EXPLORE.space), help="c: grow a tree in C-space; ef: grow a graph over end-effector cells (paper §5)."),
    resolution: float = typer.Option(EXPLORE.resolution, help="--space ef: edge of a workspace cell, m."),
    workers: int = typer.Option(EXPLORE.workers, help="Processes exploring modes side by side; the artifacts do not depend on it."),
    executor: Executor = typer.Option(
        Executor(EXPLORE.executor), help="local: the --workers processes of this machine; ray: the same tasks on a Ray "
                                         "cluster (needs cpmp's ray extra; docs/ray.md), the same artifacts."),
    address: Optional[str] = typer.Option(
        None, help="--executor ray: the cluster's head, HOST:PORT (default: $RAY_ADDRESS, else the cluster "
                   "`ray start --head` started on this machine)."),
    connect_checks: int = typer.Option(
        EXPLORE.connect_checks, help="Validity checks per OMPL RRTConnect query that joins region pieces or lands a mode switch."),
    switch_tries: int = typer.Option(
        EXPLORE.switch_tries, help="Per mode switch: zone configurations tried per piece, and join targets tried per kind."),
    graft_patience: int = typer.Option(
        EXPLORE.graft_patience, min=1, help="Zone searches: when every query to a zone missed, one last query with this "
                                            "many times --connect-checks (1: none more)."),
    no_self_motion: bool = typer.Option(
        not EXPLORE.self_motion, "--no-self-motion",
        help="Mode switches: skip the IK self-motion (keeping the end-effector in the zone) that is tried when no "
             "label-keeping RRTConnect query lands, before a join across labels."),
    strict: bool = typer.Option(
        False, "--strict", help="Exit 8 when the completeness audit finds a gap (a finding of severity gap; "
                              "warnings and notes do not count; the artifacts are still written)."),
    time_limit: Optional[float] = typer.Option(
        None, help="Wall-clock seconds for the whole exploration (default: no limit); past it every phase stops and "
                   "explore saves what it has, stopped_by: time."),
    clearance: float = typer.Option(EXPLORE.clearance, callback=_clearance, help=CLEARANCE_HELP),
    max_modes: int = typer.Option(
        EXPLORE.max_modes, help="Modes explored at most (movable objects multiply them: docs/movable.md); the modes "
                                "left are listed in explore.json and audited."),
) -> None:
    """Explore the scene's C-space (OMPL's RRT) or EF-Space with MuJoCo collision checking; label every vertex."""
    from cpmp_cli.motion.audit import severity, summary_line, untouched_lines
    from cpmp_cli.errors import IncompleteExplorationError
    from cpmp_cli.motion.explore import run_explore

    settings = ExploreSettings(
        budget=budget, seed=seed, range=range_, step=step, sampling=sampling.value, window=window, space=space.value,
        resolution=resolution, workers=workers, executor=executor.value, address=address,
        connect_checks=connect_checks, switch_tries=switch_tries, graft_patience=graft_patience, self_motion=not no_self_motion, time_limit=time_limit,
        max_modes=max_modes, progress=True, clearance=clearance,
    )
    result = run_explore(scene, _writable(out), settings)
    report = result.report
    _say(
        f"explore: {report['states']} states, {report['edges']} edges "
        f"({report['label_changing_edges']} change labels) in {report['seconds']:.1f} s; "
        f"touched {len(report['touched'])}/{len(report['touched']) + len(report['unreachable'])} objects"
        + ("" if report["saturated"] else " (stopped by the time limit: what was found is saved)"
           if report["stopped_by"] == "time" else " (not saturated: raise --budget)")
    )
    for line in untouched_lines(report["audit"], report["unreachable"]):
        _say(f"explore: never touched: {line}")
    if not report["audit"]["complete"]:
        _say(f"explore: warning: {summary_line(report['audit'])}")
    elif any(severity(f) == "warning" for f in report["audit"]["findings"]):
        _say(f"explore: audit: {summary_line(report['audit'])}")
    if strict and not report["audit"]["complete"]:
        raise IncompleteExplorationError(f"{result.report_path}: --strict: {summary_line(report['audit'])}")


@app.command()
@_stage
def extract(
    ctx: typer.Context,
    tree: Path = typer.Argument(..., help="tree.npz written by explore."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for kb_m.json and kb_m.pddl (default: the tree's)."),
) -> None:
    """Algorithm 3: regions and the actions between them (KB_M) from the explored graph."""
    from cpmp_cli.symbolic.extract import run_extract

    record = run_extract(tree, _writable(out or tree.parent))
    _say(
        f"extract: {len(record['regions'])} regions, {len(record['actions'])} actions "
        f"from {record['label_changing_edges']} label-changing edges"
    )


@app.command()
@_stage
def merge(
    ctx: typer.Context,
    kb_m: Path = typer.Argument(..., help="kb_m.json written by extract."),
    kb: Path = typer.Option(..., "--kb", help="Knowledge base of objects (KB_O), e.g. kb/phone.yaml."),
    task: str = typer.Option(..., "--task", help="Task name in the tasks file."),
    tasks: Optional[Path] = typer.Option(None, "--tasks", help="Tasks file (default: the KB's path with .tasks.yaml)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for domain.pddl, problem.pddl, merge.json (default: kb_m.json's)."),
    flavour: Flavour = typer.Option(Flavour("strips"), help="strips (every planner reads it) or adl (:derived, negative preconditions)."),
    naive: bool = typer.Option(
        False, "--naive", help="The naive hierarchical encoding: KB_O alone, every object assumed reachable (no KB_M motions)."
    ),
    time_limit: Optional[float] = typer.Option(
        None, help="Wall-clock limit in seconds (default: no limit); when it runs out: exit 5, nothing written."
    ),
    prune: bool = typer.Option(
        False, "--prune", help="Drop actions no reachable state can use (exact search when small, else delete relaxation)."
    ),
) -> None:
    """Γ(KB_M, KB_O): compile KB_M and the knowledge base into PDDL for one task."""
    from cpmp_cli.symbolic.merge import run_merge
    from cpmp_cli.processes import time_limit as limited

    tasks_path = tasks or kb.with_name(kb.name.removesuffix(".yaml") + ".tasks.yaml")
    with limited(_time_limit(time_limit)):
        result = run_merge(kb_m, kb, tasks_path, task, _writable(out or kb_m.parent), flavour=flavour.value, naive=naive, prune=prune)
    _say(result.summary())
    for rule, reason in result.dropped:
        _say(f"merge: dropped rule {rule}: {reason}")


@app.command()
@_stage
def partition(
    ctx: typer.Context,
    domain: Path = typer.Argument(..., help="domain.pddl written by merge."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for partition.json, partition.dot, partition.png (default: the domain's)."),
    heuristic: Heuristic = typer.Option(Heuristic("min-fill"), help="Elimination heuristic (networkx): min-fill or min-degree."),
    places: Optional[Path] = typer.Option(
        None, "--places",
        help="Geometry-guided: kb_m.json or a cpmp.places file; eliminates region by region (Fig. 2's rooms).",
    ),
    problem: Optional[Path] = typer.Option(
        None, "--problem", help="For STRIPS PDDL beyond cpmp's own (types, parameters): the problem to ground it with."
    ),
) -> None:
    """PartitionKBtoTree: tree-decompose the domain's interaction graph; assign each action to a node."""
    from cpmp_cli.artifacts.files import check_member
    from cpmp_cli.planning.partition import run_partition

    check_member(domain)  # merge's domain.pddl, not one left from another merge
    result = run_partition(domain, _writable(out or domain.parent), heuristic.value, places, problem=problem)
    _say(result.summary())
    if result.png_skipped:
        _say(f"partition: no picture ({result.png_skipped}); partition.dot is written")


@app.command()
@_stage
def plan(
    ctx: typer.Context,
    domain: Path = typer.Argument(..., help="domain.pddl written by merge."),
    problem: Optional[Path] = typer.Argument(None, help="problem.pddl (default: beside the domain)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for plan.txt (default: the domain's)."),
    planner: str = typer.Option(
        "fd", parser=_planner, metavar="<name|up:name>",
        help="fd (Fast Downward), factored (Algorithm 4), external (see --command) or up:NAME"
        " (a unified-planning engine: up:pyperplan, up:tamer, up:enhsp, up:lpg, up:symk, ...).",
    ),
    command: Optional[str] = typer.Option(
        None, help="External planner command with {domain} {problem} {plan} placeholders."
    ),
    plan_file: Optional[str] = typer.Option(
        None, "--plan-file",
        help="external: the file the planner writes instead of {plan}, in its working folder"
        " ({problem} and {domain} allowed: '{problem}.soln' for pyperplan).",
    ),
    time_limit: float = typer.Option(300.0, help="Wall-clock limit for the whole stage: reading, planning, validating (s)."),
    fd_alias: str = typer.Option("lama-first", help="Fast Downward alias."),
    optimal: bool = typer.Option(
        False, "--optimal", help="An optimal plan: Fast Downward's seq-opt-lmcut (STRIPS flavour), or an optimal up:NAME engine.",
    ),
    validator: Validator = typer.Option(
        Validator("auto"), help="auto (cpmp's simulator for cpmp's files, Fast Downward's translator for other PDDL), cpmp, fd or up (unified-planning's validator).",
    ),
    partition_file: Optional[Path] = typer.Option(
        None, "--partition",
        help="factored: partition.json (default: beside the domain if there, else computed with min-fill).",
    ),
    depth: int = typer.Option(DEFAULT_DEPTH, help="factored: segments per node and parent."),
    why_budget: float = typer.Option(
        30.0, help="Seconds why-not may spend re-planning relaxed variants of a task proven unsolvable (0: none)."
    ),
) -> None:
    """Solve the merged task with Fast Downward, the factored planner or any PDDL planner; validate; write plan.txt."""
    from cpmp_cli.planning.plan import process_start, run_plan

    if planner != "factored" and (partition_file is not None or _given(ctx, "depth")):
        raise typer.BadParameter("--partition and --depth are options of --planner factored", param_hint="--planner")
    if planner != "external" and plan_file is not None:
        raise typer.BadParameter("--plan-file is an option of --planner external", param_hint="--plan-file")
    if optimal and _given(ctx, "fd_alias"):
        raise typer.BadParameter("--optimal chooses Fast Downward's configuration; give --fd-alias or --optimal, not both", param_hint="--optimal")
    if planner == "fd" and _given(ctx, "fd_alias"):
        from cpmp_cli.planning.plan import fd_aliases

        if fd_alias not in fd_aliases():
            raise typer.BadParameter(f"unknown alias {fd_alias!r}; Fast Downward's are {', '.join(fd_aliases())}", param_hint="--fd-alias")
    if depth < 1:
        raise typer.BadParameter(f"expected a positive depth, got {depth}", param_hint="--depth")
    if not 0 <= why_budget < float("inf"):
        raise typer.BadParameter(f"expected a number of seconds, 0 or more, got {why_budget}", param_hint="--why-budget")
    problem = problem or domain.with_name("problem.pddl")
    if planner == "factored" and partition_file is None and domain.with_name("partition.json").is_file():
        partition_file = domain.with_name("partition.json")
    from cpmp_cli.artifacts.files import check_member

    for pddl_file in (domain, problem):
        check_member(pddl_file)  # the domain and problem one merge wrote together
    try:
        result = run_plan(
            domain, problem, _writable(out or domain.parent), planner=planner, command=command,
            time_limit=time_limit, fd_alias=fd_alias, partition=partition_file, depth=depth,
            optimal=optimal, validator=validator.value, plan_file=plan_file, started=process_start(),
        )
    except UnsolvableError:
        from cpmp_cli.planning.whynot import explain

        for line in explain(domain, problem, budget=why_budget):  # the reasons, in terms of the scene
            _say(f"cpmp plan: why: {line}")
        raise
    steps = f"{len(result.steps)} steps" + (" (optimal)" if result.optimal else "")
    _say(f"plan: {steps} from {result.planner} in {result.seconds:.2f} s, validated ({result.validator})")


@app.command()
@_stage
def decode(
    ctx: typer.Context,
    plan_file: Path = typer.Argument(..., metavar="PLAN", help="plan.txt written by plan."),
    scene: Path = typer.Option(..., "--scene", help="The scene folder explore was run on."),
    merge_json: Optional[Path] = typer.Option(None, "--merge", help="merge.json (default: beside the plan)."),
    kb_m: Optional[Path] = typer.Option(
        None, "--kb-m", help="kb_m.json (default: beside merge.json, else in its parent folder, where make puts it)."),
    tree: Optional[Path] = typer.Option(None, "--tree", help="tree.npz (default: beside kb_m.json)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for path.json and replay.json (default: the plan's)."),
    time_limit: Optional[float] = typer.Option(
        None, help="Wall-clock limit in seconds (default: no limit); when it runs out: exit 5, nothing written."
    ),
    clearance: Optional[float] = typer.Option(
        None, callback=_clearance, help="The clearance to decode and replay with, m (default: the one tree.npz was "
        "explored with, recorded in it); a different value is refused (exit 3): explore again with it."),
) -> None:
    """Turn the plan into a joint-space path on the graph, smooth and time it, and replay it in MuJoCo."""
    from cpmp_cli.replay.decode import DecodeInputs, run_decode
    from cpmp_cli.processes import time_limit as limited

    merge_json = merge_json or plan_file.with_name("merge.json")
    kb_m = kb_m or _beside_or_above(merge_json, "kb_m.json", "--kb-m")
    tree = tree or kb_m.with_name("tree.npz")
    inputs = DecodeInputs(plan=plan_file, merge=merge_json, kb_m=kb_m, tree=tree, scene=scene, clearance=clearance)
    with limited(_time_limit(time_limit)):
        result = run_decode(inputs, _writable(out or plan_file.parent))
    replay, before, after = result.replay, result.smoothing["before"], result.smoothing["after"]
    _say(
        f"decode: {replay['steps']} steps, {replay['states_checked']} states replayed, "
        f"{replay['collisions']} collisions, {len(replay['events'])} events, ok={str(replay['ok']).lower()}; "
        f"smoothed {before['length']:.2f} -> {after['length']:.2f} rad, "
        f"timed {before['duration']:.1f} -> {after['duration']:.1f} s"
    )


def _beside_or_above(anchor: Path, name: str, option: str) -> Path:
    """``name`` beside ``anchor`` or in its parent folder (``merge --out <tree dir>/<task>``), else a usage error."""
    places = [anchor.with_name(name), anchor.parent.parent / name]
    if not anchor.is_file():
        return places[0]  # the anchor's own reader says what is missing first
    for place in places:
        if place.is_file():
            return place
    raise typer.BadParameter(f"no {name} in {places[0].parent} or {places[1].parent}; name it with {option}",
                             param_hint=option)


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
    ctx: typer.Context,
    path_file: Path = typer.Argument(..., metavar="PATH", help="path.json written by decode."),
    scene: Path = typer.Option(..., "--scene", help="The scene folder explore was run on."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Folder for replay.mp4 and keyframes.png (default: the path's)."),
    width: int = typer.Option(640, help="Frame width in pixels (even)."),
    height: int = typer.Option(480, help="Frame height in pixels (even)."),
    fps: float = typer.Option(30.0, min=1.0, max=120.0, help="Frames per second of the video."),
    rate: float = typer.Option(1.0, min=0.01, help="Playback rate of the path's timed trajectory (2: twice as fast)."),
    speed: float = typer.Option(3.0, min=0.01, help="A path without a timed trajectory: joint-space speed, rad/s (door joints included)."),
    hold: float = typer.Option(0.5, min=0.0, help="Seconds the video holds the pose at each step's end."),
    plane: Optional[Plane] = typer.Option(None, help="The scene's main plane: xy (seen top-down), yz or xz (default: chosen from the zones)."),
    azimuth: Optional[float] = typer.Option(None, help="Camera azimuth, degrees (default: chosen from the scene)."),
    elevation: Optional[float] = typer.Option(None, help="Camera elevation, degrees, negative looks down (default: chosen from the scene)."),
    distance: Optional[float] = typer.Option(None, min=0.01, help="Camera distance from the point it looks at, m (default: chosen from the scene)."),
    lookat: Optional[str] = typer.Option(None, help="The point the camera looks at, x,y,z in m (default: chosen from the scene)."),
) -> None:
    """Render the decoded path in MuJoCo (offscreen, EGL or OSMesa): replay.mp4 and keyframes.png."""
    from cpmp_cli.pictures import gl

    settings_args = dict(
        width=_even_pixels(width, "--width"), height=_even_pixels(height, "--height"), fps=fps, speed=speed,
        rate=rate, hold=hold, plane=plane and plane.value, azimuth=azimuth, elevation=elevation, distance=distance, lookat=_lookat(lookat),
    )
    backend = gl.choose_backend()  # before anything imports MuJoCo
    from cpmp_cli.pictures.render import RenderSettings, run_render

    result = run_render(path_file, scene, _writable(out or path_file.parent), RenderSettings(**settings_args))
    cam = result.camera
    _say(
        f"render: {result.frames} frames ({result.frames / fps:.1f} s at {fps:g} fps, "
        + (f"the timed trajectory at rate {rate:g}" if result.timed else f"untimed path at {speed:g} rad/s")
        + f") and {result.keyframe_count} key frames "
        f"in {result.seconds:.1f} s ({1000 * result.seconds_per_frame:.1f} ms a frame, {backend}); camera azimuth "
        f"{cam.azimuth:g}, elevation {cam.elevation:g}, distance {cam.distance:.2f}; wrote {result.video} and {result.keyframes}"
    )


@picture_app.command("exploration")
@_stage
def picture_exploration(
    ctx: typer.Context,
    tree: Path = typer.Argument(..., metavar="TREE", help="tree.npz written by explore."),
    scene: Path = typer.Option(..., "--scene", help="The scene folder explore was run on."),
    path_file: Optional[Path] = typer.Option(None, "--path", help="A decoded path.json to draw on top."),
    kb_m: Optional[Path] = typer.Option(None, "--kb-m", help="kb_m.json to check regions against (default: beside the tree, if there)."),
    plane: Optional[Plane] = typer.Option(None, help="The plane to project onto, xy, yz or xz (default: chosen from the zones)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="The PNG to write (default: exploration.png beside the tree)."),
) -> None:
    """The exploration as a PNG, one panel per mode: the graph's vertices coloured by region, the path on top."""
    from cpmp_cli.pictures import figures

    beside = tree.with_name("kb_m.json")
    inputs = figures.ExplorationInputs(
        tree=tree, scene=scene, kb_m=kb_m or (beside if beside.is_file() else None), path=path_file,
        plane=plane and plane.value,
    )
    target = out or tree.with_name(figures.EXPLORATION_FILE)
    _writable(target.parent)
    panels = figures.exploration_picture(inputs, target)
    _say(f"picture: {len(panels)} mode panel(s) of the exploration" + (" with the path" if path_file else "") + f" in {target}")


@picture_app.command("partition")
@_stage
def picture_partition(
    ctx: typer.Context,
    partition: Path = typer.Argument(..., metavar="PARTITION", help="partition.json written by partition."),
    drawer: Drawer = typer.Option(Drawer("auto"), help="dot, matplotlib, or auto (dot for small trees when installed)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="The PNG to write (default: decomposition.png beside the partition)."),
) -> None:
    """The partition's tree decomposition as a PNG (Fig. 2): its nodes, their propositions and actions."""
    from cpmp_cli.pictures import figures

    target = out or partition.with_name(figures.DECOMPOSITION_FILE)
    _writable(target.parent)
    how = figures.partition_picture(partition, target, drawer.value)
    _say(f"picture: the decomposition drawn with {how} in {target}")


app.add_typer(picture_app, name="picture")


@app.command()
@_stage
def show(
    ctx: typer.Context,
    artifact: Path = typer.Argument(..., help="Any artifact: tree.npz, explore.json, kb_m.json, domain.pddl, problem.pddl, merge.json, partition.json, plan.txt, path.json, replay.json."),
) -> None:
    """Summarise an artifact: its counts, and its regions, actions, rules or steps as tables (rich on a terminal)."""
    import sys

    from cpmp_cli.pictures.show import describe, plain_text, print_rich

    report = describe(artifact)
    if sys.stdout.isatty():
        print_rich(report)
    else:
        typer.echo(plain_text(report), nl=False)


# The interruptions a running stage's handlers raised. Python drops an exception raised where it
# ignores errors (a weakref callback such as importlib's module-lock one, a __del__: "Exception
# ignored in ..."), and some libraries catch KeyboardInterrupt; a stage that then ran to its end is
# still ended as interrupted, its line saying that its files were written (bench/soak.py: 3 of
# 500 late signals to extract were lost so, the stage exiting 0).
_RAISED: list[KeyboardInterrupt] = []


def _on_sigint(signum, frame) -> None:
    _RAISED.append(KeyboardInterrupt())
    raise _RAISED[-1]


def _on_sigterm(signum, frame) -> None:
    _RAISED.append(StageInterrupted("SIGTERM"))
    raise _RAISED[-1]


@contextmanager
def _signals_end_the_stage():
    """While a stage runs, SIGINT and SIGTERM raise (``_stage`` makes them one line, exit 130).

    Outside it (parsing the command line, the interpreter's exit) the console
    script leaves both at the system's default, which ends the process at once
    and silently: there is nothing of a stage to stop or report yet, or any more.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    _RAISED.clear()
    _set_handlers(_on_sigint, _on_sigterm)
    try:
        yield
    finally:
        _set_handlers(*previous)
    if _RAISED:  # raised, then swallowed on the way: the stage was interrupted all the same
        raise _RAISED[0]


_STAGE_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _set_handlers(on_sigint, on_sigterm) -> None:
    """Swap SIGINT's and SIGTERM's handlers with both blocked: one arriving meanwhile meets the new handler.

    Unblocked, CPython's ``signal.signal`` has a window (its own check for pending signals done,
    its C handler still in place) in which a signal that arrives is handled later by the handler
    set by then: the default one at the stage's end, which CPython does not apply but drops with
    "Signal 15 ignored due to race condition". Blocked, the signal waits: the stage's handler
    raises as ever, the default one ends the process as any signal before or after a stage does.
    """
    held = signal.pthread_sigmask(signal.SIG_BLOCK, _STAGE_SIGNALS)
    try:
        signal.signal(signal.SIGINT, on_sigint)
        signal.signal(signal.SIGTERM, on_sigterm)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def _time_limit(value: Optional[float], name: str = "--time-limit") -> Optional[float]:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise typer.BadParameter(f"expected a positive number of seconds, got {value}", param_hint=name)
    return value


def _writable(folder: Path) -> Path:
    """The output folder, refused before any work when it cannot be written (exit 3)."""
    from cpmp_cli.artifacts.files import check_output_folder

    check_output_folder(folder)
    return folder


def main() -> None:
    """Run the command line (``cpmp_cli.__main__.main``, the console script, calls it).

    SIGTERM (``kill``, a supervisor, ``timeout``) ends a stage the way Ctrl-C
    does: one line, exit 130, children ended, nothing half-written
    (``_signals_end_the_stage``); before and after the stage both have their
    default effect (no Python traceback for a Ctrl-C while parsing options).
    ``__main__`` sets them so before importing this module; setting them here
    again serves a console script installed before the entry point moved there.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    app()
