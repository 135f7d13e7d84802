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
"""

from __future__ import annotations

import multiprocessing
import queue
import threading
import traceback
from pathlib import Path

from cpmp_cli.errors import CpmpError, InputError


def _outcome(function, args) -> tuple:
    """Run ``function(*args)``; an exception becomes a picklable error record."""
    try:
        return ("ok", function(*args))
    except Exception as exc:  # reported to the caller, which maps it to an exit code
        if isinstance(exc, InputError):
            return ("error", "InputError", exc.detail, exc.where)
        return ("error", type(exc).__name__, str(exc), traceback.format_exc())


def _unwrap(message: tuple, what: str, origin: Path):
    if message[0] == "ok":
        return message[1]
    _, kind, text, trace_or_where = message
    if kind == "InputError":
        raise InputError(trace_or_where or origin, text)
    raise CpmpError(f"{what} failed: {kind}: {text}\n{trace_or_where}")


def _child_main(function, args, sender) -> None:
    try:
        sender.send(_outcome(function, args))
    finally:
        sender.close()


def run_in_fresh_process(what: str, origin: Path, function, *args):
    """``function(*args)`` in a freshly spawned process (it may start its own workers); its result.

    ``what`` names the work in error messages ("the explorer"); ``origin`` is
    the file an ``InputError`` raised there is about.
    """
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    # Not a daemon: a daemonic process may not start the workers of a TaskPool.
    child = context.Process(target=_child_main, args=(function, args, sender))
    child.start()
    sender.close()
    try:
        message = receiver.recv()
    except EOFError:
        child.join()
        raise CpmpError(f"{what} process died (exit code {child.exitcode}); rerun with --debug") from None
    finally:
        receiver.close()
    child.join()
    return _unwrap(message, what, origin)


# ------------------------------------------------------------------ the pool

def _worker_main(initializer, initargs, index: int, tasks, results) -> None:
    """A spawned worker: build its context once, say it is ready, then run tasks until terminated."""
    context = initializer(*initargs)
    results.put((index, None, None))  # ready: only now is it handed tasks (start-up takes a second or two)
    while True:
        task_id, function, args = tasks.get()
        results.put((index, task_id, _outcome(function, (context, *args))))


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
    (speculative ones) are dropped.
    """

    def __init__(self, workers: int, initializer, initargs: tuple, inline_context, what: str, origin: Path):
        self.workers = workers
        self.what, self.origin = what, Path(origin)
        self.inline_context = inline_context
        self._waiting: dict[int, tuple] = {}  # submitted, not handed out (insertion order: first come, first served)
        self._running: set[int] = set()  # task ids a spawned worker is running
        self._done: dict[int, tuple] = {}
        self._next_id = 0
        self._processes, self._inboxes, self._idle = [], [], []
        self._starting: set[int] = set()  # spawned workers still importing: tasks wait or run here meanwhile
        self._lock = threading.Condition()
        self._failure: CpmpError | None = None
        self._closing = False
        if workers > 1:
            context = multiprocessing.get_context("spawn")
            self._results = context.Queue()
            for index in range(workers - 1):
                inbox = context.Queue()
                process = context.Process(target=_worker_main, daemon=True,
                                          args=(initializer, initargs, index, inbox, self._results))
                process.start()
                self._processes.append(process)
                self._inboxes.append(inbox)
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
        """Give waiting tasks to idle workers (the lock held)."""
        while self._idle and self._waiting:
            task_id = next(iter(self._waiting))
            function, args = self._waiting.pop(task_id)
            index = self._idle.pop(0)
            self._running.add(task_id)
            self._inboxes[index].put((task_id, function, args))

    def _dispatch(self) -> None:
        """The thread that takes the workers' messages: results, "ready", and notices that one died."""
        while not self._closing:
            try:
                index, task_id, message = self._results.get(timeout=0.5)
            except queue.Empty:
                dead = [p.exitcode for p in self._processes if not p.is_alive()]
                if dead and not self._closing:
                    with self._lock:
                        self._failure = CpmpError(f"a worker of {self.what} died (exit code {dead[0]}); rerun with --debug")
                        self._lock.notify_all()
                    return
                continue
            except (EOFError, OSError):
                return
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
        for process in self._processes:
            process.terminate()
        for process in self._processes:
            process.join()
        if self._processes:
            self._dispatcher.join()
        self._processes = []
