"""``hpts import-scxml``: an SCXML document -> a ``.hpts`` machine.

Only the part of SCXML (W3C, 2015) that means the same thing in HPTS is
converted; everything else is refused, every refusal at once, each as
``FILE.scxml:line: <element> is not supported: why`` (never a silent
approximation).  The mapping and every difference between SCXML's
run-to-completion steps and HPTS's ticks are in ``LANGUAGE.md``, section
"Importing SCXML".

The XML is read with expat directly (the standard library), safely: a document
with a DOCTYPE, an entity declaration or an external reference is refused
before any entity is expanded, the file size, the element count and the
nesting depth are bounded.

Structure of this module: :func:`read_xml` (XML -> :class:`Node` tree with line
numbers), :class:`Converter` (nodes -> SCXML states -> checks -> ``.hpts``
text), :func:`convert_expr` (the ECMAScript expression subset -> an hpts
expression, printed by :mod:`hpts.pretty`), :func:`import_scxml` (the entry
point used by the command line).
"""

from __future__ import annotations

import re
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

from hpts.errors import HptsError
from hpts.model import Binary, Call, Expr, Field, Index, ListExpr, Literal, Loc, Name, Unary
from hpts.pretty import format_expr, format_literal

SCXML_NS = "http://www.w3.org/2005/07/scxml"
MAX_BYTES = 4 * 1024 * 1024  # an SCXML chart is a few kB; refuse anything absurd
MAX_ELEMENTS = 50_000
MAX_DEPTH = 60  # hpts nests regions at most 64 levels deep (hpts.compiler)

# words the hpts grammar reserves (grammar.lark); a state or variable named so
# gets a trailing underscore
KEYWORDS = {
    "import", "machine", "resources", "priority", "input", "output", "var", "stop",
    "suspend", "state", "initial", "final", "adaptation", "uninterruptible", "uses",
    "for", "every", "on", "enter", "exit", "during", "region", "timeout", "when",
    "after", "prefer", "do", "emit", "to", "start", "resume", "if", "else", "or",
    "and", "not", "in", "true", "false", "none", "event",
}
# names the compiler reserves for built-ins and resource predicates
_RESERVED = {"len", "min", "max", "abs", "round", "floor", "ceil", "sqrt", "clamp", "random",
             "uniform", "choice", "str", "num", "contains", "free", "wanted", "event"}
# first words of event names that hpts keeps for its own clauses (`on timeout`,
# `on done`): such an SCXML event is renamed with an underscore (timeout_)
_EVENT_WORDS = ("timeout", "done")
_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9]*\Z")


class ScxmlError(HptsError):
    """The document cannot be converted: ``.problems`` lists every message."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems))


# --------------------------------------------------------------------------
# XML -> nodes
# --------------------------------------------------------------------------


@dataclass
class Node:
    tag: str  # local name ("state"), or "{uri}name" outside the SCXML namespace
    attrs: dict[str, str]
    line: int
    children: list[Node] = field(default_factory=list)
    text: str = ""


def read_xml(data: bytes, filename: str) -> Node:
    """Parse ``data`` into a :class:`Node` tree; raise :class:`ScxmlError` for
    malformed or unsafe XML (DOCTYPE, entities, external references, too big)."""
    if len(data) > MAX_BYTES:
        raise ScxmlError([f"{filename}:1: the document is larger than {MAX_BYTES} bytes"])
    p = xml.parsers.expat.ParserCreate(namespace_separator=" ")
    stack: list[Node] = []
    root: list[Node] = []
    count = [0]

    class Refused(Exception):
        pass

    def refuse(what: str) -> None:
        raise Refused(f"{filename}:{p.CurrentLineNumber}: {what}")

    def start(name: str, attrs: dict[str, str]) -> None:
        count[0] += 1
        if count[0] > MAX_ELEMENTS:
            refuse(f"more than {MAX_ELEMENTS} elements")
        if len(stack) >= MAX_DEPTH:
            refuse(f"elements nested more than {MAX_DEPTH} levels deep")
        uri, _, local = name.rpartition(" ")
        tag = local if uri in ("", SCXML_NS) else f"{{{uri}}}{local}"
        clean = {}
        for k, v in attrs.items():
            kuri, _, klocal = k.rpartition(" ")
            clean[klocal if kuri == "" else f"{{{kuri}}}{klocal}"] = v
        node = Node(tag, clean, p.CurrentLineNumber)
        (stack[-1].children if stack else root).append(node)
        stack.append(node)

    def end(name: str) -> None:
        stack.pop()

    def chars(text: str) -> None:
        if stack:
            stack[-1].text += text

    def doctype(*_args) -> None:
        refuse("a DOCTYPE is not supported: SCXML documents need none, and its entities "
               "could expand without bound")

    def entity(*_args) -> None:
        refuse("entity declarations are not supported")

    def external(*_args) -> int:
        refuse("external entities are not supported")
        return 0

    p.StartElementHandler = start
    p.EndElementHandler = end
    p.CharacterDataHandler = chars
    p.StartDoctypeDeclHandler = doctype
    p.EntityDeclHandler = entity
    p.ExternalEntityRefHandler = external
    p.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    try:
        p.Parse(data, True)
    except Refused as e:
        raise ScxmlError([str(e)]) from None
    except xml.parsers.expat.ExpatError as e:
        msg = xml.parsers.expat.ErrorString(e.code)
        raise ScxmlError([f"{filename}:{e.lineno}: not well-formed XML: {msg}"]) from None
    if not root:  # pragma: no cover - expat refuses a document without an element
        raise ScxmlError([f"{filename}:1: no element"])
    return root[0]


# --------------------------------------------------------------------------
# Expressions: the ECMAScript subset
# --------------------------------------------------------------------------

_TOKEN = re.compile(
    r"\s*(?:(?P<num>\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)"
    r"|(?P<str>'(?:[^'\\\n]|\\.)*'|\"(?:[^\"\\\n]|\\.)*\")"
    r"|(?P<name>[A-Za-z_$][A-Za-z_0-9$]*)"
    r"|(?P<op>===|!==|==|!=|<=|>=|&&|\|\||[-+*/%<>!()\[\],.?:=]))"
)
_BINARY_LEVELS = [
    ("||",),
    ("&&",),
    ("==", "!=", "===", "!=="),
    ("<", "<=", ">", ">="),
    ("+", "-"),
    ("*", "/", "%"),
]
_HPTS_OP = {"||": "or", "&&": "and", "===": "==", "!==": "!="}
_JS_ESCAPES = {"n": "\n", "t": "\t", "\\": "\\", "'": "'", '"': '"'}


class ExprError(HptsError):
    """An ECMAScript expression with no hpts equivalent (the message says why)."""


class _ExprParser:
    """Precedence climbing over ECMAScript's operators, building hpts model
    expressions (printed back by :func:`hpts.pretty.format_expr`)."""

    def __init__(self, text: str, names: dict[str, str], loc: Loc,
                 states: dict[str, str] | None = None, event_ok: bool = False) -> None:
        self.loc = loc
        self.names = names
        self.states = states or {}
        self.event_ok = event_ok
        self.toks: list[tuple[str, str]] = []
        pos = 0
        text = text.strip()
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m or m.end() == pos:
                raise ExprError(f"cannot read {text[pos:pos + 10]!r}")
            kind = m.lastgroup
            self.toks.append((kind, m.group(kind)))
            pos = m.end()
            while pos < len(text) and text[pos].isspace():
                pos += 1
        self.i = 0

    def peek(self) -> tuple[str, str] | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def take(self) -> tuple[str, str]:
        t = self.peek()
        if t is None:
            raise ExprError("the expression ends too early")
        self.i += 1
        return t

    def expect(self, op: str) -> None:
        t = self.take()
        if t != ("op", op):
            raise ExprError(f"expected {op!r}, found {t[1]!r}")

    def parse(self) -> Expr:
        if not self.toks:
            raise ExprError("empty expression")
        e = self.binary(0)
        t = self.peek()
        if t is not None:
            if t[1] in ("?", ":"):
                raise ExprError("the conditional operator '?:' is not supported")
            if t[1] == "=":
                raise ExprError("assignment inside an expression is not supported")
            raise ExprError(f"unexpected {t[1]!r}")
        return e

    def event_data(self) -> Expr:
        """``_event.data`` (the triggering event's data: its first argument in hpts)."""
        if self.peek() != ("op", ".") or self.i + 1 >= len(self.toks) or \
                self.toks[self.i + 1] != ("name", "data"):
            nxt = self.toks[self.i + 1][1] if self.i + 1 < len(self.toks) else ""
            raise ExprError(f"_event.{nxt} is not supported (only _event.data, the event's "
                            "data)" if nxt else "_event alone is not supported (only "
                            "_event.data)")
        if not self.event_ok:
            raise ExprError("_event.data is read only in a transition with an event")
        self.i += 2
        return Index(self.loc, Name(self.loc, "event"), Literal(self.loc, 0))

    def binary(self, level: int) -> Expr:
        if level == len(_BINARY_LEVELS):
            return self.unary()
        left = self.binary(level + 1)
        while True:
            t = self.peek()
            if t is None or t[0] != "op" or t[1] not in _BINARY_LEVELS[level]:
                return left
            self.i += 1
            right = self.binary(level + 1)
            left = Binary(self.loc, _HPTS_OP.get(t[1], t[1]), left, right)

    def unary(self) -> Expr:
        t = self.peek()
        if t == ("op", "!"):
            self.i += 1
            return Unary(self.loc, "not", self.unary())
        if t == ("op", "-"):
            self.i += 1
            inner = self.unary()
            if isinstance(inner, Literal) and isinstance(inner.value, int | float):
                return Literal(self.loc, -inner.value)
            return Unary(self.loc, "-", inner)
        if t == ("op", "+"):
            self.i += 1
            return self.unary()
        return self.postfix()

    def postfix(self) -> Expr:
        e = self.atom()
        while True:
            t = self.peek()
            if t == ("op", "."):
                self.i += 1
                kind, name = self.take()
                if kind != "name":
                    raise ExprError(f"expected a property name after '.', found {name!r}")
                e = Field(self.loc, e, name)
            elif t == ("op", "["):
                self.i += 1
                index = self.binary(0)
                self.expect("]")
                e = Index(self.loc, e, index)
            elif t == ("op", "("):
                raise ExprError("function calls are not supported")
            else:
                return e

    def atom(self) -> Expr:
        kind, text = self.take()
        if kind == "num":
            v = float(text)
            if v != v or v in (float("inf"), float("-inf")):
                raise ExprError(f"{text} is not a finite number")
            return Literal(self.loc, int(v) if v.is_integer() and "." not in text
                           and "e" not in text.lower() else v)
        if kind == "str":
            body, out, i = text[1:-1], [], 0
            while i < len(body):
                if body[i] == "\\":
                    nxt = body[i + 1]
                    if nxt not in _JS_ESCAPES:
                        raise ExprError(f"the string escape \\{nxt} is not supported")
                    out.append(_JS_ESCAPES[nxt])
                    i += 2
                else:
                    out.append(body[i])
                    i += 1
            return Literal(self.loc, "".join(out))
        if kind == "name":
            if text in ("true", "false"):
                return Literal(self.loc, text == "true")
            if text in ("null", "undefined"):
                return Literal(self.loc, None)
            if text == "In":
                self.expect("(")
                kind, sid = self.take()
                self.expect(")")
                if kind != "str":
                    raise ExprError("In() takes a state id between quotes")
                sid = sid[1:-1]
                if sid not in self.states:
                    raise ExprError(f"In({sid!r}): no state {sid!r}")
                return Call(self.loc, "in", [Name(self.loc, self.states[sid])])
            if text == "_event":
                return self.event_data()
            if text.startswith("_"):
                raise ExprError(f"the system variable {text} is not supported")
            if self.peek() == ("op", "("):
                raise ExprError(f"function calls are not supported ({text}(...))")
            if text not in self.names:
                raise ExprError(f"{text!r} is not a <data> of the document")
            return Name(self.loc, self.names[text])
        if (kind, text) == ("op", "("):
            e = self.binary(0)
            self.expect(")")
            return e
        if (kind, text) == ("op", "["):
            items: list[Expr] = []
            if self.peek() != ("op", "]"):
                items.append(self.binary(0))
                while self.peek() == ("op", ","):
                    self.i += 1
                    items.append(self.binary(0))
            self.expect("]")
            return ListExpr(self.loc, items)
        raise ExprError(f"unexpected {text!r}")


def convert_expr(text: str, names: dict[str, str], loc: Loc | None = None,
                 states: dict[str, str] | None = None, event_ok: bool = False) -> str:
    """An ECMAScript expression of the supported subset as hpts source text.

    Supported: numbers, strings, ``true false null undefined``, the document's
    ``<data>`` names, array literals, ``|| && !``, ``== != === !==``,
    ``< <= > >=``, ``+ - * / %``, unary ``-``/``+``, parentheses, ``a.b`` and
    ``a[i]``, ``In('state')`` (``in(state)``; ``states`` maps ids to hpts names),
    ``_event.data`` (``event[0]``, with ``event_ok``).  Anything else raises
    :class:`ExprError` naming it."""
    return format_expr(_ExprParser(text, names, loc or Loc("<scxml>", 1, 1), states,
                                   event_ok).parse())


# --------------------------------------------------------------------------
# SCXML states
# --------------------------------------------------------------------------


@dataclass
class SAction:
    text: str  # hpts source of the action
    assigns: str | None = None  # the variable it writes


@dataclass
class STransition:
    node: Node
    events: list[str]  # hpts event patterns; [] = eventless
    cond: str | None
    target: SState | None  # the first target; None = targetless
    actions: list[SAction]
    targets: list[SState] = field(default_factory=list)
    history: SState | None = None  # a <history> target: resume its parent
    done_of: list[SState] = field(default_factory=list)  # done.state.X descriptors
    prefer: float | None = None  # set when an inner transition must win over this one


@dataclass
class SState:
    node: Node
    kind: str  # "atomic" | "compound" | "parallel" | "final" | "scxml"
    id: str
    name: str = ""
    parent: SState | None = None
    children: list[SState] = field(default_factory=list)
    initial: SState | None = None
    entry: list[SAction] = field(default_factory=list)
    exit: list[SAction] = field(default_factory=list)
    transitions: list[STransition] = field(default_factory=list)

    history_type: str = ""  # "shallow" | "deep" for a <history>

    def ancestors(self) -> list[SState]:
        out, s = [], self.parent
        while s is not None:
            out.append(s)
            s = s.parent
        return out


def _mangle(raw: str, used: set[str], fallback: str) -> str:
    name = re.sub(r"[^A-Za-z_0-9]", "_", raw) or fallback
    if not re.match(r"[A-Za-z_]", name):
        name = "s_" + name
    if name in KEYWORDS or name in _RESERVED:
        name += "_"
    base, k = name, 2
    while name in used:
        name = f"{base}_{k}"
        k += 1
    used.add(name)
    return name


_EXECUTABLE_REFUSED = {
    "if": "conditional executable content has no hpts equivalent (an action list has no "
          "branches)",
    "elseif": "conditional executable content has no hpts equivalent",
    "else": "conditional executable content has no hpts equivalent",
    "foreach": "loops in executable content have no hpts equivalent",
    "script": "scripts are not run (hpts never evaluates host-language code)",
}
_STATE_REFUSED = {
    "invoke": "invoking external services is not supported (start an hpts machine instead)",
    "donedata": "done events carry no data in hpts",
    "script": "scripts are not run (hpts never evaluates host-language code)",
}


class Converter:
    """One SCXML document -> ``.hpts`` text; ``problems`` collects every refusal."""

    def __init__(self, root: Node, filename: str) -> None:
        self.root = root
        self.filename = filename
        self.problems: list[str] = []
        self.by_id: dict[str, SState] = {}
        self.used_names: set[str] = set()
        self.data: dict[str, str] = {}  # SCXML data id -> hpts variable name
        self.data_init: list[tuple[str, str]] = []  # (hpts name, hpts expr)
        self.pending: list[tuple[SState, Node]] = []  # transitions, read once ids are known
        self.initial_refs: list[tuple[SState, str, Node]] = []
        # (event, seconds, with data) of each delayed <send>
        self.delayed: list[tuple[str, float, bool]] = []
        self.renamed_events: dict[str, str] = {}
        self.send_ids: dict[str, str] = {}  # <send id> -> the variable of its timer
        self.pending_blocks: list[tuple[SState, Node]] = []  # onentry/onexit, read later
        self.histories: list[tuple[SState, Node]] = []
        self.event_context = False  # reading a transition with an event (_event readable)
        self.all_events = {w for n in _iter(root) for w in n.attrs.get("event", "").split()}
        self.machine_name = _machine_name(root.attrs.get("name", "") or Path(filename).stem)

    # ------------------------------------------------------------- reporting
    def refuse(self, node: Node, what: str, why: str) -> None:
        self.problems.append(f"{self.filename}:{node.line}: {what} is not supported: {why}")

    def bad(self, node: Node, message: str) -> None:
        self.problems.append(f"{self.filename}:{node.line}: {message}")

    def loc(self, node: Node) -> Loc:
        return Loc(self.filename, node.line, 1)

    # ------------------------------------------------------------- reading
    def convert(self) -> str:
        r = self.root
        if r.tag != "scxml":
            raise ScxmlError([f"{self.filename}:{r.line}: the root element is <{r.tag}>, "
                              "expected <scxml> (namespace " + SCXML_NS + ")"])
        dm = r.attrs.get("datamodel", "ecmascript")
        if dm not in ("ecmascript", "null"):
            self.refuse(r, f'<scxml datamodel="{dm}">',
                        "only the ecmascript subset and the null data model are read")
        if r.attrs.get("binding", "early") != "early":
            self.refuse(r, '<scxml binding="late">',
                        "hpts initialises every variable when the machine starts (early "
                        "binding)")
        self.null_dm = dm == "null"
        for n in _iter(r):
            for k in n.attrs:
                if k.startswith("{") and not k.startswith("{http://www.w3.org/XML/1998/"):
                    self.refuse(n, f"the attribute {k}", "attributes of other namespaces "
                                "are not read (e.g. a conformance test's conf:* before its "
                                "XSLT to a data model)")
        # data first: expressions anywhere may read any <data> (early binding)
        self.collect_data(r)
        top = SState(r, "scxml", r.attrs.get("name", ""))
        self.read_children(top, r)
        if not top.children:
            self.bad(r, "the document has no state")
        self.resolve_initial(top, r.attrs.get("initial"), r)
        for ref_state, ref, node in self.initial_refs:
            self.resolve_initial(ref_state, ref, node)
        for s, block in self.pending_blocks:
            (s.entry if block.tag == "onentry" else s.exit).extend(self.read_actions(block))
        for h, hnode in self.histories:
            self.check_history(h, hnode)
        for s, tnode in self.pending:
            self.read_transition(s, tnode)
        self.check(top)
        if self.problems:
            raise ScxmlError(self.problems)
        return self.emit(top)

    def collect_data(self, node: Node) -> None:
        for c in node.children:
            if c.tag == "datamodel":
                for d in c.children:
                    if d.tag != "data":
                        self.unknown(d, "<datamodel>")
                        continue
                    self.read_data(d)
            elif c.tag in ("state", "parallel", "final"):
                self.collect_data(c)

    def read_data(self, d: Node) -> None:
        did = d.attrs.get("id")
        if not did:
            self.bad(d, "<data> needs an id")
            return
        if self.null_dm:
            self.refuse(d, "<data>", 'the null data model has no variables (datamodel="null")')
            return
        if "src" in d.attrs:
            self.refuse(d, "<data src>", "data is never read from other files")
            return
        if did in self.data:
            self.bad(d, f"<data id={did!r}> is declared twice")
            return
        if not _NAME.match(did):
            self.refuse(d, f"<data id={did!r}>", "the id must be an identifier (it becomes "
                        "an hpts variable)")
            return
        name = _mangle(did, self.used_names, "data")
        self.data[did] = name
        text = d.attrs.get("expr")
        if text is None and d.text.strip():
            text = d.text.strip()
        if d.children:
            self.refuse(d.children[0], f"<{d.children[0].tag}> inside <data>",
                        "data is an expression")
            return
        if text is None:
            self.data_init.append((name, "none"))
            return
        try:
            value = convert_expr(text, {}, self.loc(d))
        except ExprError as e:
            why = str(e)
            if "is not a <data>" in why:
                why = "a variable starts from a constant (it may not read another <data>)"
            self.refuse(d, f"<data expr={text!r}>", why)
            return
        self.data_init.append((name, value))

    def unknown(self, node: Node, where: str) -> None:
        tag = node.tag
        if tag.startswith("{"):
            self.refuse(node, f"<{tag}>", "elements of other namespaces are not read")
        else:
            self.refuse(node, f"<{tag}> inside {where}", "it is not an element of this SCXML "
                        "subset")

    def read_children(self, s: SState, node: Node) -> None:
        initial_elem = None
        for c in node.children:
            if c.tag in ("state", "parallel", "final"):
                child = self.read_state(c, s)
                if child is not None:
                    s.children.append(child)
            elif c.tag == "history":
                self.read_history(c, s)
            elif c.tag == "datamodel":
                pass  # read by collect_data
            elif c.tag == "initial" and s.kind != "scxml":
                initial_elem = c
            elif c.tag in ("onentry", "onexit") and s.kind != "scxml":
                self.pending_blocks.append((s, c))  # read once every state is known
            elif c.tag == "transition" and s.kind != "scxml":
                self.pending.append((s, c))
            elif c.tag in _STATE_REFUSED:
                self.refuse(c, f"<{c.tag}>", _STATE_REFUSED[c.tag])
            else:
                self.unknown(c, f"<{node.tag}>")
        if s.kind in ("atomic", "compound") and s.children:
            s.kind = "compound"
        if initial_elem is not None and s.kind == "parallel":
            self.bad(initial_elem, "<parallel> has no <initial> (every child is entered)")
        elif initial_elem is not None:
            if "initial" in node.attrs:
                self.bad(initial_elem, f"<{node.tag} id={s.id!r}> has both an initial "
                         "attribute and an <initial> element")
            trs = [c for c in initial_elem.children if c.tag == "transition"]
            others = [c for c in initial_elem.children if c.tag != "transition"]
            for o in others:
                self.unknown(o, "<initial>")
            if len(trs) != 1:
                self.bad(initial_elem, "<initial> needs exactly one <transition>")
            else:
                tr = trs[0]
                if tr.children:
                    self.refuse(tr, "executable content in <initial>'s <transition>",
                                "hpts enters the initial state without running actions on "
                                "the way (put them in the target's <onentry>)")
                if "target" not in tr.attrs:
                    self.bad(tr, "<initial>'s <transition> needs a target")
                else:
                    self.initial_refs.append((s, tr.attrs["target"], tr))
        elif s.kind == "compound":
            self.initial_refs.append((s, node.attrs.get("initial"), node))

    def read_history(self, node: Node, parent: SState) -> None:
        """<history id type> of a compound or parallel state: a target meaning
        `-> resume shallow|deep Parent`."""
        hid = node.attrs.get("id")
        typ = node.attrs.get("type", "shallow")
        if typ not in ("shallow", "deep"):
            self.bad(node, f'<history type="{typ}">: the type is shallow or deep')
            return
        if not hid:
            self.bad(node, "<history> needs an id (it is only ever a transition's target)")
            return
        if parent.kind == "scxml":
            self.unknown(node, "<scxml>")
            return
        h = SState(node, "history", hid, parent=parent)
        h.history_type = typ
        if hid in self.by_id:
            self.bad(node, f"the id {hid!r} is used twice (first at line "
                     f"{self.by_id[hid].node.line})")
        self.by_id[hid] = h
        self.histories.append((h, node))

    def check_history(self, h: SState, node: Node) -> None:
        """The default of a history (when its state never ran) must be the state's own
        initial configuration: hpts's `-> resume X` enters X's initial states then."""
        trs = [c for c in node.children if c.tag == "transition"]
        for c in node.children:
            if c.tag != "transition":
                self.unknown(c, "<history>")
        if len(trs) > 1:
            self.bad(node, "<history> has at most one <transition>")
            return
        if not trs:
            return
        tr = trs[0]
        if tr.children:
            self.refuse(tr, "executable content in <history>'s <transition>", "hpts resumes "
                        "without running actions on the way")
            return
        ids = tr.attrs.get("target", "").split()
        x = h.parent
        default = x.initial if x.kind != "parallel" else None
        ok = (x.kind == "parallel" and sorted(ids) == sorted(c.id for c in x.children)) or \
            (default is not None and ids == [default.id])
        if not ok:
            self.refuse(tr, f"the default target {tr.attrs.get('target', '')!r} of "
                        f"<history id={h.id!r}>", f"hpts resumes a state never left in its "
                        f"initial configuration (here {default.id if default else 'every child'}"
                        f" of {x.id!r})")

    def read_state(self, node: Node, parent: SState) -> SState | None:
        sid = node.attrs.get("id")
        kind = {"state": "atomic", "parallel": "parallel", "final": "final"}[node.tag]
        s = SState(node, kind, sid or "", parent=parent)
        if sid:
            if sid in self.by_id:
                self.bad(node, f"the id {sid!r} is used twice (first at line "
                         f"{self.by_id[sid].node.line})")
            self.by_id[sid] = s
        s.name = _mangle(sid or "", self.used_names, f"state{len(self.used_names) + 1}")
        if kind == "final":
            for c in node.children:
                if c.tag in ("onentry", "onexit"):
                    self.pending_blocks.append((s, c))
                elif c.tag == "donedata":
                    self.refuse(c, "<donedata>", _STATE_REFUSED["donedata"])
                else:
                    self.unknown(c, "<final>")
            return s
        if "initial" in node.attrs and kind == "parallel":
            self.bad(node, "<parallel> has no initial attribute (every child is entered)")
        self.read_children(s, node)
        if kind == "parallel" and not s.children:
            self.bad(node, f"<parallel id={sid!r}> has no child state")
        return s

    def resolve_initial(self, s: SState, ref: str | None, node: Node) -> None:
        if not s.children or s.kind == "parallel":
            return
        if ref is None:
            s.initial = s.children[0]
            return
        ids = ref.split()
        if len(ids) != 1:
            self.refuse(node, f"initial={ref!r}", "several initial states (only a <parallel> "
                        "enters several states)")
            return
        target = self.by_id.get(ids[0])
        if target is not None and target.kind == "history":
            self.refuse(node, f"initial={ref!r}", "a history is a transition's target in "
                        "hpts, never an initial state")
        elif target is None:
            self.bad(node, f"initial state {ids[0]!r} does not exist")
        elif target.parent is not s:
            self.refuse(node, f"initial={ref!r}", f"{ids[0]!r} is not a child of "
                        f"{s.id or 'the document'} (hpts enters a composite through its own "
                        "initial state)")
        else:
            s.initial = target

    def read_actions(self, block: Node) -> list[SAction]:
        out = []
        for c in block.children:
            a = self.read_action(c)
            if a is not None:
                out.append(a)
        return out

    def read_action(self, c: Node) -> SAction | None:
        if c.tag == "assign":
            loc = c.attrs.get("location")
            if loc is None:
                self.bad(c, "<assign> needs a location")
                return None
            if loc not in self.data:
                if _NAME.match(loc):
                    self.bad(c, f"<assign location={loc!r}>: no <data id={loc!r}>")
                else:
                    self.refuse(c, f"<assign location={loc!r}>", "only whole variables are "
                                "assigned (no property or index paths)")
                return None
            text = c.attrs.get("expr")
            if text is None:
                self.refuse(c, "<assign> with content", "the value must be an expr attribute")
                return None
            value = self.expr(c, text, "<assign>")
            if value is None:
                return None
            return SAction(f"{self.data[loc]} = {value}", self.data[loc])
        if c.tag in ("raise", "send"):
            return self.read_event_action(c)
        if c.tag == "cancel":
            if "sendidexpr" in c.attrs:
                self.refuse(c, "<cancel sendidexpr>", "the id must be a constant (sendid)")
                return None
            sid = c.attrs.get("sendid")
            if not sid:
                self.bad(c, "<cancel> needs a sendid")
                return None
            # a <cancel> of an id no delayed <send> uses cancels nothing (SCXML too)
            return SAction(f"stop {self.send_handle(sid)}")
        if c.tag == "log":
            return None  # no effect on the machine
        if c.tag in _EXECUTABLE_REFUSED:
            self.refuse(c, f"<{c.tag}>", _EXECUTABLE_REFUSED[c.tag])
            return None
        self.unknown(c, "executable content")
        return None

    def read_event_action(self, c: Node) -> SAction | None:
        tag = f"<{c.tag}>"
        for attr, why in (("eventexpr", "event names are fixed in hpts"),
                          ("targetexpr", "events go to the machine itself"),
                          ("typeexpr", "events go to the machine itself"),
                          ("idlocation", "sent events have no ids")):
            if attr in c.attrs:
                self.refuse(c, f"{tag} with {attr}", why)
                return None
        target = c.attrs.get("target")
        if target not in (None, "#_internal"):
            self.refuse(c, f"{tag} target={target!r}", "only events to the machine itself "
                        "(no target, or #_internal) are supported")
            return None
        typ = c.attrs.get("type")
        if typ not in (None, "http://www.w3.org/TR/scxml/#SCXMLEventProcessor", "scxml"):
            self.refuse(c, f"{tag} type={typ!r}", "only the SCXML event processor is "
                        "supported")
            return None
        data = self.event_data(c)
        if data is False:
            return None
        ev = c.attrs.get("event")
        if not ev:
            self.bad(c, f"{tag} needs an event")
            return None
        name = self.event_name(c, ev)
        if name is None:
            return None
        delay = self.delay(c) if c.tag == "send" else 0.0
        if delay is None:
            return None
        if delay > 0:
            # a child machine waits, then emits: the event arrives whatever the
            # sender does meanwhile, as SCXML's delayed <send>; with an id, its
            # handle is kept for <cancel> (stopping it before it emits)
            self.delayed.append((name, delay, data is not None))
            arg = f"data={data}" if data is not None else ""
            start = f"start {self.machine_name}_send{len(self.delayed)}({arg})"
            sid = c.attrs.get("id")
            if sid is not None:
                return SAction(f"{self.send_handle(sid)} = {start}", self.send_handle(sid))
            return SAction(start)
        return SAction(f"emit {name}" + (f"({data})" if data is not None else ""))

    def event_data(self, c: Node):
        """The data of a <send> as an hpts expression: a map of its <param>s and
        namelist (SCXML's _event.data), or its <content expr>; None without data,
        False when refused."""
        keys: list[tuple[str, str]] = []
        content = None
        for name in c.attrs.get("namelist", "").split():
            if name not in self.data:
                self.bad(c, f"namelist: no <data id={name!r}>")
                return False
            keys.append((name, self.data[name]))
        for k in c.children:
            if k.tag == "param":
                pname = k.attrs.get("name")
                if not pname:
                    self.bad(k, "<param> needs a name")
                    return False
                if "location" in k.attrs:
                    loc = k.attrs["location"]
                    if loc not in self.data:
                        self.bad(k, f"<param location={loc!r}>: no <data id={loc!r}>")
                        return False
                    keys.append((pname, self.data[loc]))
                elif "expr" in k.attrs:
                    value = self.expr(k, k.attrs["expr"], "<param expr>")
                    if value is None:
                        return False
                    keys.append((pname, value))
                else:
                    self.bad(k, "<param> needs an expr or a location")
                    return False
            elif k.tag == "content" and "expr" in k.attrs and not k.children:
                content = self.expr(k, k.attrs["expr"], "<content expr>")
                if content is None:
                    return False
            elif k.tag == "content":
                self.refuse(k, "<content> without expr", "event data is an expression")
                return False
            else:
                self.unknown(k, f"<{c.tag}>")
                return False
        if content is not None and keys:
            self.bad(c, f"<{c.tag}> has both <content> and params")
            return False
        if content is not None:
            return content
        if not keys:
            return None
        def key(k: str) -> str:
            return k if _NAME.match(k) and k not in KEYWORDS else format_literal(k)

        return "{" + ", ".join(f"{key(k)}: {v}" for k, v in keys) + "}"

    def send_handle(self, sid: str) -> str:
        """The variable holding the timer machine of the delayed <send id=sid>."""
        if sid not in self.send_ids:
            self.send_ids[sid] = _mangle("send_" + sid, self.used_names, "send")
        return self.send_ids[sid]

    def delay(self, c: Node) -> float | None:
        """The seconds of a <send>'s delay (CSS2 time: 1s, 500ms, 1.5s); 0 without one."""
        if "delay" in c.attrs and "delayexpr" in c.attrs:
            self.bad(c, "<send> has both delay and delayexpr")
            return None
        text = c.attrs.get("delay")
        if "delayexpr" in c.attrs:
            m = re.fullmatch(r"\s*(['\"])(.*)\1\s*", c.attrs["delayexpr"])
            if not m:
                self.refuse(c, f"<send delayexpr={c.attrs['delayexpr']!r}>", "a delay must be "
                            "a constant (a quoted time such as '1s')")
                return None
            text = m.group(2)
        if text is None:
            return 0.0
        m = re.fullmatch(r"\s*(\d+(?:\.\d*)?|\.\d+)\s*(ms|s)\s*", text)
        if not m:
            self.bad(c, f"<send> delay {text!r} is not a time (CSS2: 2s, 500ms, 1.5s)")
            return None
        seconds = float(m.group(1)) * (0.001 if m.group(2) == "ms" else 1.0)
        if seconds > 1e6:
            self.bad(c, f"<send> delay {text!r} is too long")
            return None
        return seconds

    def event_name(self, node: Node, ev: str) -> str | None:
        """An SCXML event name as an hpts one: dotted names stay; a first word
        hpts keeps for itself (`timeout`, `done`) gets an underscore."""
        words = ev.split(".")
        if not all(_NAME.match(w) for w in words):
            self.refuse(node, f"the event {ev!r}", "each part of an event name must be an "
                        "identifier")
            return None
        if words[0] in _EVENT_WORDS:
            new = words[0] + "_"
            if new in {e.split(".")[0] for e in self.all_events}:
                self.refuse(node, f"the event {ev!r}", f"{words[0]!r} is renamed {new!r} in "
                            f"hpts, a name the document already uses")
                return None
            self.renamed_events[words[0]] = new
            words[0] = new
        return ".".join(words)

    def expr(self, node: Node, text: str, what: str) -> str | None:
        try:
            states = {k: v.name for k, v in self.by_id.items() if v.kind != "history"}
            return convert_expr(text, self.data, self.loc(node), states, self.event_context)
        except ExprError as e:
            self.refuse(node, f"{what} {text!r}", str(e))
            return None

    def read_transition(self, s: SState, t: Node) -> None:
        """One <transition> -> an STransition: hpts event patterns (SCXML's prefix
        matching: `e` is `on e.*`), completion guards, the targets text."""
        events: list[str] = []
        done_of: list[SState] = []  # done.state.X descriptors
        ok = True
        for desc in t.attrs.get("event", "").split():
            if desc == "*":
                self.refuse(t, 'event="*"', "hpts has no pattern matching every event")
                ok = False
                continue
            d = desc[:-2] if desc.endswith(".*") else desc.rstrip(".")
            words = d.split(".")
            if words[:2] == ["done", "state"] and len(words) > 2:
                x = self.by_id.get(".".join(words[2:]))
                if x is None or x.kind in ("history", "atomic", "final"):
                    self.bad(t, f"event {desc!r}: no compound or parallel state "
                             f"{'.'.join(words[2:])!r} to complete")
                    ok = False
                else:
                    done_of.append(x)
                continue
            if words[0] in ("done", "error"):
                why = ("hpts reports a runtime error and stops: it raises no error events"
                       if words[0] == "error" else "only done.state.ID (the completion of "
                       "a state) has an hpts equivalent")
                self.refuse(t, f"the event {desc!r}", why)
                ok = False
                continue
            name = self.event_name(t, d)
            if name is None:
                ok = False
            elif name + ".*" not in events:
                events.append(name + ".*")
        if "event" in t.attrs and not t.attrs["event"].split():
            self.bad(t, 'event="" names no event (leave the attribute out for an eventless '
                     "transition)")
            ok = False
        self.event_context = bool(events)
        try:
            cond = None
            if "cond" in t.attrs:
                if done_of and not events:
                    self.event_context = False
                cond = self.expr(t, t.attrs["cond"], "cond")
                ok = ok and cond is not None
            actions = self.read_actions(t)
        finally:
            self.event_context = False
        if len(actions) != len([c for c in t.children if c.tag != "log"]):
            ok = False
        targets: list[SState] = []
        history = None
        for tid in t.attrs.get("target", "").split():
            tgt = self.by_id.get(tid)
            if tgt is None:
                self.bad(t, f"the target {tid!r} does not exist")
                return
            targets.append(tgt)
        hist = [x for x in targets if x.kind == "history"]
        if hist:
            if len(targets) > 1:
                self.refuse(t, f"target={t.attrs['target']!r}", "a history is resumed alone "
                            "in hpts (no history among several targets)")
                return
            history = hist[0]
            x = history.parent
            chain = [s] + s.ancestors()
            if not any(self.region_of(x) is self.region_of(a) for a in chain):
                self.refuse(t, f"the transition from {s.id!r} to the history {history.id!r}",
                            f"hpts resumes {x.id!r} only from its own region or one inside it")
                return
        if t.attrs.get("type") == "internal" and targets and s.kind != "atomic" and \
                all(s in x.ancestors() for x in targets):
            self.refuse(t, 'type="internal" with a target inside the source',
                        "hpts has no transition to a sub-state that does not exit its source")
            return
        if done_of and (not targets or any(not (x is s or s in x.ancestors())
                                           for x in done_of)):
            self.refuse(t, "done.state.ID", "hpts sees completion as a condition, not an "
                        "event: the transition must leave the completed state (be written "
                        "on it or an ancestor, with a target)")
            return
        if not ok:
            return
        tr = STransition(t, events, cond, targets[0] if targets else None, actions)
        tr.targets = targets
        tr.history = history
        tr.done_of = done_of
        s.transitions.append(tr)

    @staticmethod
    def region_of(s: SState) -> SState | None:
        """The hpts region a state lives in: its parent, or itself when its parent is a
        <parallel> (each child of a parallel is a region holding just that child)."""
        if s.parent is not None and s.parent.kind == "parallel":
            return s
        return s.parent

    def same_region(self, a: SState, b: SState) -> bool:
        return self.region_of(a) is self.region_of(b) and a.parent is b.parent

    # ------------------------------------------------------------- checks
    def check(self, top: SState) -> None:
        states = list(self.walk(top))
        # SCXML lets an inner transition win over an outer one it conflicts with, and
        # takes eventless transitions before event ones; hpts weighs them (priority x
        # preference, a tie going to the outer one): every transition of a state
        # involved in such a conflict gets a preference growing with its depth,
        # eventless ones above event ones
        involved: set[int] = set()
        for st in states:
            for anc in st.ancestors():
                if anc.kind == "scxml":
                    continue
                if any(_overlap(t, u) for t in st.transitions for u in anc.transitions):
                    involved.update((id(st), id(anc)))
        for st in states:
            if id(st) in involved:
                d = len(st.ancestors())
                for t in st.transitions:
                    eventless = not t.events
                    t.prefer = round((0.5 if eventless else 0.1) + 0.4 * d / (d + 1), 6)
        # two writes of one variable in one phase of one tick by two parallel regions
        # (nested levels are ordered in hpts, parallel regions have one writer)
        for phase in ("entry", "exit"):
            writers: dict[str, list[SState]] = {}
            for s in states:
                for a in getattr(s, phase):
                    if a.assigns and s not in writers.setdefault(a.assigns, []):
                        writers[a.assigns].append(s)
            for var, ss in writers.items():
                for i, a in enumerate(ss):
                    for b in ss[i + 1:]:
                        nested = a in b.ancestors() or b in a.ancestors()
                        if not nested and self.lca(a, b).kind == "parallel":
                            tag = "onentry" if phase == "entry" else "onexit"
                            self.refuse(b.node, f"<{tag}> assigning {var!r} in both {a.id!r} "
                                        f"and {b.id!r}",
                                        "hpts runs the actions of parallel regions entered (or "
                                        "exited) together in one phase, where a variable has "
                                        "one writer; SCXML runs them in sequence")

    def walk(self, s: SState):
        yield s
        for c in s.children:
            yield from self.walk(c)

    @staticmethod
    def lca(a: SState, b: SState) -> SState:
        anc = set(map(id, [a] + a.ancestors()))
        for s in [b] + b.ancestors():
            if id(s) in anc:
                return s
        raise AssertionError("states of one document share the root")  # pragma: no cover

    # ------------------------------------------------------------- writing
    def emit(self, top: SState) -> str:
        name = self.machine_name
        lines = [f"# converted from {Path(self.filename).name} by `hpts import-scxml`",
                 f"machine {name}"]
        for old, new in self.renamed_events.items():
            lines.append(f"    # event {old!r} is named {new}")
        renamed = [(s.id, s.name) for s in self.walk(top) if s.kind != "scxml" and s.id
                   and s.id != s.name]
        for sid, sname in renamed:
            lines.append(f"    # state {sid!r} is named {sname}")
        for var, value in self.data_init:
            lines.append(f"    var {var} = {value}")
        for sid, var in self.send_ids.items():
            lines.append(f"    var {var} = none  # the timer of <send id={sid!r}>")
        for c in top.children:
            self.emit_state(c, top, 1, lines)
        for k, (event, seconds, with_data) in enumerate(self.delayed, 1):
            lines += ["", f"# <send event={event!r} delay=\"{seconds:g}s\">",
                      f"machine {name}_send{k}" + ("(data)" if with_data else ""),
                      f"    initial state Wait for ..{seconds:g}s",
                      f"        -> Sent on timeout do emit {event}"
                      + ("(data)" if with_data else ""),
                      "    final state Sent"]
        return "\n".join(lines) + "\n"

    def emit_state(self, s: SState, parent: SState, depth: int, lines: list[str]) -> None:
        pad = "    " * depth
        mods = ""
        if parent.kind != "parallel" and parent.initial is s:
            mods += "initial "
        if parent.kind == "parallel":
            mods += "initial "
        if s.kind == "final":
            mods += "final "
        lines.append(f"{pad}{mods}state {s.name}")
        inner = pad + "    "
        for label, acts in (("on enter", s.entry), ("on exit", s.exit)):
            if acts:
                lines.append(f"{inner}{label}:")
                lines.extend(f"{inner}    {a.text}" for a in acts)
        if s.kind == "compound":
            for c in s.children:
                self.emit_state(c, s, depth + 1, lines)
        elif s.kind == "parallel":
            for c in s.children:
                lines.append(f"{inner}region {c.name}")
                self.emit_state(c, s, depth + 2, lines)
        # eventless transitions first: SCXML takes them before any event
        ordered = [t for t in s.transitions if not t.events] + \
                  [t for t in s.transitions if t.events]
        for t in ordered:
            target = self.target_text(s, t)
            clauses: list[tuple[str, str | None]] = []  # (on clause, extra guard)
            for x in t.done_of:
                if x is s and x.kind == "compound":
                    clauses.append(("on done", None))
                else:
                    clauses.append(("", self.done_guard(x)))
            clauses += [(f"on {ev}", None) for ev in t.events]
            if not t.events and not t.done_of:
                clauses.append(("", None))
            for on, guard in clauses:
                text = f"{inner}-> {target}" + (f" {on}" if on else "")
                cond = " and ".join(f"({c})" if guard and t.cond else c
                                    for c in (guard, t.cond) if c)
                if cond:
                    text += f" when {cond}"
                if t.prefer is not None:
                    text += f" prefer {t.prefer:g}"
                if t.actions:
                    text += " do " + "; ".join(a.text for a in t.actions)
                lines.append(text)

    def target_text(self, s: SState, t: STransition) -> str:
        if t.history is not None:
            return f"resume {t.history.history_type} {t.history.parent.name}"
        if not t.targets:
            return "internal"
        names = []
        chain = [s] + s.ancestors()
        for x in t.targets:
            # a child of a parallel is its own region in hpts: re-entering it from
            # inside re-enters the whole parallel state in SCXML
            if x.parent is not None and x.parent.kind == "parallel" and x in chain:
                x = x.parent
            names.append(x.name)
        return ", ".join(names)

    def done_guard(self, x: SState) -> str:
        """`x` has completed (SCXML's done.state.x): a compound is in one of its final
        children, a parallel state has every child completed."""
        if x.kind == "compound":
            finals = [c for c in x.children if c.kind == "final"]
            return " or ".join(f"in({c.name})" for c in finals) or "false"
        if x.kind == "parallel":
            parts = [self.done_guard(c) for c in x.children]
            if "false" in parts:
                return "false"
            return " and ".join(f"({p})" if " or " in p else p for p in parts)
        return "false"


def _overlap(t: STransition, u: STransition) -> bool:
    """Would SCXML fire the inner transition ``t`` where hpts, by default, fires the
    outer ``u``: both eventless (completions count as eventless), or both on events
    one pattern can match for both (one a prefix of the other).  (An inner eventless
    transition against an outer event one: SCXML takes the eventless first, then the
    event fires the outer one; hpts's default, the outer one, ends in the same
    configuration.  An inner event transition against an outer eventless one: SCXML
    takes the outer one first, as hpts's default.)"""
    if not t.events or not u.events:
        return not t.events and not u.events
    for a in t.events:
        for b in u.events:
            pa, pb = a[:-2].split("."), b[:-2].split(".")
            n = min(len(pa), len(pb))
            if pa[:n] == pb[:n]:
                return True
    return False


def _iter(node: Node):
    yield node
    for c in node.children:
        yield from _iter(c)


def _machine_name(raw: str) -> str:
    name = re.sub(r"[^A-Za-z_0-9]", "_", raw) or "Chart"
    if not re.match(r"[A-Za-z_]", name):
        name = "M_" + name
    name = name[0].upper() + name[1:]
    return name + "_" if name in KEYWORDS else name


def convert_text(data: bytes, filename: str) -> str:
    """SCXML bytes -> ``.hpts`` text; raises :class:`ScxmlError`."""
    return Converter(read_xml(data, filename), filename).convert()


def import_scxml(path: str, output: str | None = None) -> str:
    """Read ``path``, convert it, check that the result compiles, write it to
    ``output`` when given; return the text.  Raises :class:`ScxmlError` for a
    document outside the subset and :class:`OSError` for unreadable files."""
    from hpts.compiler import compile_source
    from hpts.diagnostics import CompileError

    p = Path(path)
    with open(p, "rb") as f:
        data = f.read(MAX_BYTES + 1)
    text = convert_text(data, str(path))
    out_name = output or (str(p.with_suffix(".hpts")))
    try:
        compile_source(text, out_name)
    except CompileError as e:
        raise ScxmlError([f"{path}:1: the converted machine does not compile: {d.headline()}"
                          for d in e.errors]) from None
    if output:
        Path(output).parent.mkdir(parents=True, exist_ok=True)
        Path(output).write_text(text, encoding="utf-8")
    return text


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def add_parser(sub) -> None:
    """``hpts import-scxml FILE.scxml [-o FILE.hpts]`` (wired by :mod:`hpts.cli`)."""
    p = sub.add_parser("import-scxml", help="convert an SCXML statechart to a .hpts machine")
    p.add_argument("file", metavar="FILE.scxml")
    p.add_argument("-o", "--output", metavar="FILE.hpts",
                   help="write the machine there (default: standard output)")
    p.set_defaults(func=run)


def run(ns) -> int:
    import sys

    def usage(message: str) -> int:  # a command-line mistake: exit 2 (contract 3)
        print(f"hpts: error: {message}", file=sys.stderr)
        return 2

    if not Path(ns.file).is_file():
        return usage(f"no such file: {ns.file}")
    try:
        text = import_scxml(ns.file, ns.output)
    except ScxmlError as e:
        print(str(e), file=sys.stderr)
        n = len(e.problems)
        print(f"{n} problem{'s' if n != 1 else ''}: {ns.file} was not converted",
              file=sys.stderr)
        return 1
    except OSError as e:
        return usage(f"cannot convert {ns.file}: {e.strerror or e}")
    if ns.output:
        print(f"wrote {ns.output}")
    else:
        sys.stdout.write(text)
    return 0
