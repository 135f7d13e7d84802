"""A corpus of bad inputs for every stage, kept as data in ``tests/bad_inputs/<case>/case.yaml``.

Each case builds its inputs in a fresh ``tmp_path`` (copying artifacts from the
session's small phone run, or the repository's scenes and knowledge bases,
then mutating them), runs the command once and checks:

* the documented exit code;
* the one line cpmp prints on stderr, ``cpmp <stage>: error: ...``, holds every
  fragment of ``message``: the file and the item (for usage errors, exit 2,
  Click's own box is searched instead; for a proven-unsolvable task, exit 4,
  ``cpmp plan: why: ...`` lines may come first; explore's progress line is
  shown on a terminal only, so a captured stderr has none);
* no traceback;
* no partial output: every path in ``absent`` is missing afterwards, and every
  folder in ``unchanged`` holds byte-identical files (temporary files included).

case.yaml keys::

    stage: merge                    # the subcommand ("picture exploration": a command of a group)
    about: one sentence             # what is wrong with the input
    copy: [kb_m.json]               # files of the session phone run copied into {run}/
    files:                          # built in order, each at a placeholder path
      - path: "{tmp}/kb/phone.yaml"
        from: "{phone_kb}"          # a file or folder to copy; or `text:` literal contents;
                                    # or neither: the file is already there (copied from the run)
        edits:                      # applied in order (see _apply_edit)
          - replace: [[old, new]]   # each `old` must occur exactly once
          - truncate: 0.5           # keep this fraction of the bytes
          - truncate_mid_line: 3    # keep lines 1-2 and half of line 3
          - append: "text"          # or append_bytes: "e90a" (hex)
          - delete_lines: [2]       # 1-based; negative counts from the end
          - replace_lines: {2: "(new step)"}
          - json: {set: [{path: actions.0.from, value: nowhere}], delete: [regions]}
          - npz: {meta_set: {version: 2}, meta_delete: [joints], meta_text: "...",
                  drop: [labels], keep_first: {labels: 10}, add: {edges: 1000}}
    setup: [[merge, ...], [python, script, ...]]   # commands that must succeed first
    args: [...]                     # the command line after the subcommand
    exit: 3
    message: ["{tmp}/kb/phone.yaml", "rules[2].pre", "column 12"]
    absent: ["{out}"]
    unchanged: ["{run}"]
    xfail: "why cpmp misbehaves here"   # optional: a known bug, pytest.mark.xfail(strict=True)

A case whose subcommand this build of cpmp lacks is skipped; every subcommand
``cpmp --help`` lists (and every command of a group it lists, as ``picture``'s)
must have at least one case.

How a case runs: in this process, through Typer's CliRunner (conftest's
``cpmp_in_process``: a process start costs more than most cases), with pytest's ``capfd`` catching what child
processes and C libraries write on the real stderr, so that the checks above
see everything a user would. The first case of every stage (in name order),
and every ``render`` case (MuJoCo's GL back-end must be chosen before MuJoCo is
first imported, which this process has long done), run the real ``cpmp``
console script in a subprocess instead, so each stage is also checked end to
end as a user starts it.

Placeholders: {plan_steps} and {plan_steps_less_1} (the session phone run's
plan length, and one less), {two_joint_run} (conftest's explored and extracted
2-joint phone, read-only; built only for a case that names it), {root} (the repository), {phone_scene}, {glasshouse_scene},
{phone_kb}, {phone_tasks}, {glasshouse_kb}, {glasshouse_tasks} (files of the
repository, read-only), {run} (this case's copy of the phone run: only the
files listed in ``copy``), {tmp} (the case's tmp_path), {out} (``{tmp}/out``,
never created beforehand) and {case} (the case's folder, read-only).
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from typer.testing import CliRunner

from conftest import PHONE_KB, PHONE_SCENE, ROOT, cpmp_in_process, run_cpmp
from cpmp_cli.cli import app
from test_cli import listed_commands

CASES_DIR = Path(__file__).resolve().parent / "bad_inputs"
CASE_KEYS = {
    "stage", "about", "copy", "files", "setup", "args", "exit", "message", "absent", "unchanged", "xfail",
}
PIPELINE = {"explore", "extract", "merge", "partition", "plan", "decode"}
FILE_KEYS = {"path", "from", "text", "edits"}


# --------------------------------------------------------------------------- placeholders


def _plan_steps(phone_run: Path) -> int:
    """Steps of the session phone run's plan (cases about a cut plan quote counts derived from it)."""
    plan = phone_run / "call_all" / "plan.txt"
    return sum(1 for line in plan.read_text(encoding="utf-8").splitlines() if line.startswith("("))


def _placeholders(tmp: Path, case_dir: Path, phone_run: Path, two_joint_run) -> dict[str, str]:
    steps = _plan_steps(phone_run)
    return {
        "two_joint_run": str(two_joint_run()),
        "plan_steps": str(steps),
        "plan_steps_less_1": str(steps - 1),
        "root": str(ROOT),
        "phone_scene": str(PHONE_SCENE),
        "glasshouse_scene": str(ROOT / "scenes" / "glasshouse"),
        "phone_kb": str(PHONE_KB),
        "phone_tasks": str(PHONE_KB.with_name("phone.tasks.yaml")),
        "glasshouse_kb": str(ROOT / "kb" / "glasshouse.yaml"),
        "glasshouse_tasks": str(ROOT / "kb" / "glasshouse.tasks.yaml"),
        "run": str(tmp / "run"),
        "tmp": str(tmp),
        "out": str(tmp / "out"),
        "case": str(case_dir),
    }


def _expand(value: Any, names: dict[str, str]) -> Any:
    """Fill ``{name}`` placeholders in strings (recursively); other braces are left alone."""
    if isinstance(value, str):
        return re.sub(r"\{(\w+)\}", lambda m: names.get(m[1], m[0]), value)
    if isinstance(value, list):
        return [_expand(v, names) for v in value]
    if isinstance(value, dict):
        return {k: _expand(v, names) for k, v in value.items()}
    return value


# --------------------------------------------------------------------------- edits


def _replace(path: Path, pairs: list) -> None:
    text = path.read_text(encoding="utf-8")
    for old, new in pairs:
        assert text.count(old) == 1, f"{old!r} should occur exactly once in {path}"
        text = text.replace(old, new)
    path.write_text(text, encoding="utf-8")


def _walk(data: Any, keys: list) -> tuple[Any, Any]:
    """The container holding the last key of ``keys`` (a list of keys and indices), and that key."""
    for key in keys[:-1]:
        data = data[key]
    return data, keys[-1]


def _keys(path: Any) -> list:
    """A JSON path: a list of keys and indices, or a dotted string (digits are indices)."""
    if isinstance(path, list):
        return path
    return [int(p) if p.isdigit() else p for p in str(path).split(".")]


def _json_edit(path: Path, edit: dict) -> None:
    data = json.loads(path.read_text(encoding="utf-8"))
    for item in edit.get("set", []):
        container, key = _walk(data, _keys(item["path"]))
        if "sha256_of" in item:
            container[key] = hashlib.sha256(Path(item["sha256_of"]).read_bytes()).hexdigest()
        else:
            container[key] = item["value"]
    for item in edit.get("delete", []):
        container, key = _walk(data, _keys(item))
        del container[key]
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")


def _read_npz_raw(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as archive:
        return {name: archive[name] for name in archive.files}


def _write_npz_raw(path: Path, arrays: dict[str, np.ndarray]) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            zf.writestr(f"{name}.npy", member.getvalue())
    path.write_bytes(buffer.getvalue())


def _npz_edit(path: Path, edit: dict) -> None:
    arrays = _read_npz_raw(path)
    if "meta_set" in edit or "meta_delete" in edit:
        meta = json.loads(arrays["meta"].tobytes().decode("utf-8"))
        for key, value in edit.get("meta_set", {}).items():
            meta[key] = value
        for key in edit.get("meta_delete", []):
            del meta[key]
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    if "meta_text" in edit:
        arrays["meta"] = np.frombuffer(edit["meta_text"].encode("utf-8"), dtype=np.uint8)
    for name in edit.get("drop", []):
        del arrays[name]
    for name, count in edit.get("keep_first", {}).items():
        arrays[name] = arrays[name][:count]
    for name, offset in edit.get("add", {}).items():
        arrays[name] = arrays[name] + np.asarray(offset, dtype=arrays[name].dtype)
    for name, value in edit.get("set", {}).items():
        arrays[name] = np.asarray(value)
    _write_npz_raw(path, arrays)


def _apply_edit(path: Path, edit: dict) -> None:
    (kind, arg), = edit.items()
    if kind == "replace":
        _replace(path, arg)
    elif kind == "truncate":  # keep this fraction of the bytes
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * float(arg))])
    elif kind == "truncate_mid_line":  # keep the lines before line N (1-based) and half of line N
        lines = path.read_bytes().splitlines(keepends=True)
        cut = lines[int(arg) - 1]
        path.write_bytes(b"".join(lines[: int(arg) - 1]) + cut[: len(cut) // 2])
    elif kind == "append":
        path.write_bytes(path.read_bytes() + arg.encode("utf-8"))
    elif kind == "append_bytes":  # hex
        path.write_bytes(path.read_bytes() + bytes.fromhex(arg))
    elif kind == "delete_lines":  # 1-based line numbers; negative counts from the end
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        gone = {n - 1 if n > 0 else len(lines) + n for n in arg}
        path.write_text("".join(line for i, line in enumerate(lines) if i not in gone), encoding="utf-8")
    elif kind == "replace_lines":  # {line number (1-based): new text of that line}
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        for number, text in arg.items():
            lines[int(number) - 1] = text + "\n"
        path.write_text("".join(lines), encoding="utf-8")
    elif kind == "json":
        _json_edit(path, arg)
    elif kind == "npz":
        _npz_edit(path, arg)
    else:
        raise AssertionError(f"unknown edit {kind!r} for {path}")


def _build_file(spec: dict) -> None:
    unknown = set(spec) - FILE_KEYS
    assert not unknown, f"unknown keys {sorted(unknown)} in files entry {spec}"
    path = Path(spec["path"])
    path.parent.mkdir(parents=True, exist_ok=True)
    if "from" in spec:
        source = Path(spec["from"])
        if source.is_dir():
            shutil.copytree(source, path, ignore=shutil.ignore_patterns("generate.py", "__pycache__"))
        else:
            shutil.copyfile(source, path)
    elif "text" in spec:
        path.write_text(spec["text"], encoding="utf-8")
    else:
        assert path.exists(), f"{path} does not exist and the entry gives neither 'from' nor 'text'"
    for edit in spec.get("edits", []):
        _apply_edit(path, edit)


# --------------------------------------------------------------------------- checks


def listing(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (temporary files included) with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def flat(text: str) -> str:
    """Text without Rich's box characters and line wrapping."""
    return " ".join(re.sub(r"[│╭╮╰╯─]", " ", text).split())


def _load_cases() -> list:
    params = []
    for case_file in sorted(CASES_DIR.glob("*/case.yaml")):
        case = yaml.safe_load(case_file.read_text(encoding="utf-8"))
        marks = [pytest.mark.xfail(strict=True, reason=case["xfail"])] if case.get("xfail") else []
        params.append(pytest.param(case_file.parent, id=case_file.parent.name, marks=marks))
    return params


CASES = _load_cases()
STAGES_IN_SUBPROCESS_ONLY = {"render"}


def _subprocess_cases() -> frozenset[str]:
    """The cases run through the console script: the first of each stage, and every case of a stage above."""
    first: dict[str, str] = {}
    chosen = set()
    for param in CASES:
        stage = yaml.safe_load((param.values[0] / "case.yaml").read_text(encoding="utf-8"))["stage"]
        first.setdefault(stage, param.id)
        if stage in STAGES_IN_SUBPROCESS_ONLY:
            chosen.add(param.id)
    return frozenset(chosen | set(first.values()))


SUBPROCESS_CASES = _subprocess_cases()


@functools.lru_cache(maxsize=1)
def _commands() -> frozenset[str]:
    """The subcommands ``cpmp --help`` lists (newer ones join the pipeline's stages); a group's as "group command"."""
    commands = set()
    for name in listed_commands(CliRunner().invoke(app, ["--help"]).output):
        page = CliRunner().invoke(app, [name, "--help"]).output
        if re.search(r"^\W*Commands\b", page, re.MULTILINE):  # a group: its commands are the stages
            commands.update(f"{name} {command}" for command in listed_commands(page))
        else:
            commands.add(name)
    return frozenset(commands)


def test_the_corpus_covers_every_subcommand():
    stages = {yaml.safe_load((p.values[0] / "case.yaml").read_text())["stage"] for p in CASES}
    assert PIPELINE <= _commands()
    assert _commands() <= stages, f"no bad-input case for {sorted(_commands() - stages)}"
    assert len(CASES) >= 40


def _run_setup(command: list[str]) -> None:
    if command[0] == "python":
        done = subprocess.run([sys.executable, *command[1:]], capture_output=True, text=True, cwd=ROOT)
        assert done.returncode == 0, f"setup {command} failed:\n{done.stderr}"
    else:
        run_cpmp(*command)  # fails the test on a non-zero exit


@pytest.mark.parametrize("case_dir", CASES)
def test_bad_input(case_dir: Path, phone_run: Path, tmp_path: Path, capfd, request):
    raw = yaml.safe_load((case_dir / "case.yaml").read_text(encoding="utf-8"))
    assert set(raw) <= CASE_KEYS, f"unknown keys {sorted(set(raw) - CASE_KEYS)}"
    if raw["stage"] not in _commands():
        pytest.skip(f"this build of cpmp has no {raw['stage']!r} subcommand")

    def two_joint_run() -> Path:  # the session fixture, started only by a case that uses it
        if "{two_joint_run}" not in (case_dir / "case.yaml").read_text(encoding="utf-8"):
            return Path("/nonexistent-two-joint-run")
        return request.getfixturevalue("two_joint_phone")[1]

    case = _expand(raw, _placeholders(tmp_path, case_dir, phone_run, two_joint_run))

    run = tmp_path / "run"
    run.mkdir()
    for name in case.get("copy", []):
        (run / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(phone_run / name, run / name)
    for spec in case.get("files", []):
        _build_file(spec)
    for command in case.get("setup", []):
        _run_setup([str(c) for c in command])
    for path in case.get("absent", []):
        assert not Path(path).exists(), f"{path} exists before the command runs"
    before = {folder: listing(Path(folder)) for folder in case.get("unchanged", [])}

    args = [str(a) for a in case["args"]]
    if case_dir.name in SUBPROCESS_CASES:
        done = run_cpmp(*case["stage"].split(), *args, check=False)
    else:
        done = cpmp_in_process(*case["stage"].split(), *args, capfd=capfd)

    assert "Traceback" not in done.stderr, done.stderr
    assert done.returncode == case["exit"], done.stderr
    if case["exit"] == 2:  # Click's usage error: a box over several lines
        text = flat(done.stderr)
    else:
        # One line, but for a proven-unsolvable task (exit 4), where plan may first
        # explain in "cpmp plan: why: ..." lines what the scene lacks.
        lines = done.stderr.strip().splitlines()
        why = f"cpmp {case['stage']}: why: "
        if case["exit"] == 4:
            lines = [line for line in lines if not line.startswith(why)]
        assert len(lines) == 1, done.stderr
        text = lines[0]
        assert text.startswith(f"cpmp {case['stage']}: error: "), text
        assert done.stderr.strip().splitlines()[-1] == text, "the error line must come last"
    for fragment in case["message"]:
        assert fragment in text, f"{fragment!r} not in: {text}"
    for path in case.get("absent", []):
        assert not Path(path).exists(), f"partial output: {path}"
    for folder, files in before.items():
        assert listing(Path(folder)) == files, f"files in {folder} changed"
