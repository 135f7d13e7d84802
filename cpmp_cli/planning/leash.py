"""Run a planner on a leash: it and everything it starts die with the cpmp process that asked.

Usage (by cpmp_cli/planning/plan.py, never by hand)::

    python -S leash.py PARENT_PID WORKDIR -- planner argv...

The leash is the process cpmp starts; it starts the planner in a process group
of its own and waits. Three ways out:

- the planner exits: every straggler of its group is killed, and the leash
  exits with the planner's status (a planner killed by signal N kills the
  leash with N, so the caller sees the same status it would have seen);
- cpmp sends the leash SIGTERM (a time limit, or cpmp itself interrupted):
  the planner's group is killed, the leash exits 143;
- cpmp dies, even by SIGKILL: the kernel sends the leash SIGTERM
  (``prctl(PR_SET_PDEATHSIG)``), the planner's group is killed and WORKDIR,
  cpmp's temporary folder, is removed, since cpmp cannot do it any more.

A planner that leaves its process group (``setsid``, ``setpgid``) escapes the
group kill; the planner process itself is still tied to the leash by its own
parent-death signal (SIGKILL).

This file imports nothing of cpmp and runs with ``-S`` (no site packages), so
the leash starts in a few milliseconds.
"""

from __future__ import annotations

import ctypes
import os
import resource
import shutil
import signal
import subprocess
import sys

PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
TERMINATED_STATUS = 128 + signal.SIGTERM


def _die_with_parent(sig: int) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent (thread) exits."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, sig, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")


def _planner_preexec() -> None:
    """In the planner, before exec: a group of its own, and death with the leash."""
    os.setpgid(0, 0)
    _die_with_parent(signal.SIGKILL)


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass  # every member has already exited


class _Stop(BaseException):
    """Raised by the SIGTERM handler: stop the planner now."""


def _on_sigterm(signum, frame) -> None:
    raise _Stop


def _wait_unreaped(pid: int) -> None:
    """Block until ``pid`` exits, without reaping it (WNOWAIT); SIGTERM interrupts the wait."""
    os.waitid(os.P_PID, pid, os.WEXITED | os.WNOWAIT)


def _exit_like(returncode: int) -> None:
    """Exit with the planner's status: its code, or death by the same signal."""
    if returncode >= 0:
        sys.exit(returncode)
    sig = -returncode
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # a crashing planner leaves no core here
    if sig not in (signal.SIGKILL, signal.SIGSTOP):  # those two have no handler to reset (EINVAL)
        signal.signal(sig, signal.SIG_DFL)
    os.kill(os.getpid(), sig)
    sys.exit(128 + sig)  # a signal that does not kill by default


def main(argv: list[str]) -> None:
    parent, workdir, separator, *command = argv
    parent_pid = int(parent)
    if separator != "--" or not command:
        sys.exit("usage: leash.py PARENT_PID WORKDIR -- planner argv...")
    signal.signal(signal.SIGTERM, _on_sigterm)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # cpmp decides what an interrupt means
    _die_with_parent(signal.SIGTERM)
    orphaned = os.getppid() != parent_pid  # cpmp died before the line above: no signal will come
    planner = None
    try:
        if orphaned:
            raise _Stop
        try:
            planner = subprocess.Popen(command, preexec_fn=_planner_preexec)
        except OSError as exc:
            sys.stderr.write(f"cannot run {command[0]!r}: {exc.strerror or exc}\n")
            sys.exit(127)
        _wait_unreaped(planner.pid)
        # The planner is a zombie now (or still running): its group id cannot
        # have been reused, so this reaches every straggler it left.
        _kill_group(planner.pid)
        planner.wait()
    except _Stop:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if planner is not None:
            _kill_group(planner.pid)
            planner.wait()
        if os.getppid() != parent_pid:  # cpmp is gone: its temporary folder is ours to remove
            shutil.rmtree(workdir, ignore_errors=True)
        sys.exit(TERMINATED_STATUS)
    _exit_like(planner.returncode)


if __name__ == "__main__":
    main(sys.argv[1:])
