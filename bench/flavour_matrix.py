"""Which tools read and solve each PDDL flavour cpmp writes: parses / solves / valid.

The files: one small exploration of the phone scene and one of the glasshouse
(explore + extract with the budgets below), merged for one task each in every
flavour ``cpmp merge`` writes: ``strips`` (the default), ``adl``, both with
``--naive``, and ``strips --prune``.

The tools, all installed from PyPI and run offline:

- parsers: unified-planning's PDDLReader, pyperplan (parse + ground), the
  ``pddl`` package, tarski, Fast Downward's translator (parse + ground, as
  ``cpmp_cli.pddl.reader.ground_with_fast_downward`` calls it);
- planners: Fast Downward lama-first and ``astar(lmcut())`` (optimal; no axioms
  allowed), pyperplan (gbf, h^FF), every unified-planning OneshotPlanner engine
  that is installed (through UP's own API on UP's parse), cpmp's factored planner.

A plan is *valid* when unified-planning's validator accepts it on the same
files; where UP cannot read them (``:derived``), cpmp's own simulator
(cpmp_cli.pddl.task.simulate) on cpmp's reader's task decides, and the cell says so.

    .venv/bin/python -m bench.flavour_matrix            # writes bench/results/flavour_matrix.{csv,json,md,png}
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import subprocess
import tempfile
from pathlib import Path

from bench.common import (
    RESULTS, ROOT, machine, pyplot, run_cpmp, run_factored, save_figure, say, utc_now, write_csv, write_json,
    write_text
)
from cpmp_cli.artifacts.plan_file import parse_plan_text
from cpmp_cli.planning.plan import call_fast_downward

SCENES = {  # name -> (scene folder, knowledge base, task, explore budget)
    "phone": ("scenes/phone", "kb/phone.yaml", "call_all", 8000),
    "glasshouse": ("scenes/glasshouse", "kb/glasshouse.yaml", "water_and_light", 7000),
}
FLAVOURS = {  # label -> merge options
    "strips": [],
    "adl": ["--flavour", "adl"],
    "strips-naive": ["--naive"],
    "adl-naive": ["--flavour", "adl", "--naive"],
    "strips-pruned": ["--prune"],
}
TIME_LIMIT = 120


def build_files(build: Path) -> list[tuple[str, str, Path]]:
    """(scene, flavour, folder with domain.pddl and problem.pddl) for every combination."""
    out = []
    for scene, (folder, kb, task, budget) in SCENES.items():
        run = build / scene
        if not (run / "kb_m.json").is_file():
            run_cpmp("explore", ROOT / folder, "--out", run, "--budget", budget, "--seed", 1)
            run_cpmp("extract", run / "tree.npz")
        for flavour, options in FLAVOURS.items():
            target = run / flavour
            run_cpmp("merge", run / "kb_m.json", "--kb", ROOT / kb, "--task", task, "--out", target, *options)
            out.append((scene, flavour, target))
    return out


# --------------------------------------------------------------------------- parsers


def parse_up(d: Path, p: Path) -> None:
    from unified_planning.io import PDDLReader

    PDDLReader().parse_problem(str(d), str(p))


def parse_pyperplan(d: Path, p: Path) -> None:
    from pyperplan.grounding import ground
    from pyperplan.pddl.parser import Parser

    parser = Parser(str(d), str(p))
    ground(parser.parse_problem(parser.parse_domain()))


def parse_pddl_package(d: Path, p: Path) -> None:
    import pddl

    pddl.parse_domain(str(d))
    pddl.parse_problem(str(p))


def parse_tarski(d: Path, p: Path) -> None:
    from tarski.io import PDDLReader

    reader = PDDLReader(raise_on_error=True)
    reader.parse_domain(str(d))
    reader.parse_instance(str(p))


def parse_fd(d: Path, p: Path) -> None:
    from cpmp_cli.pddl.reader import ground_with_fast_downward

    ground_with_fast_downward(d, p)


PARSERS = {"unified-planning": parse_up, "pyperplan": parse_pyperplan, "pddl (package)": parse_pddl_package,
           "tarski": parse_tarski, "fd translator": parse_fd}


# --------------------------------------------------------------------------- planners (each returns steps or None)


def _fd(d: Path, p: Path, alias: str | None, options: tuple[str, ...] = ()) -> list[str]:
    """Fast Downward's driver as cpmp plan runs it (public runner), under TIME_LIMIT; its last line if it fails."""
    with tempfile.TemporaryDirectory(prefix="cpmp-matrix-fd-") as tmp:
        run = call_fast_downward(d, p, Path(tmp), alias, TIME_LIMIT, options)
        if run.returncode != 0 or run.plan is None:
            raise RuntimeError(run.stdout.strip().splitlines()[-1] if run.stdout.strip() else f"exit {run.returncode}")
        return list(parse_plan_text(run.plan.read_text(), "fd"))


def plan_fd_lama(d, p):
    return _fd(d, p, "lama-first")


def plan_fd_lmcut(d, p):
    return _fd(d, p, None, ("--search", "astar(lmcut())"))


def plan_pyperplan(d, p):
    from pyperplan.planner import HEURISTICS, SEARCHES, search_plan

    plan = search_plan(str(d), str(p), SEARCHES["gbf"], HEURISTICS["hff"])
    return None if plan is None else [op.name.strip("()") for op in plan]


def plan_factored(d, p):
    with tempfile.TemporaryDirectory(prefix="cpmp-matrix-factored-") as tmp:
        outcome = run_factored(Path(d), Path(p), Path(tmp) / "plan", TIME_LIMIT)
        if outcome["status"] != "solved":
            raise RuntimeError(outcome.get("message", outcome["status"]))
        return list(parse_plan_text((Path(tmp) / "plan").read_text(), "factored"))


def up_engine(name: str):
    def plan(d, p):
        from unified_planning.io import PDDLReader
        from unified_planning.shortcuts import OneshotPlanner

        problem = PDDLReader().parse_problem(str(d), str(p))
        with OneshotPlanner(name=name) as planner:
            result = planner.solve(problem, timeout=TIME_LIMIT)
        if result.plan is None:
            raise RuntimeError(str(result.status).split(".")[-1])
        return [str(a).replace("(", " ").replace(")", " ").replace(",", " ").split() for a in result.plan.actions]

    return plan


def installed_up_engines() -> list[str]:
    from unified_planning.shortcuts import get_environment

    factory = get_environment().factory
    names = []
    # pyperplan-opt is left out: it ignores the timeout and its blind search runs for hours on the glasshouse
    for name in ("fast-downward", "fast-downward-opt", "pyperplan", "symk", "enhsp", "tamer", "lpg"):
        try:
            factory.engine(name)
        except Exception:  # noqa: BLE001 - not installed
            continue
        names.append(name)
    return names


# --------------------------------------------------------------------------- validation


def validate(d: Path, p: Path, steps: list) -> tuple[bool, str]:
    # imported outside the try: a moved function must fail the bench, not quietly hand every cell to cpmp
    from cpmp_cli.planning.up_run import load_task, plan_failure

    steps = [" ".join(s) if isinstance(s, list) else s for s in steps]
    try:
        task = load_task(d, p)
    except Exception:  # noqa: BLE001 - UP cannot read it: cpmp's simulator
        from cpmp_cli.pddl.task import simulate
        from cpmp_cli.pddl.reader import read_task

        return simulate(read_task(d, p), steps).ok, "cpmp simulate"
    return plan_failure(task, tuple(steps)) is None, "unified-planning"


def _quiet(call, *args):
    logging.disable(logging.CRITICAL)
    with contextlib.redirect_stdout(io.StringIO()):
        return call(*args)


def measure(files: list[tuple[str, str, Path]]) -> list[dict]:
    planners = {"fd lama-first": plan_fd_lama, "fd astar(lmcut())": plan_fd_lmcut, "pyperplan gbf hff": plan_pyperplan,
                "cpmp factored": plan_factored}
    planners.update({f"up:{name}": up_engine(name) for name in installed_up_engines()})
    rows = []
    for scene, flavour, folder in files:
        d, p = folder / "domain.pddl", folder / "problem.pddl"
        requirements = next((line.strip() for line in d.read_text().splitlines() if ":requirements" in line), "")
        for tool, parse in PARSERS.items():
            row = {"scene": scene, "flavour": flavour, "requirements": requirements, "tool": tool, "kind": "parser"}
            try:
                _quiet(parse, d, p)
                row["parses"] = True
            except Exception as exc:  # noqa: BLE001 - the tool's own verdict
                row.update(parses=False, message=f"{type(exc).__name__}: {str(exc)[:160]}")
            rows.append(row)
        for tool, plan in planners.items():
            row = {"scene": scene, "flavour": flavour, "requirements": requirements, "tool": tool, "kind": "planner"}
            try:
                steps = _quiet(plan, d, p)
                row["solves"] = steps is not None
                if steps is not None:
                    row["plan_length"] = len(steps)
                    row["valid"], row["validator"] = validate(d, p, steps)
            except Exception as exc:  # noqa: BLE001
                row.update(solves=False, message=f"{type(exc).__name__}: {str(exc)[:160]}")
            rows.append(row)
            say(f"{scene} {flavour} {tool}: {row.get('solves')} {row.get('valid', '')} {row.get('message', '')[:80]}")
    return rows


# --------------------------------------------------------------------------- outputs


def _cell(row: dict) -> str:
    if row["kind"] == "parser":
        return "parses" if row["parses"] else "no"
    if not row["solves"]:
        return "no"
    mark = "valid" if row["valid"] else "INVALID"
    return f"{mark} ({row['plan_length']})" + ("*" if row["validator"] != "unified-planning" else "")


def markdown(rows: list[dict]) -> str:
    columns = list(dict.fromkeys((r["scene"], r["flavour"]) for r in rows))
    tools = list(dict.fromkeys(r["tool"] for r in rows))
    lines = ["| tool | " + " | ".join(f"{s} {f}" for s, f in columns) + " |", "|---|" + "---|" * len(columns)]
    for tool in tools:
        cells = {(r["scene"], r["flavour"]): r for r in rows if r["tool"] == tool}
        lines.append(f"| {tool} | " + " | ".join(_cell(cells[c]) for c in columns) + " |")
    lines += ["", "Requirements of each file:", ""]
    for s, f in columns:
        req = next(r["requirements"] for r in rows if (r["scene"], r["flavour"]) == (s, f))
        lines.append(f"- {s} {f}: `{req}`")
    reasons = sorted({(r["tool"], r["message"].split(":")[0] + ": " + r["message"].split(":", 1)[1][:90])
                      for r in rows if r.get("message")})
    if reasons:
        lines += ["", "Why not (the tool's own words):", ""]
        lines += [f"- {tool}: {message.strip()}" for tool, message in reasons]
    lines += ["", "(n): plan length. *: validated by cpmp's simulator (unified-planning cannot read the file)."]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    plt = pyplot()
    columns = list(dict.fromkeys((r["scene"], r["flavour"]) for r in rows))
    tools = list(dict.fromkeys(r["tool"] for r in rows))
    grid = []
    for tool in tools:
        cells = {(r["scene"], r["flavour"]): r for r in rows if r["tool"] == tool}
        grid.append([2 if _cell(cells[c]).startswith(("parses", "valid")) else (1 if "INVALID" in _cell(cells[c]) else 0)
                     for c in columns])
    fig, ax = plt.subplots(figsize=(1.1 * len(columns) + 3, 0.42 * len(tools) + 1.5))
    ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=2, aspect="auto")
    ax.set_xticks(range(len(columns)), [f"{s}\n{f}" for s, f in columns], fontsize=7)
    ax.set_yticks(range(len(tools)), tools, fontsize=8)
    for i, tool in enumerate(tools):
        cells = {(r["scene"], r["flavour"]): r for r in rows if r["tool"] == tool}
        for j, c in enumerate(columns):
            ax.text(j, i, _cell(cells[c]).split(" (")[0], ha="center", va="center", fontsize=6)
    ax.set_title("cpmp's PDDL flavours: parses / solves with a valid plan (green) / no (red)")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", type=Path, default=ROOT / "build" / "flavour_matrix")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    rows = measure(build_files(args.build))
    args.out.mkdir(parents=True, exist_ok=True)
    columns = ["scene", "flavour", "tool", "kind", "parses", "solves", "valid", "validator", "plan_length",
               "requirements", "message"]
    write_csv(args.out / "flavour_matrix.csv", rows, columns, extra="ignore")
    git = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    record = {"settings": {"scenes": SCENES, "flavours": FLAVOURS, "git": git, "finished": utc_now()},
              "machine": machine(), "rows": rows}
    write_json(args.out / "flavour_matrix.json", record, sort_keys=True)
    write_text(args.out / "flavour_matrix.md", markdown(rows))
    plot(rows, args.out / "flavour_matrix.png")
    print(markdown(rows))


if __name__ == "__main__":
    main()
