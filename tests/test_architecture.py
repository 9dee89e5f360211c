"""The rooms' one-way doors (ARCHITECTURE.md): ``hpts`` and ``servo`` never
import ``director`` nor each other; only ``director`` may import both."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "hpts": {"servo", "director"},
    "servo": {"hpts", "director"},
}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split(".")[0])
    return found


@pytest.mark.parametrize("room", sorted(FORBIDDEN))
def test_room_does_not_import_forbidden_rooms(room: str) -> None:
    files = sorted((ROOT / room).rglob("*.py"))
    assert files, f"{room}/ has no Python files"
    offenders = {
        str(f.relative_to(ROOT)): sorted(imported_packages(f) & FORBIDDEN[room]) for f in files
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, f"one-way doors broken: {offenders}"


def test_top_level_layout_is_the_design_card() -> None:
    for name in ("pyproject.toml", "hpts", "servo", "director", "stories", "tests", "tools"):
        assert (ROOT / name).exists(), name


# --------------------------------------------------------------------------- cycles


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """Every module of ``modules`` that ``path`` imports, at module level or inside a
    function (both are dependencies), but not under ``if TYPE_CHECKING:`` (type
    hints only, never executed)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    me = _module_name(path)
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for b in node.body for n in ast.walk(b))
    found: set[str] = set()

    def add(name: str) -> None:
        # importing a.b.c runs a.b's __init__ too; a package's own submodules
        # importing each other through it is how packages work (not a cycle)
        parts = name.split(".")
        for k in range(1, len(parts) + 1):
            m = ".".join(parts[:k])
            if m in modules and m != me and not me.startswith(m + "."):
                found.add(m)

    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for a in node.names:
                add(a.name)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            add(node.module)
            for a in node.names:
                add(f"{node.module}.{a.name}")
    return found


def import_graph(room: str) -> dict[str, set[str]]:
    files = sorted((ROOT / room).rglob("*.py"))
    modules = {_module_name(f) for f in files}
    return {_module_name(f): _imports(f, modules) for f in files}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of the graph (as a path a -> ... -> a), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (c := visit(m)) is not None:
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)) is not None:
            return c
    return None


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.parametrize("room", ["hpts", "servo", "director"])
def test_no_import_cycle_inside_a_room(room: str) -> None:
    graph = import_graph(room)
    assert len(graph) > 5
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle in {room}/: {' -> '.join(cycle or [])}"


def test_the_world_imports_nothing_above_it_and_rendering_depends_on_it() -> None:
    graph = import_graph("director")
    assert graph["director.world"] <= {"director.errors"}, graph["director.world"]
    assert "director.world" in graph["director.render"]
    assert "director.story" not in graph["director.world"]
    assert "director.world" in graph["director.scene_build"]
    assert "director.story" in graph["director.scene_build"]


def test_the_director_calls_pinocchio_only_through_servo() -> None:
    offenders = [str(f.relative_to(ROOT)) for f in sorted((ROOT / "director").rglob("*.py"))
                 if "pinocchio" in imported_packages(f)]
    assert not offenders, offenders


# --------------------------------------------------------------------------- errors

#: the room's one error base (ARCHITECTURE.md "Errors, hints, poses: one of each")
ERROR_BASES = {"director": "director.errors.DirectorError", "hpts": "hpts.errors.HptsError",
               "servo": "servo.errors.ServoError"}
#: exception classes that are not errors but control flow, caught inside their module
#: and never seen by a caller (private ones, ``_Name``, are excepted as well)
NOT_ERRORS = {
    "hpts.fastparse.Refused": "the fast parser's signal to fall back to Lark (hpts.parser)",
}


def _room_modules(room: str):
    import importlib
    import os

    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # director.render's import
    for path in sorted((ROOT / room).rglob("*.py")):
        name = _module_name(path)
        if name.endswith("__main__"):  # runs the command line
            continue
        yield importlib.import_module(name)


def _exception_classes(owner, module: str, prefix: str = ""):
    """Every exception class defined in ``module`` (top level and inside classes)."""
    import inspect

    for attr, obj in vars(owner).items():
        if inspect.isclass(obj) and obj.__module__ == module and \
                obj.__qualname__ == prefix + attr:
            if issubclass(obj, BaseException):
                yield obj
            yield from _exception_classes(obj, module, prefix + attr + ".")


@pytest.mark.parametrize("room", sorted(ERROR_BASES))
def test_every_error_of_a_room_derives_from_its_base(room: str) -> None:
    import importlib

    mod_name, _, cls_name = ERROR_BASES[room].rpartition(".")
    base = getattr(importlib.import_module(mod_name), cls_name)
    seen, offenders = 0, []
    for mod in _room_modules(room):
        for cls in _exception_classes(mod, mod.__name__):
            full = f"{mod.__name__}.{cls.__qualname__}"
            seen += 1
            if cls is base or cls.__name__.startswith("_") or full in NOT_ERRORS:
                continue
            if not issubclass(cls, base):
                offenders.append(f"{full}({', '.join(b.__name__ for b in cls.__bases__)})")
    assert seen >= 3, f"{room}: found only {seen} exception classes"
    assert not offenders, f"{room}: errors not deriving from {base.__name__}: {offenders}"
