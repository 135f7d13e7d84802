"""Reading and writing the artifacts that stages pass to each other.

Every artifact is written to a temporary file beside its target and renamed
into place, so an interrupted stage leaves the previous artifact intact.
JSON is canonical (sorted keys, fixed float formatting through ``json``) and
``.npz`` archives carry fixed timestamps, so the same inputs give the same bytes.

A stage's files form a set (``OutputSet``: merge's domain.pddl, problem.pddl
and merge.json): they are staged as temporary files, then committed together
under the folder's lock (``.cpmp.lock``, an flock) by the process the user
started: a manifest ``.<stage>.set.json`` naming each file's SHA-256 and its
staged file is written first, then the staged files are renamed into place.
A commit cut short (SIGKILL between two renames) is finished by the next
stage that reads or writes in the folder (``settle``), so a reader never
sees half of one set beside half of another. ``plan`` also checks the
domain and problem against merge's manifest (``check_member``): a problem
copied in from another merge is refused. See docs/artifacts.md, "Sets of files".
"""

from __future__ import annotations

import errno
import fcntl
import glob
import hashlib
import json
import os
import re
import secrets
import sys
import threading
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Callable, Iterator, Mapping

from cpmp_cli.errors import CpmpError, InputError, OutputError

if TYPE_CHECKING:  # numpy is imported where .npz files are read or written: `cpmp plan` needs none
    import numpy as np

FORMAT_VERSION = 1

# numpy's own savez stamps each member with the current time; a fixed stamp
# keeps archives byte-identical across runs.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)

_UMASK = os.umask(0)
os.umask(_UMASK)  # read without changing it

# What each stage writes into its output folder, as one set (partition.png only when graphviz drew it).
STAGE_FILES: dict[str, tuple[str, ...]] = {
    "explore": ("tree.npz", "explore.json"),
    "extract": ("kb_m.json", "kb_m.pddl"),
    "merge": ("domain.pddl", "problem.pddl", "merge.json"),
    "partition": ("partition.json", "partition.dot", "partition.png"),
    "decode": ("path.json", "replay.json"),
}
_STAGE_OF = {name: stage for stage, names in STAGE_FILES.items() for name in names}
LOCK_FILE = ".cpmp.lock"

# An output folder the user cannot write to is their setup, not a bug: these become one line (exit 3).
_OUTPUT_ERRNOS = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is exceeded",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EFBIG: "the file is too large for the file system or the file size limit",
}
# A temporary file's name: .<target>.<pid of the process the write is for>.<random token>.tmp
_TEMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>[0-9]+)\.(?P<token>[0-9a-f]+)\.tmp$")
_OLD_TEMP_SECONDS = 3600  # a temporary file without a pid (older cpmp) is stale after an hour
_PROBE_NAME = "cpmp-probe"  # check_output_folder's probe: a temporary file of this name


@contextmanager
def output_errors(path: Path) -> Iterator[None]:
    """Turn a write failing for the user's reasons (full, read-only, no permission) into an OutputError naming ``path``."""
    try:
        yield
    except OSError as exc:
        if exc.errno in _OUTPUT_ERRNOS:
            raise OutputError(path, f"cannot write: {_OUTPUT_ERRNOS[exc.errno]} ({exc.strerror})") from None
        raise


def check_output_folder(folder: Path) -> None:
    """Refuse, before any work, an output folder that cannot be written (exit 3, one line).

    An existing folder is probed by writing a small file into it (removed at
    once; the probes of stages killed meanwhile, whose pid is dead, go too);
    a folder still to be made is not created here (a stage that fails on its
    inputs leaves nothing), its nearest existing parent is checked instead.
    """
    folder = Path(folder)
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(existing, "is a file; expected an output folder")
    if existing == folder:
        probe = _temp_path(folder / _PROBE_NAME, os.getpid(), secrets.token_hex(4))
        with output_errors(folder):
            try:
                with open(probe, "wb") as handle:
                    handle.write(b"\0" * 4096)  # a block of data: an empty file fits on a full disk
                    handle.flush()
                    os.fsync(handle.fileno())
            finally:
                probe.unlink(missing_ok=True)
            remove_stale_temps(folder, _PROBE_NAME)  # a SIGKILL between the probe's write and its removal
        return
    usage = os.statvfs(existing)
    if usage.f_flag & os.ST_RDONLY:
        raise OutputError(folder, f"cannot create the output folder: {existing} is on a read-only file system")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(folder, f"cannot create the output folder: no permission to write into {existing}")
    if usage.f_bavail == 0:
        raise OutputError(folder, f"cannot create the output folder: the disk holding {existing} is full")


_HASHES: dict[tuple, str] = {}  # (path, device, inode, size, mtime) -> sha256: a big tree.npz is hashed once per process


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes (recorded as provenance in artifacts)."""
    stat = os.stat(path)
    key = (str(Path(path).resolve()), stat.st_dev, stat.st_ino, stat.st_size, stat.st_mtime_ns)
    if key not in _HASHES:
        digest = hashlib.sha256()
        with open(path, "rb") as handle:
            for chunk in iter(lambda: handle.read(1 << 20), b""):
                digest.update(chunk)
        _HASHES[key] = digest.hexdigest()
    return _HASHES[key]


def _temp_path(target: Path, owner: int, token: str) -> Path:
    return target.with_name(f".{target.name}.{owner}.{token}.tmp")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale_temps(folder: Path, name: str) -> None:
    """Remove the temporary files of ``name`` whose writer is dead; another writer's file in progress stays.

    The pid in a temporary file's name is the process the write is for (a
    stage's explorer child writes for the stage's process, and dies with it).
    """
    for leftover in Path(folder).glob(f".{glob.escape(name)}.*.tmp"):
        match = _TEMP.match(leftover.name)
        if match is None or match["name"] != name:
            try:  # an older cpmp's name, without a pid: stale once old enough to be no write in progress
                stale = time.time() - leftover.stat().st_mtime > _OLD_TEMP_SECONDS
            except FileNotFoundError:
                continue
        else:
            stale = not _pid_alive(int(match["pid"]))
        if stale:
            leftover.unlink(missing_ok=True)


# A helper's working folder in the temporary folder: cpmp-<kind>-<pid of the stage>-<random>
_WORK_FOLDER = re.compile(r"^cpmp-(?P<kind>[a-z]+)-(?P<pid>[0-9]+)-[a-z0-9_]+$")


def _temporary_root() -> Path:
    """The temporary folder Python's tempfile takes from the environment ($TMPDIR, $TEMP, $TMP, else /tmp).

    Found here rather than by ``tempfile.gettempdir``, whose first call probes the folder with a
    file of its own (random name, "blat" inside): a stage killed at that moment left it there.
    """
    for variable in ("TMPDIR", "TEMP", "TMP"):
        value = os.environ.get(variable)
        if value and os.path.isdir(value):
            return Path(value)
    return Path("/tmp")


@contextmanager
def work_folder(kind: str) -> Iterator[Path]:
    """A temporary folder for a stage's helpers (a planner's files), removed on the way out.

    Named with the stage's pid: a stage killed by SIGKILL before its planner's leash took the
    folder over (the leash removes it when cpmp dies) or after the leash ended leaves it behind,
    and the next stage of the same ``kind`` removes such folders of dead stages first (found by
    bench/soak.py: ``cpmp-plan-*`` folders left in $TMPDIR by a SIGKILLed plan).
    """
    import shutil
    import tempfile

    root = _temporary_root()
    for leftover in root.glob(f"cpmp-{glob.escape(kind)}-*-*"):
        match = _WORK_FOLDER.match(leftover.name)
        if match and match["kind"] == kind and not _pid_alive(int(match["pid"])) and leftover.is_dir():
            shutil.rmtree(leftover, ignore_errors=True)
    with tempfile.TemporaryDirectory(prefix=f"cpmp-{kind}-{os.getpid()}-", dir=root) as folder:
        yield Path(folder)


def _write_file(path: Path, write: Callable[[BinaryIO], Any], fresh: bool = True) -> None:
    """Create ``path`` (a new file, unless not ``fresh``) and let ``write`` fill it; on the disk before returning."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | (os.O_EXCL if fresh else os.O_TRUNC), 0o666)
    os.fchmod(fd, 0o666 & ~_UMASK)  # the usual permissions, whatever made the file
    with os.fdopen(fd, "w+b") as handle:
        write(handle)
        handle.flush()
        os.fsync(handle.fileno())


def _make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(folder, "is a file; expected an output folder") from None
    except OSError as exc:
        with output_errors(folder):
            raise exc


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename (see :func:`write_atomic`)."""
    write_atomic(path, lambda handle: handle.write(data))


def write_atomic(path: Path, write: Callable[[BinaryIO], Any]) -> None:
    """Let ``write`` fill a temporary file beside ``path``, then rename it into place.

    A stage killed mid-write (SIGKILL cannot be caught) leaves its temporary
    file behind but never a partial artifact; the next successful write of the
    same artifact removes such leftovers, once their writer is dead. Streaming
    into the file (rather than building the bytes first) keeps a large graph
    from being held twice. Inside an ``OutputSet``'s staging, a file of the
    set is only staged: the set's commit renames it.
    """
    path = Path(path)
    staged = _staged_path(path)
    _make_folder(path.parent)
    if staged is not None:
        with output_errors(path):
            _write_file(staged, write, fresh=False)
        return
    tmp = _temp_path(path, os.getpid(), secrets.token_hex(6))
    with output_errors(path):
        try:
            _write_file(tmp, write)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    remove_stale_temps(path.parent, path.name)


# ------------------------------------------------------------------ sets of files

_STAGING: dict[Path, Path] = {}  # target -> staged temporary file, for the OutputSets staging in this process


def _staged_path(target: Path) -> Path | None:
    return _STAGING.get(Path(os.path.abspath(target))) if _STAGING else None


@contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """The folder's lock (an flock on ``.cpmp.lock``): commits into one folder take turns."""
    path = Path(folder) / LOCK_FILE
    with output_errors(path):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_UMASK)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"cpmp: waiting for another cpmp process writing into {folder}", file=sys.stderr)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGALRM wait while a set is committed (a few renames): it ends whole
    (``processes.signals_held``).

    A time limit is disarmed for good: the work was done in time.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from cpmp_cli.processes import disarm_time_limit, signals_held

    with signals_held():
        disarm_time_limit()
        yield


def _manifest_path(folder: Path, stage: str) -> Path:
    return Path(folder) / f".{stage}.set.json"


def _read_manifest(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise InputError(path, "not valid JSON; delete it (it only records which files one stage wrote together)") from None
    if not isinstance(data, dict) or data.get("format") != "cpmp.set" or not isinstance(data.get("files"), dict):
        raise InputError(path, "expected a cpmp.set manifest; delete it (it only records which files one stage wrote together)")
    return data


def _pending(folder: Path, manifest: dict) -> bool:
    return any((Path(folder) / temp).exists() for temp in manifest.get("staged", {}).values())


def _apply(folder: Path, manifest: dict) -> None:
    """Rename each staged file of a committed set into place; remove the set's files it did not write."""
    folder = Path(folder)
    for name, temp in sorted(manifest.get("staged", {}).items()):
        if (folder / temp).exists():
            with output_errors(folder / name):
                os.replace(folder / temp, folder / name)
    for name, digest in sorted(manifest["files"].items()):
        if digest is None:
            (folder / name).unlink(missing_ok=True)
    with output_errors(folder):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)  # the renames are on the disk before the stage says it is done
        finally:
            os.close(fd)


def _settle_locked(folder: Path) -> None:
    for path in sorted(Path(folder).glob(".*.set.json")):
        manifest = _read_manifest(path)
        if manifest is not None and _pending(folder, manifest):
            _apply(folder, manifest)


def settle(folder: Path) -> None:
    """Finish any commit into ``folder`` that was cut short (the lock taken only when there is one)."""
    folder = Path(folder)
    manifests = [m for m in (_read_manifest(p) for p in sorted(folder.glob(".*.set.json"))) if m is not None]
    if any(_pending(folder, m) for m in manifests):
        with folder_lock(folder):
            _settle_locked(folder)


def check_member(path: Path) -> None:
    """Refuse a file of a stage's set that is not the one the stage wrote with the others.

    Files without a manifest (copied on their own, or from an older cpmp) are not checked.
    """
    path = Path(path)
    stage = _STAGE_OF.get(path.name)
    if stage is None or not path.is_file():
        return
    settle(path.parent)
    manifest_path = _manifest_path(path.parent, stage)
    manifest = _read_manifest(manifest_path)
    expected = manifest["files"].get(path.name) if manifest is not None else None
    if expected is not None and sha256_file(path) != expected:
        others = ", ".join(n for n, d in sorted(manifest["files"].items()) if d is not None and n != path.name)
        raise InputError(
            path, f"is not the file {stage} wrote together with {others} ({manifest_path.name} records another "
            f"SHA-256): replaced or edited since; run {stage} again, or delete {manifest_path.name} to use the files as they are"
        )


class OutputSet:
    """One stage's files in one folder, written together or not at all.

    Use as a context manager around the stage's writes: inside it, writing a
    file of the set (``write_json``, ``write_npz``... to ``folder/name``) only
    stages it; leaving the block without an exception commits the set (see the
    module's docstring), with one an exception discards the staged files. The
    object can be handed to a child process, which then stages under
    ``staging()``; the commit is always done by the process that made it.
    Files of the set not written this time are removed at the commit (an old
    partition.png beside a new partition.json would be another set's).
    """

    def __init__(self, folder: Path, stage: str):
        self.folder = Path(os.path.abspath(folder))
        self.stage = stage
        self.names = STAGE_FILES[stage]
        self.owner = os.getpid()
        self.token = secrets.token_hex(6)
        self.committed = False

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_staging"}  # what a child process needs

    def staged(self, name: str) -> Path:
        return _temp_path(self.folder / name, self.owner, self.token)

    @contextmanager
    def staging(self) -> Iterator[OutputSet]:
        """Writes to this set's files stage them (also in a child process the set was handed to)."""
        targets = {self.folder / name: self.staged(name) for name in self.names}
        _STAGING.update(targets)
        try:
            yield self
        finally:
            for target in targets:
                _STAGING.pop(target, None)

    def __enter__(self) -> OutputSet:
        check_output_folder(self.folder)  # the folder itself is made by the first file staged
        self._staging = self.staging()
        self._staging.__enter__()
        return self

    def __exit__(self, kind, error, trace) -> None:
        self._staging.__exit__(None, None, None)
        if kind is None:
            self.commit()
        else:
            self.discard()

    def discard(self) -> None:
        for name in self.names:
            self.staged(name).unlink(missing_ok=True)

    def commit(self) -> None:
        """Rename the staged files into place together (see the module's docstring)."""
        if os.getpid() != self.owner:
            raise CpmpError(f"bug: the {self.stage} set is committed by the process that made it, not pid {os.getpid()}")
        written = [name for name in self.names if self.staged(name).exists()]
        if not written:
            raise CpmpError(f"bug: {self.stage} staged none of {list(self.names)} in {self.folder}")
        manifest = {
            "format": "cpmp.set", "version": FORMAT_VERSION, "stage": self.stage,
            "files": {name: sha256_file(self.staged(name)) if name in written else None for name in self.names},
            "staged": {name: self.staged(name).name for name in written},
        }
        recorded = False
        try:
            with _signals_held(), folder_lock(self.folder):
                _settle_locked(self.folder)
                write_text_atomic(_manifest_path(self.folder, self.stage), dumps_canonical(manifest))
                recorded = True  # from here on the set is committed: a rename that fails is redone by ``settle``
                _apply(self.folder, manifest)
                # Counted as written before the signals held meanwhile are raised on the way out: the stage's
                # interrupted line must say so (it said "nothing written" of a merge it had committed: bench/soak.py).
                self.committed = True
                COMMITTED.append(self)
                for name in self.names:
                    remove_stale_temps(self.folder, name)
        except BaseException:
            if not recorded:
                self.discard()  # a commit that failed before its manifest: the old set stays
            raise


COMMITTED: list[OutputSet] = []  # the sets this process committed (the CLI names them when interrupted)


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def dumps_canonical(obj: Any) -> str:
    """JSON with sorted keys and a trailing newline: stable bytes for stable input."""
    return json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_json(path: Path, obj: Mapping[str, Any]) -> None:
    write_text_atomic(path, dumps_canonical(obj))


def artifact_header(kind: str, inputs: Mapping[str, Path]) -> dict[str, Any]:
    """The fields every JSON artifact starts with: its kind, format version and input hashes."""
    return {
        "format": f"cpmp.{kind}",
        "version": FORMAT_VERSION,
        "inputs": {name: sha256_file(Path(p)) for name, p in sorted(inputs.items())},
    }


def read_json(path: Path, kind: str) -> dict[str, Any]:
    """Read a JSON artifact of the given kind, refusing other kinds and versions."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, f"no such file (expected a cpmp {kind} artifact)")
    settle(path.parent)  # a commit cut short is finished before its files are read
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, f"not valid JSON ({exc}); the file may be truncated") from None
    if not isinstance(data, dict) or data.get("format") != f"cpmp.{kind}":
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InputError(path, f"expected a cpmp.{kind} artifact, found format {found!r}")
    if data.get("version") != FORMAT_VERSION:
        raise InputError(
            path, f"format version {data.get('version')!r}; this build reads version {FORMAT_VERSION}"
        )
    return data


def write_npz(path: Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> None:
    """Write arrays plus a JSON ``meta`` member as a deterministic ``.npz`` archive."""
    import numpy as np

    members = dict(arrays)
    members["meta"] = np.frombuffer(dumps_canonical(dict(meta)).encode("utf-8"), dtype=np.uint8)

    def write(handle) -> None:
        with zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name in sorted(members):
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
                info.compress_type = zipfile.ZIP_DEFLATED
                with archive.open(info, "w") as member:  # streamed: no copy of the array in memory
                    np.lib.format.write_array(member, np.ascontiguousarray(members[name]), allow_pickle=False)

    write_atomic(path, write)


def read_npz(path: Path, kind: str, required: tuple[str, ...]) -> tuple[dict[str, np.ndarray], dict]:
    """Read an archive written by :func:`write_npz`; check its kind, version and members."""
    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise InputError(path, f"no such file (expected a cpmp {kind} archive)")
    settle(path.parent)  # a commit cut short is finished before its files are read
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except Exception as exc:  # numpy raises many types for a damaged zip
        raise InputError(path, f"not a readable .npz archive ({exc}); the file may be truncated") from None
    if "meta" not in arrays:
        raise InputError(path, "the archive has no 'meta' member; it was not written by cpmp")
    try:
        meta = json.loads(arrays.pop("meta").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise InputError(path, "the 'meta' member is not valid JSON") from None
    if not isinstance(meta, dict):
        raise InputError(path, f"the 'meta' member must be a JSON object, found {type(meta).__name__}")
    if meta.get("format") != f"cpmp.{kind}":
        raise InputError(path, f"expected a cpmp.{kind} archive, found format {meta.get('format')!r}")
    if meta.get("version") != FORMAT_VERSION:
        raise InputError(
            path, f"format version {meta.get('version')!r}; this build reads version {FORMAT_VERSION}"
        )
    missing = [name for name in required if name not in arrays]
    if missing:
        raise InputError(path, f"missing arrays {missing}; expected {list(required)}")
    return arrays, meta
