"""Killing `cpmp plan` by its pid leaves no planner running and no temporary folder (issue 15, item 2).

Each test starts the real console script with a private TMPDIR, waits until
the planner runs (its processes have their working folder in that TMPDIR),
signals cpmp alone, and then polls /proc until every process seen is gone and
the TMPDIR is empty.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import cpmp_executable, load_bench

FIXTURES = Path(__file__).parent / "fixtures" / "pddl"


def _cwd(pid: int) -> str:
    try:
        return os.readlink(f"/proc/{pid}/cwd")
    except OSError:  # gone, a zombie, or not ours
        return ""


def processes_in(folder: Path) -> set[int]:
    """Pids of live processes whose working folder is inside ``folder``."""
    return {int(p) for p in os.listdir("/proc") if p.isdigit() and _cwd(int(p)).startswith(str(folder))}


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_for(condition, seconds: float, what: str):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    pytest.fail(f"timed out after {seconds} s waiting for {what}")


def start_plan(tmp_path: Path, *args: str) -> tuple[subprocess.Popen, Path]:
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    env = {**os.environ, "TMPDIR": str(tmpdir)}
    proc = subprocess.Popen([*cpmp_executable(), "plan", *args, "--out", str(tmp_path / "out")],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, tmpdir


def check_stopped(proc: subprocess.Popen, tmpdir: Path, planner_pids: set[int], sig: int) -> None:
    """cpmp's exit status and line; then no planner process and no temporary folder left."""
    _, stderr = proc.communicate(timeout=30)
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 128 + sig, stderr
        lines = stderr.strip().splitlines()
        assert lines == [f"cpmp plan: interrupted by {signal.Signals(sig).name};"
                         " nothing written (the previous files are intact)"], stderr
    wait_for(lambda: not any(alive(pid) for pid in planner_pids), 15, f"planner processes {planner_pids} to die")
    wait_for(lambda: not processes_in(tmpdir), 15, "no process working in the temporary folder")
    wait_for(lambda: list(tmpdir.iterdir()) == [], 15, f"the temporary folder to go: {list(tmpdir.iterdir())}")


def sleeper_command(tmp_path: Path) -> tuple[str, Path]:
    """An external planner that starts a child, writes both pids, and sleeps."""
    pids = tmp_path / "pids"
    script = tmp_path / "sleeper.py"
    script.write_text(textwrap.dedent(f"""
        import os, subprocess, sys, time
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
        with open({str(pids)!r} + ".tmp", "w") as f:
            f.write(f"{{os.getpid()}} {{child.pid}}")
        os.replace({str(pids)!r} + ".tmp", {str(pids)!r})
        time.sleep(120)
    """))
    return f"{sys.executable} {script} {{plan}}", pids


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGINT])
def test_killing_cpmp_plan_stops_an_external_planner_and_its_child(sig, tmp_path):
    command, pids = sleeper_command(tmp_path)
    corridor = FIXTURES / "corridor"
    proc, tmpdir = start_plan(tmp_path, str(corridor / "domain.pddl"), "--planner", "external",
                              "--command", command, "--time-limit", "100")
    wait_for(pids.exists, 60, "the planner to start")
    planner_pids = set(map(int, pids.read_text().split()))
    assert all(alive(pid) for pid in planner_pids)
    os.kill(proc.pid, sig)
    check_stopped(proc, tmpdir, planner_pids, sig)
    assert not (tmp_path / "out" / "plan.txt").exists()


def fast_downward_pids(tmpdir: Path) -> set[int]:
    """FD's processes (driver, translator or search) working in the temporary folder, once its search runs."""
    pids = processes_in(tmpdir)
    cmdlines = {pid: Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ") for pid in pids}
    search_runs = any(b"downward" in line and b"fast-downward.py" not in line and b"translate" not in line
                      for line in cmdlines.values())
    return pids if search_runs else set()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killing_cpmp_plan_stops_fast_downward(sig, tmp_path):
    # Unsolvable, yet the delete relaxation reaches the goal: FD's search runs for minutes.
    scaling = load_bench("scaling_domains")
    domain, _, _ = scaling.write_instance(scaling.generate("rooms-chain", 8, "trapped"), tmp_path / "trapped")
    proc, tmpdir = start_plan(tmp_path, str(domain), "--time-limit", "200")
    planner_pids = wait_for(lambda: fast_downward_pids(tmpdir), 60, "Fast Downward's search to start")
    time.sleep(0.5)
    os.kill(proc.pid, sig)
    check_stopped(proc, tmpdir, planner_pids, sig)
