"""Imports run one way: every ``sim2real`` import, checked against the floors of the layout.

A module imports only packages on lower floors, or modules inside its own package; nothing
sideways (another package on the same floor), nothing up. Lazy imports inside functions count.
The floors are the README's "Layout" section (and ARCHITECTURE.md's picture).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "sim2real"

FLOORS: dict[str, int] = {
    "errors": 0,
    "servos": 1,
    "optim": 1,
    "config": 2,
    "characters": 3,
    "rig": 4,
    "controllers": 4,
    "tasks": 4,
    "policy": 5,
    "hal": 5,
    "sim": 6,
    "deploy": 6,
    "emulator": 7,
    "importers": 7,
    "sysid": 7,
    "anneal": 8,
    "envs": 8,
    "connect": 8,
    "viz": 9,
    "rl": 9,
    "bench": 10,
    "bench_optimizers": 10,
    "demo": 10,
    "cli": 11,
    "__main__": 12,
}
"""Room (first name under ``sim2real``) -> floor, from the bottom."""


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _imports(path: Path, module: str) -> list[tuple[int, str]]:
    """(line, imported module) of every ``sim2real`` import in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [f"{target}.{a.name}" for a in node.names]  # a module, or a name in one
            found += [(node.lineno, name) for name in names if name.startswith("sim2real")]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("sim2real")]
    return found


def _modules() -> list[tuple[Path, str]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out.append((path, module))
    return out


def test_every_room_has_a_floor() -> None:
    rooms = {_room(module) for _, module in _modules()} - {""}
    assert rooms <= set(FLOORS), f"rooms without a floor: {sorted(rooms - set(FLOORS))}"


def test_the_root_package_imports_nothing_of_its_own() -> None:
    assert _imports(PACKAGE / "__init__.py", "sim2real") == []


def _violations(path: Path, module: str) -> list[str]:
    """Each import of ``module`` (in ``path``) that goes sideways or up, as a sentence."""
    room = _room(module)
    if not room:
        return []
    floor = FLOORS[room]
    wrong = []
    for line, target in _imports(path, module):
        target_room = _room(target)
        if target_room in ("", "__version__", room):  # the version, or inside its own package
            continue
        if FLOORS.get(target_room, 99) >= floor:
            wrong.append(f"{path.name}:{line} imports {target} (floor {FLOORS.get(target_room)})")
    return wrong


@pytest.mark.parametrize("path,module", _modules(), ids=lambda v: str(v))
def test_imports_go_down_only(path: Path, module: str) -> None:
    wrong = _violations(path, module)
    assert not wrong, f"{module} (floor {FLOORS[_room(module)]}) imports at or above it: {wrong}"


def test_the_checker_sees_violations(tmp_path: Path) -> None:
    """Up (lazily), sideways and relative imports are named; lower floors and its own pass."""
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from sim2real.optim import Annealer\n"
        "from sim2real.anneal.log import RunLog\n"
        "from ..connect import open_bus\n"
        "def f():\n"
        "    from sim2real.viz.plots import plot_anneal\n"
    )
    assert _imports(bad, "sim2real.sim.bad")[-1] == (5, "sim2real.viz.plots.plot_anneal")
    assert _violations(bad, "sim2real.anneal.bad") == [
        "bad.py:3 imports sim2real.connect.open_bus (floor 8)",
        "bad.py:5 imports sim2real.viz.plots.plot_anneal (floor 9)",
    ]
    assert len(_violations(bad, "sim2real.sim.bad")) == 3  # anneal, connect and viz are all up
    assert _violations(bad, "sim2real.viz.bad") == []


def test_no_import_cycles() -> None:
    """Within a package too: no module reaches itself through its imports (lazy ones included)."""
    known = {module for _, module in _modules()}
    graph: dict[str, set[str]] = {}
    for path, module in _modules():
        targets = set()
        for _, target in _imports(path, module):
            while target not in known and "." in target:  # `from pkg.mod import name`
                target = target.rsplit(".", 1)[0]
            if target != module and target in known:
                targets.add(target)
        graph[module] = targets
    cycles = []
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(graph[module]):
            if state.get(target) == 1:
                cycles.append(" -> ".join([*path[path.index(target) :], target]))
            elif target not in state:
                visit(target, [*path, target])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert not cycles, f"import cycles: {cycles}"


SIZE_EXEMPT = {"sim2real.servos.models"}
"""Servo data tables: long by nature, no logic to split."""


@pytest.mark.parametrize("path,module", _modules(), ids=lambda v: str(v))
def test_no_module_over_450_lines(path: Path, module: str) -> None:
    if module in SIZE_EXEMPT:
        return
    lines = len(path.read_text().splitlines())
    assert lines <= 450, f"{path.relative_to(PACKAGE.parent)} has {lines} lines: split it by job"
