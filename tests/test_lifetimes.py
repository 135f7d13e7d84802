"""Nothing outlives its stage, nothing is half-written: children die with the stage, a stage's
files form a set, interruptions and time limits are one line, unwritable folders an input error.

The processes a test starts carry a marker in their environment (every child
inherits it), so the test finds them all, even adopted by pid 1 after their
parent died, and ends the ones a failing test left behind.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from conftest import PHONE_KB, PHONE_SCENE, ROOT, cpmp_executable, run_cpmp
from cpmp_cli.artifacts import files
from cpmp_cli.errors import OutputError

HUGE_BUDGET = "100000000"  # an exploration that never ends by itself within a test


# --------------------------------------------------------------------------- marked processes


class Marked:
    """Processes started with a marker in their environment, found through /proc."""

    def __init__(self):
        self.marker = uuid.uuid4().hex
        self.env = {**os.environ, "CPMP_TEST_MARKER": self.marker}

    def pids(self) -> list[int]:
        needle = f"CPMP_TEST_MARKER={self.marker}".encode()
        found = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/environ", "rb") as handle:
                    if needle in handle.read().split(b"\0"):
                        found.append(int(entry))
                with open(f"/proc/{entry}/stat") as handle:  # a zombie is dead, only not reaped yet
                    if handle.read().rsplit(")", 1)[1].split()[0] == "Z":
                        found.pop()
            except OSError:
                continue
        return found

    def wait_for(self, count: int, seconds: float = 60.0) -> list[int]:
        """Wait until at least ``count`` marked processes live (the stage and its children)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            alive = self.pids()
            if len(alive) >= count:
                return alive
            time.sleep(0.1)
        pytest.fail(f"only {self.pids()} started within {seconds} s")

    def survivors(self, seconds: float = 5.0) -> list[int]:
        """The marked processes still alive after ``seconds`` (the time the kernel needs to end them)."""
        deadline = time.monotonic() + seconds
        while self.pids() and time.monotonic() < deadline:
            time.sleep(0.1)
        return self.pids()

    def end_all(self) -> None:
        for pid in self.pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.fixture
def marked():
    processes = Marked()
    yield processes
    processes.end_all()  # a failing test must not leave an explorer running


def start(marked: Marked, *args, stderr=subprocess.DEVNULL, new_session: bool = True) -> subprocess.Popen:
    # A new session: the test's own process group never gets the signals sent to the stage's group,
    # and the default SIGINT handler is in place (libraries.md section 10).
    return subprocess.Popen([*cpmp_executable(), *map(str, args)], cwd=ROOT, env=marked.env,
                            stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=new_session)


def listing(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()} if folder.exists() else {}


# --------------------------------------------------------------------------- children die with the stage


# subprocess.run's timeout SIGKILLs the stage's pid, as ("SIGKILL", 2) does once the children are up; the
# "timeout" case only adds a fixed 12 s wait (a guess that they are up), so it runs with the slow tests.
@pytest.mark.parametrize("how,workers", [("SIGTERM", 1), ("SIGKILL", 1), ("SIGKILL", 2),
                                         pytest.param("timeout", 2, marks=pytest.mark.slow)])
def test_killing_explore_by_pid_ends_every_child_and_writes_nothing_later(marked, phone_run, tmp_path, how, workers):
    for name in ("tree.npz", "explore.json"):
        shutil.copy(phone_run / name, tmp_path / name)
    before = listing(tmp_path)
    args = ["explore", PHONE_SCENE, "--out", tmp_path, "--budget", HUGE_BUDGET, "--workers", workers]
    # the stage, the resource tracker of multiprocessing, the explorer, its worker
    expected = 3 + (workers > 1)
    if how == "timeout":  # a user's script: subprocess.run kills the stage (SIGKILL) on its timeout
        with pytest.raises(subprocess.TimeoutExpired):
            subprocess.run([*cpmp_executable(), *map(str, args)], cwd=ROOT, env=marked.env, timeout=12,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    else:
        stage = start(marked, *args, new_session=False)
        marked.wait_for(expected)
        stage.send_signal(getattr(signal, how))  # the stage's pid only, not its group
        stage.wait(timeout=30)
    assert marked.survivors() == [], "a child of explore outlived it"
    time.sleep(2)
    assert listing(tmp_path) == before, "something was written into --out after the stage was killed"


def test_a_child_whose_parent_is_gone_before_it_starts_does_nothing(tmp_path):
    """The race the parent-death signal alone leaves open: the parent dies while the child imports."""
    script = (
        "import os, sys\n"
        "from cpmp_cli import processes\n"
        "processes._die_with_parent(int(sys.argv[1]))\n"  # a pid that is not our parent
        "open(sys.argv[2], 'w').write('ran')\n"
    )
    done = subprocess.run([sys.executable, "-c", script, "1", str(tmp_path / "ran")], cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=60, capture_output=True, text=True)
    assert done.returncode == 1 and done.stderr == "", done.stderr
    assert not (tmp_path / "ran").exists()


# --------------------------------------------------------------------------- interruptions: one line, exit 130


def _interrupted(done_stderr: str, signal_name: str) -> str:
    assert "Traceback" not in done_stderr, done_stderr
    assert "leaked" not in done_stderr, done_stderr
    lines = [line for line in done_stderr.splitlines() if line.strip()]
    assert len(lines) == 1, done_stderr
    assert f"interrupted by {signal_name}" in lines[0]
    return lines[0]


@pytest.mark.parametrize("signal_name,to_group,workers", [
    ("SIGINT", True, 1), ("SIGINT", True, 2), ("SIGTERM", False, 2), ("SIGTERM", True, 1),
])
def test_interrupting_explore_is_one_line_and_exit_130_or_143(marked, tmp_path, signal_name, to_group, workers):
    """Ctrl-C reaches the whole process group; a supervisor's SIGTERM often only the stage."""
    err = tmp_path / "stderr"
    out = tmp_path / "out"
    with open(err, "w") as handle:
        stage = start(marked, "explore", PHONE_SCENE, "--out", out, "--budget", HUGE_BUDGET, "--workers", workers,
                      stderr=handle)
        marked.wait_for(3 + (workers > 1))
        time.sleep(1.0)  # the workers are exploring, not starting
        number = getattr(signal, signal_name)
        os.killpg(stage.pid, number) if to_group else stage.send_signal(number)
        stage.wait(timeout=60)
    assert stage.returncode == 128 + number  # 130 for SIGINT, 143 for SIGTERM
    time.sleep(1.0)  # a leaked-semaphore warning comes from the resource tracker, after the stage exits
    line = _interrupted(err.read_text(), signal_name)
    assert "nothing written" in line
    assert marked.survivors() == []
    assert listing(out) == {}


def test_interrupting_decode_ends_its_simplifier_child_quietly(marked, phone_run, tmp_path):
    task = phone_run / "call_all"
    err = tmp_path / "stderr"
    with open(err, "w") as handle:
        stage = start(marked, "decode", task / "plan.txt", "--scene", PHONE_SCENE, "--kb-m", phone_run / "kb_m.json",
                      "--out", tmp_path / "out", stderr=handle)
        marked.wait_for(3)  # decode, the resource tracker, the path simplifier
        os.killpg(stage.pid, signal.SIGINT)
        stage.wait(timeout=60)
    assert stage.returncode == 130
    time.sleep(1.0)
    _interrupted(err.read_text(), "SIGINT")
    assert marked.survivors() == []
    assert listing(tmp_path / "out") == {}


# --------------------------------------------------------------------------- time limits


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_time_limit_must_be_a_positive_number_of_seconds(phone_run, tmp_path, value):
    done = run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", tmp_path,
                    "--time-limit", value, check=False)
    assert done.returncode == 2, done.stderr
    assert "--time-limit" in done.stderr and "expected a positive number of seconds" in done.stderr
    assert listing(tmp_path) == {}


def test_merge_stopped_by_its_time_limit_exits_5_and_writes_nothing(phone_run, tmp_path):
    done = run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", tmp_path,
                    "--time-limit", "0.001", check=False)
    assert done.returncode == 5, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--time-limit of 0.001 s ran out" in lines[0], done.stderr
    assert listing(tmp_path) == {}


def test_decode_stopped_by_its_time_limit_leaves_no_child_and_writes_nothing(marked, phone_run, tmp_path):
    """A limit far below decode's own time (~0.5 s idle, counted from the stage's start) always runs out.

    A limit near decode's time would make the test depend on the machine's load; the child's end on an
    interruption mid-smoothing is tested with SIGINT above.
    """
    task = phone_run / "call_all"
    done = subprocess.run(
        [*cpmp_executable(), "decode", str(task / "plan.txt"), "--scene", str(PHONE_SCENE),
         "--kb-m", str(phone_run / "kb_m.json"), "--out", str(tmp_path), "--time-limit", "0.05"],
        cwd=ROOT, env=marked.env, capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 5, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "--time-limit of 0.05 s ran out" in done.stderr
    assert marked.survivors() == []
    assert listing(tmp_path) == {}


def test_a_time_limit_long_enough_changes_nothing(phone_run, tmp_path):
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", tmp_path,
             "--time-limit", "600")
    for name in ("domain.pddl", "problem.pddl", "merge.json"):
        assert (tmp_path / name).read_bytes() == (phone_run / "call_all" / name).read_bytes(), name


# --------------------------------------------------------------------------- unwritable output folders


def _in_small_file_system(tmp_path: Path, script: str, size_kb: int = 64, read_only: bool = False) -> Path:
    """Run ``script`` (bash) with $FS a fresh tmpfs of ``size_kb`` (remounted read-only if asked) in a
    private mount namespace; returns $KEEP, a normal folder the script copies what it wants kept into."""
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare (util-linux) for a private small file system")
    probe = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"user namespaces unavailable: {probe.stderr.decode().strip()}")
    fs, keep = tmp_path / "fs", tmp_path / "keep"
    fs.mkdir()
    keep.mkdir()
    remount = 'mount -o remount,ro "$FS"\n' if read_only else ""
    body = f'mount -t tmpfs -o size={size_kb}k cpmp-test "$FS"\n{remount}{script}'
    env = {**os.environ, "FS": str(fs), "KEEP": str(keep), "CPMP": " ".join(cpmp_executable())}
    done = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "bash", "-c", body], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    return keep


def _stage_result(keep: Path) -> tuple[int, str]:
    return int((keep / "rc").read_text()), (keep / "stderr").read_text()


def _one_output_error_line(stderr: str, names: str) -> str:
    assert "Traceback" not in stderr and "internal error" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert names in lines[0], stderr
    return lines[0]


def test_a_read_only_output_folder_is_refused_before_any_work(phone_run, tmp_path):
    script = f"""
$CPMP explore {PHONE_SCENE} --out "$FS/run" --budget {HUGE_BUDGET} 2>"$KEEP/stderr" && echo 0 >"$KEEP/rc" || echo $? >"$KEEP/rc"
$CPMP merge {phone_run / 'kb_m.json'} --kb {PHONE_KB} --task call_all --out "$FS" 2>"$KEEP/merge.stderr" && echo 0 >"$KEEP/merge.rc" || echo $? >"$KEEP/merge.rc"
ls -A "$FS" >"$KEEP/listing"
"""
    keep = _in_small_file_system(tmp_path, script, read_only=True)  # a huge budget: only a check first ends in time
    rc, stderr = _stage_result(keep)
    assert rc == 3, stderr
    assert "read-only" in _one_output_error_line(stderr, "run")
    assert int((keep / "merge.rc").read_text()) == 3
    assert "read-only" in _one_output_error_line((keep / "merge.stderr").read_text(), str(tmp_path / "fs"))
    assert (keep / "listing").read_text() == ""


def test_merge_on_a_full_disk_keeps_the_previous_set_and_names_the_file(phone_run, tmp_path):
    """The previous merge's three files stay as they were: no new problem.pddl beside the old merge.json."""
    old = tmp_path / "old"
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", old)
    script = f"""
cp -a {old}/. "$FS/"
dd if=/dev/zero of="$FS/filler" bs=4k 2>/dev/null || true  # until the disk is full
truncate -s -8K "$FS/filler"  # two pages free: the check before work passes, the outputs do not fit
$CPMP merge {phone_run / 'kb_m.json'} --kb {PHONE_KB} --task unlock_only --out "$FS" 2>"$KEEP/stderr" && echo 0 >"$KEEP/rc" || echo $? >"$KEEP/rc"
rm "$FS/filler"
mkdir "$KEEP/after" && cp -a "$FS/." "$KEEP/after/"
"""
    keep = _in_small_file_system(tmp_path, script, size_kb=128)
    rc, stderr = _stage_result(keep)
    assert rc == 3, stderr
    line = _one_output_error_line(stderr, str(tmp_path / "fs"))
    assert "disk is full" in line
    after = keep / "after"
    for name in ("domain.pddl", "problem.pddl", "merge.json"):
        assert (after / name).read_bytes() == (old / name).read_bytes(), f"{name} changed on a full disk"
    assert not [p.name for p in after.iterdir() if p.name.endswith(".tmp")]


def test_a_write_failing_for_lack_of_space_is_an_output_error_naming_the_file(tmp_path, monkeypatch):
    import errno

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError) as caught:
        files.write_json(tmp_path / "kb_m.json", {"a": 1})
    assert str(tmp_path / "kb_m.json") in str(caught.value) and "disk is full" in str(caught.value)
    assert caught.value.exit_code == 3
    assert listing(tmp_path) == {}


def test_an_output_path_that_is_a_file_is_refused(phone_run, tmp_path):
    (tmp_path / "file").write_text("x")
    done = run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all",
                    "--out", tmp_path / "file" / "task", check=False)
    assert done.returncode == 3
    assert "is a file; expected an output folder" in _one_output_error_line(done.stderr, str(tmp_path / "file"))


# --------------------------------------------------------------------------- a stage's files form a set

MERGE_FILES = ("domain.pddl", "problem.pddl", "merge.json")


def test_a_stage_waits_for_the_folder_lock_and_commits_its_set_after(phone_run, tmp_path):
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", tmp_path)
    before = listing(tmp_path)
    err = tmp_path.parent / f"{tmp_path.name}.stderr"
    with files.folder_lock(tmp_path):  # another writer in the middle of its commit
        with open(err, "w") as handle:
            merge = subprocess.Popen([*cpmp_executable(), "merge", str(phone_run / "kb_m.json"), "--kb", str(PHONE_KB),
                                      "--task", "unlock_only", "--out", str(tmp_path)], cwd=ROOT, stderr=handle)
            deadline = time.monotonic() + 60
            while "waiting for another cpmp process" not in err.read_text() and merge.poll() is None:
                assert time.monotonic() < deadline, "merge neither waited nor finished"
                time.sleep(0.1)
            assert merge.poll() is None, f"merge did not wait for the lock: {err.read_text()}"
            now = listing(tmp_path)  # the previous set, and at most the waiting merge's staged files
            assert {k: v for k, v in now.items() if not k.endswith(".tmp")} == before
    assert merge.wait(timeout=60) == 0
    record = json.loads((tmp_path / "merge.json").read_text())
    assert record["task"] == "unlock_only"
    for name in ("domain.pddl", "problem.pddl"):
        assert record["outputs"][name] == files.sha256_file(tmp_path / name)
    assert not [n for n in listing(tmp_path) if n.endswith(".tmp")]


_DIE_AT_RENAME = """
import os, sys
real, fatal = os.replace, sys.argv[1]
def dying(src, dst, *a, **k):
    if os.path.basename(str(dst)) == fatal:
        os._exit(9)  # SIGKILL's effect: nothing after this runs
    return real(src, dst, *a, **k)
os.replace = dying
from cpmp_cli.cli import main
sys.argv = ["cpmp", *sys.argv[2:]]
main()
"""


def test_a_merge_killed_between_two_renames_leaves_no_mixed_set_for_plan(phone_run, tmp_path):
    """The old code renamed domain.pddl, then died before problem.pddl and merge.json: plan planned the mix."""
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", tmp_path)
    done = subprocess.run(
        [sys.executable, "-c", _DIE_AT_RENAME, "problem.pddl", "merge", str(phone_run / "kb_m.json"), "--kb", str(PHONE_KB),
         "--task", "unlock_only", "--out", str(tmp_path)],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 9, done.stderr
    run_cpmp("plan", tmp_path / "domain.pddl")  # reads the set: finds the cut commit and finishes it
    record = json.loads((tmp_path / "merge.json").read_text())
    plan_text = (tmp_path / "plan.txt").read_text()
    for name in ("domain.pddl", "problem.pddl"):
        assert record["outputs"][name] == files.sha256_file(tmp_path / name), f"{name} is of another merge"
        assert record["outputs"][name] in plan_text, f"plan.txt was planned for another {name}"
    assert not [n for n in listing(tmp_path) if n.endswith(".tmp")]


def test_plan_refuses_a_domain_replaced_from_another_merge(phone_run, tmp_path):
    other = tmp_path / "other"
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "unlock_only", "--out", other)
    task = tmp_path / "task"
    run_cpmp("merge", phone_run / "kb_m.json", "--kb", PHONE_KB, "--task", "call_all", "--out", task)
    shutil.copy(other / "problem.pddl", task / "problem.pddl")
    done = run_cpmp("plan", task / "domain.pddl", check=False)
    assert done.returncode == 3, done.stderr
    line = done.stderr.strip().splitlines()[-1]
    assert str(task / "problem.pddl") in line and "merge" in line
    assert not (task / "plan.txt").exists()


def test_a_partition_without_a_picture_removes_the_old_picture_of_its_set(tmp_path, monkeypatch):
    from cpmp_cli.planning import partition as part

    domain = ROOT / "tests" / "fixtures" / "pddl" / "corridor" / "domain.pddl"
    if shutil.which("dot") is None:
        pytest.skip("needs graphviz's dot for the first picture")
    part.run_partition(domain, tmp_path)
    assert (tmp_path / "partition.png").is_file()
    monkeypatch.setattr(part.shutil, "which", lambda name: None)
    part.run_partition(domain, tmp_path)
    assert not (tmp_path / "partition.png").exists(), "a picture of another partition stayed beside the new one"


def test_explore_commits_its_two_files_from_the_stage_process(tmp_path):
    run_cpmp("explore", PHONE_SCENE, "--out", tmp_path, "--budget", "500")
    manifest = json.loads((tmp_path / ".explore.set.json").read_text())
    assert manifest["files"] == {name: files.sha256_file(tmp_path / name) for name in ("explore.json", "tree.npz")}


# --------------------------------------------------------------------------- temporary files of other writers


def _dead_pid() -> int:
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def test_a_write_removes_only_temporary_files_whose_writer_is_dead(tmp_path):
    target = tmp_path / "kb_m.json"
    live = tmp_path / f".kb_m.json.{os.getpid()}.0123456789ab.tmp"  # another writer, in progress
    dead = tmp_path / f".kb_m.json.{_dead_pid()}.0123456789ab.tmp"
    old = tmp_path / ".kb_m.json.abc123.tmp"  # an older cpmp's name, without a pid, from yesterday
    young = tmp_path / ".kb_m.json.def456.tmp"  # the same, written a moment ago
    for path in (live, dead, old, young):
        path.write_bytes(b"half")
    os.utime(old, (time.time() - 86400, time.time() - 86400))
    files.write_bytes_atomic(target, b"{}\n")
    assert target.read_bytes() == b"{}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["kb_m.json", live.name, young.name])


def test_checking_a_folder_removes_the_probes_of_dead_stages_only(tmp_path):
    """Found by bench/soak.py: extract killed by SIGKILL while it probed its output folder left
    .cpmp-probe.PID.*.tmp there for good (no write of a file of that name ever removed it)."""
    dead = tmp_path / f".cpmp-probe.{_dead_pid()}.0a1b2c3d.tmp"
    live = tmp_path / f".cpmp-probe.{os.getppid()}.4e5f6a7b.tmp"  # another stage probing at this moment
    other = tmp_path / f".kb_m.json.{_dead_pid()}.8c9d0e1f.tmp"  # left to the next write of kb_m.json
    for path in (dead, live, other):
        path.write_bytes(b"\0" * 4096)
    files.check_output_folder(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, other.name])


def test_a_work_folder_is_named_by_its_stage_and_removes_those_of_dead_stages(tmp_path, monkeypatch):
    """Found by bench/soak.py: plan killed by SIGKILL before its leash took its temporary folder over
    left cpmp-plan-* in $TMPDIR for good, and once the probe file of Python's tempfile. Work folders
    carry the stage's pid, the next one removes those of dead stages, and $TMPDIR is not probed."""
    import tempfile

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", None)
    monkeypatch.setattr(tempfile, "_get_default_tempdir", lambda: pytest.fail("tempfile probed $TMPDIR"))
    dead = tmp_path / f"cpmp-plan-{_dead_pid()}-abc123"
    live = tmp_path / f"cpmp-plan-{os.getppid()}-def456"  # another plan, running
    other_kind = tmp_path / f"cpmp-whynot-{_dead_pid()}-0a1b2c"
    not_ours = tmp_path / "cpmp-plan-notes"
    for folder in (dead, live, other_kind, not_ours):
        folder.mkdir()
        (folder / "output.sas").write_text("begin_version\n")
    with files.work_folder("plan") as work:
        assert work.parent == tmp_path and work.name.startswith(f"cpmp-plan-{os.getpid()}-")
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted([work.name, live.name, other_kind.name, not_ours.name])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, other_kind.name, not_ours.name])


def test_ctrl_c_during_a_commit_comes_after_it_and_the_line_says_the_files_were_written(tmp_path, monkeypatch):
    """Found by bench/soak.py: a SIGINT held while merge committed was raised before the set was counted
    as committed, so the one line said "nothing written (the previous files are intact)" of new files."""
    from cpmp_cli import cli

    real_apply = files._apply

    def apply_then_ctrl_c(folder, manifest):
        real_apply(folder, manifest)
        os.kill(os.getpid(), signal.SIGINT)  # held until the commit ends

    monkeypatch.setattr(files, "_apply", apply_then_ctrl_c)
    monkeypatch.setattr(files, "COMMITTED", [])
    with pytest.raises(KeyboardInterrupt) as raised:
        with files.OutputSet(tmp_path, "extract") as outputs:
            files.write_text_atomic(tmp_path / "kb_m.json", "{}\n")
            files.write_text_atomic(tmp_path / "kb_m.pddl", "; kb_m\n")
    assert files.COMMITTED == [outputs] and (tmp_path / "kb_m.json").read_text() == "{}\n"
    assert cli._interrupted_line("extract", raised.value) == (
        f"cpmp extract: interrupted by SIGINT; after writing extract's files in {tmp_path}")


def test_a_time_limit_running_out_during_the_commit_lets_it_finish(tmp_path, monkeypatch):
    """Writing the outputs is not cut by the limit: the work was done in time, the set is written whole."""
    from cpmp_cli import processes

    real_apply = files._apply

    def slow_apply(folder, manifest):  # a slow disk: the renames outlast the limit
        time.sleep(0.5)
        real_apply(folder, manifest)

    monkeypatch.setattr(files, "_apply", slow_apply)
    with processes.time_limit(0.2):
        with files.OutputSet(tmp_path, "extract"):
            files.write_text_atomic(tmp_path / "kb_m.json", "{}\n")
            files.write_text_atomic(tmp_path / "kb_m.pddl", "; kb_m\n")
        time.sleep(0.5)  # a pending alarm would be raised here
    assert (tmp_path / "kb_m.json").read_text() == "{}\n" and (tmp_path / "kb_m.pddl").read_text() == "; kb_m\n"
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_a_stage_s_signal_handlers_are_swapped_with_its_signals_blocked(monkeypatch):
    """A SIGTERM arriving while a finishing stage puts the default handler back can fall into CPython's
    window inside signal.signal and be dropped ("Signal 15 ignored due to race condition", exit 0).
    Each swap, at the start and at the end, happens with SIGINT and SIGTERM blocked."""
    import signal as signals

    from cpmp_cli import cli

    masks = []
    real_signal = signals.signal

    def noting(number, handler):
        if number in (signals.SIGINT, signals.SIGTERM):
            masks.append(signals.pthread_sigmask(signals.SIG_BLOCK, []))
        return real_signal(number, handler)

    before = signals.getsignal(signals.SIGINT), signals.getsignal(signals.SIGTERM)
    monkeypatch.setattr(cli.signal, "signal", noting)
    with cli._signals_end_the_stage():
        assert signals.getsignal(signals.SIGTERM) is cli._on_sigterm
        inside = signals.pthread_sigmask(signals.SIG_BLOCK, [])
    assert len(masks) == 4 and all({signals.SIGINT, signals.SIGTERM} <= mask for mask in masks)
    assert not {signals.SIGINT, signals.SIGTERM} & inside, "blocked only while swapping"
    assert not {signals.SIGINT, signals.SIGTERM} & signals.pthread_sigmask(signals.SIG_BLOCK, [])
    assert (signals.getsignal(signals.SIGINT), signals.getsignal(signals.SIGTERM)) == before


class _InterruptingDescriptor:
    def __set_name__(self, owner, name):
        from cpmp_cli.errors import StageInterrupted

        raise StageInterrupted("SIGTERM")  # as cpmp's SIGTERM handler raises, wherever the stage is


def test_a_signal_during_a_class_s_creation_is_an_interruption_not_an_internal_error(monkeypatch, tmp_path):
    """Found by bench/soak.py: SIGTERM while partition imported networkx was raised in a descriptor's
    __set_name__, which Python 3.11 wraps in a RuntimeError: exit 70 "internal error". An error raised
    from an interruption is the interruption: one line, exit 143."""
    from typer.testing import CliRunner

    from cpmp_cli import cli
    from cpmp_cli.planning import partition

    def importing_a_graph_library(*args, **kwargs):
        type("DiGraph", (), {"succ": _InterruptingDescriptor()})

    monkeypatch.setattr(partition, "run_partition", importing_a_graph_library)
    monkeypatch.setattr(files, "COMMITTED", [])  # the sets earlier in-process stages of this session wrote
    domain = tmp_path / "domain.pddl"
    domain.write_text("(define (domain d))\n")
    done = CliRunner().invoke(cli.app, ["partition", str(domain)])
    assert done.exit_code == 143, done.output
    assert done.output.strip().splitlines() == ["cpmp partition: interrupted by SIGTERM; nothing written (the previous files are intact)"]


# --------------------------------------------------------------------------- children's environment


def _rendering_choice() -> tuple[str | None, bool]:
    """In a spawned child: its MUJOCO_GL, and whether importing MuJoCo imported glfw."""
    import mujoco  # noqa: F401  (the import is what is tested)

    return os.environ.get("MUJOCO_GL"), "glfw" in sys.modules


def test_spawned_children_start_with_rendering_off_unless_the_user_chose(monkeypatch):
    """glfw's import starts a version-probing grandchild that no parent-death signal reaches:
    killed mid-import by a time limit, it printed a BrokenPipeError traceback after the one line."""
    from cpmp_cli import processes

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    assert processes.run_in_fresh_process("the probe", ROOT, _rendering_choice) == ("disable", False)
    assert "MUJOCO_GL" not in os.environ  # this process is left as it was
    monkeypatch.setenv("MUJOCO_GL", "egl")
    assert processes.run_in_fresh_process("the probe", ROOT, _rendering_choice)[0] == "egl"


# Runs a stage through the console script's entry point, noting every subprocess.Popen it starts (glfw's
# version probe is one): prints the exit code, whether glfw was imported, and how many probes ran.
_GLFW_PROBE = """
import subprocess, sys
started = []
popen_init = subprocess.Popen.__init__
def noted(self, args, *rest, **options):
    started.append(" ".join(map(str, args)))
    popen_init(self, args, *rest, **options)
subprocess.Popen.__init__ = noted
from cpmp_cli.__main__ import main
sys.argv = ["cpmp", *sys.argv[1:]]
try:
    main()
except SystemExit as end:
    code = end.code
print(code, "glfw" in sys.modules, sum("glfwGetVersion" in command for command in started))
"""


def test_a_stage_s_own_process_imports_mujoco_with_rendering_off(marked, tmp_path):
    """Found by bench/soak.py: explore killed by SIGKILL while MuJoCo's import ran glfw's version probe
    (a ``python -c`` grandchild no parent-death signal reaches) left that probe writing a BrokenPipeError
    traceback on the terminal. Stages that never render import MuJoCo with MUJOCO_GL=disable: no glfw."""
    env = {k: v for k, v in marked.env.items() if k != "MUJOCO_GL"}
    args = ["explore", PHONE_SCENE, "--out", tmp_path / "run", "--budget", 200]
    done = subprocess.run([sys.executable, "-c", _GLFW_PROBE, *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["0", "False", "0"], done.stdout + done.stderr


# A parent handing a fresh child a big argument (as decode hands its walks to the path simplifier).
_BIG_ARGUMENT = """
from pathlib import Path
from cpmp_cli import processes
processes.run_in_fresh_process("the reader", Path("."), len, b"x" * (32 << 20))
"""


def test_a_parent_killed_while_handing_its_child_a_big_argument_leaves_no_traceback(marked, tmp_path):
    """Found by bench/soak.py: decode SIGKILLed while its path simplifier started; the child, reading
    its start-up data, printed "pickle data was truncated" with a traceback. The arguments now come
    after the child is tied to its parent: it dies with it, silently."""
    err = tmp_path / "stderr"
    with open(err, "w") as handle:
        parent = subprocess.Popen([sys.executable, "-c", _BIG_ARGUMENT], cwd=ROOT, env=marked.env,
                                  stdout=subprocess.DEVNULL, stderr=handle)
        marked.wait_for(3)  # the parent, multiprocessing's resource tracker, the child starting
        parent.kill()
        parent.wait(timeout=30)
    assert marked.survivors() == []
    assert err.read_text() == ""


_MASK_PROBE = """
import multiprocessing, signal
from cpmp_cli import processes
with processes._spawning():
    child = multiprocessing.get_context("spawn").Process(target=int)
    child.start()  # the first spawned child: multiprocessing starts its resource tracker here
    held = signal.pthread_sigmask(signal.SIG_BLOCK, [])
child.join()
print(signal.SIGINT in held, signal.SIGTERM in held)
"""


def test_starting_the_first_child_keeps_ctrl_c_held_until_the_child_has_set_up():
    """multiprocessing's resource tracker unblocks SIGINT and SIGTERM after it starts: inside
    ``_spawning`` that let a Ctrl-C kill the next child in its interpreter's start-up, with a
    traceback (seen once in the suite, on a loaded machine)."""
    done = subprocess.run([sys.executable, "-c", _MASK_PROBE], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "True"]


def test_a_time_limit_caught_while_a_child_starts_is_raised_once_it_has_started():
    """A signal the kernel delivered just before the block can have its Python handler run inside
    ``Process.start``, after the fork and before the child's start-up data is written: the child then
    printed EOFError tracebacks (4 in 40 decodes at --time-limit 0.05). Here the handler such a signal
    would run is run inside the block: the limit must be raised after it, not inside."""
    from cpmp_cli import processes
    from cpmp_cli.errors import TimeLimitReached

    finished_inside = False
    with processes.time_limit(1000.0):
        with pytest.raises(TimeLimitReached):
            with processes._spawning():
                signal.getsignal(signal.SIGALRM)(signal.SIGALRM, None)
                finished_inside = True
    assert finished_inside


def _sleep_then_say(seconds: float) -> str:
    time.sleep(seconds)
    return "done"


def _prove_unsolvable() -> None:
    from cpmp_cli.errors import UnsolvableError

    raise UnsolvableError("no plan reaches the goal")


def _fail_like_a_bug() -> None:
    raise ZeroDivisionError("a bug in the child")


def test_a_fresh_process_past_its_deadline_or_aborted_is_killed_and_says_why():
    """``plan --planner factored`` runs on these: the deadline is --time-limit, abort is "the PDDL
    turned out unreadable meanwhile". Both must end the wait at once and leave no child."""
    from cpmp_cli import processes

    started = time.monotonic()
    with pytest.raises(processes.WaitStopped) as stopped:
        processes.run_in_fresh_process("the sleeper", ROOT, _sleep_then_say, 60.0, deadline=time.monotonic() + 3.0)
    assert stopped.value.reason == "deadline" and time.monotonic() - started < 30
    calls = []
    with pytest.raises(processes.WaitStopped) as stopped:
        processes.run_in_fresh_process("the sleeper", ROOT, _sleep_then_say, 60.0,
                                       abort=lambda: calls.append(1) or len(calls) > 3)
    assert stopped.value.reason == "abort" and len(calls) == 4
    assert multiprocessing.active_children() == []
    assert processes.run_in_fresh_process("the sleeper", ROOT, _sleep_then_say, 0.0,
                                          deadline=time.monotonic() + 60.0) == "done"


def test_a_fresh_process_s_answers_come_back_as_themselves_and_its_bugs_as_internal_errors():
    """An unsolvable task found in the factored planner's process is exit 4 in the stage, not 70."""
    from cpmp_cli import processes
    from cpmp_cli.errors import CpmpError, UnsolvableError

    with pytest.raises(UnsolvableError, match="no plan reaches the goal"):
        processes.run_in_fresh_process("the planner", ROOT, _prove_unsolvable)
    with pytest.raises(CpmpError) as bug:
        processes.run_in_fresh_process("the planner", ROOT, _fail_like_a_bug)
    assert type(bug.value) is CpmpError and "ZeroDivisionError" in str(bug.value)


def _threads_while_the_stage_runs(argv: list[str], env: dict) -> int:
    """The most threads the cpmp process had while its stage's SIGTERM handler was in place."""
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    threads = None
    try:
        while proc.poll() is None:
            try:
                status = dict(line.split(":", 1) for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines())
            except (OSError, ValueError):
                break
            if int(status["SigCgt"], 16) >> (signal.SIGTERM - 1) & 1:
                threads = max(threads or 0, int(status["Threads"]))
            time.sleep(0.001)
    finally:
        _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert threads is not None, "the stage ended before it was seen running"
    return threads


def test_a_stage_runs_numpy_on_one_thread_so_a_signal_cannot_land_elsewhere(phone_run, tmp_path):
    """While the main thread holds SIGINT/SIGTERM blocked (a commit, a handler swap) the kernel gives a
    signal to any thread that does not block it; on an OpenBLAS thread CPython notes it but cannot wake
    the main thread, which finished the stage and exited 0 (bench/soak.py: 2 lost signals in 200)."""
    argv = [*cpmp_executable(), "extract", str(phone_run / "tree.npz"), "--out", str(tmp_path / "out")]
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    assert _threads_while_the_stage_runs(argv, env) == 1
    # the user's own choice stands (numpy's and scipy's OpenBLAS: the count above would have seen them)
    assert _threads_while_the_stage_runs(argv, {**env, "OPENBLAS_NUM_THREADS": "2"}) > 1


def test_an_interruption_python_swallowed_on_its_way_still_ends_the_stage_as_interrupted(monkeypatch):
    """bench/soak.py: a late SIGTERM whose handler ran inside importlib's module-lock weakref callback
    ("Exception ignored in ...") was lost and the stage exited 0. The handler's interruption is kept:
    the stage that ran on to its end is ended as interrupted (one line, 143) once its work is done."""
    from cpmp_cli import cli
    from cpmp_cli.errors import StageInterrupted

    class SignalledWhenCollected:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):  # bytecode after the signal: its handler raises here, inside __del__
                pass

    dropped = []
    monkeypatch.setattr(sys, "unraisablehook", lambda unraisable: dropped.append(unraisable.exc_value))
    finished = []
    with pytest.raises(StageInterrupted, match="SIGTERM"):
        with cli._signals_end_the_stage():
            SignalledWhenCollected()  # collected at once: the exception is printed and dropped by Python
            finished.append(True)
    assert finished == [True]
    assert len(dropped) == 1 and isinstance(dropped[0], StageInterrupted)  # Python did drop it
    with cli._signals_end_the_stage():  # the next stage starts with nothing recorded
        pass
