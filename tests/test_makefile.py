"""The Makefile's file dependencies: touching the KB reruns merge onward, not explore."""

from __future__ import annotations

import os
import subprocess
import time

from conftest import ROOT

ARTIFACTS = [
    "phone/tree.npz", "phone/kb_m.json", "phone/call_all/domain.pddl", "phone/call_all/partition.json",
    "phone/call_all/plan.txt", "phone/call_all/replay.json",
]


def _dry_run(build, *extra: str) -> str:
    done = subprocess.run(
        ["make", "-n", f"BUILD={build}", "phone", *extra], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return done.stdout


def _up_to_date_build(tmp_path):
    """Fake artifacts, each newer than the inputs and the one before it."""
    base = time.time() + 10
    for offset, name in enumerate(ARTIFACTS):
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("stand-in\n")
        os.utime(path, (base + offset, base + offset))
    return tmp_path


def test_an_up_to_date_build_runs_nothing(tmp_path):
    out = _dry_run(_up_to_date_build(tmp_path))
    assert "cpmp" not in out


def test_a_changed_kb_reruns_merge_plan_decode_but_not_explore(tmp_path):
    out = _dry_run(_up_to_date_build(tmp_path), "-W", "kb/phone.yaml")
    assert "cpmp explore" not in out and "cpmp extract" not in out
    for stage in ("cpmp merge", "cpmp plan", "cpmp decode"):
        assert stage in out


def test_a_changed_scene_reruns_everything(tmp_path):
    out = _dry_run(_up_to_date_build(tmp_path), "-W", "scenes/phone/scene.xml")
    for stage in ("cpmp explore", "cpmp extract", "cpmp merge", "cpmp plan", "cpmp decode"):
        assert stage in out


def test_a_joint_variant_is_generated_into_its_own_folder(tmp_path):
    out = _dry_run(tmp_path, "JOINTS=7")
    assert f"generate.py --joints 7 --out {tmp_path}/phone-7/scene" in out
    assert f"cpmp explore {tmp_path}/phone-7/scene --out {tmp_path}/phone-7" in out
