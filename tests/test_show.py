"""cpmp show on every artifact kind (plain text when piped, rich tables on a terminal), its refusals,
and explore's progress line, which only a terminal gets."""

from __future__ import annotations

import json
import os
import pty
import re
import subprocess

import numpy as np
import pytest

from typer.testing import CliRunner

from conftest import PHONE_SCENE, ROOT, cpmp_executable, run_cpmp
from cpmp_cli.cli import app
from cpmp_cli.artifacts.graph import read_tree
from cpmp_cli.artifacts.plan_file import read_plan
from cpmp_cli.pictures.show import JSON_KINDS, artifact_kind

FIXTURE_PARTITION = ROOT / "tests" / "fixtures" / "pictures" / "partition.json"


@pytest.fixture(scope="module")
def phone_partition(phone_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("phone_partition")
    run_cpmp("partition", phone_run / "call_all" / "domain.pddl", "--out", out)
    return out / "partition.json"


def _show(path, in_a_subprocess: bool = False) -> str:
    """``cpmp show path``'s stdout, checked to be plain text: in this process through CliRunner (whose
    stdout is no terminal either), or with ``in_a_subprocess`` through a pipe from the console script."""
    if in_a_subprocess:
        done = run_cpmp("show", path)
        code, out, err = done.returncode, done.stdout, done.stderr
    else:
        result = CliRunner().invoke(app, ["show", str(path)])
        code, out, err = result.exit_code, result.stdout, result.stderr
    assert code == 0 and err == "", err
    first = out.splitlines()[0]
    assert first.startswith(str(path)), first
    assert "│" not in out and "━" not in out, "box drawing in piped output"
    return out


def _table_rows(text: str, title: str) -> int:
    match = re.search(rf"^{re.escape(title)} \((\d+)\)$", text, re.MULTILINE)
    assert match, f"no table {title!r} in:\n{text[:2000]}"
    return int(match.group(1))


def test_every_kind_is_recognised(phone_run, phone_partition):
    task = phone_run / "call_all"
    files = {
        "tree": phone_run / "tree.npz", "explore": phone_run / "explore.json", "kb_m": phone_run / "kb_m.json",
        "domain": task / "domain.pddl", "problem": task / "problem.pddl", "merge": task / "merge.json",
        "partition": phone_partition, "plan": task / "plan.txt", "path": task / "path.json", "replay": task / "replay.json",
    }
    assert set(files) == {"tree", "domain", "problem", "plan", *JSON_KINDS}
    for kind, path in files.items():
        assert artifact_kind(path) == kind
        assert f"({kind})" in _show(path, in_a_subprocess=kind == "tree").splitlines()[0]


def test_the_tree_and_exploration_counts(phone_run):
    tree, _ = read_tree(phone_run / "tree.npz")
    text = _show(phone_run / "tree.npz")
    assert f"{len(tree.vertices)} vertices, {len(tree.edges)} edges, 1 mode(s)" in text
    explore = json.loads((phone_run / "explore.json").read_text())
    text = _show(phone_run / "explore.json")
    assert f"{explore['states']} tree states" in text and f"stopped by {explore['stopped_by']}" in text
    clearance = f"clearance {explore['settings']['clearance'] * 1000:.3g} mm"
    assert clearance in text and clearance in _show(phone_run / "tree.npz")
    assert _table_rows(text, "modes") == len(explore["modes"])


def test_kb_m_lists_every_region_and_action(phone_run):
    kb_m = json.loads((phone_run / "kb_m.json").read_text())
    text = _show(phone_run / "kb_m.json")
    assert f"{len(kb_m['regions'])} regions, {len(kb_m['actions'])} actions" in text
    assert _table_rows(text, "regions") == len(kb_m["regions"])
    assert _table_rows(text, "actions") == len(kb_m["actions"])
    lines = text.splitlines()
    for region in kb_m["regions"]:
        assert any(line.split()[:1] == [region["name"]] for line in lines), region["name"]


def test_pddl_merge_and_partition_counts(phone_run, phone_partition):
    task = phone_run / "call_all"
    merge = json.loads((task / "merge.json").read_text())
    text = _show(task / "domain.pddl")
    assert f"{merge['counts']['actions']} actions" in text
    assert _table_rows(text, "actions") == merge["counts"]["actions"]
    text = _show(task / "problem.pddl")
    assert "goal:" in text and "at free" in text
    text = _show(task / "merge.json")
    assert _table_rows(text, "rules") == len(merge["rules"])
    assert f"{merge['counts']['actions']} actions, {merge['counts']['propositions']} propositions" in text
    partition = json.loads(phone_partition.read_text())
    text = _show(phone_partition)
    assert f"{partition['counts']['nodes']} nodes, width {partition['width']}" in text
    assert _table_rows(text, "nodes") == partition["counts"]["nodes"]
    assert "4 nodes, width 2" in _show(FIXTURE_PARTITION)


def test_a_plan_says_what_each_step_does_to_which_proposition(phone_run, tmp_path):
    task = phone_run / "call_all"
    plan = read_plan(task / "plan.txt")
    merge = json.loads((task / "merge.json").read_text())
    text = _show(task / "plan.txt")
    assert _table_rows(text, "steps") == len(plan)
    rules = {r["name"]: r for r in merge["kb"]["rules"]}
    fired = [(n, rule) for n, a in enumerate(plan, start=1) for rule in merge["actions"][a]["rules"]]
    assert fired, "the phone plan fires rules"
    lines = text.splitlines()
    for number, rule in fired:
        row = next(line for line in lines if line.split()[:2] == [str(number), plan[number - 1]])
        for proposition, value in rules[rule]["eff"].items():
            assert f"{proposition} := {str(value).lower()}" in row
        assert "->" in row  # the move: from region -> to region
    (tmp_path / "plan.txt").write_text((task / "plan.txt").read_text())  # without merge.json beside it
    assert _table_rows(_show(tmp_path / "plan.txt"), "steps") == len(plan)


def test_path_and_replay(phone_run):
    task = phone_run / "call_all"
    path = json.loads((task / "path.json").read_text())
    text = _show(task / "path.json")
    assert f"{len(path['steps'])} steps" in text
    assert _table_rows(text, "steps") == len(path["steps"])
    replay = json.loads((task / "replay.json").read_text())
    text = _show(task / "replay.json")
    assert f"ok {str(replay['ok']).lower()}; {replay['states_checked']} states checked" in text
    clearance = replay["clearance"]
    obstacle, zone = clearance["obstacles"], clearance["zones_not_entered"]
    assert (f"clearance {clearance['required'] * 1000:.3g} mm required: nearest obstacle "
            f"{obstacle['minimum'] * 1000:.3g} mm ({' / '.join(obstacle['geoms'])}, step {obstacle['step']}); "
            f"nearest zone not entered {zone['minimum'] * 1000:.3g} mm ({zone['zone']}, step {zone['step']}); "
            f"kept: {str(clearance['kept']).lower()}") in text


@pytest.mark.parametrize("name, content", [
    ("broken.json", "{\"format\": \"cpmp.kb_m\", \"version\": 1, \"regi"),
    ("other.json", "{\"format\": \"somebody.else\"}"),
    ("tree.npz", "not a zip archive"),
    ("plan.txt", "(go_a)\nthis is no plan\n"),
    ("domain.pddl", "(define (domain d) (:predicates (p)) (:action a :parameters () :effect (q)))"),
    ("notes.pddl", "nothing to define here"),
])
def test_a_bad_file_is_one_line_and_exit_3(tmp_path, name, content):
    bad = tmp_path / name
    bad.write_text(content)
    done = run_cpmp("show", bad, check=False)
    assert done.returncode == 3, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "Traceback" not in done.stderr
    assert done.stdout == ""


def test_a_kb_m_with_missing_fields_is_an_input_error(phone_run, tmp_path):
    record = json.loads((phone_run / "kb_m.json").read_text())
    del record["regions"][0]["labels"]
    bad = tmp_path / "kb_m.json"
    bad.write_text(json.dumps(record))
    done = run_cpmp("show", bad, check=False)
    assert done.returncode == 3 and "labels" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    done = run_cpmp("show", tmp_path / "missing.json", check=False)
    assert done.returncode == 3 and "no such file" in done.stderr


def _on_a_terminal(args: list[str], env: dict | None = None, stream: str = "stdout") -> tuple[int, str]:
    """Run cpmp with stdout (or stderr) on a pseudo-terminal; returns the exit code and what the terminal got."""
    leader, follower = pty.openpty()
    streams = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, stream: follower}
    proc = subprocess.Popen([*cpmp_executable(), *map(str, args)], cwd=ROOT, stdin=subprocess.DEVNULL,
                            env={**os.environ, "COLUMNS": "160", **(env or {})}, **streams)
    os.close(follower)
    chunks = []
    while True:
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the other end closed
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(leader)
    return proc.wait(timeout=120), b"".join(chunks).decode("utf-8", errors="replace")


def test_rich_tables_on_a_terminal(phone_run):
    code, text = _on_a_terminal(["show", phone_run / "call_all" / "replay.json"])
    assert code == 0
    assert "┃" in text or "│" in text, text[:500]
    assert "states checked" in text


def test_explore_shows_a_progress_line_on_a_terminal_only(tmp_path):
    args = ["explore", PHONE_SCENE, "--out", tmp_path / "tty", "--budget", 1500, "--seed", 2]
    code, text = _on_a_terminal(args, stream="stderr")
    assert code == 0
    assert re.search(r"explore .*mode 1 initial\s+\d+/1500 states\s+\d+ label sets", text), text[-1500:]
    assert "\r" in text
    done = run_cpmp(*args[:3], tmp_path / "pipe", *args[4:])
    assert "label sets" not in done.stderr and "\r" not in done.stderr
    a, b = np.load(tmp_path / "tty" / "tree.npz"), np.load(tmp_path / "pipe" / "tree.npz")
    assert np.array_equal(a["vertices"], b["vertices"]), "the progress line changed the exploration"
