"""Fuzzing the loaders: whatever a user writes, cpmp either reads it or says why in an InputError.

Random YAML documents, random mutations of the real knowledge bases, tasks
files and scenes (keys deleted or renamed, values replaced by random scalars or
lists), random strings and random formula-like token sequences go to
``kb.load_kb``, ``kb.load_tasks``, ``scene.load_scene`` and ``formula.parse``.
The property: the call returns, or raises ``InputError`` (which the CLI turns
into one line and exit 3) — never any other exception (exit 70).

Runs are derandomized, so a failure is reproducible and an xfail stays one.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import PHONE_KB, PHONE_SCENE, ROOT
from cpmp_cli.pddl import formula as fm
from cpmp_cli.errors import InputError
from cpmp_cli.symbolic.kb import load_kb, load_tasks
from cpmp_cli.artifacts.yaml_input import StrictLoader
from cpmp_cli.motion.scene import load_scene

GLASSHOUSE_KB = ROOT / "kb" / "glasshouse.yaml"
GLASSHOUSE_SCENE = ROOT / "scenes" / "glasshouse"
KB_FILES = {"phone": PHONE_KB, "glasshouse": GLASSHOUSE_KB}
TASK_FILES = {name: path.with_name(f"{name}.tasks.yaml") for name, path in KB_FILES.items()}
SCENES = {"phone": PHONE_SCENE, "glasshouse": GLASSHOUSE_SCENE}

FAST = settings(
    max_examples=200, deadline=None, derandomize=True, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
# load_scene compiles the MJCF whenever the YAML gets that far: fewer examples.
SCENE = settings(FAST, max_examples=60)


def loads_or_input_error(call, *args) -> Any:
    """Run ``call``: its result, or None when it raised InputError. Anything else fails the test."""
    try:
        return call(*args)
    except InputError as error:
        assert str(error).strip(), "an InputError must say what is wrong"
        return None


# --------------------------------------------------------------------------- strategies

_words = st.sampled_from([
    "name", "description", "propositions", "rules", "axioms", "invariants", "derived", "on", "pre", "eff",
    "init", "goal", "mjcf", "robot", "joints", "end_effector", "home", "objects", "kind", "zone", "joint",
    "states", "initial", "verbs", "switch", "articulated", "locked", "key1", "door1", "touching(key1)",
    "not locked", "a and b", "scene.xml", "j1", "ee", "open", "closed", "call_all", "true", "false",
])
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True), _words, st.text(max_size=20),
)
keys = st.one_of(_words, st.text(max_size=12), st.integers(-5, 5), st.booleans())


def _documents(key_strategy) -> st.SearchStrategy:
    return st.recursive(
        scalars,
        lambda children: st.one_of(
            st.lists(children, max_size=5),
            st.dictionaries(key_strategy, children, max_size=5),
        ),
        max_leaves=30,
    )


documents = _documents(keys)
string_keyed_documents = _documents(st.one_of(_words, st.text(max_size=12)))


def _dump(value: Any) -> str:
    return yaml.safe_dump(value, allow_unicode=True, sort_keys=False)


def _containers(node: Any, path: tuple = ()) -> list[tuple]:
    """Paths to every mapping or list in ``node`` (the root included)."""
    found = []
    if isinstance(node, (dict, list)):
        found.append(path)
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, child in items:
            found += _containers(child, path + (key,))
    return found


def _at(node: Any, path: tuple) -> Any:
    for key in path:
        node = node[key]
    return node


def _typo(data, text: str) -> str:
    if not text:
        return data.draw(st.text(min_size=1, max_size=8), label="new key")
    i = data.draw(st.integers(0, len(text) - 1), label="position")
    how = data.draw(st.sampled_from(["drop", "double", "upper", "append"]), label="typo")
    return {
        "drop": text[:i] + text[i + 1:],
        "double": text[:i] + text[i] + text[i:],
        "upper": text[:i] + text[i].upper() + text[i + 1:],
        "append": text + "_",
    }[how]


def mutate(data, document: Any, rounds: int = 3) -> Any:
    """Apply 1..rounds random edits to a parsed YAML document (in place; returns it)."""
    for _ in range(data.draw(st.integers(1, rounds), label="rounds")):
        places = [p for p in _containers(document) if _at(document, p)]
        if not places:
            break
        path = data.draw(st.sampled_from(places), label="where")
        node = _at(document, path)
        key = data.draw(st.sampled_from(list(node) if isinstance(node, dict) else list(range(len(node)))), label="item")
        edit = data.draw(st.sampled_from(["delete", "scalar", "list", "mapping", "rename", "duplicate"]), label="edit")
        if edit == "delete":
            del node[key]
        elif edit == "scalar":
            node[key] = data.draw(scalars, label="scalar")
        elif edit == "list":
            node[key] = data.draw(st.lists(scalars, max_size=4), label="list")
        elif edit == "mapping":
            node[key] = data.draw(st.dictionaries(keys, scalars, max_size=3), label="mapping")
        elif edit == "rename" and isinstance(node, dict):
            new = _typo(data, str(key)) if data.draw(st.booleans(), label="typo?") else data.draw(keys, label="key")
            value = node.pop(key)
            node[new] = value
        elif edit == "duplicate" and isinstance(node, list):
            node.append(node[key])
    return document


def _load_real(path: Path) -> Any:
    # The KB loader's own YAML rules (`on` stays a string), so mutations start from what cpmp reads.
    return yaml.load(path.read_text(encoding="utf-8"), Loader=StrictLoader)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def scene_dirs(workdir) -> dict[str, Path]:
    """A copy of each scene folder whose scene.yaml the tests overwrite."""
    out = {}
    for name, folder in SCENES.items():
        target = workdir / f"scene-{name}"
        shutil.copytree(folder, target, ignore=shutil.ignore_patterns("generate.py", "__pycache__"))
        out[name] = target
    return out


@pytest.fixture(scope="module")
def real_kbs() -> dict:
    return {name: load_kb(path) for name, path in KB_FILES.items()}


# --------------------------------------------------------------------------- knowledge bases and tasks


@FAST
@given(document=documents)
def test_random_documents_as_a_kb(workdir, document):
    path = workdir / "random.yaml"
    path.write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_kb, path)


@FAST
@given(text=st.text(max_size=200))
def test_random_text_as_a_kb(workdir, text):
    path = workdir / "text.yaml"
    path.write_text(text, encoding="utf-8")
    loads_or_input_error(load_kb, path)


@FAST
@given(name=st.sampled_from(sorted(KB_FILES)), data=st.data())
def test_mutated_kb(workdir, name, data):
    document = mutate(data, _load_real(KB_FILES[name]))
    path = workdir / f"{name}.yaml"
    path.write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_kb, path)


@FAST
@given(name=st.sampled_from(sorted(KB_FILES)), document=documents)
def test_random_documents_as_tasks(workdir, real_kbs, name, document):
    path = workdir / "random.tasks.yaml"
    path.write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_tasks, path, real_kbs[name])


@FAST
@given(name=st.sampled_from(sorted(TASK_FILES)), data=st.data())
def test_mutated_tasks(workdir, real_kbs, name, data):
    document = mutate(data, _load_real(TASK_FILES[name]))
    path = workdir / f"{name}.tasks.yaml"
    path.write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_tasks, path, real_kbs[name])


def test_the_real_files_load(real_kbs):
    """The starting points of the mutations are valid (else every mutation tests nothing)."""
    for name, path in TASK_FILES.items():
        assert load_tasks(path, real_kbs[name])
    for folder in SCENES.values():
        assert load_scene(folder)


# --------------------------------------------------------------------------- scenes


@SCENE
@given(name=st.sampled_from(sorted(SCENES)), document=documents)
def test_random_documents_as_a_scene(scene_dirs, name, document):
    (scene_dirs[name] / "scene.yaml").write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_scene, scene_dirs[name])


@SCENE
@given(name=st.sampled_from(sorted(SCENES)), document=string_keyed_documents)
def test_random_string_keyed_documents_as_a_scene(scene_dirs, name, document):
    """As above with string keys only, so the rest of load_scene stays fuzzed while that bug stands."""
    (scene_dirs[name] / "scene.yaml").write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_scene, scene_dirs[name])


@SCENE
@given(name=st.sampled_from(sorted(SCENES)), data=st.data())
def test_mutated_scene(scene_dirs, name, data):
    document = mutate(data, yaml.safe_load((SCENES[name] / "scene.yaml").read_text(encoding="utf-8")))
    (scene_dirs[name] / "scene.yaml").write_text(_dump(document), encoding="utf-8")
    loads_or_input_error(load_scene, scene_dirs[name])


# --------------------------------------------------------------------------- formulas

TOKENS = ["(", ")", "not", "and", "or", "true", "false", "p", "q_1", "locked", "Bad", "1x", "_x", "&", "|", "!",
          "-", "é", "not_p", "andp", ""]


@FAST
@given(text=st.one_of(st.text(max_size=60), st.text(alphabet="()notandrufsepq_ 1&|", max_size=60)))
def test_random_strings_as_formulas(text):
    f = loads_or_input_error(fm.parse, text, "fuzz")
    if f is not None:
        assert fm.parse(fm.to_text(f), "again") == f


@FAST
@given(tokens=st.lists(st.sampled_from(TOKENS), max_size=25), spaced=st.booleans())
def test_token_sequences_as_formulas(tokens, spaced):
    text = (" " if spaced else "").join(tokens)
    f = loads_or_input_error(fm.parse, text, "fuzz")
    if f is not None:
        assert fm.parse(fm.to_text(f), "again") == f


@FAST
@given(value=documents.filter(lambda v: not isinstance(v, str)))
def test_non_strings_as_formulas(value):
    with pytest.raises(InputError):
        fm.parse(value, "fuzz")


# --------------------------------------------------------------------------- found by fuzzing

def test_scene_with_unknown_keys_of_mixed_types(scene_dirs):
    (scene_dirs["glasshouse"] / "scene.yaml").write_text("description: null\n0: null\n", encoding="utf-8")
    loads_or_input_error(load_scene, scene_dirs["glasshouse"])


@pytest.mark.parametrize("text", ["\x08", "name: k\x01\n", "a: \ufffe\n"])
def test_unreadable_character_in_a_kb_is_a_one_line_message(workdir, text):
    path = workdir / "control.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as caught:
        load_kb(path)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("depth", [50, 1000])
@pytest.mark.parametrize("shape", ["parentheses", "negations"])
def test_deeply_nested_formula(shape, depth):
    text = "(" * depth + "p" + ")" * depth if shape == "parentheses" else "not " * depth + "p"
    loads_or_input_error(fm.parse, text, "fuzz")


@pytest.mark.parametrize("depth", [50, 2000])
@pytest.mark.parametrize("loader", ["kb", "tasks", "scene"])
def test_deeply_nested_yaml(workdir, real_kbs, scene_dirs, loader, depth):
    text = "[" * depth + "]" * depth + "\n"
    if loader == "scene":
        (scene_dirs["phone"] / "scene.yaml").write_text(text, encoding="utf-8")
        loads_or_input_error(load_scene, scene_dirs["phone"])
        return
    path = workdir / "deep.yaml"
    path.write_text(text, encoding="utf-8")
    if loader == "kb":
        loads_or_input_error(load_kb, path)
    else:
        loads_or_input_error(load_tasks, path, real_kbs["phone"])
