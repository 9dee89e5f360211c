"""What the fuzzer feeds, and what counts as a clean answer (``tools/fuzz/README.md``).

A *target* has a hypothesis strategy drawing one input (JSON-able, so a finding can be
written to ``findings/`` and replayed), a ``setup(workdir)`` run once per worker, and
``run(input)`` that feeds the input to the real code.  ``run`` returns normally, or
raises one of the target's ``clean`` exceptions (a user error: the message the CLI
would print); anything else escaping it -- or a hang, or running out of the worker's
memory cap -- is a finding.

- ``grammar``: behaviour files, mutated from the project's examples and library or
  assembled from the language's tokens, through ``hpts check`` (``check_files``);
- ``expr``: expressions of the language, generated from its grammar (huge and tiny
  numbers, strings, lists, built-ins, operators), compiled into a machine that runs
  six ticks on the stub host with its trace serialised as the trace writer does;
- ``story``: story files, mutated from the project's stories (YAML aliases, merge
  keys, tags, deep nesting, control characters, bad paths) or generated from the
  story keys with values of every type, through ``director.story.check_story`` in a
  story folder holding an image, a decompression-bomb image, a FIFO and behaviours;
- ``recording``: a small real recording damaged in every part (header, footer,
  chunks: bytes, arrays' shapes / dtypes / values, layout, per-tick metadata, a FIFO
  or a folder instead of a chunk), read back in full through
  ``director.recording.Recording``;
- ``events``: events files (``director.events_file.read_events``) of random JSON.
"""

from __future__ import annotations

import io
import json
import os
import shutil
from pathlib import Path

from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "stories" / "behaviours"
HPTS_EXAMPLES = sorted((ROOT / "tests" / "data" / "hpts").glob("*.hpts")) + sorted(
    LIB.glob("*.hpts"))
STORIES = [ROOT / "stories" / "museum" / "story.yaml", ROOT / "stories" / "pillar" / "story.yaml"]

# --------------------------------------------------------------------------- mutation


def _mutations(draw, text: str, noise: list[str], n_max: int = 4) -> str:
    """A few edits of ``text``: characters, lines, indentation, noise tokens."""
    ops = ["del_char", "dup_char", "insert", "insert", "del_line", "dup_line", "swap_lines",
           "indent", "dedent", "cut", "repeat_line"]
    for _ in range(draw(st.integers(1, n_max))):
        kind = draw(st.sampled_from(ops))
        lines = text.split("\n")
        if kind in ("del_char", "dup_char", "insert", "cut") and text:
            i = draw(st.integers(0, len(text) - 1))
            if kind == "del_char":
                text = text[:i] + text[i + 1:]
            elif kind == "dup_char":
                text = text[:i] + text[i] + text[i:]
            elif kind == "cut":
                text = text[:i]
            else:
                text = text[:i] + draw(st.sampled_from(noise)) + text[i:]
        elif lines:
            j = draw(st.integers(0, len(lines) - 1))
            if kind == "del_line":
                del lines[j]
            elif kind == "dup_line":
                lines.insert(j, lines[j])
            elif kind == "repeat_line":
                lines[j:j + 1] = [lines[j]] * draw(st.integers(2, 60))
            elif kind == "swap_lines" and j + 1 < len(lines):
                lines[j], lines[j + 1] = lines[j + 1], lines[j]
            elif kind == "indent":
                lines[j] = "    " + lines[j]
            elif kind == "dedent":
                lines[j] = lines[j][4:] if lines[j].startswith("    ") else lines[j].lstrip()
            text = "\n".join(lines)
    return text


# --------------------------------------------------------------------------- grammar

HPTS_NOISE = list("\t \n()[]{}\"'#:;.,=<>-+*/%!&|\\@$~^`0123456789") + [
    "->", "..", "\r", "\x00", "é", "\u00a0", "\ufeff", "\x0c", "state ", "initial ",
    "final ", "adaptation ", "uninterruptible ", "region ", "on ", "do ", "do:", "when ",
    "if ", "else ", "resume", "start ", "emit ", "stop ", "suspend ", "2s", "500ms",
    "1.5min", "1e999", "1e308", "9" * 400, "-0.0", "    ", "machine ", "var ", "input ",
    "output ", "priority ", "resources ", "uses ", "for ", "every ", "after ", "prefer ",
    "timeout", "none", "true", "false", "not ", " and ", " or ", " in ", "event",
    "import \"x.hpts\"\n", "import \"/dev/zero\"\n", "import \"fifo.hpts\"\n",
    "import \"dir.hpts\"\n", "import \"../../etc/passwd\"\n", "import \"a\x00b.hpts\"\n",
    "free(viewpoint)", "wanted(vision)", "len(", "str(", "[" * 50, "(" * 50,
]
TOKENS = ["machine", "M", "N", "(", ")", ":", "state", "S", "T", "initial", "final", "->",
          "on", "e", "when", "x", "=", "1", "2s", "do", "var", "region", "R", "\n", "\n    ",
          "\n        ", "\n            ", "start", "emit", "priority", "uses", "r",
          "resources", "+", "*", "[", "]", ",", "\"s\"", "for", "..", "after", "resume",
          "adaptation", "every", "import", "\"m.hpts\"", "none", "true", "if", "else"]


@st.composite
def hpts_source(draw) -> str:
    kind = draw(st.sampled_from(["mutate", "mutate", "mutate", "tokens", "splice"]))
    if kind == "tokens":
        return " ".join(draw(st.lists(st.sampled_from(TOKENS), max_size=120)))
    base = draw(st.sampled_from(HPTS_EXAMPLES)).read_text()
    if kind == "splice":
        other = draw(st.sampled_from(HPTS_EXAMPLES)).read_text().split("\n")
        i = draw(st.integers(0, max(0, len(other) - 1)))
        lines = base.split("\n")
        j = draw(st.integers(0, len(lines)))
        lines[j:j] = other[i:i + draw(st.integers(1, 30))]
        base = "\n".join(lines)
    return _mutations(draw, base, HPTS_NOISE)


# --------------------------------------------------------------------------- expr

NUMBERS = ["0", "1", "2", "-1", "0.5", "1e308", "1e999", "1e-320", "9" * 30, "9" * 400,
           "4294967296", "18446744073709551616", "3.5", "1000000", "2s", "500ms"]
STRINGS = ['""', '"a"', '"é"', '"\\n"', '"' + "x" * 200 + '"', '"\\t\\"\\\\"']
NAMES = ["x", "l", "s", "p", "h", "event", "t"]
BUILTINS = ["len", "min", "max", "abs", "round", "floor", "ceil", "sqrt", "clamp", "random",
            "uniform", "choice", "str", "num", "contains", "free", "wanted", "look_at", "nope"]
BINOPS = ["+", "-", "*", "/", "%", "==", "!=", "<", "<=", ">", ">=", "and", "or", "in"]


def _expr_strategy():
    atom = st.one_of(st.sampled_from(NUMBERS), st.sampled_from(STRINGS),
                     st.sampled_from(NAMES), st.sampled_from(["true", "false", "none"]),
                     st.integers(-10**6, 10**6).map(str),
                     st.floats(allow_nan=False, allow_infinity=False).map(repr))

    def extend(inner):
        return st.one_of(
            st.tuples(inner, st.sampled_from(BINOPS), inner).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"),
            inner.map(lambda e: f"not ({e})"), inner.map(lambda e: f"-{e}"),
            st.lists(inner, max_size=5).map(lambda es: "[" + ", ".join(es) + "]"),
            st.tuples(inner, inner).map(lambda t: f"{t[0]}[{t[1]}]"),
            st.tuples(inner, st.sampled_from(["done", "status", "error", "x", "state"])).map(
                lambda t: f"{t[0]}.{t[1]}"),
            st.tuples(inner, inner, inner).map(lambda t: f"({t[0]} if {t[1]} else {t[2]})"),
            st.tuples(st.sampled_from(BUILTINS), st.lists(inner, max_size=3)).map(
                lambda t: f"{t[0]}({', '.join(t[1])})"),
        )

    return st.recursive(atom, extend, max_leaves=25)


_NUM = st.sampled_from(NUMBERS)
#: an expression, or arithmetic between the edge numbers (overflow, 1e999, 400 digits),
#: which a recursive strategy alone reaches too rarely
EXPR = st.one_of(_expr_strategy(),
                 st.tuples(_NUM, st.sampled_from(["+", "-", "*", "/", "%", "<", "=="]),
                           _NUM).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
                 st.tuples(st.sampled_from(["round", "floor", "ceil", "sqrt", "abs", "str",
                                            "num", "min", "len"]), _NUM).map(
                     lambda t: f"{t[0]}({t[1]})"))
EXPR_MACHINE = """machine M(p = 3)
    resources viewpoint
    var x = 2
    var l = [1, 2, 3]
    var s = "ab"
    var h = none
    var t = 0
    initial state A uses viewpoint
        on enter: x = {0}; h = look_at("cam", "ball")
        during: l = {1}; t = t + 1
        -> B when {2}
        -> B after 0.1
    state B
        on enter: s = {3}
        during: x = {4}
        -> A on go do x = {5}
        -> C when t > 4
    final state C
"""


EXPR_DEFAULTS = ["x + 1", "l + [x]", "t > 2", "s + \"c\"", "x * 2", "x - 1"]


@st.composite
def expr_program(draw) -> str:
    """The machine with one or two of its six expression slots generated (a program
    compiles only if every slot does: one at a time keeps most programs running)."""
    es = list(EXPR_DEFAULTS)
    for _ in range(draw(st.integers(1, 2))):
        es[draw(st.integers(0, 5))] = draw(EXPR)
    return EXPR_MACHINE.format(*es)


# --------------------------------------------------------------------------- story

YAML_NOISE = ["&a ", "*a", "<<: *a\n", "&b [*a, *a, *a, *a, *a, *a, *a, *a]",
              "!!python/object:os.system ", "!!binary ", "!!int ", "!!float ", "!!str ",
              "!!map ", "!!set ", "? ", "[" * 70,
              "{" * 70, "\"\\0\"", "\"\\x01\"", "\x00", "\x07", "\t", "\r", "\ufeff", "...\n",
              "---\n", "%YAML 1.1\n", "1e999", ".nan", "-.inf", ".inf", "9" * 200,
              "99999999999999999999999", "~", "null", "0x7fffffffffffffffff", "0o777",
              "'@behaviours/../../x.hpts'", "'/etc/passwd'", "'../story.yaml'",
              "'paintings/big.png'", "'fifo.png'", "'dir.png'", "'behaviours/fifo.hpts'",
              "'a\\0b.hpts'", "\"a\\0b.png\"", "'" + "x" * 300 + ".png'", "-0.0", "1e-320",
              "font_size: 512\n", "text: '" + "W" * 3000 + "'\n", "  ", "- ", ": ", "#",
              "\"\\U0010ffff\"", "'\\n'", "!", "|\n  x\n", ">\n  y\n"]
KEYS = ["version", "title", "description", "duration", "dt", "seed", "render", "scene",
        "actors", "cameras", "behaviours", "resources", "timeline", "interactive",
        "objects", "lights", "name", "type", "position", "rotation", "facing", "color",
        "size", "radius", "height", "width", "image", "text", "font_size", "file", "faces",
        "info", "path", "points", "times", "loop", "machine", "agent", "args", "priority",
        "start", "at", "event", "move", "per", "initial", "fov", "look_at", "params",
        "eyelids", "blink_rate", "heading", "bound_to", "intensity", "on_enter", "help"]
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(), st.integers(-10**30, 10**30),
    st.floats(), st.text(max_size=30),
    st.sampled_from(["box", "sphere", "plane", "painting", "text", "mesh", "cylinder",
                     "human", "point", "spot", "directional", "actor", "camera", "cam",
                     "ball", "paintings/monet.png", "paintings/big.png", "behaviours/b.hpts",
                     "@behaviours/observe_paintings.hpts", "ObservePaintings", "B", "fifo.png",
                     "a\x00b", "a\nb", "\x7f", " ", "W" * 2000]))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(KEYS), inner, max_size=6)),
    max_leaves=15)


@st.composite
def story_text(draw) -> str:
    kind = draw(st.sampled_from(["mutate", "mutate", "generate", "base"]))
    if kind == "generate":
        import yaml

        doc = draw(st.dictionaries(st.sampled_from(KEYS), VALUES, max_size=12))
        doc.setdefault("duration", draw(st.sampled_from([1.0, 0.01, 1e-9, 10, 1e300])))
        try:
            return yaml.safe_dump(doc, allow_unicode=draw(st.booleans()))
        except (yaml.YAMLError, ValueError):
            return "duration: 1\n"
    base = draw(st.sampled_from(STORY_TEXTS))
    if kind == "base":  # a real story with one value replaced
        lines = base.split("\n")
        j = draw(st.integers(0, len(lines) - 1))
        if ":" in lines[j]:
            k = lines[j].index(":")
            lines[j] = lines[j][:k + 1] + " " + draw(st.sampled_from(YAML_NOISE))
        return "\n".join(lines)
    return _mutations(draw, base, YAML_NOISE)


STORY_TEXTS = [p.read_text() for p in STORIES] + [
    "duration: 2\nscene:\n  objects:\n    - {name: p, type: painting, image: paintings/monet.png,"
    " width: 1}\n    - {name: t, type: text, text: hi, width: 1, font_size: 64}\n"
    "cameras:\n  - {name: cam, position: [0, 0, 1]}\nbehaviours:\n  - {file: behaviours/b.hpts,"
    " machine: B, agent: cam, args: {target: p}}\ntimeline:\n  - {at: 1, event: go, args: "
    "{a: 1}}\ninteractive: [go]\n"]


# --------------------------------------------------------------------------- recording

ARRAY_NAMES = ["tick", "time", "poses", "meta", "layout", "joints_0", "eyelids_0",
               "signals_0", "extra"]
ARRAY_FILLS = ["zeros", "nan", "inf", "big", "random", "neg"]
REC_OPS = st.one_of(
    st.tuples(st.just("header"), st.sampled_from(["format", "version", "dt", "meta", "minor"]),
              VALUES),
    st.tuples(st.just("header_text"), st.text(max_size=50)),
    st.tuples(st.just("footer"), VALUES),
    st.tuples(st.just("bytes"), st.integers(0, 2), st.sampled_from(["truncate", "flip"]),
              st.integers(0, 100_000)),
    st.tuples(st.just("array"), st.integers(0, 2), st.sampled_from(ARRAY_NAMES),
              st.sampled_from(["f8", "i8", "U5", "?", "f4", "u1"]),
              st.lists(st.integers(0, 6), max_size=4), st.sampled_from(ARRAY_FILLS)),
    st.tuples(st.just("drop_array"), st.integers(0, 2), st.sampled_from(ARRAY_NAMES)),
    st.tuples(st.just("layout"), st.integers(0, 2), VALUES),
    st.tuples(st.just("meta"), st.integers(0, 2), st.integers(0, 2), VALUES),
    st.tuples(st.just("meta_text"), st.integers(0, 2), st.integers(0, 2), st.text(max_size=40)),
    st.tuples(st.just("time"), st.integers(0, 2), st.integers(0, 2),
              st.floats(allow_nan=True, allow_infinity=True)),
    st.tuples(st.just("replace"), st.sampled_from(["chunk_000000.npz", "chunk_000001.npz",
                                                   "header.json", "footer.json"]),
              st.sampled_from(["fifo", "dir", "delete", "empty"])),
)
RECORDING = st.lists(REC_OPS, min_size=1, max_size=4)


# --------------------------------------------------------------------------- events

EVENT_ENTRY = st.one_of(
    st.fixed_dictionaries({"t": st.one_of(st.floats(), st.integers(), st.booleans(),
                                          st.text(max_size=5)),
                           "event": st.one_of(st.text(max_size=20), st.sampled_from(
                               ["go", "", "a\nb", "a\x00b", "x" * 300]), st.integers())}),
    VALUES)
EVENTS = st.one_of(st.lists(EVENT_ENTRY, max_size=8).map(json.dumps), VALUES.map(
    lambda v: json.dumps(v, allow_nan=True)), st.text(max_size=60),
    st.integers(1, 3000).map(lambda n: "[" * n + "]" * n))


# --------------------------------------------------------------------------- targets


class Target:
    name = ""
    suffix = ".txt"
    strategy = None
    clean: tuple = ()

    def setup(self, work: Path) -> None:
        self.work = work

    def run(self, x) -> None:
        raise NotImplementedError

    def write_input(self, x, path: Path) -> None:
        """Write an input as a file a person can replay (``fuzz.py --replay``)."""
        path.write_text(x if isinstance(x, str) else json.dumps(x), encoding="utf-8",
                        errors="surrogatepass")

    def read_input(self, path: Path):
        text = path.read_text(encoding="utf-8", errors="surrogatepass")
        return text if self.suffix != ".json" else json.loads(text)


class Grammar(Target):
    name, suffix = "grammar", ".hpts"
    strategy = hpts_source()

    def setup(self, work):
        super().setup(work)
        (work / "x.hpts").write_text("machine X\n    initial state S\n")
        os.mkfifo(work / "fifo.hpts")
        (work / "dir.hpts").mkdir()

    def run(self, text):
        from hpts.compiler import check_files

        path = self.work / "input.hpts"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        rc = check_files([path], stream=io.StringIO())
        if rc not in (0, 1):
            raise AssertionError(f"hpts check returned {rc}")


class Expr(Target):
    name, suffix = "expr", ".hpts"
    strategy = expr_program()

    def run(self, text):
        from hpts.compiler import compile_source
        from hpts.diagnostics import CompileError
        from hpts.expr import HptsRuntimeError
        from hpts.runtime import Runtime
        from hpts.stubhost import StubHost
        from hpts.trace import clean

        self.clean = (CompileError, HptsRuntimeError)
        prog = compile_source(text, str(self.work / "expr.hpts"))

        def listener(rec):
            json.dumps(clean(rec), allow_nan=False)

        rt = Runtime(prog, StubHost(task_time=0.08), dt=0.04, seed=1, listeners=[listener])
        rt.post("go", [1], at=0.12)
        rt.launch("M", {})
        for _ in range(8):
            rt.step()


class Story(Target):
    name, suffix = "story", ".yaml"
    strategy = story_text()
    warm = STORY_TEXTS  # the lazy imports (the bridge, hpts) happen before the timer

    def setup(self, work):
        super().setup(work)
        import numpy as np
        from PIL import Image

        folder = work / "story"
        (folder / "paintings").mkdir(parents=True)
        (folder / "behaviours").mkdir()
        Image.fromarray(np.full((40, 60, 3), 128, np.uint8)).save(folder / "paintings/monet.png")
        _bomb_png(folder / "paintings" / "big.png")
        for p in (ROOT / "stories" / "museum").rglob("*"):
            if p.is_file() and p.suffix in (".hpts", ".png", ".jpg"):
                dest = folder / p.relative_to(ROOT / "stories" / "museum")
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(p, dest)
        shutil.copy(ROOT / "stories" / "pillar" / "behaviours" / "pillar.hpts",
                    folder / "behaviours" / "pillar.hpts")
        (folder / "behaviours" / "b.hpts").write_text(
            "machine B(camera, target)\n    initial state S\n"
            "        on enter: look_at(camera, target)\n")
        os.mkfifo(folder / "fifo.png")
        os.mkfifo(folder / "behaviours" / "fifo.hpts")
        (folder / "dir.png").mkdir()
        self.path = folder / "story.yaml"

    def run(self, text):
        from director.story import check_story

        self.path.write_text(text, encoding="utf-8", errors="surrogatepass")
        story, problems = check_story(self.path)
        for p in problems:
            s = str(p)
            if not s.startswith(str(self.path) + ":"):
                raise AssertionError(f"a problem without its file: {s[:200]}")
        if story is not None:
            _ = story.ticks, story.resource_names()


class RecordingTarget(Target):
    name, suffix = "recording", ".json"
    strategy = RECORDING

    def setup(self, work):
        super().setup(work)
        import numpy as np

        from director.recording import RecordingWriter, Tick

        self.base = work / "base"
        with RecordingWriter(self.base, 0.04, {"story": "x", "title": "t"},
                             chunk_ticks=3) as w:
            for k in range(7):
                w.append(Tick(k, k * 0.04, poses={"cam": np.eye(4), "ball": np.eye(4)},
                              joints={"sara": np.arange(3.0)}, eyelids={"sara": np.ones(1)},
                              signals={"cam.error": np.zeros(1)}, live_camera="cam",
                              machines={"M#1": "A"}, behaviours={"M#1": "m"},
                              resources={"viewpoint": "M#1"},
                              tasks={"t1": {"agent": "cam", "status": "done", "error": 0.1}},
                              events=[{"name": "go", "args": [1]}]))

    def run(self, ops):
        from director.recording import Recording, RecordingError

        self.clean = (RecordingError,)
        folder = self.work / "rec"
        if folder.exists():
            _rmtree(folder)
        shutil.copytree(self.base, folder)
        for op in ops:
            try:
                _damage(folder, op)
            except (OSError, ValueError, TypeError, KeyError):
                pass  # this damage could not be applied (an earlier one got there first)
        rec = Recording.open(folder)
        for i in range(len(rec)):
            rec[i]
        rec.live_cameras()
        rec.behaviours()
        for n in rec.pose_names:
            rec.pose(n)
        for n in rec.actors:
            rec.joints(n), rec.eyelids(n)
        for n in rec.signal_names:
            rec.signal(n)
        rec.index_at(0.05)


class Events(Target):
    name, suffix = "events", ".json"
    strategy = EVENTS

    def setup(self, work):
        super().setup(work)
        self.path = work / "events.json"

    def run(self, text):
        from director.events_file import EventsFileError, read_events

        self.clean = (EventsFileError,)
        self.path.write_text(text, encoding="utf-8", errors="surrogatepass")
        read_events(self.path, declared=["go"])

    def write_input(self, x, path):
        path.write_text(x, encoding="utf-8", errors="surrogatepass")

    def read_input(self, path):
        return path.read_text(encoding="utf-8", errors="surrogatepass")


def _rmtree(folder: Path) -> None:
    for p in folder.iterdir():
        if p.is_dir() and not p.is_symlink():
            _rmtree(p)
        else:
            p.unlink()
    folder.rmdir()


def _bomb_png(path: Path) -> None:
    """A small PNG of 30 000 x 30 000 pixels (a decompression bomb)."""
    import struct
    import zlib

    w = h = 30_000

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(
            ">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    comp = zlib.compressobj(9)
    row = b"\x00" + b"\x00" * w
    body = b"".join(comp.compress(row) for _ in range(200)) + comp.flush()
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0,
                                                                         0, 0, 0))
                     + chunk(b"IDAT", body) + chunk(b"IEND", b""))


def _array(dtype: str, shape: list[int], fill: str):
    import numpy as np

    shape = tuple(shape)
    if dtype.startswith("U"):
        return np.full(shape, "{}", dtype=dtype)
    a = np.zeros(shape, dtype=dtype)
    if a.dtype.kind == "f":
        a[...] = {"zeros": 0.0, "nan": np.nan, "inf": np.inf, "big": 1e308, "random": 0.3,
                  "neg": -1.0}[fill]
    elif a.dtype.kind in "iu":
        a[...] = {"big": np.iinfo(a.dtype).max, "neg": 0 if a.dtype.kind == "u" else -1}.get(
            fill, 1)
    return a


def _plain(p: Path) -> bool:
    """The harness writes only where no earlier damage left a FIFO or a folder."""
    return p.is_file() or not (p.exists() or p.is_symlink())


def _damage(folder: Path, op) -> None:
    import numpy as np

    kind = op[0]
    if kind in ("header", "header_text") and not _plain(folder / "header.json"):
        return
    if kind == "footer" and not _plain(folder / "footer.json"):
        return
    if kind == "header":
        h = json.loads((folder / "header.json").read_text())
        h[op[1]] = op[2]
        (folder / "header.json").write_text(json.dumps(h, allow_nan=True))
    elif kind == "header_text":
        (folder / "header.json").write_text(op[1], encoding="utf-8", errors="surrogatepass")
    elif kind == "footer":
        (folder / "footer.json").write_text(json.dumps(op[1], allow_nan=True))
    elif kind == "replace":
        p = folder / op[1]
        if p.is_dir():
            p.rmdir()
        elif p.exists() or p.is_symlink():
            p.unlink()
        if op[2] == "fifo":
            os.mkfifo(p)
        elif op[2] == "dir":
            p.mkdir()
        elif op[2] == "empty":
            p.write_bytes(b"")
    else:
        p = folder / f"chunk_{op[1]:06d}.npz"
        if not p.is_file():
            return
        if kind == "bytes":
            b = bytearray(p.read_bytes())
            i = op[3] % max(1, len(b))
            if op[2] == "truncate":
                del b[i:]
            elif b:
                b[i] ^= 0xFF
            p.write_bytes(bytes(b))
            return
        try:
            with np.load(p, allow_pickle=False) as z:
                data = {n: z[n] for n in z.files}
        except Exception:  # noqa: BLE001 - damaged already by an earlier op
            return
        if kind == "array":
            data[op[2]] = _array(op[3], op[4], op[5])
        elif kind == "drop_array":
            data.pop(op[2], None)
        elif kind == "layout":
            data["layout"] = np.array(json.dumps(op[2], allow_nan=True))
        elif kind in ("meta", "meta_text") and "meta" in data and data["meta"].ndim == 1:
            v3 = data["meta"].dtype == np.uint8 and "meta_at" in data  # format 3: UTF-8
            if v3:
                raw, at = data["meta"].tobytes(), [int(a) for a in data["meta_at"]]
                meta = [raw[a:b].decode("utf-8", "replace")
                        for a, b in zip(at, at[1:] + [len(raw)])]
            else:
                meta = [str(s) for s in data["meta"]]
            if meta:
                i = op[2] % len(meta)
                meta[i] = json.dumps(op[3], allow_nan=True) if kind == "meta" else op[3]
                if v3:
                    enc = [m.encode("utf-8", "surrogatepass") for m in meta]
                    data["meta"] = np.frombuffer(b"".join(enc), dtype=np.uint8)
                    data["meta_at"] = np.cumsum([0] + [len(b) for b in enc[:-1]])
                else:
                    data["meta"] = np.array(meta)
        elif kind == "time" and "time" in data and data["time"].ndim == 1 and len(data["time"]):
            data["time"] = data["time"].astype(float)
            data["time"][op[2] % len(data["time"])] = op[3]
        with open(p, "wb") as f:
            np.savez(f, **data)


class SelfTest(Target):
    """The harness's own check (``tests/test_reliability_fuzz.py``): inputs that are
    fine, raise, hang, eat memory or crash the process must come out as ok, an
    exception, a hang, a memory finding and a crash."""

    name, suffix = "selftest", ".input"
    strategy = st.sampled_from(["ok", "boom", "hang", "memory", "crash"])

    def run(self, x):
        if x == "boom":
            raise ZeroDivisionError("selftest")
        if x == "hang":
            while True:
                pass
        if x == "memory":
            _ = bytearray(8 << 30)
        if x == "crash":
            os.abort()


TARGETS = {t.name: t for t in (Grammar(), Expr(), Story(), RecordingTarget(), Events(),
                               SelfTest())}
