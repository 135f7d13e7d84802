"""Work done in other processes: a fresh child for a stage, a pool of workers for independent tasks.

OMPL and MuJoCo run outside the CLI's own process, so that a crash in them
becomes one error line with an exit code instead of a dead command, and so
that OMPL's generator starts from a known seed. Two shapes are needed:

- ``run_in_fresh_process``: one spawned child runs one function and sends its
  result back (explore's coordinator, decode's path simplifier);
- ``TaskPool``: independent tasks (one mode's exploration, one mode's zone
  search) on ``workers`` processes, the calling one among them, each task
  handed to whichever worker is free. With one worker the tasks run in the
  calling process, when their result is first asked for. A task must not depend on where it runs:
  it reseeds OMPL from its own key (``rrt.reseed``), so artifacts do not
  depend on the number of workers.

A task raising an exception is reported as ``("error", kind, detail, trace)``
(for an ``InputError``: the file it names instead of the trace) and raised
again in the caller as a ``CpmpError`` or that same ``InputError``, so the
exit-code mapping sees one kind of error wherever the work ran.

Every child dies with the process that started it and ignores Ctrl-C, which
that process handles for it (``_die_with_parent``): nothing outlives a stage
killed by its pid, nothing prints a traceback of its own on Ctrl-C. The stage's
wall-clock limit (``time_limit``) is here too, since it must end a child as well.
See docs/processes.md.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import threading
import time
import traceback
from contextlib import contextmanager
from multiprocessing import resource_tracker
from multiprocessing.connection import wait as wait_for
from pathlib import Path
from typing import Callable

from cpmp_cli.errors import (
    CpmpError, IncompleteExplorationError, InputError, LimitReachedError, ReplayFailedError, StageInterrupted,
    TimeLimitReached, ToolFailedError, UnsolvableError,
)

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _outcome(function, args) -> tuple:
    """Run ``function(*args)``; an exception becomes a picklable error record."""
    try:
        return ("ok", function(*args))
    except Exception as exc:  # reported to the caller, which maps it to an exit code
        if isinstance(exc, InputError):
            return ("error", "InputError", exc.detail, exc.where)
        return ("error", type(exc).__name__, str(exc), traceback.format_exc())


# Errors that are answers, not bugs: raised again in the caller as themselves (same message, same exit
# code): a task unsolvable, a limit reached, a missing or unreachable Ray cluster (ToolFailedError, exit 7;
# cluster.py)... Any other exception of the child is a bug there: a CpmpError (exit 70) with the child's trace.
_ANSWERS = {kind.__name__: kind for kind in (
    UnsolvableError, LimitReachedError, ReplayFailedError, ToolFailedError, IncompleteExplorationError)}


def _unwrap(message: tuple, what: str, origin: Path):
    if message[0] == "ok":
        return message[1]
    _, kind, text, trace_or_where = message
    if kind == "InputError":
        raise InputError(trace_or_where or origin, text)
    if kind in _ANSWERS:
        raise _ANSWERS[kind](text)
    raise CpmpError(f"{what} failed: {kind}: {text}\n{trace_or_where}")


# ------------------------------------------------------------------ lifetimes

def _die_with_parent(parent_pid: int) -> None:
    """A spawned child's first act: never outlive the process that started it, never see Ctrl-C.

    Linux's parent-death signal kills this process (SIGKILL: nothing runs, so
    nothing is written) as soon as its parent exits, however the parent died
    (SIGKILL by pid, ``subprocess.run(timeout=...)``, a crash); a child of
    ours that starts its own children sets it there too, so a whole tree goes.
    If the parent died before the signal was set, ``getppid`` tells: the child
    was adopted by another process. Ctrl-C reaches the whole terminal process
    group: the children ignore it and the process the user started, which
    gets it too, ends them (no traceback of theirs, no half-done file). The
    parent started us with SIGINT blocked (``_spawning``) so that no Ctrl-C
    during our start-up raised here; it is ignored before it is unblocked.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(_HELD_WHILE_SPAWNING))
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the parent's kill on its way out must do
        pass
    if os.getppid() != parent_pid:
        os._exit(1)  # the parent is gone already: do nothing on its behalf


# Signals that end a stage: Ctrl-C, SIGTERM and the --time-limit's SIGALRM (``time_limit``).
# Raised in the middle of ``Process.start`` (after the fork, before the child's pid is known and
# its pickled start-up data written), one would leave a child that cannot be killed and that
# prints an EOFError traceback on the user's terminal.
_HELD_WHILE_SPAWNING = (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)


@contextmanager
def _spawning():
    """A child starts whole: no signal's exception is raised inside ``Process.start``
    (``signals_held``); the child inherits the block, so one sent to it during its start-up
    waits until it has set up (``_die_with_parent``). Once the child is started a noted signal
    is handled as it would have been (the caller then ends the child like any other time).
    The child also starts with MuJoCo's rendering off (``without_rendering``).
    """
    with without_rendering():
        # multiprocessing starts its resource tracker with the first spawned child and then
        # *unblocks* SIGINT and SIGTERM on its way out, in the middle of our block: the child
        # would start with Ctrl-C deliverable and die in its interpreter's start-up with a
        # traceback. Started here, before the block, the tracker leaves the mask alone.
        resource_tracker.ensure_running()
        with signals_held():
            yield


@contextmanager
def signals_held():
    """SIGINT, SIGTERM and SIGALRM neither raise nor interrupt inside; handled on the way out.

    Two layers, because a signal can be caught by the kernel just before the block and its
    Python handler still run later, inside: the handlers are swapped for one that only notes
    the signal (``_signals_deferred``), and the signals are blocked (what a child started
    inside inherits). For work that must end whole: a child's start, a set's commit
    (``artifacts.files.OutputSet``). Main thread only, where Python runs signal handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with _signals_deferred():
        held = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_WHILE_SPAWNING)
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)


@contextmanager
def _signals_deferred():
    """Inside: the stage-ending signals are only noted. On the way out: the first one is handled
    by the handler it had (which raises: KeyboardInterrupt, SIGTERM's, the time limit's)."""
    noted: list[int] = []

    def note(signum, frame) -> None:
        noted.append(signum)

    previous = {number: signal.signal(number, note) for number in _HELD_WHILE_SPAWNING}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
    if noted:
        handler = previous[noted[0]]
        if callable(handler):
            handler(noted[0], None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(noted[0])


@contextmanager
def without_rendering():
    """``MUJOCO_GL=disable`` in this process's environment inside, unless the user chose one.

    For work that never renders: spawned children (they explore and simplify) and every
    stage but ``render`` (``cli._stage``), which import MuJoCo only to check, explore and
    replay. Importing MuJoCo with ``MUJOCO_GL`` unset imports glfw, whose import runs a
    Python subprocess to read the library's version: a grandchild no parent-death signal
    reaches, which, when the process importing MuJoCo is killed meanwhile (SIGKILL, a time
    limit, Ctrl-C), writes a BrokenPipeError traceback on the user's terminal.
    """
    if "MUJOCO_GL" in os.environ:
        yield
        return
    os.environ["MUJOCO_GL"] = "disable"
    try:
        yield
    finally:
        os.environ.pop("MUJOCO_GL", None)


def _end(process) -> None:
    """Kill a child at once and reap it (SIGKILL: it holds nothing that needs an orderly end)."""
    if process.is_alive():
        process.kill()
    process.join()


def _died_message(what: str, exitcode: int | None) -> BaseException:
    """A child found dead: killed by SIGINT or SIGTERM is an interruption (exit 130), else a failure."""
    if exitcode is not None and exitcode < 0 and -exitcode in (signal.SIGINT, signal.SIGTERM):
        return StageInterrupted(signal.Signals(-exitcode).name, f"{what} was stopped")
    return CpmpError(f"{what} process died (exit code {exitcode}); rerun with --debug")


def _child_main(parent_pid: int, work, sender) -> None:
    """A fresh child: tied to its parent first, then the work (function and arguments) read from ``work``.

    The arguments come over a pipe of their own, not in the start-up data multiprocessing hands
    a spawned child: a big one (decode's walks) fills the pipe, so the parent writes while the
    child reads, and a parent killed by SIGKILL meanwhile left the child's interpreter printing
    "pickle data was truncated" with its traceback on the user's terminal (found by bench/soak.py).
    Read after the parent-death signal is set, a cut-off read ends with the child killed, silently.
    """
    _die_with_parent(parent_pid)
    try:
        function, args = work.recv()
        work.close()
        sender.send(_outcome(function, args))
    finally:
        sender.close()


class WaitStopped(Exception):
    """``run_in_fresh_process`` stopped waiting and killed the child: ``reason`` is "deadline" or "abort"."""

    def __init__(self, what: str, reason: str):
        self.reason = reason
        super().__init__(f"{what}: {reason}")


def run_in_fresh_process(what: str, origin: Path, function, *args, deadline: float | None = None,
                         abort: Callable[[], bool] | None = None):
    """``function(*args)`` in a freshly spawned process (it may start its own workers); its result.

    ``what`` names the work in error messages ("the explorer"); ``origin`` is
    the file an ``InputError`` raised there is about. The child dies with
    this process (``_die_with_parent``), and if this one stops waiting for
    any reason (Ctrl-C, SIGTERM, a time limit) it kills the child first.
    ``deadline`` (a ``time.monotonic()`` value) and ``abort`` (polled while
    waiting: True stops) end the wait early with ``WaitStopped``: a limit of
    the caller's own rather than the stage's SIGALRM (``time_limit``).
    Errors that are answers (unsolvable, a limit reached, a bad input file...)
    come back as themselves; anything else the child raised is a bug (exit 70).
    """
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    work_receiver, work_sender = context.Pipe(duplex=False)
    # Not a daemon: a daemonic process may not start the workers of a TaskPool.
    child = context.Process(target=_child_main, args=(os.getpid(), work_receiver, sender))
    try:
        with _spawning():
            child.start()
        sender.close()
        work_receiver.close()
        try:
            work_sender.send((function, args))  # the child reads it once it dies with this process (_child_main)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the child died first: its end of the result pipe says so below
        finally:
            work_sender.close()
        _wait_for_message(receiver, what, deadline, abort)
        try:
            message = receiver.recv()
        except EOFError:
            child.join()
            raise _died_message(what, child.exitcode) from None
    finally:
        receiver.close()
        if child.pid is not None:
            _end(child)
    return _unwrap(message, what, origin)


def _wait_for_message(receiver, what: str, deadline: float | None, abort: Callable[[], bool] | None) -> None:
    """Return once the child's message (or its death: EOF) can be read; WaitStopped past the deadline or on abort."""
    if deadline is None and abort is None:
        return  # recv() blocks (a signal's exception still ends it)
    while not receiver.poll(_POLL_SECONDS if deadline is None else max(0.0, min(_POLL_SECONDS, deadline - time.monotonic()))):
        if deadline is not None and time.monotonic() >= deadline:
            raise WaitStopped(what, "deadline")
        if abort is not None and abort():
            raise WaitStopped(what, "abort")


_POLL_SECONDS = 0.02  # how often a waiting parent looks at its deadline and abort()


# ------------------------------------------------------------------ time limits

_limit = {"armed": False, "what": ""}


def _on_alarm(signum, frame) -> None:
    if _limit["armed"]:
        _limit["armed"] = False
        raise TimeLimitReached(_limit["what"])


@contextmanager
def time_limit(seconds: float | None):
    """A wall-clock limit on the work inside: TimeLimitReached (exit 5) is raised when it runs out.

    SIGALRM interrupts the work wherever it is (a child it waits for is killed
    on the way out, ``run_in_fresh_process``); committing the outputs disarms
    it (``artifacts.OutputSet.commit``), so a stage is never stopped halfway
    through writing them. ``None``: no limit. Main thread only.
    """
    if seconds is None:
        yield
        return
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    _limit.update(armed=True, what=f"the --time-limit of {seconds:g} s ran out")
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        disarm_time_limit()
        signal.signal(signal.SIGALRM, previous)


def disarm_time_limit() -> None:
    """The work is done in time: no SIGALRM raises any more (a pending one is ignored)."""
    _limit["armed"] = False
    if threading.current_thread() is threading.main_thread():
        signal.setitimer(signal.ITIMER_REAL, 0)


# ------------------------------------------------------------------ the pool

def _worker_main(parent_pid: int, initializer, initargs, index: int, connection) -> None:
    """A spawned worker: build its context once, say it is ready, then run tasks until the pipe closes.

    Tasks and results travel over one pipe per worker, not ``multiprocessing``
    queues: a queue's semaphores are registered with the resource tracker,
    which prints "leaked semaphore objects" whenever a worker is killed.
    """
    _die_with_parent(parent_pid)
    context = initializer(*initargs)
    connection.send((None, None))  # ready: only now is it handed tasks (start-up takes a second or two)
    while True:
        try:
            task_id, function, args = connection.recv()
        except EOFError:  # the pool closed
            return
        connection.send((task_id, _outcome(function, (context, *args))))


class TaskPool:
    """Tasks ``function(context, *args)`` on ``workers`` processes; results asked for by task id.

    The calling process is one of the workers: it keeps the tasks not handed
    out yet, a thread of it gives one at a time to each of the ``workers - 1``
    spawned processes as soon as that one is idle, and the caller runs a
    task itself (with ``inline_context``) while it waits for a result no
    process has finished. So one worker means no process at all, and two
    keep both cores busy. ``initializer(*initargs)`` builds each spawned
    worker's context once (a scene and its simulator). Use as a context
    manager: leaving it stops the workers; tasks nobody asked for
    (speculative ones) are dropped. The workers die with the process that
    made the pool (``_die_with_parent``).
    """

    def __init__(self, workers: int, initializer, initargs: tuple, inline_context, what: str, origin: Path):
        self.workers = workers
        self.what, self.origin = what, Path(origin)
        self.inline_context = inline_context
        self._waiting: dict[int, tuple] = {}  # submitted, not handed out (insertion order: first come, first served)
        self._running: set[int] = set()  # task ids a spawned worker is running
        self._done: dict[int, tuple] = {}
        self._next_id = 0
        self._processes, self._connections, self._idle = [], [], []
        self._starting: set[int] = set()  # spawned workers still importing: tasks wait or run here meanwhile
        self._lock = threading.Condition()
        self._failure: CpmpError | None = None
        self._closing = False
        if workers > 1:
            context = multiprocessing.get_context("spawn")
            for index in range(workers - 1):
                mine, theirs = context.Pipe(duplex=True)
                process = context.Process(target=_worker_main, daemon=True,
                                          args=(os.getpid(), initializer, initargs, index, theirs))
                with _spawning():
                    process.start()
                theirs.close()
                self._processes.append(process)
                self._connections.append(mine)
                self._starting.add(index)
            self._dispatcher = threading.Thread(target=self._dispatch, daemon=True)
            self._dispatcher.start()

    def __enter__(self) -> TaskPool:
        return self

    def __exit__(self, *_) -> None:
        self.close()

    def submit(self, function, *args) -> int:
        """Queue ``function(context, *args)``; returns the id to ask for its result with."""
        with self._lock:
            task_id = self._next_id
            self._next_id += 1
            self._waiting[task_id] = (function, args)
            self._hand_out()
        return task_id

    def outstanding(self) -> int:
        """Tasks submitted whose results have not arrived yet."""
        with self._lock:
            return self._next_id - len(self._done)

    def result(self, task_id: int):
        """The task's result; while it runs elsewhere, this process runs the next waiting task itself."""
        while True:
            with self._lock:
                if self._failure is not None:
                    raise self._failure
                if task_id in self._done:
                    message = self._done[task_id]
                    break
                if not self._waiting:
                    self._lock.wait(timeout=1.0)
                    continue
                mine = task_id if task_id in self._waiting else next(iter(self._waiting))
                function, args = self._waiting.pop(mine)
            outcome = _outcome(function, (self.inline_context, *args))
            with self._lock:
                self._done[mine] = outcome
        return _unwrap(message, self.what, self.origin)

    def _hand_out(self) -> None:
        """Give waiting tasks to idle workers (the lock held; an idle worker is waiting on its pipe)."""
        while self._idle and self._waiting:
            task_id = next(iter(self._waiting))
            function, args = self._waiting.pop(task_id)
            index = self._idle.pop(0)
            self._running.add(task_id)
            try:
                self._connections[index].send((task_id, function, args))
            except OSError:  # the worker died: the dispatcher reports it; the task waits here meanwhile
                self._running.discard(task_id)
                self._waiting[task_id] = (function, args)
                return

    def _dispatch(self) -> None:
        """The thread that takes the workers' messages: results, "ready", and notices that one died."""
        by_connection = {c: i for i, c in enumerate(self._connections)}
        by_sentinel = {p.sentinel: p for p in self._processes}
        while not self._closing:
            ready = wait_for([*by_connection, *by_sentinel], timeout=0.5)
            for item in ready:
                if item in by_connection:
                    try:
                        task_id, message = item.recv()
                    except (EOFError, OSError):  # its process is dead: its sentinel says so
                        del by_connection[item]
                        continue
                    self._took(by_connection[item], task_id, message)
            dead = [process for sentinel, process in by_sentinel.items() if sentinel in ready]
            if dead and not self._closing:
                dead[0].join()
                with self._lock:
                    self._failure = CpmpError(
                        f"a worker of {self.what} died (exit code {dead[0].exitcode}); rerun with --debug")
                    self._lock.notify_all()
                return

    def _took(self, index: int, task_id, message) -> None:
        with self._lock:
            if task_id is None:  # a worker finished starting
                self._starting.discard(index)
            else:
                self._running.discard(task_id)
                self._done[task_id] = message
            self._idle.append(index)
            self._hand_out()
            self._lock.notify_all()

    def close(self) -> None:
        self._closing = True
        if self._processes:
            self._dispatcher.join()  # it looks at the flag twice a second
        for process in self._processes:
            _end(process)
        for connection in self._connections:
            connection.close()
        self._processes, self._connections = [], []
