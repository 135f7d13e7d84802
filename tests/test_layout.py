"""The package's layers (docs/layout.md): no module imports one above its layer, and no import cycle.

Read from the code's own imports (every ``import`` and ``from ... import``, inside functions too),
so a new module or a moved function that breaks the layering fails here, not in review.
"""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "cpmp_cli"
# docs/layout.md's order, bottom to top; motion and pddl are side by side (neither imports the other)
LAYERS = {"errors": 0, "processes": 0, "cores": 0, "collector": 0, "cluster": 0, "artifacts": 1, "pddl": 2, "motion": 2, "symbolic": 3,
          "planning": 4, "replay": 5, "pictures": 6, "cli": 7, "__main__": 8, "__init__": 0}


def modules() -> dict[str, Path]:
    found = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name] = path
    return found


def imports(known: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the cpmp_cli modules it imports (a package's names resolved to its modules)."""
    edges: dict[str, set[str]] = {name: set() for name in known}
    for name, path in known.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cpmp_cli"):
                targets = [f"{node.module}.{a.name}" for a in node.names]
                edges[name] |= {t for t in targets if t in known} or ({node.module} & set(known))
            elif isinstance(node, ast.Import):
                edges[name] |= {a.name for a in node.names if a.name in known}
        edges[name].discard(name)
    return edges


def layer(module: str) -> tuple[str, int]:
    part = module.split(".")[1] if "." in module else "__init__"
    return part, LAYERS.get(part, -1)


def test_every_module_has_a_layer():
    unknown = sorted(m for m in modules() if m != "cpmp_cli" and layer(m)[0] not in LAYERS)
    assert unknown == []


def test_no_module_imports_from_a_layer_above_its_own():
    wrong = []
    for source, targets in imports(modules()).items():
        if source == "cpmp_cli":
            continue
        (part, level) = layer(source)
        for target in targets:
            if target == "cpmp_cli":
                continue
            target_part, target_level = layer(target)
            side_by_side = level == target_level and part != target_part and level > 0
            if target_level > level or side_by_side:
                wrong.append(f"{source} -> {target}")
    assert wrong == []


def test_there_is_no_import_cycle():
    edges = imports(modules())
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    cycles = []

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(edges[module]):
            if state.get(target) == 1:
                cycles.append(path[path.index(target):] + [target])
            elif target not in state:
                visit(target, path + [target])
        state[module] = 2

    for module in sorted(edges):
        if module not in state:
            visit(module, [module])
    assert cycles == []


def test_the_collector_is_paused_inside_the_block_and_restored_after_it_even_on_an_error():
    import gc

    from cpmp_cli import collector

    assert gc.isenabled()
    with collector.paused():
        assert not gc.isenabled()
        with collector.paused():  # nested: the outer block decides
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()
    try:
        with collector.paused():
            raise KeyError("x")
    except KeyError:
        pass
    assert gc.isenabled()
    gc.disable()  # a caller that switched it off keeps it off
    try:
        with collector.paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
