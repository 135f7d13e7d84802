"""Nothing lost: a stage killed at any moment leaves the previous artifacts intact."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time

import pytest

from conftest import PHONE_SCENE, ROOT, cpmp_executable
from cpmp_cli.artifacts.files import write_bytes_atomic
from cpmp_cli.artifacts.graph import read_tree

ARTIFACTS = ("tree.npz", "explore.json")


@pytest.mark.parametrize("delay", [0.3, 0.9, 1.5, 2.5, 4.0])
def test_sigkill_during_explore_leaves_the_previous_artifacts(phone_run, tmp_path, delay):
    for name in ARTIFACTS:
        shutil.copy(phone_run / name, tmp_path / name)
    before = {name: (tmp_path / name).read_bytes() for name in ARTIFACTS}
    child = subprocess.Popen(
        [*cpmp_executable(), "explore", str(PHONE_SCENE), "--out", str(tmp_path), "--budget", "20000", "--seed", "5"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    time.sleep(delay)
    os.killpg(child.pid, signal.SIGKILL)  # the stage and its explorer child process
    child.wait()
    changed = {name for name in ARTIFACTS if (tmp_path / name).read_bytes() != before[name]}
    # either untouched, or the whole set rewritten and readable: the run committed its files (a kill
    # between the commit and the exit still says -9); a kill amid the commit's renames leaves the
    # set's manifest, from which the next reader finishes it (tests/test_lifetimes.py)
    if changed and changed != set(ARTIFACTS):
        assert (tmp_path / ".explore.set.json").exists(), changed
    if changed == set(ARTIFACTS):
        read_tree(tmp_path / "tree.npz")
        json.loads((tmp_path / "explore.json").read_text())
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    if child.returncode != 0:
        # a kill mid-write may leave a temporary file, never a partial artifact (the lock and the
        # set's manifest are the stage's bookkeeping: see tests/test_lifetimes.py)
        assert all(name.endswith(".tmp") or name in (".cpmp.lock", ".explore.set.json") for name in leftovers)


def test_the_next_write_removes_leftover_temporary_files(tmp_path):
    target = tmp_path / "kb_m.json"
    dead = subprocess.Popen(["true"])
    dead.wait()  # its pid names a writer that is gone
    (tmp_path / f".kb_m.json.{dead.pid}.abc123.tmp").write_bytes(b"half")
    write_bytes_atomic(target, b"{}\n")
    assert target.read_bytes() == b"{}\n"
    assert [p.name for p in tmp_path.iterdir()] == ["kb_m.json"]


def test_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "plan.txt"
    target.write_bytes(b"(old)\n")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError):
        write_bytes_atomic(target, b"(new)\n")
    assert target.read_bytes() == b"(old)\n"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.txt"]


def test_artifacts_get_the_usual_permissions(tmp_path):
    target = tmp_path / "plan.txt"
    write_bytes_atomic(target, b"(a)\n")
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
