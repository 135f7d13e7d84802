"""The classical domains shipped by the PyPI package ``pddlgym``: Fast Downward, ``cpmp plan`` and the factored planner.

For every domain pddlgym registers (the ``("name", {...})`` list of its
``__init__.py``, read as text: importing pddlgym would import gym) that has a
domain file and a folder of problems, the first ``--problems`` problems (in
natural order) are run, each planner as a subprocess under the same wall-clock
limit:

- ``fd``: Fast Downward's driver, alias lama-first (the baseline). A problem
  counts only if FD solves it within the limit; the others are listed with FD's
  outcome (unsolvable, limit, or "not STRIPS"/"unreadable" from its translator).
- ``cpmp plan``: the console script with its defaults (Fast Downward, then its
  validation), exactly as a user runs it on the two files; solved when it exits 0.
  What its reader and validator accept is the plan stage's (cpmp_cli/planning/plan.py) at
  the time of the run: the git revision is recorded.
- ``factored``: ``cpmp_cli.planning.factored.solve_files`` in a fresh process (what ``cpmp plan
  --planner factored`` runs): cpmp's own files as they are, any other STRIPS grounded by
  Fast Downward's translator, min-fill partition, Algorithm 4 at depth 8. Its
  summary gives the partition's width. Its plan is checked independently
  of Fast Downward and of cpmp: grounded by pyperplan and replayed; where
  pyperplan cannot read the files (negative preconditions), by
  unified-planning's validator; where neither reads them, by replaying it with
  cpmp's simulator on FD's grounding (which the planner used too: said so).

Wall seconds include each process's start-up; CPU seconds (user + system of
the reaped child) are recorded beside them, since the machine may be shared.
Nothing here asserts on time.

    .venv/bin/python -m bench.pddlgym_domains                         # 2 problems per domain, 60 s limit
    .venv/bin/python -m bench.pddlgym_domains --domains blocks hanoi --problems 5

Writes into --out (default bench/results/): pddlgym.csv, pddlgym.json, pddlgym.md, pddlgym.png.
pddlgym is installed by ``pip install --no-deps pddlgym`` (only its PDDL files are read).
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import tempfile
import time
from pathlib import Path

from bench.common import (
    RESULTS, children_cpu, cpmp_command, git_revision, machine, pyplot, run_factored, save_figure, say, utc_now,
    write_csv, write_json, write_text
)
from cpmp_cli.errors import LimitReachedError
from cpmp_cli.planning.plan import fast_downward_command, run_on_leash

_REGISTERED = re.compile(r'^\s*\("(?P<name>[a-z0-9_]+)",\s*\{', re.M)


def pddlgym_folder() -> Path:
    """pddlgym's ``pddl`` folder, found without importing the package."""
    spec = importlib.util.find_spec("pddlgym")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("pddlgym is not installed: pip install --no-deps pddlgym")
    return Path(list(spec.submodule_search_locations)[0])


def registered_domains(package: Path) -> list[str]:
    """The environment names pddlgym registers, in its order, that have a domain file and problems."""
    names = _REGISTERED.findall((package / "__init__.py").read_text(encoding="utf-8"))
    pddl = package / "pddl"
    return [n for n in dict.fromkeys(names) if (pddl / f"{n}.pddl").is_file() and (pddl / n).is_dir()]


def _natural(path: Path) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def problems_of(package: Path, domain: str, count: int) -> list[Path]:
    return sorted((package / "pddl" / domain).glob("*.pddl"), key=_natural)[:count]


# --------------------------------------------------------------------------- runs


def _timed(argv: list[str], work: Path, time_limit: float, label: str):
    """(finished or None on the limit, wall seconds, CPU seconds)."""
    started, cpu = time.perf_counter(), children_cpu()
    try:
        finished = run_on_leash(argv, work, time_limit, label)
    except LimitReachedError:
        finished = None
    return finished, time.perf_counter() - started, children_cpu() - cpu


def _plan_steps(path: Path) -> list[str]:
    """The steps of an IPC plan file, as written (object names may start with a digit here)."""
    steps = []
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split(";", 1)[0].strip()
        if line.startswith("(") and line.endswith(")"):
            steps.append(" ".join(line[1:-1].lower().split()))
    return steps


def run_fd(domain: Path, problem: Path, time_limit: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="cpmp-gym-fd-") as tmp:
        work = Path(tmp)
        # FD's own CPU limit a second above the wall limit: the wall limit (the leash) decides
        argv = fast_downward_command(domain, problem, work / "sas_plan", "lama-first", int(time_limit) + 1)
        finished, wall, cpu = _timed(argv, work, time_limit, "fd")
        record = {"wall": wall, "cpu": cpu}
        # Fast Downward's exit codes: 10-12 no plan, 22-24 and 33-34 resource limits,
        # 31 the translator cannot read the input, 32 it uses an unsupported feature.
        if finished is None or finished.returncode in (22, 23, 24, 33, 34):
            return {**record, "status": "limit"}
        if finished.returncode in (10, 11, 12):
            return {**record, "status": "unsolvable"}
        plan = work / "sas_plan"
        if finished.returncode != 0 or not plan.is_file():
            kind = {31: "unreadable", 32: "unsupported"}.get(finished.returncode, f"exit {finished.returncode}")
            return {**record, "status": kind, "message": finished.last_line()[:200]}
        return {**record, "status": "solved", "plan_length": len(_plan_steps(plan))}


def run_cpmp_plan(domain: Path, problem: Path, time_limit: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="cpmp-gym-plan-") as tmp:
        work = Path(tmp)
        argv = [*cpmp_command(), "plan", str(domain), str(problem), "--out", str(work / "out"), "--time-limit", f"{time_limit:g}"]
        finished, wall, cpu = _timed(argv, work, time_limit + 30, "cpmp plan")
        record = {"wall": wall, "cpu": cpu}
        if finished is None:
            return {**record, "status": "limit"}
        if finished.returncode != 0:
            return {**record, "status": f"exit {finished.returncode}", "message": finished.last_line()[:200]}
        return {**record, "status": "solved", "plan_length": len(_plan_steps(work / "out" / "plan.txt"))}


def run_factored_planner(domain: Path, problem: Path, time_limit: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="cpmp-gym-factored-") as tmp:
        plan = Path(tmp) / "plan.txt"
        started, cpu_before = time.perf_counter(), children_cpu()
        outcome = run_factored(domain, problem, plan, time_limit)
        record = {"wall": time.perf_counter() - started, "cpu": children_cpu() - cpu_before}
        record["status"] = outcome["status"]  # solved | input | unsolvable | depth | limit
        if outcome["status"] != "solved":
            if "message" in outcome:
                record["message"] = outcome["message"][:200]
            return record
        steps = _plan_steps(plan)
        record.update(plan_length=len(steps), width=outcome["width"], grounder=outcome.get("grounder", ""))
        record["valid"], record["validator"] = validate(domain, problem, steps)
        return record


# --------------------------------------------------------------------------- independent validation


def _pyperplan_replay(domain: Path, problem: Path, steps: list[str]) -> bool:
    from pyperplan.grounding import ground
    from pyperplan.pddl.parser import Parser

    parser = Parser(str(domain), str(problem))
    task = ground(parser.parse_problem(parser.parse_domain()), remove_irrelevant_operators=False)
    operators = {op.name.strip("()").lower(): op for op in task.operators}
    state = task.initial_state
    for step in steps:
        op = operators.get(step)
        if op is None:
            # pyperplan drops operators whose static preconditions fail: such a step is inapplicable
            return False
        if not op.applicable(state):
            return False
        state = op.apply(state)
    return task.goal_reached(state)


def _up_valid(domain: Path, problem: Path, steps: list[str]) -> bool:
    from cpmp_cli.planning.up_run import load_task, plan_failure

    return plan_failure(load_task(domain, problem), tuple(steps)) is None


def _fd_grounded_replay(domain: Path, problem: Path, steps: list[str]) -> bool:
    """Last resort: Fast Downward's grounding (the one the planner used) and cpmp's simulator."""
    from cpmp_cli.pddl.task import simulate
    from cpmp_cli.pddl.reader import ground_with_fast_downward

    grounded = ground_with_fast_downward(domain, problem)
    by_step = {step: name for name, step in (grounded.plan_names or {}).items()}
    return simulate(grounded.task, [by_step.get(s, s) for s in steps]).ok


def validate(domain: Path, problem: Path, steps: list[str]) -> tuple[bool | None, str]:
    """(valid?, by which tool): pyperplan's grounding and replay, else unified-planning's validator,
    else FD's grounding replayed by cpmp's simulator (not independent of the planner's grounding)."""
    import contextlib
    import io
    import logging

    import pyperplan.grounding  # noqa: F401 - missing tools fail the bench here, not as 'cannot read the files'
    import cpmp_cli.planning.up_run  # noqa: F401

    logging.disable(logging.CRITICAL)  # pyperplan logs every phase
    for name, check in (("pyperplan", _pyperplan_replay), ("unified-planning", _up_valid),
                        ("fd grounding + cpmp simulate", _fd_grounded_replay)):
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                return check(domain, problem, steps), name
        except Exception:  # noqa: BLE001 - a tool that cannot read the files: try the next
            continue
    return None, "unchecked"


# --------------------------------------------------------------------------- the sweep


def measure(package: Path, domains: list[str], count: int, time_limit: float) -> list[dict]:
    rows = []
    for domain in domains:
        domain_file = package / "pddl" / f"{domain}.pddl"
        for problem in problems_of(package, domain, count):
            row = {"domain": domain, "problem": problem.name, "fd": run_fd(domain_file, problem, time_limit)}
            if row["fd"]["status"] == "solved":
                row["cpmp_plan"] = run_cpmp_plan(domain_file, problem, time_limit)
                row["factored"] = run_factored_planner(domain_file, problem, time_limit)
            rows.append(row)
            say(f"{domain}/{problem.name}: fd {row['fd']['status']} {row['fd']['wall']:.2f} s"
                + (f"; cpmp plan {row['cpmp_plan']['status']}; factored {row['factored']['status']}"
                   f" {row['factored']['wall']:.2f} s valid={row['factored'].get('valid')}" if "factored" in row else ""))
    return rows


# --------------------------------------------------------------------------- outputs

CSV_FIELDS = [
    "domain", "problem", "fd_status", "fd_wall", "fd_cpu", "fd_length", "cpmp_plan_status", "cpmp_plan_wall",
    "cpmp_plan_message", "factored_status", "factored_wall", "factored_cpu", "factored_length", "factored_width",
    "factored_valid", "factored_validator", "factored_message",
]


def _flat(row: dict) -> dict:
    fd, plan, fac = row["fd"], row.get("cpmp_plan", {}), row.get("factored", {})
    num = lambda d, k: f"{d[k]:.3f}" if k in d else ""  # noqa: E731
    return {
        "domain": row["domain"], "problem": row["problem"], "fd_status": fd["status"], "fd_wall": num(fd, "wall"),
        "fd_cpu": num(fd, "cpu"), "fd_length": fd.get("plan_length", ""), "cpmp_plan_status": plan.get("status", ""),
        "cpmp_plan_wall": num(plan, "wall"), "cpmp_plan_message": plan.get("message", ""),
        "factored_status": fac.get("status", ""), "factored_wall": num(fac, "wall"), "factored_cpu": num(fac, "cpu"),
        "factored_length": fac.get("plan_length", ""), "factored_width": fac.get("width", ""),
        "factored_valid": fac.get("valid", ""), "factored_validator": fac.get("validator", ""),
        "factored_message": fac.get("message", ""),
    }


def write_row_csv(rows: list[dict], path: Path) -> None:
    write_csv(path, [_flat(row) for row in rows], CSV_FIELDS)


def summary(rows: list[dict]) -> dict:
    solved = [r for r in rows if r["fd"]["status"] == "solved"]
    fac = [r["factored"] for r in solved]
    both = [r for r in solved if r["factored"]["status"] == "solved"]
    return {
        "problems": len(rows),
        "domains": len({r["domain"] for r in rows}),
        "fd_solved": len(solved),
        "fd_solved_domains": len({r["domain"] for r in solved}),
        "cpmp_plan_solved": sum(r["cpmp_plan"]["status"] == "solved" for r in solved),
        "factored_solved": sum(f["status"] == "solved" for f in fac),
        "factored_valid": sum(f.get("valid") is True for f in fac),
        "factored_invalid": sum(f.get("valid") is False for f in fac),
        "factored_faster": sum(r["factored"]["wall"] < r["fd"]["wall"] for r in both),
        "factored_shorter": sum(r["factored"]["plan_length"] < r["fd"]["plan_length"] for r in both),
        "factored_longer": sum(r["factored"]["plan_length"] > r["fd"]["plan_length"] for r in both),
    }


def _cell(run: dict | None) -> str:
    if not run:
        return ""
    text = run["status"]
    if "wall" in run:
        text += f" {run['wall']:.2f} s"
    if "plan_length" in run:
        text += f" ({run['plan_length']})"
    return text


def markdown(rows: list[dict], settings: dict) -> str:
    s = summary(rows)
    lines = [
        f"pddlgym {settings['pddlgym']}: {s['domains']} registered domains with problems, first "
        f"{settings['problems']} problem(s) each, {settings['time_limit']:g} s limit per planner; wall seconds "
        "(plan length). Git revision " + str(settings["git"]) + ".",
        "",
        f"- Fast Downward (lama-first) solves {s['fd_solved']} of {s['problems']} problems "
        f"({s['fd_solved_domains']} domains).",
        f"- `cpmp plan` (fd) solves {s['cpmp_plan_solved']} of those {s['fd_solved']}.",
        f"- the factored planner solves {s['factored_solved']} ({s['factored_valid']} validated, "
        f"{s['factored_invalid']} invalid); faster than FD on {s['factored_faster']}, shorter plan on "
        f"{s['factored_shorter']}, longer on {s['factored_longer']}.",
        "",
        "| domain | problem | fd | cpmp plan | factored | width | valid (by) | why not |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        fac = r.get("factored", {})
        why = r.get("cpmp_plan", {}).get("message", "") if r.get("cpmp_plan", {}).get("status") != "solved" else ""
        why = why or fac.get("message", "") or (r["fd"].get("message", "") if r["fd"]["status"] != "solved" else "")
        valid = f"{fac['valid']} ({fac['validator']})" if "valid" in fac else ""
        lines.append(f"| {r['domain']} | {r['problem']} | {_cell(r['fd'])} | {_cell(r.get('cpmp_plan'))} | "
                     f"{_cell(fac)} | {fac.get('width', '')} | {valid} | {why.replace('|', '/')[:140]} |")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], time_limit: float, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.2, 5.2))
    styles = {"solved": ("o", "C0"), "depth": ("s", "C1"), "limit": ("v", "C3"), "input": ("x", "C7"),
              "unsolvable": ("D", "C4"), "crashed": ("*", "C3")}
    for status, (marker, colour) in styles.items():
        pts = [(r["fd"]["wall"], min(r["factored"]["wall"], time_limit)) for r in rows
               if "factored" in r and r["factored"]["status"] == status]
        if pts:
            ax.scatter(*zip(*pts), marker=marker, color=colour, label=f"factored: {status} ({len(pts)})")
    low = min([r["fd"]["wall"] for r in rows if "factored" in r] + [0.1])
    ax.plot([low, time_limit], [low, time_limit], color="grey", linestyle=":", linewidth=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Fast Downward wall seconds")
    ax.set_ylabel("factored planner wall seconds")
    ax.set_title("pddlgym problems FD solves (below the diagonal: factored faster)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", nargs="+", default=None, help="default: every registered domain")
    parser.add_argument("--problems", type=int, default=2, help="problems per domain (natural order)")
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    package = pddlgym_folder()
    domains = args.domains or registered_domains(package)
    started = time.time()
    rows = measure(package, domains, args.problems, args.time_limit)
    from importlib.metadata import version

    settings = {"domains": domains, "problems": args.problems, "time_limit": args.time_limit,
                "pddlgym": version("pddlgym"), "git": git_revision(),
                "finished": utc_now(),
                "wall_seconds": round(time.time() - started, 1)}
    args.out.mkdir(parents=True, exist_ok=True)
    write_row_csv(rows, args.out / "pddlgym.csv")
    record = {"settings": settings, "summary": summary(rows), "rows": rows, "machine": machine()}
    write_json(args.out / "pddlgym.json", record, sort_keys=True)
    write_text(args.out / "pddlgym.md", markdown(rows, settings))
    plot(rows, args.time_limit, args.out / "pddlgym.png")
    print(markdown(rows, settings))


if __name__ == "__main__":
    main()
