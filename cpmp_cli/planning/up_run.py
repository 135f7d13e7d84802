"""unified-planning, in a child process of ``cpmp plan``: its engines (``--planner up:NAME``) and its validator.

UP takes about 1-2 s to import and its PDDL reader minutes on domains of
thousands of actions, so it never runs in the CLI's own process: plan.py
starts ``python -m cpmp_cli.planning.up_run solve|validate ...`` on a leash, under the
remaining ``--time-limit``, and reads the JSON status this module writes::

    {"status": "solved", "engine": "...", "optimal": true}
    {"status": "unsolvable" | "timeout" | "memout" | "unsupported" | "error" | "input" | "unknown-engine",
     "message": "...", "where": "..."}
    {"status": "valid"} | {"status": "invalid", "message": "..."}

The functions are importable too (the tests call ``load_task`` and
``plan_failure`` directly).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from cpmp_cli.errors import InputError

if TYPE_CHECKING:
    from unified_planning.model import Problem

# UP's result statuses, as cpmp's JSON statuses (plan.py maps them to exit codes).
_STATUS = {
    "SOLVED_SATISFICING": "solved",
    "SOLVED_OPTIMALLY": "solved",
    "UNSOLVABLE_PROVEN": "unsolvable",
    "UNSOLVABLE_INCOMPLETELY": "incomplete",
    "TIMEOUT": "timeout",
    "MEMOUT": "memout",
    "INTERNAL_ERROR": "error",
    "UNSUPPORTED_PROBLEM": "unsupported",
    "INTERMEDIATE": "error",
}


def _quiet_environment():
    from unified_planning.shortcuts import get_environment

    environment = get_environment()
    environment.credits_stream = None  # UP prints a banner on stdout otherwise
    return environment


def load_task(domain: Path, problem: Path) -> "Problem":
    """Parse the two PDDL files with unified-planning; InputError names the bad file."""
    from unified_planning.io import PDDLReader

    _quiet_environment()
    for path in (domain, problem):
        if not Path(path).is_file():
            raise InputError(path, "no such file (expected a PDDL file)")
    # PDDLReader's errors do not say which file they are in: parse the domain
    # alone first, so an error in the second parse belongs to the problem.
    _parse_pddl(domain, lambda: PDDLReader().parse_problem(str(domain)))
    return _parse_pddl(problem, lambda: PDDLReader().parse_problem(str(domain), str(problem)))


def _parse_pddl(path: Path, parse: Callable[[], "Problem"]) -> "Problem":
    try:
        return parse()
    # PDDLReader raises SyntaxError, pyparsing's ParseException, UP's own
    # exceptions, KeyError...: any of them means this file is not PDDL UP reads.
    except Exception as exc:  # noqa: BLE001
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(path, f"unified-planning's reader cannot parse it as PDDL: {detail}") from None


# --------------------------------------------------------------------------- validation


def plan_failure(task: "Problem", steps: tuple[str, ...]) -> str | None:
    """Why ``steps`` do not solve ``task`` (first failing step or unmet goals), or None."""
    from unified_planning.plans import SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    instances = []
    for number, step in enumerate(steps, start=1):
        instance = _action_instance(task, step)
        if isinstance(instance, str):
            return f"step {number} ({step}): {instance}"
        instances.append(instance)
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(task, SequentialPlan(instances))
    if result.status.name == "VALID":
        return None
    return _describe_invalid(result, instances, steps)


def _action_instance(task: "Problem", step: str):
    """The UP ActionInstance for ``step``, or a string saying why there is none."""
    from unified_planning.exceptions import UPException
    from unified_planning.plans import ActionInstance

    name, *args = step.split()
    if not task.has_action(name):
        return f"the domain has no action {name!r}"
    action = task.action(name)
    if len(args) != len(action.parameters):
        return f"action {name!r} takes {len(action.parameters)} arguments, the plan gives {len(args)}"
    unknown = [arg for arg in args if not task.has_object(arg)]
    if unknown:
        return f"unknown object {unknown[0]!r}"
    try:
        return ActionInstance(action, [task.object(arg) for arg in args])
    except UPException as exc:  # an object of the wrong type
        return str(exc)


def _describe_invalid(result, instances: list, steps: tuple[str, ...]) -> str:
    messages = " ".join(m.message for m in (result.log_messages or []))
    reason = result.reason.name if result.reason is not None else result.status.name
    if reason == "INAPPLICABLE_ACTION":
        number = next(i for i, inst in enumerate(instances, 1) if inst is result.inapplicable_action)
        pre = re.search(r"Preconditions (\[.*\]) of", messages)
        why = f"preconditions {pre[1]} do not hold" if pre else messages
        return f"step {number} ({steps[number - 1]}) is not applicable: {why}"
    if reason == "UNSATISFIED_GOALS":
        goals = re.search(r"Goals (\[.*\]) are not", messages)
        return f"after all {len(steps)} steps the goals {goals[1] if goals else ''} do not hold"
    return f"{reason.lower()}: {messages}"


def _validate(args) -> dict:
    from cpmp_cli.artifacts.plan_file import read_plan

    failure = plan_failure(load_task(args.domain, args.problem), read_plan(args.plan))
    return {"status": "valid"} if failure is None else {"status": "invalid", "message": failure}


# --------------------------------------------------------------------------- engines


def oneshot_engines() -> list[str]:
    """Names of the installed engines UP can use as a OneshotPlanner."""
    from unified_planning.engines.mixins.oneshot_planner import OneshotPlannerMixin

    factory = _quiet_environment().factory
    return sorted(
        name for name in factory.engines
        if isinstance(factory.engine(name), type) and issubclass(factory.engine(name), OneshotPlannerMixin)
    )


def _solve(args) -> dict:
    from unified_planning.engines import OptimalityGuarantee
    from unified_planning.model.metrics import MinimizeSequentialPlanLength
    from unified_planning.shortcuts import OneshotPlanner

    engines = oneshot_engines()
    if args.engine not in engines:
        return {"status": "unknown-engine", "message": f"no unified-planning OneshotPlanner engine {args.engine!r}"
                f" is installed; installed: {', '.join(engines)}"}
    engine_class = _quiet_environment().factory.engine(args.engine)
    if args.optimal and not engine_class.satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY):
        optimal = [name for name in engines if _quiet_environment().factory.engine(name).satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY)]
        return {"status": "not-optimal", "message": f"engine {args.engine!r} guarantees no optimal plans;"
                f" optimal ones installed: {', '.join(optimal)}"}
    task = load_task(args.domain, args.problem)
    if args.optimal:  # cpmp's actions have unit cost: optimal means shortest
        task.add_quality_metric(MinimizeSequentialPlanLength())
    with OneshotPlanner(name=args.engine) as planner:
        if not planner.supports(task.kind):
            return {"status": "unsupported", "message": f"engine {args.engine!r} does not support this task's features"
                    f" ({', '.join(sorted(_features(task.kind) - _features(planner.supported_kind())))})"}
        result = planner.solve(task, timeout=args.timeout)
    status = _STATUS.get(result.status.name, "error")
    record = {"status": status, "engine": args.engine, "up_status": result.status.name}
    if status != "solved":
        logs = " ".join(" ".join(m.message.split()) for m in (result.log_messages or []))
        record["message"] = f"unified-planning engine {args.engine!r}: {result.status.name}" + (f": {logs[-300:]}" if logs else "")
        return record
    _write_plan(result.plan, args.plan)
    record["optimal"] = result.status.name == "SOLVED_OPTIMALLY"
    return record


def _features(kind) -> set[str]:
    return {feature for feature in kind.features}


def _write_plan(plan, path: Path) -> None:
    """The plan in plain IPC form, one ``(action arg ...)`` line a step."""
    from unified_planning.plans import SequentialPlan

    if not isinstance(plan, SequentialPlan):
        raise ValueError(f"a {type(plan).__name__} is not a sequential plan")
    lines = []
    for instance in plan.actions:
        words = [instance.action.name] + [str(p.object().name if p.is_object_exp() else p) for p in instance.actual_parameters]
        lines.append("(" + " ".join(words) + ")")
    Path(path).write_text("".join(line + "\n" for line in lines), encoding="utf-8")


# --------------------------------------------------------------------------- entry point


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m cpmp_cli.planning.up_run")
    sub = parser.add_subparsers(dest="command", required=True)
    solve = sub.add_parser("solve")
    solve.add_argument("engine")
    validate = sub.add_parser("validate")
    for command in (solve, validate):
        command.add_argument("domain", type=Path)
        command.add_argument("problem", type=Path)
        command.add_argument("plan", type=Path)
        command.add_argument("status", type=Path)
    solve.add_argument("--optimal", action="store_true")
    solve.add_argument("--timeout", type=float, default=None)
    args = parser.parse_args(argv)
    try:
        record = _solve(args) if args.command == "solve" else _validate(args)
    except InputError as exc:
        record = {"status": "input", "where": exc.where, "message": exc.detail}
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        record = {"status": "error", "message": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
    args.status.write_text(json.dumps(record), encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1:])
