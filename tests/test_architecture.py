"""The rooms' one-way doors (ARCHITECTURE.md): ``hpts`` and ``servo`` never
import ``director`` nor each other; only ``director`` may import both."""

from __future__ import annotations

import ast
import re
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


#: Pinocchio's objects the director never reads (issue 12): a humanoid's Pinocchio models
#: (``Humanoid.model``, its visual models), the members of Pinocchio's Model, Data,
#: Frame, JointModel and GeometryObject, and its algorithms -- servo.humanoid answers
#: instead (``Humanoid.q_limits``, ``support_q_indices``, ``joint_parents``,
#: ``servo.humanoid.body.PartPose``, ``PartPlacements``, ``visual_part_table``...)
PINOCCHIO_ATTRS = frozenset({
    "model", "visual_model", "visual_frames",
    "oMi", "oMf", "oMg", "iMf", "liMi", "createData", "idx_q", "idx_v", "nq", "nv",
    "njoints", "nframes", "names", "parents", "frames", "joints", "supports",
    "parentJoint", "parentFrame", "jointPlacements", "lowerPositionLimit",
    "upperPositionLimit", "velocityLimit", "effortLimit", "geometryObjects", "meshPath",
    "meshScale", "shortname", "getFrameId", "getJointId", "existFrame", "existJointName",
    "forwardKinematics", "framesForwardKinematics", "updateFramePlacement",
    "updateFramePlacements", "updateGeometryPlacements", "computeFrameJacobian",
    "computeJointJacobians", "getFrameJacobian",
})
#: attributes of PINOCCHIO_ATTRS that are the director's own elsewhere (a recording's
#: ``names``, a path's ``parents``...): forbidden only on a Pinocchio object reached
#: through another forbidden attribute (``humanoid.model.names``)
PINOCCHIO_ATTRS_CHAINED = frozenset({"names", "parents", "frames", "joints"})


def pinocchio_reads(path: Path) -> list[str]:
    """``file:line: expression`` of every read of Pinocchio's objects in ``path``
    (:data:`PINOCCHIO_ATTRS`, and any name imported under one of those names)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []

    def reaches_pinocchio(node: ast.expr) -> bool:
        while True:
            if isinstance(node, ast.Attribute) and node.attr in PINOCCHIO_ATTRS and \
                    node.attr not in PINOCCHIO_ATTRS_CHAINED:
                return True
            if isinstance(node, ast.Call):
                node = node.func
            elif isinstance(node, (ast.Attribute, ast.Subscript)):
                node = node.value
            else:
                return False

    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in PINOCCHIO_ATTRS:
            if node.attr not in PINOCCHIO_ATTRS_CHAINED or reaches_pinocchio(node.value):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.ImportFrom):
            found += [f"{path.name}:{node.lineno}: import {a.name}" for a in node.names
                      if a.name in PINOCCHIO_ATTRS]
    return sorted(found)


def test_the_pinocchio_reads_finder_finds_them(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("def f(h, q, rec, p):\n"
                 "    d = h.model.createData()\n"
                 "    M = d.oMi[3].homogeneous\n"
                 "    n = h.model.names[1:]\n"
                 "    lo = h.model.lowerPositionLimit[[0, 1]]\n"
                 "    return rec.names, p.parents, h.q_limits(('eye_yaw',)), h.joint_names\n")
    got = sorted(pinocchio_reads(f))
    assert [g.split(":")[1] for g in got] == ["2", "2", "3", "4", "4", "5", "5"], got
    assert "m.py:4: h.model.names" in got


def test_the_director_never_reaches_into_pinocchio_objects() -> None:
    """The director asks servo.humanoid (issue 12): no Pinocchio model, data, frame,
    joint or algorithm is read in director/ -- it holds a ``Humanoid`` and asks it."""
    offenders = [r for f in sorted((ROOT / "director").rglob("*.py"))
                 for r in pinocchio_reads(f)]
    assert not offenders, offenders


def test_director_world_re_exports_only_inverse_pose() -> None:
    """No module takes a servo name from ``director.world`` but ``inverse_pose``
    (``se3.inv``, ARCHITECTURE.md): the poses' and the slabs' functions are imported
    from servo itself."""
    world = ast.parse((ROOT / "director" / "world.py").read_text())
    from_servo = {a.asname or a.name for n in world.body if isinstance(n, ast.ImportFrom)
                  and (n.module or "").split(".")[0] == "servo" for a in n.names}
    assert "inverse_pose" in from_servo
    offenders = []
    for room in ("director", "tests", "tools"):
        for f in sorted((ROOT / room).rglob("*.py")):
            if "node_modules" in f.parts:
                continue
            for node in ast.walk(ast.parse(f.read_text(), filename=str(f))):
                if isinstance(node, ast.ImportFrom) and node.module == "director.world":
                    offenders += [f"{f.relative_to(ROOT)}:{node.lineno}: {a.name}"
                                  for a in node.names
                                  if a.name in from_servo - {"inverse_pose"}]
    assert not offenders, offenders
def _eye_call(node: ast.AST) -> bool:
    """``np.eye(…)`` / ``np.identity(…)`` (or the bare names)."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
    return name in ("eye", "identity")


def linalg_offenders(tree: ast.AST) -> list[tuple[int, str]]:
    """What only ``servo/linalg.py`` may do: ``np.linalg.pinv`` / ``lstsq``, an inverse
    written as ``np.linalg.solve(A, np.eye(…))``, and scipy's LAPACK (``scipy.linalg``,
    its ``lapack`` / ``blas`` modules: ``dpotrf``, ``dpotrs``…, or servo.linalg's private
    ``_lapack``)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in ("pinv", "lstsq") and \
                isinstance(node.value, ast.Attribute) and node.value.attr == "linalg":
            out.append((node.lineno, f"linalg.{node.attr}"))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                node.func.attr == "solve" and any(_eye_call(a) for a in node.args[1:]):
            out.append((node.lineno, "solve(A, eye): an inverse"))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names
                    if a.name == "scipy.linalg" or a.name.startswith("scipy.linalg.")]
        elif isinstance(node, ast.ImportFrom) and node.module:
            m = node.module
            if m == "scipy.linalg" or m.startswith("scipy.linalg."):
                out.append((node.lineno, f"from {m}"))
            elif m == "scipy" and any(a.name == "linalg" for a in node.names):
                out.append((node.lineno, "from scipy import linalg"))
            elif m == "servo.linalg" and any(a.name.startswith("_") for a in node.names):
                out.append((node.lineno, "servo.linalg's private names"))
        elif isinstance(node, ast.Attribute) and node.attr in ("get_lapack_funcs", "lapack") \
                and isinstance(node.value, ast.Attribute) and node.value.attr == "linalg":
            out.append((node.lineno, f"linalg.{node.attr}"))
    return out


def test_pseudo_inverses_come_from_servo_linalg() -> None:
    """One linear-algebra core (ARCHITECTURE.md): no ``np.linalg.pinv`` / ``lstsq``, no
    ``np.linalg.solve(A, np.eye(…))`` inverse and no scipy LAPACK (``dpotrf``…) in
    servo/ or director/ outside ``servo/linalg.py`` (its thresholds are named there or
    where a caller passes a smaller one; damped least squares is ``dls_solve``)."""
    offenders = []
    for room in ("servo", "director"):
        for f in sorted((ROOT / room).rglob("*.py")):
            if f == ROOT / "servo" / "linalg.py":
                continue
            for line, what in linalg_offenders(ast.parse(f.read_text(), filename=str(f))):
                offenders.append(f"{f.relative_to(ROOT)}:{line}: {what}")
    assert not offenders, offenders


@pytest.mark.parametrize("src", [
    "import numpy as np\nx = np.linalg.pinv(A)",
    "import numpy as np\nx = np.linalg.lstsq(A, b)",
    "import numpy as np\nx = np.linalg.solve(A, np.eye(3))",
    "import numpy as np\nx = J.T @ np.linalg.solve(J @ J.T + d * np.eye(3), np.identity(3))",
    "from scipy.linalg.lapack import dpotrf, dpotrs",
    "from scipy.linalg import cho_factor",
    "import scipy.linalg",
    "from scipy import linalg",
    "import scipy\nf = scipy.linalg.get_lapack_funcs('potrf')",
    "from servo.linalg import _lapack",
])
def test_the_linalg_rule_catches(src: str) -> None:
    assert linalg_offenders(ast.parse(src)), src


def test_the_linalg_rule_lets_a_linear_solve_pass() -> None:
    src = "import numpy as np\nv = np.linalg.solve(V, M[:3, 3])\nn = np.linalg.norm(v)"
    assert not linalg_offenders(ast.parse(src))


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


# --------------------------------------------------------------------------- tests

_PRIVATE = re.compile(r"^_[^_]")  # _name, not a dunder
#: private-looking names that are public API (collections.namedtuple's methods)
_PUBLIC_UNDERSCORED = {"_replace", "_asdict", "_fields", "_make", "_field_defaults"}
#: (test file, private name) still read, each with the public hook it waits for (none
#: left: session 5 gave the last five theirs -- CameraAgent.steps, GazeServo.lean_ticks,
#: gaze.embedding, Locomotion.reused_legs / forget_legs, set_gaze's time)
PENDING: dict[tuple[str, str], str] = {}


def private_reads(path: Path) -> list[tuple[int, str]]:
    """(line, name) of every private attribute (``x._name``) and private import
    (``from m import _name``) in a test file whose name the file does not define
    itself (its functions, classes, variables, arguments and ``self._x`` fields)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    own: set[str] = set()
    for n in ast.walk(tree):
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(n.name)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            own.add(n.id)
        elif isinstance(n, ast.arg):
            own.add(n.arg)
        elif isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store) and \
                isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"):
            own.add(n.attr)
    found = []
    for n in ast.walk(tree):
        names = []
        if isinstance(n, ast.Attribute):
            names = [n.attr]
        elif isinstance(n, ast.ImportFrom):
            names = [a.name for a in n.names]
        elif isinstance(n, ast.Call):
            # a private name as a string: getattr / setattr / hasattr / delattr (x, "_a"),
            # monkeypatch.setattr / delattr (X, "_a"), mock.patch.object (X, "_a"), and a
            # dotted target ending in one: monkeypatch.setattr("m._a", v), mock.patch("m._a")
            fn = n.func.id if isinstance(n.func, ast.Name) else (
                n.func.attr if isinstance(n.func, ast.Attribute) else "")
            second = n.args[1] if len(n.args) >= 2 else None
            if fn in ("getattr", "setattr", "hasattr", "delattr", "object") and \
                    isinstance(second, ast.Constant) and isinstance(second.value, str):
                names = [second.value]
            elif fn in ("setattr", "delattr", "patch") and n.args and \
                    isinstance(n.args[0], ast.Constant) and isinstance(n.args[0].value, str) \
                    and "." in n.args[0].value:
                names = [n.args[0].value.rsplit(".", 1)[1]]
        for name in names:
            if _PRIVATE.match(name) and name not in own and name not in _PUBLIC_UNDERSCORED:
                found.append((n.lineno, name))
    return sorted(found)


def test_the_private_reads_finder_finds_them(tmp_path: Path) -> None:
    f = tmp_path / "test_x.py"
    f.write_text("from m import _hidden, shown\n"
                 "class Spy:\n    def __init__(self):\n        self._mine = 1\n"
                 "def test_a(obj, _arg):\n    '''obj._in_a_docstring'''\n"
                 "    obj._cache.clear()  # obj._in_a_comment\n"
                 "    return Spy()._mine, obj.__dict__, _arg, obj._replace(a=1)\n"
                 "def test_b(monkeypatch, obj, mock):\n"
                 "    monkeypatch.setattr(obj, '_park', None)\n"
                 "    return getattr(obj, '_slot'), getattr(obj, 'shown')\n"
                 "def test_c(monkeypatch, obj, mock):\n"
                 "    monkeypatch.setattr('director.engine._helper', None)\n"
                 "    monkeypatch.delattr(obj, '_gone')\n"
                 "    mock.patch.object(obj, '_obj')\n"
                 "    mock.patch('m._dotted')\n"
                 "    monkeypatch.setattr('m.public', None)\n"
                 "    return hasattr(obj, '_has'), setattr(obj, 'ok', 1)\n")
    assert private_reads(f) == [(1, "_hidden"), (7, "_cache"), (10, "_park"), (11, "_slot"),
                                (13, "_helper"), (14, "_gone"), (15, "_obj"), (16, "_dotted"),
                                (18, "_has")]


def test_tests_read_public_interfaces_only() -> None:
    """A test reads what a user of the module can read: no ``obj._private`` of the
    code under test (a private attribute is free to change; a test pinning it would
    block the change or pass on a lie).  ``PENDING`` lists what is left."""
    found, pending_seen = [], set()
    for f in sorted((ROOT / "tests").glob("*.py")):
        for line, name in private_reads(f):
            if (f.name, name) in PENDING:
                pending_seen.add((f.name, name))
            else:
                found.append(f"tests/{f.name}:{line}: {name}")
    assert not found, "tests reading private state:\n" + "\n".join(found)
    assert pending_seen == set(PENDING), f"done, remove from PENDING: " \
                                         f"{sorted(set(PENDING) - pending_seen)}"


# --------------------------------------------------------------------------- director layers


def director_layers() -> list[set[str]]:
    """ARCHITECTURE.md's director layer diagram: one set of modules per line."""
    text = (ROOT / "ARCHITECTURE.md").read_text()
    section = text.split("## The director room: layers (no cycle)", 1)[1]
    block = section.split("```\n", 2)[1]
    graph = import_graph("director")
    named = {"director." + n.replace("/", ".") for line in block.splitlines()
             for n in line.partition("|")[0].split() if n != "shots/*"}
    # `shots/*`: every shot module not named on a line of its own
    shots = {m for m in graph if m.startswith("director.shots.") and m not in named}
    layers = []
    for line in block.splitlines():
        names, _, _desc = line.partition("|")
        mods: set[str] = set()
        for n in names.split():
            mods |= shots if n == "shots/*" else {"director." + n.replace("/", ".")}
        layers.append(mods)
    return layers


def test_the_director_layers_are_this_diagram() -> None:
    graph = import_graph("director")
    layers = director_layers()
    level = {}
    for k, mods in enumerate(layers):
        for m in mods:
            assert m not in level, f"{m} is on two lines of the diagram"
            level[m] = k
    modules = set(graph) - {"director", "director.__main__"}  # the package, its entry point
    assert not set(level) - modules, f"not director modules: {sorted(set(level) - modules)}"
    assert not modules - set(level), \
        f"director modules missing from ARCHITECTURE.md's layers: {sorted(modules - set(level))}"
    upward = sorted(f"{m} (line {level[m] + 1}) imports {d} (line {level[d] + 1})"
                    for m in level for d in graph[m] if d in level and level[d] >= level[m])
    assert not upward, "imports not from a line above:\n" + "\n".join(upward)
