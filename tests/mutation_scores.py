"""Per-module scores of the last `make mutation` run, as a Markdown table (docs/mutation.md quotes it).

mutmut 3 keeps each mutant's outcome (its pytest exit code) in ``mutants/cpmp_cli/<module>.py.meta``;
``mutmut results`` lists mutants one by one, this counts them per module. Usage, from the repository:
``python tests/mutation_scores.py [mutants]``; ``--survivors`` lists the surviving mutants' names;
``--sample N`` counts only each module's sample of N mutants, and ``--names MODULE N`` prints the
names of that sample not checked yet (what ``make mutation MUTATION_SAMPLE=N`` hands to mutmut).

The sample of a module is its first N mutants ordered by the SHA-256 of their names: fixed for a
given source, spread over the module's functions, and the same in every run.
"""

from __future__ import annotations

import hashlib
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


def _codes(meta: Path) -> dict:
    return json.loads(meta.read_text(encoding="utf-8")).get("exit_code_by_key", {})


def sample(codes: dict, size: int | None) -> dict:
    """The module's sample of ``size`` mutants (all of them for None)."""
    if size is None:
        return codes
    chosen = sorted(codes, key=lambda name: hashlib.sha256(name.encode()).hexdigest())[:size]
    return {name: codes[name] for name in chosen}


def _module_name(folder: Path, meta: Path) -> str:
    """``mutants/cpmp_cli/pddl/formula.py.meta`` -> ``pddl.formula`` (the name MUTATION_MODULES uses)."""
    relative = meta.relative_to(folder / "cpmp_cli").as_posix().removesuffix(".py.meta")
    return relative.replace("/", ".")


def module_counts(folder: Path, size: int | None = None) -> dict[str, Counter]:
    counts = {}
    for meta in sorted((folder / "cpmp_cli").rglob("*.py.meta")):
        codes = sample(_codes(meta), size)
        counts[_module_name(folder, meta)] = Counter(outcome(c) for c in codes.values())
    return counts


def survivors(folder: Path) -> list[str]:
    names = []
    for meta in sorted((folder / "cpmp_cli").rglob("*.py.meta")):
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
    if "--names" in argv:  # --names MODULE N [folder]
        at = argv.index("--names")
        module, size = argv[at + 1], int(argv[at + 2])
        rest = argv[:at] + argv[at + 3:]
        folder = Path(rest[0]) if rest else Path("mutants")
        codes = sample(_codes(folder / "cpmp_cli" / f"{module.replace('.', '/')}.py.meta"), size)
        print("\n".join(name for name, code in codes.items() if code is None))
        return 0
    size = None
    if "--sample" in argv:
        at = argv.index("--sample")
        size = int(argv[at + 1])
        argv = argv[:at] + argv[at + 2:]
    folder = Path(next((a for a in argv if not a.startswith("--")), "mutants"))
    if "--survivors" in argv:
        print("\n".join(survivors(folder)))
    else:
        print(table(module_counts(folder, size)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
