"""The artifact records (cpmp_cli/artifacts/records.py): one reader per artifact, one provenance check.

A real run's artifacts read into records whose recorded inputs chain up (each
artifact was made from the one before it); a stale input is named in one
wording by every stage that checks it; the one partition.json reader refuses a
broken decomposition the same way for ``plan``, ``picture`` and ``show``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from conftest import PHONE_SCENE, ROOT, run_cpmp
from cpmp_cli.artifacts import records
from cpmp_cli.artifacts.graph import read_tree
from cpmp_cli.artifacts.plan_file import read_plan
from cpmp_cli.errors import InputError
from cpmp_cli.symbolic.kb_m import load_kb_m

FIXTURE_PARTITION = ROOT / "tests" / "fixtures" / "pictures" / "partition.json"
DOMAIN = ROOT / "tests" / "fixtures" / "pddl" / "corridor" / "domain.pddl"


def test_a_runs_records_chain_each_artifact_to_the_files_it_was_made_from(phone_run):
    task = phone_run / "call_all"
    _, meta = read_tree(phone_run / "tree.npz")
    kb_m = load_kb_m(phone_run / "kb_m.json")
    merge = records.read_merge(task / "merge.json")
    path = records.read_path(task / "path.json")
    replay = records.read_replay(task / "replay.json")
    plan = read_plan(task / "plan.txt")
    assert records.made_from(meta, "scene.xml", PHONE_SCENE / "scene.xml")
    assert records.made_from(kb_m, "tree.npz", phone_run / "tree.npz")
    assert records.made_from(merge, "kb_m.json", phone_run / "kb_m.json")
    assert not records.made_from(merge, "kb_m.json", task / "merge.json")
    for made in (path, replay):
        for name, source in (("plan.txt", task / "plan.txt"), ("merge.json", task / "merge.json"),
                             ("kb_m.json", phone_run / "kb_m.json"), ("tree.npz", phone_run / "tree.npz")):
            records.require_input(made, name, source, "decode again")
    assert merge.wrote("domain.pddl", task / "domain.pddl") and merge.wrote("problem.pddl", task / "problem.pddl")
    assert not merge.wrote("domain.pddl", task / "problem.pddl")
    planned = records.read_plan_header(task / "plan.txt")
    for name in ("domain.pddl", "problem.pddl"):
        records.require_input(planned, name, task / name, "plan again")
    # what the records say agrees across artifacts
    assert tuple(s.action for s in path.steps) == plan
    assert {s.kb_m_action for s in path.steps} - {None} <= {m.name for m in kb_m.moves}
    assert set(plan) <= set(merge.actions)
    assert replay.ok and replay.goal_reached and replay.collisions == 0
    assert path.trajectory is not None and path.trajectory.samples[-1].t == pytest.approx(path.duration)


def test_a_stale_input_is_one_line_in_one_wording(phone_run, tmp_path):
    """kb_m.json edited after merge: decode names merge.json, the input and what to rerun."""
    run = tmp_path / "run"
    shutil.copytree(phone_run, run)
    kb_m = run / "kb_m.json"
    kb_m.write_text(kb_m.read_text() + "\n")  # the same content, another SHA-256
    done = run_cpmp("decode", run / "call_all" / "plan.txt", "--scene", PHONE_SCENE, "--kb-m", kb_m,
                    "--out", tmp_path / "out", check=False)
    assert done.returncode == 3
    assert done.stderr.strip().splitlines() == [
        f"cpmp decode: error: {run / 'call_all' / 'merge.json'}: was made from another kb_m.json than {kb_m}; "
        "rerun the stages after it"
    ]
    assert not (tmp_path / "out").exists()
    with pytest.raises(InputError) as caught:
        records.require_input(records.read_merge(run / "call_all" / "merge.json"), "kb_m.json", kb_m, "merge again")
    assert str(caught.value) == f"{run / 'call_all' / 'merge.json'}: was made from another kb_m.json than {kb_m}; merge again"


def _broken_partition(tmp_path: Path) -> Path:
    """The fixture's partition, recorded as made from DOMAIN, with n3 hung from n1 as well as n2: not a tree."""
    from cpmp_cli.artifacts.files import sha256_file

    data = json.loads(FIXTURE_PARTITION.read_text())
    data["edges"].append({"child": "n3", "parent": "n1", "shared": []})
    data["inputs"]["domain.pddl"] = sha256_file(DOMAIN)
    path = tmp_path / "partition.json"
    path.write_text(json.dumps(data))
    return path


def test_plan_picture_and_show_refuse_a_broken_partition_alike(tmp_path):
    from cpmp_cli.pictures import figures, show
    from cpmp_cli.planning.partition import load_partition

    path = _broken_partition(tmp_path)
    messages = set()
    for read in (
        lambda: load_partition(path, None, DOMAIN),  # refused before the task is needed
        lambda: figures.partition_picture(path, tmp_path / "p.png"),
        lambda: show.describe(path),
    ):
        with pytest.raises(InputError) as caught:
            read()
        messages.add(str(caught.value))
    assert len(messages) == 1, messages
    (message,) = messages
    assert message.startswith(f"{path}: edges: ") and "not a tree rooted at n0" in message
    assert not (tmp_path / "p.png").exists()


def test_a_partition_of_another_domain_is_refused_before_its_shape(tmp_path):
    from cpmp_cli.planning.partition import load_partition

    path = _broken_partition(tmp_path)
    with pytest.raises(InputError, match=r"partition\.json: was made from another domain\.pddl than .*; rerun `cpmp partition`"):
        load_partition(path, None, FIXTURE_PARTITION)  # any other file as the domain


def test_a_path_whose_trajectory_goes_back_in_time_is_named(phone_run, tmp_path):
    data = json.loads((phone_run / "call_all" / "path.json").read_text())
    samples = data["trajectory"]["samples"]
    samples[2]["t"] = samples[1]["t"] - 1.0
    bad = tmp_path / "path.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"path\.json: trajectory\.samples\[2\]\.t goes back in time"):
        records.read_path(bad)
    data["trajectory"]["samples"] = samples[:2]
    data["steps"][0]["modes"][0] = len(data["mode_states"])
    bad.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"steps\[0\]\.modes must be indices into mode_states"):
        records.read_path(bad)
