"""The one YAML reader of cpmp: scene.yaml, KB_O files and tasks files all go through :func:`read_yaml`.

PyYAML's ``safe_load`` follows YAML 1.1, which hides mistakes in hand-written
files: it keeps the last of two equal keys (a second ``robot:`` block silently
replaces the first), and reads ``yes``, ``no``, ``on`` and ``off`` as booleans
(an object named ``yes`` would become ``True``). This loader refuses duplicate
keys and reads only ``true``/``false`` as booleans (YAML 1.2's core schema), so
names stay strings. Every problem becomes one :class:`InputError` naming the
file, the line and the key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping

import yaml

from cpmp_cli.errors import InputError

# PyYAML refuses a plain or quoted key longer than this (YAML's limit for an implicit key),
# with a message that does not say so ("could not find expected ':'" and the like).
MAX_KEY_CHARACTERS = 1024
_MERGE_TAG = "tag:yaml.org,2002:merge"
_KEY_ON_A_LINE = re.compile(r"""(?:^|[\s{,\[])("[^"]*"|'[^']*'|[^\s{},\[\]:#][^{},\[\]:]*?)\s*:(?:\s|$)""")


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with duplicate keys refused and only true/false read as booleans."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        first_line: dict = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE_TAG:  # '<<: *base' may be overridden by the keys beside it
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                earlier = first_line.get(key)
            except TypeError:
                continue  # an unhashable key: the base class reports it
            if earlier is not None:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first at line {earlier})", key_node.start_mark
                )
            first_line[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)


def read_yaml(path: Path, expected: str) -> Any:
    """The document in ``path``; ``expected`` (e.g. "a scene file") completes the messages about unreadable text."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, f"no such file (expected {expected})")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start}); expected {expected}") from None
    try:
        return yaml.load(text, Loader=StrictLoader)
    except yaml.MarkedYAMLError as exc:
        raise InputError(path, _describe(exc, text)) from None
    except yaml.YAMLError as exc:
        raise InputError(path, " ".join(f"YAML syntax error: {exc}".split())) from None
    except RecursionError:
        raise InputError(path, f"nested too deeply (thousands of levels) to be {expected}") from None


def check_keys(data: Any, allowed: Mapping[str, bool], where: str | Path, item: str) -> dict:
    """``data`` itself once it is a mapping with only ``allowed`` keys and every required one (``allowed[key]``).

    ``item`` names the mapping in the messages ("the scene", "the rule"); the
    keys are listed in ``allowed``'s order. The one check of keys for every YAML input.
    """
    if not isinstance(data, dict):
        raise InputError(where, f"expected {item} to be a mapping with keys {', '.join(allowed)}, found {kind_of(data)}")
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise InputError(where, f"unknown key {unknown[0]!r} in {item}; allowed keys: {', '.join(allowed)}")
    missing = [k for k, required in allowed.items() if required and k not in data]
    if missing:
        required = ", ".join(k for k, needed in allowed.items() if needed)
        raise InputError(where, f"missing key {missing[0]!r} in {item} (required keys: {required})")
    return data


def kind_of(value: Any) -> str:
    """What a wrong value is, for a message: ``nothing`` or ``a list ([1, 2])``."""
    return "nothing" if value is None else f"a {type(value).__name__} ({value!r})"


def _describe(exc: yaml.MarkedYAMLError, text: str) -> str:
    """One line for PyYAML's error: where, and what (a duplicate key, a key too long, a syntax error)."""
    mark = exc.problem_mark or exc.context_mark
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
    if isinstance(exc, yaml.constructor.ConstructorError):
        return " ".join(f"{where}{exc.problem or exc.context}".split())
    long_key = _long_key(text, [m for m in (exc.context_mark, exc.problem_mark) if m is not None])
    if long_key:
        return long_key
    return " ".join(f"{where}YAML syntax error: {exc.problem or exc.context}".split())


def _long_key(text: str, marks: list) -> str | None:
    """A message naming a key over YAML's 1024-character limit on one of the lines the error points at."""
    lines = text.splitlines()
    for line_number in sorted({m.line for m in marks}):
        if line_number >= len(lines) or len(lines[line_number]) <= MAX_KEY_CHARACTERS:
            continue
        for match in _KEY_ON_A_LINE.finditer(lines[line_number]):
            key = match.group(1).strip()
            if key[:1] in "'\"" and key[-1:] == key[:1]:
                key = key[1:-1]  # the name, without its quotes
            if len(key) > MAX_KEY_CHARACTERS:
                return (f"line {line_number + 1}, column {match.start(1) + 1}: a key of {len(key)} characters "
                        f"('{key[:20]}...'); YAML allows at most {MAX_KEY_CHARACTERS} characters in a key "
                        "(use a shorter name)")
    return None
