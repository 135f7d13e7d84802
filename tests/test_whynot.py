"""Why not: an unsolvable task is explained in terms of the scene."""

from __future__ import annotations

import subprocess
import sys

from conftest import PHONE_KB, ROOT, run_cpmp
from cpmp_cli.pddl import StripsAction, StripsTask
from cpmp_cli.whynot import relaxed_reachable


def test_relaxed_reachability_ignores_deletes_and_stops_at_missing_preconditions():
    task = StripsTask(
        name="toy", problem="toy-1", propositions=("a", "b", "c", "d"),
        actions=(
            StripsAction("ab", pre=("a",), add=("b",), delete=("a",)),
            StripsAction("bc", pre=("a", "b"), add=("c",), delete=()),
            StripsAction("dd", pre=("d",), add=("a",), delete=()),
        ),
        init=("a",), goal=("c",),
    )
    assert relaxed_reachable(task) == {"a", "b", "c"}  # 'bc' needs a, which 'ab' deleted: relaxed, still fine


def test_a_two_joint_arm_cannot_call_and_plan_says_why(tmp_path):
    scene = tmp_path / "scene"
    subprocess.run([sys.executable, str(ROOT / "scenes/phone/generate.py"), "--joints", "2", "--out", str(scene)], check=True)
    run_cpmp("explore", scene, "--out", tmp_path, "--budget", 3000)
    run_cpmp("extract", tmp_path / "tree.npz")
    run_cpmp("merge", tmp_path / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", tmp_path / "call_all")
    done = run_cpmp("plan", tmp_path / "call_all" / "domain.pddl", check=False)
    assert done.returncode == 4
    why = [line for line in done.stderr.splitlines() if "why:" in line]
    assert any("called_a" in line and "even ignoring every delete effect" in line for line in why)
    assert any("rule call_a" in line and "call was never touched" in line and "states of 1 mode" in line for line in why)
    assert any("objects never reached during exploration" in line and "call" in line for line in why)
    assert "Traceback" not in done.stderr and not (tmp_path / "call_all" / "plan.txt").exists()
