"""Per-module scores of the last `make mutation` run, as a Markdown table (docs/mutation.md quotes it).

mutmut 3 keeps each mutant's outcome (its pytest exit code) in ``mutants/cpmp_cli/<module>.py.meta``;
``mutmut results`` lists mutants one by one, this counts them per module. Usage, from the repository:
``python tests/mutation_scores.py [mutants]``; ``--survivors`` lists the surviving mutants' names.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

# mutmut 3.8's exit codes (mutmut/stats.py): a mutant is killed when the tests fail (1, or 3: pytest's
# internal error) or run out of time (the timeout codes); 0 is a survivor; 33 or 5: no test calls it.
KILLED = {1, 3}
TIMEOUT = {36, -24, 24, 152, 255}
SURVIVED = {0}
NO_TESTS = {33, 5}
NOT_CHECKED = {None}


def outcome(code) -> str:
    for name, codes in (("killed", KILLED), ("timeout", TIMEOUT), ("survived", SURVIVED),
                        ("no tests", NO_TESTS), ("not checked", NOT_CHECKED)):
        if code in codes:
            return name
    return "other"


def module_counts(folder: Path) -> dict[str, Counter]:
    counts = {}
    for meta in sorted((folder / "cpmp_cli").glob("*.py.meta")):
        codes = json.loads(meta.read_text(encoding="utf-8")).get("exit_code_by_key", {})
        counts[meta.name.removesuffix(".py.meta")] = Counter(outcome(c) for c in codes.values())
    return counts


def survivors(folder: Path) -> list[str]:
    names = []
    for meta in sorted((folder / "cpmp_cli").glob("*.py.meta")):
        codes = json.loads(meta.read_text(encoding="utf-8")).get("exit_code_by_key", {})
        names += sorted(k for k, c in codes.items() if outcome(c) == "survived")
    return names


def table(counts: dict[str, Counter]) -> str:
    """Killed counts timeouts; the score is over the mutants checked (no tests counts against it)."""
    lines = [
        "| module | mutants | checked | killed | timeout | survived | no tests | score (checked) | score (tested) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for module, c in counts.items():
        total = sum(c.values())
        checked = total - c["not checked"]
        dead = c["killed"] + c["timeout"]
        tested = dead + c["survived"] + c["other"]
        score = f"{100 * dead / checked:.1f}%" if checked else "-"
        among_tested = f"{100 * dead / tested:.1f}%" if tested else "-"
        lines.append(f"| {module} | {total} | {checked} | {c['killed']} | {c['timeout']} | {c['survived']} | "
                     f"{c['no tests']} | {score} | {among_tested} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    folder = Path(next((a for a in argv if not a.startswith("--")), "mutants"))
    if "--survivors" in argv:
        print("\n".join(survivors(folder)))
    else:
        print(table(module_counts(folder)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
