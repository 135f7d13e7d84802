"""Work done in other processes: a fresh child for a stage, a pool of workers for independent tasks.

OMPL and MuJoCo run outside the CLI's own process, so that a crash in them
becomes one error line with an exit code instead of a dead command, and so
that OMPL's generator starts from a known seed. Two shapes are needed:

- ``run_in_fresh_process``: one spawned child runs one function and sends its
  result back (explore's coordinator, decode's path simplifier);
- ``TaskPool``: independent tasks (one mode's exploration, one mode's zone
  search) on ``workers`` spawned processes, each task handed to whichever
  worker is free. With one worker the tasks run in the calling process, when
  their result is first asked for. A task must not depend on where it runs:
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

_WORKER_CONTEXT = None  # what the initializer built, handed to every task in a worker


def _worker_main(initializer, initargs, tasks, results) -> None:
    global _WORKER_CONTEXT
    _WORKER_CONTEXT = initializer(*initargs)
    while True:
        job = tasks.get()
        if job is None:
            return
        task_id, function, args = job
        results.put((task_id, _outcome(function, (_WORKER_CONTEXT, *args))))


class TaskPool:
    """Tasks ``function(context, *args)`` on ``workers`` processes; results asked for by task id.

    ``initializer(*initargs)`` builds each worker's context once (a scene and
    its simulator); with one worker, ``inline_context`` is used instead, in
    this process. Use as a context manager: leaving it stops the workers, and
    tasks nobody asked for (speculative ones) are dropped unfinished.
    """

    def __init__(self, workers: int, initializer, initargs: tuple, inline_context, what: str, origin: Path):
        self.workers = workers
        self.what, self.origin = what, Path(origin)
        self.inline_context = inline_context
        self._pending: dict[int, tuple] = {}  # inline: tasks not run yet
        self._done: dict[int, tuple] = {}
        self._next_id = 0
        self._processes = []
        if workers > 1:
            context = multiprocessing.get_context("spawn")
            self._tasks, self._results = context.Queue(), context.Queue()
            self._processes = [
                context.Process(target=_worker_main, args=(initializer, initargs, self._tasks, self._results), daemon=True)
                for _ in range(workers)
            ]
            for process in self._processes:
                process.start()

    def __enter__(self) -> TaskPool:
        return self

    def __exit__(self, *_) -> None:
        self.close()

    def submit(self, function, *args) -> int:
        """Queue ``function(context, *args)``; returns the id to ask for its result with."""
        task_id = self._next_id
        self._next_id += 1
        if self._processes:
            self._tasks.put((task_id, function, args))
        else:
            self._pending[task_id] = (function, args)
        return task_id

    def outstanding(self) -> int:
        """Tasks submitted whose results have not arrived yet (inline: not run yet)."""
        self._collect(block=False)
        return self._next_id - len(self._done)

    def result(self, task_id: int):
        """The task's result (waiting for it); its exception, re-raised as a CpmpError."""
        if task_id in self._pending:
            function, args = self._pending.pop(task_id)
            self._done[task_id] = _outcome(function, (self.inline_context, *args))
        while task_id not in self._done:
            self._collect(block=True)
        return _unwrap(self._done[task_id], self.what, self.origin)

    def _collect(self, block: bool) -> None:
        if not self._processes:
            return
        while True:
            try:
                task_id, message = self._results.get(timeout=1.0) if block else self._results.get_nowait()
            except queue.Empty:
                if block and not all(p.is_alive() for p in self._processes):
                    codes = sorted({p.exitcode for p in self._processes if not p.is_alive()}, key=str)
                    raise CpmpError(f"a worker of {self.what} died (exit code {codes}); rerun with --debug") from None
                if block:
                    continue
                return
            self._done[task_id] = message
            if block:
                return

    def close(self) -> None:
        for process in self._processes:
            process.terminate()
        for process in self._processes:
            process.join()
        self._processes = []
