"""What why-not's relaxation costs, with its exact search and with Fast Downward alone (the baseline).

For each seed, explores the phone scene (and a 2-joint phone arm) through the
installed ``cpmp``, merges an unsolvable task, and runs the relaxation of
cpmp_cli/planning/relax.py twice on the same merged task: deciding each variant with
cpmp_cli/solvable.decide (relaxed reachability, then an exact breadth-first
search, Fast Downward only beyond its size) and with Fast Downward alone. Both
must name the same causes; the script reports the wall seconds of each, their
medians over seeds and the ratio.

    .venv/bin/python -m bench.whynot_cost                 # seeds 1 2 3
    .venv/bin/python -m bench.whynot_cost --seeds 1 --keep

Cases:
  undo      scenes/phone (5 joints), kb/phone.yaml with select_a clearing called_b and
            select_b clearing called_a, task call_all: the goal is reachable ignoring
            deletes, only the order fails (single causes exist)
  two_joint a generated 2-joint arm that reaches 2 of 8 buttons, task call_all: the goal
            is unreachable even ignoring deletes (no single cause: pairs are tried)

Writes into --out (default bench/results/): whynot_cost.csv (one row per seed x
case x decider), whynot_cost.json (settings, rows, medians, ratios), whynot_cost.png.
Wall clock on whatever machine runs it; read medians. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from bench.common import (
    PHONE_KB, PHONE_SCENE, RESULTS, ROOT, generate_phone, git_revision, pyplot, run_cpmp, save_figure,
    say, utc_now, write_csv, write_json
)
from cpmp_cli.planning import relax
from cpmp_cli.planning.solvable import Verdict, decide, fast_downward, relaxed_goal_reachable
from cpmp_cli.symbolic.merge import run_merge

from cpmp_cli.artifacts.records import read_merge
from cpmp_cli.symbolic.kb_m import load_kb_m

PHONE_TASKS = ROOT / "kb" / "phone.tasks.yaml"
BUDGET = 1200.0  # large enough that both deciders try every variant
PER_VARIANT = 20.0


def undo_kb(folder: Path) -> Path:
    text = PHONE_KB.read_text()
    text = text.replace("eff: [selected_b, not selected_a, not selected_c]",
                        "eff: [selected_b, not selected_a, not selected_c, not called_a]")
    text = text.replace("eff: [selected_a, not selected_b, not selected_c]",
                        "eff: [selected_a, not selected_b, not selected_c, not called_b]")
    path = folder / "undo.yaml"
    path.write_text(text)
    return path


def explored(folder: Path, case: str, seed: int) -> tuple[Path, Path]:
    """(kb_m.json, KB file) of one exploration for ``case``."""
    folder.mkdir(parents=True)
    if case == "undo":
        scene, budget, kb = PHONE_SCENE, 8000, undo_kb(folder)
    else:
        scene, budget, kb = generate_phone(2, folder / "scene"), 3000, PHONE_KB
    run_cpmp("explore", scene, "--out", folder, "--budget", budget, "--seed", seed)
    run_cpmp("extract", folder / "tree.npz")
    return folder / "kb_m.json", kb


def fd_only(task, time_limit: float) -> Verdict:
    """The baseline: every variant goes to Fast Downward (after the same relaxed check)."""
    if not relaxed_goal_reachable(task):
        return Verdict(False, "relaxation")
    return fast_downward(task, time_limit)


def relaxation(merged: relax.Merged, decider) -> tuple[float, relax.Attribution]:
    original = relax.decide
    relax.decide = decider
    try:
        start = time.perf_counter()
        found = relax.attribute(merged, BUDGET, PER_VARIANT)
        return time.perf_counter() - start, found
    finally:
        relax.decide = original


def named(found: relax.Attribution) -> list[str]:
    return sorted([f"{c.kind} {c.target}" for c in found.singles]
                  + [f"{a.kind} {a.target} + {b.kind} {b.target}" for a, b in found.pairs])


def run_case(work: Path, case: str, seed: int) -> list[dict]:
    folder = work / f"{case}_{seed}"
    kb_m, kb = explored(folder, case, seed)
    result = run_merge(kb_m, kb, PHONE_TASKS, "call_all", folder / "call_all")
    merged = relax.merged_from(read_merge(result.merge_json), load_kb_m(kb_m))
    rows = []
    for name, decider in (("search", decide), ("fd_only", fd_only)):
        seconds, found = relaxation(merged, decider)
        rows.append({
            "case": case, "seed": seed, "decider": name, "seconds": round(seconds, 3),
            "variants": found.tried + found.pairs_tried, "undecided": len(found.undecided),
            "out_of_budget": found.out_of_budget, "causes": named(found),
            "regions": len(merged.kb_m.regions), "moves": len(merged.kb_m.moves),
        })
        say(f"{case} seed {seed} {name}: {seconds:.2f} s, {rows[-1]['variants']} variants, causes {rows[-1]['causes']}")
    return rows


def summary(rows: list[dict]) -> dict:
    out = {}
    for case in sorted({r["case"] for r in rows}):
        medians = {d: statistics.median(r["seconds"] for r in rows if r["case"] == case and r["decider"] == d)
                   for d in ("search", "fd_only")}
        agree = all(
            a["causes"] == b["causes"] for a in rows for b in rows
            if a["case"] == b["case"] == case and a["seed"] == b["seed"] and a["decider"] != b["decider"]
        )
        out[case] = {"median_seconds": medians, "fd_only_over_search": round(medians["fd_only"] / medians["search"], 2),
                     "same_causes": agree}
    return out


def plot(result: dict, path: Path) -> None:
    plt = pyplot()
    cases = sorted(result["summary"])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    width = 0.38
    for k, decider in enumerate(("search", "fd_only")):
        heights = [result["summary"][c]["median_seconds"][decider] for c in cases]
        ax.bar([i + (k - 0.5) * width for i in range(len(cases))], heights, width, label=decider)
    ax.set_xticks(range(len(cases)), cases)
    ax.set_ylabel("relaxation wall seconds (median)")
    ax.set_title("why-not: exact search vs Fast Downward alone")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--keep", action="store_true", help="keep the temporary run folders")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="whynot-cost-"))
    rows = []
    try:
        for seed in args.seeds:
            for case in ("undo", "two_joint"):
                rows += run_case(work, case, seed)
    finally:
        if args.keep:
            say(f"runs kept in {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)
    result = {
        "settings": {"seeds": args.seeds, "budget": BUDGET, "per_variant": PER_VARIANT, "git": git_revision() or "",
                     "machine": platform.platform(), "python": platform.python_version(), "date": utc_now()},
        "rows": rows, "summary": summary(rows),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "whynot_cost.csv", [{**row, "causes": "; ".join(row["causes"])} for row in rows],
              ["case", "seed", "decider", "seconds", "variants", "undecided", "out_of_budget", "regions", "moves",
               "causes"])
    write_json(args.out / "whynot_cost.json", result, sort_keys=True)
    plot(result, args.out / "whynot_cost.png")
    print(json.dumps(result["summary"], indent=2))


if __name__ == "__main__":
    main()
