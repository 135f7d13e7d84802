"""Reading and writing the artifacts that stages pass to each other.

Every artifact is written to a temporary file beside its target and renamed
into place, so an interrupted stage leaves the previous artifact intact.
JSON is canonical (sorted keys, fixed float formatting through ``json``) and
``.npz`` archives carry fixed timestamps, so the same inputs give the same bytes.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Callable, Mapping

from cpmp_cli.errors import InputError

if TYPE_CHECKING:  # numpy is imported where .npz files are read or written: `cpmp plan` needs none
    import numpy as np

FORMAT_VERSION = 1

# numpy's own savez stamps each member with the current time; a fixed stamp
# keeps archives byte-identical across runs.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)

_UMASK = os.umask(0)
os.umask(_UMASK)  # read without changing it


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes (recorded as provenance in artifacts)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename (see :func:`write_atomic`)."""
    write_atomic(path, lambda handle: handle.write(data))


def write_atomic(path: Path, write: Callable[[BinaryIO], Any]) -> None:
    """Let ``write`` fill a temporary file beside ``path``, then rename it into place.

    A stage killed mid-write (SIGKILL cannot be caught) leaves its temporary
    file behind but never a partial artifact; the next successful write of the
    same artifact removes such leftovers. Streaming into the file (rather than
    building the bytes first) keeps a large graph from being held twice.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise InputError(path.parent, "is a file; expected an output folder") from None
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; artifacts get the usual permissions
        with os.fdopen(fd, "w+b") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    for leftover in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        leftover.unlink(missing_ok=True)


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
