"""Tasks on a Ray cluster (``explore --executor ray``): the local ``TaskPool``'s interface, Ray's engine.

``RayPool`` takes the tasks ``processes.TaskPool`` takes (``function(context, *args)``,
results asked for by id) and submits each as one Ray task. What every task shares
(the scene) is put in Ray's object store once, and each worker process builds its
context from it once (``_context``); a task's other arguments (a mode's graph to
graft onto) travel by object reference too. The caller asks for results in its own
order, so the artifacts are those of the local pool: each task seeds itself from
its key (``motion.explore.task_seed``), whichever node runs it.

Failures:

- a worker process or node lost mid-task: Ray runs the task again (``MAX_RETRIES``);
  the task is a pure function of its arguments, so the retry's result is the same.
  Past the retries, one error line, exit 7.
- past the stage's deadline (``--time-limit``) and a grace for the tasks to return
  what they have: the task and every one still running are cancelled
  (``ray.cancel(force=True)``), exit 5.
- Ctrl-C: the CLI kills the explorer's process, which is this pool's Ray driver; Ray
  ends a dead driver's job and kills the workers running its tasks (docs/ray.md).
  Leaving the pool (an error, the end of the work) ends the driver's job, and with it
  the tasks nobody asked for (speculative ones).

Ray is an optional extra (``pip install 'cpmp-cli[ray]'``): nothing here imports it
(nor anything else heavy: the command line reads ``EXECUTORS``) before a pool is made,
and ``require_ray`` says in one line when it is missing. See docs/ray.md.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from cpmp_cli.errors import InputError, LimitReachedError, ToolFailedError

EXECUTORS = ("local", "ray")  # --executor NAME (motion.explorers reads it too: cheap to import)
MAX_RETRIES = 3  # Ray's reruns of a task whose worker process or node died (its default for tasks)
INSTALL_HINT = "pip install 'cpmp-cli[ray]'"


def require_ray() -> None:
    """ToolFailedError (exit 7) in one line when Ray is not installed: cheap, imports nothing."""
    if importlib.util.find_spec("ray") is None:
        raise ToolFailedError(f"--executor ray: Ray is not installed (install it with {INSTALL_HINT})")


def cluster_address(address: str | None) -> str:
    """The cluster to join: --address, else $RAY_ADDRESS, else "auto" (the one `ray start --head` made here)."""
    return address or os.environ.get("RAY_ADDRESS") or "auto"


def preflight(address: str | None) -> None:
    """What can be checked in a moment before the work starts: Ray is installed, the cluster's address answers."""
    require_ray()
    _reachable(cluster_address(address))


def connect(address: str | None, project: Path | None = None, excludes: tuple[str, ...] = ()) -> None:
    """Join the Ray cluster as a driver, shipping this cpmp_cli to its workers; ToolFailedError when none answers.

    The workers run the driver's own cpmp_cli (``py_modules``: Ray uploads the
    package once per content hash and puts it first on the workers' PYTHONPATH, so
    a ``cpmp`` a task starts runs it too), so a cluster needs cpmp's dependencies on
    every node (``pip install 'cpmp-cli[ray]'``), not the same checkout. ``project``:
    ship that whole folder instead (Ray's ``working_dir``, less ``excludes``), the
    workers' current folder: the benchmarks need scenes/ and kb/ beside the code.
    The workers never render: ``MUJOCO_GL=disable`` (processes.without_rendering).
    """
    preflight(address)
    import ray

    import cpmp_cli

    where = cluster_address(address)
    runtime_env = {"env_vars": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "disable")},
                   "excludes": ["__pycache__", "*.pyc", *excludes]}
    if project is None:
        runtime_env["py_modules"] = [str(Path(cpmp_cli.__file__).resolve().parent)]
    else:
        runtime_env["working_dir"] = str(project)
    try:
        with _stderr_kept_back() as kept:
            ray.init(address=where, runtime_env=runtime_env, logging_level=logging.ERROR, log_to_driver=False)
        os.write(2, b"".join(kept))  # joined: whatever Ray said is shown after all
    except (ConnectionError, RuntimeError, ValueError) as error:
        first = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise ToolFailedError(f"--executor ray: could not join the Ray cluster at {where}: {first} "
                              f"(docs/ray.md)") from None


@contextmanager
def _stderr_kept_back():
    """File descriptor 2 into a temporary file while inside; yields a list that then holds what was written.

    Ray's C++ core writes its warnings there before any of its log settings apply (a refused
    token: "gcs_client.cc: Failed to get cluster ID ..."); when joining fails, cpmp's one line
    quotes Ray's error instead. Only around ``ray.init``, in the explorer's own process.
    """
    saved, written = os.dup(2), []
    with tempfile.TemporaryFile() as kept:
        os.dup2(kept.fileno(), 2)
        try:
            yield written
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            kept.seek(0)
            written.append(kept.read())


def _reachable(where: str, seconds: float = 5.0) -> None:
    """ToolFailedError unless HOST:PORT accepts a connection: Ray itself retries a dead address for minutes."""
    import socket

    if where == "auto":
        return  # Ray looks the local cluster up itself and says at once when there is none
    host, _, port = where.split("://")[-1].rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=seconds).close()
    except ValueError:
        raise InputError("--address", f"expected HOST:PORT of a Ray cluster's head, got {where!r}") from None
    except OSError as error:
        raise ToolFailedError(f"--executor ray: no Ray cluster answered at {where} ({error.strerror or error}); "
                              f"start one with `ray start --head` or pass its --address HOST:PORT (docs/ray.md)") from None


def cluster_cpus() -> int:
    """The cluster's CPUs: how many tasks run side by side (the local pool's --workers)."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))


# ------------------------------------------------------------------ in a worker

_contexts: dict[str, object] = {}  # per worker process: the context built from each shared object (one per run)


def _context(key: str, initializer, initargs: tuple):
    """The worker's context for this run's shared arguments, built on its first task (a scene and its simulator)."""
    if key not in _contexts:
        _contexts.clear()  # a worker serves one run at a time: an older run's simulator is not kept
        _contexts[key] = initializer(*initargs)
    return _contexts[key]


def cpmp_task(key: str, initializer, initargs: tuple, function, args: tuple) -> tuple:
    """One task in a Ray worker: ``function(context, *args)`` as a picklable outcome (processes._outcome).

    Named for what ``ps`` shows while it runs: ``ray::cpmp_task``.
    """
    from cpmp_cli.processes import _outcome

    return _outcome(function, (_context(key, initializer, initargs), *args))


# ------------------------------------------------------------------ the pool

class RayPool:
    """``processes.TaskPool``'s interface on a Ray cluster: submit tasks, ask for their results by id.

    ``initializer(*initargs)`` builds each worker's context once; ``initargs`` are
    put in the object store once and must not name files of this machine (ship
    their contents: ``pack_files``). ``deadline`` (a ``time.time()``) bounds the
    wait for any result: ``grace`` seconds past it, what still runs is cancelled.
    ``workers`` is the cluster's CPU count, read when the pool is made.
    """

    def __init__(self, address: str | None, initializer, initargs: tuple, what: str, origin: Path,
                 deadline: float | None = None, grace: float = 10.0):
        import ray

        connect(address)
        self.what, self.origin = what, Path(origin)
        self.deadline, self.grace = deadline, grace
        self.workers = cluster_cpus()
        self._shared = ray.put(initargs)
        self._key = self._shared.hex()
        self._initializer = initializer
        self._remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(cpmp_task)
        self._refs: dict[int, object] = {}
        self._asked: set[int] = set()

    def __enter__(self) -> RayPool:
        return self

    def __exit__(self, *_) -> None:
        self.close()

    def submit(self, function, *args) -> int:
        """Submit ``function(context, *args)`` as a Ray task; returns the id to ask for its result with."""
        import ray

        task_id = len(self._refs)
        argument = ray.put(args)  # a mode's graph is a snapshot: put once, passed by reference
        # the shared reference is fetched once per node; a worker builds its context from it once (``_context``)
        self._refs[task_id] = self._remote.remote(self._key, self._initializer, self._shared, function, argument)
        return task_id

    def outstanding(self) -> int:
        """Tasks submitted whose results have not been asked for yet (those still running, or done early)."""
        return len(self._refs) - len(self._asked)

    def result(self, task_id: int):
        """The task's result (an error it raised is raised here, as by the local pool)."""
        import ray
        from ray.exceptions import GetTimeoutError, RayError, TaskCancelledError

        from cpmp_cli.processes import _unwrap

        ref = self._refs[task_id]
        self._asked.add(task_id)
        try:
            message = ray.get(ref, timeout=self._wait())
        except GetTimeoutError:
            self._cancel_running()
            raise LimitReachedError(f"a task of {self.what} ran {self.grace:g} s past the --time-limit and was "
                                    f"cancelled, with every task still running on the cluster") from None
        except TaskCancelledError:
            raise ToolFailedError(f"a task of {self.what} was cancelled on the Ray cluster (by someone else)") from None
        except RayError as error:  # its worker or node died more often than Ray reruns a task, or the cluster went
            first = (str(error).strip().splitlines() or [type(error).__name__])[0]
            raise ToolFailedError(f"a task of {self.what} failed on the Ray cluster, rerun {MAX_RETRIES} times "
                                  f"({type(error).__name__}: {first})") from None
        return _unwrap(message, self.what, self.origin)

    def _wait(self) -> float | None:
        """Seconds to wait for a result: until ``grace`` past the deadline (at least a moment), or without end."""
        if self.deadline is None:
            return None
        return max(0.1, self.deadline + self.grace - time.time())

    def _cancel_running(self) -> None:
        """Cancel every task not asked for, or asked for and not done (force: a running one's worker is killed)."""
        import ray

        done, pending = ray.wait(list(self._refs.values()), num_returns=len(self._refs), timeout=0)
        for ref in pending:
            ray.cancel(ref, force=True)

    def close(self) -> None:
        """Leave the cluster: Ray ends the driver's job and, with it, the tasks nobody asked for (speculative ones).

        Not ``ray.cancel``: cancelling a task whose reply is on its way crashes Ray 2.61's driver
        ("Tried to complete task that was not pending"), which a finished run must not risk.
        """
        import ray

        if ray.is_initialized():
            ray.shutdown()


# ------------------------------------------------------------------ shipping files

def pack_files(files) -> tuple[dict[str, bytes], Path]:
    """Files' contents by their paths relative to the files' common folder, and that folder.

    A worker on another machine has no copy of the user's scene; these bytes
    travel in the object store and ``unpack_files`` lays them out the same way.
    """
    paths = sorted({Path(p).resolve() for p in files})
    base = Path(os.path.commonpath([p.parent for p in paths]))
    return {p.relative_to(base).as_posix(): p.read_bytes() for p in paths}, base


def unpack_files(contents: dict[str, bytes]) -> Path:
    """Write packed files into a folder of this machine's temp dir named by their hash (once); the folder.

    Each file is written to a temporary name and renamed, so two worker
    processes of one node unpacking the same scene never read a half-written file.
    """
    digest = hashlib.sha256()
    for name in sorted(contents):
        digest.update(name.encode() + b"\0" + hashlib.sha256(contents[name]).digest())
    folder = Path(tempfile.gettempdir()) / f"cpmp-shipped-{digest.hexdigest()[:16]}"
    for name, data in contents.items():
        target = folder / name
        if target.exists() and target.read_bytes() == data:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        partial.write_bytes(data)
        os.replace(partial, target)
    return folder
