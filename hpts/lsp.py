"""``hpts lsp``: a language server for ``.hpts`` files (pygls / lsprotocol, stdio).

What an editor gets:

* **diagnostics** as you type: the compiler's errors and warnings
  (:func:`hpts.compiler.compile_source` on the unsaved text; imports read from
  disk), each with the range of the word it points at; an error inside an
  imported file is shown on the ``import`` line;
* **completion**: keywords, the states of the machine under the cursor (after
  ``->``), events (after ``on``), machines (after ``start``), variables, built-ins
  and the host's primitives with their parameters (a snippet), handle fields
  after ``.``;
* **hover**: a primitive's documentation and parameters, a built-in's arity, a
  state's resources and transitions, a machine's parameters, a variable's
  declaration;
* **go to definition / find references** for states, machines, variables and
  imported files (across the file and the files it imports);
* **signature help** inside the parentheses of a primitive, a built-in or
  ``start Machine(``, the current parameter highlighted;
* **rename** of a state, variable, machine or event (every reference above);
* **document symbols** (machines, their variables, states and regions nested);
* **formatting** (:mod:`hpts.fmt`; nothing when the text has syntax errors).

Host primitives come from the signatures of contract 1 (``--host NAME`` for an
entry point of the ``hpts.hosts`` group, or ``--host FILE.json``); without a host
any unknown call is taken for a primitive, as ``hpts check`` does.

The analysis (:class:`Analysis`) is plain Python over the model and the text;
:func:`build_server` wires it to pygls.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import cast

from hpts.diagnostics import CompileError, Diagnostic
from hpts.errors import HptsError
from hpts.model import (
    Call,
    Emit,
    InState,
    Loc,
    Machine,
    Name,
    Region,
    Start,
    State,
    Transition,
    Var,
)

KEYWORDS = [
    "import", "machine", "resources", "priority", "input", "output", "var", "initial",
    "final", "adaptation", "uninterruptible", "state", "uses", "for", "every", "on",
    "enter", "exit", "during", "region", "timeout", "when", "after", "prefer", "do",
    "emit", "to", "start", "stop", "suspend", "resume", "if", "else", "or", "and", "not",
    "in", "true", "false", "none", "events", "internal", "shallow", "deep", "keep", "done",
]
TASK_FIELDS = ["done", "impossible", "running", "status", "error"]
CHILD_FIELDS = ["done", "state", "priority", "name", "running"]
_WORD = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")


# --------------------------------------------------------------------------
# Host signatures (contract 1)
# --------------------------------------------------------------------------


class HostError(HptsError):
    """A ``--host`` that cannot be loaded (clean message, exit 2)."""


def load_host(spec: str | None) -> dict | None:
    """The host's signature dict: ``None`` for no host, else what ``hpts check --host``
    reads (:func:`hpts.signatures.load_host`: a JSON file or an ``hpts.hosts`` entry
    point)."""
    if not spec:
        return None
    from hpts.signatures import SignatureError
    from hpts.signatures import load_host as load

    try:
        return load(spec)
    except SignatureError as e:
        raise HostError(str(e)) from None


def _signature(p: dict) -> str:
    parts = []
    for a in p.get("params", []):
        text = f"{a.get('name')}: {a.get('kind', 'any')}"
        if "default" in a:
            text += f" = {json.dumps(a['default'])}"
        parts.append(text)
    return f"{p.get('name')}({', '.join(parts)})"


def primitive_doc(p: dict) -> str:
    lines = [f"```hpts\n{_signature(p)}\n```", p.get("doc", "")]
    params = p.get("params", [])
    if params:
        lines.append("")
        for a in params:
            opt = f" (default {json.dumps(a['default'])})" if "default" in a else ""
            lines.append(f"- `{a.get('name')}` *{a.get('kind', 'any')}*{opt}: {a.get('doc', '')}")
    if p.get("handle"):
        lines.append(f"\nReturns a task handle: `{'`, `'.join(p['handle'])}`")
    return "\n".join(lines).strip()


# --------------------------------------------------------------------------
# Analysis of one document
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Span:
    """A name's place: file, 0-based line, 0-based start and end columns."""

    file: str
    line: int
    start: int
    end: int

    def contains(self, file: str, line: int, col: int) -> bool:
        return file == self.file and line == self.line and self.start <= col <= self.end


@dataclass
class Occurrence:
    kind: str  # "state" | "var" | "machine" | "import" | "event" | "call"
    name: str
    scope: str  # the machine for states and variables, "" otherwise
    span: Span
    definition: bool = False
    target: object = None  # the model object (State, Var, Machine, Call) or a path


@dataclass
class Analysis:
    file: str
    text: str
    diagnostics: list[Diagnostic] = field(default_factory=list)
    machines: dict[str, Machine] = field(default_factory=dict)  # every machine of the program
    own: list[Machine] = field(default_factory=list)  # machines of this file, in order
    occurrences: list[Occurrence] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    events: set[str] = field(default_factory=set)
    ok: bool = True  # the text parsed (its index is usable)


def _lines(analysis: Analysis, file: str) -> list[str]:
    return (analysis.sources.get(file) or "").splitlines()


def _word_span(lines: list[str], file: str, line: int, col: int, name: str) -> Span:
    """The span of ``name`` on ``line`` (1-based), searched from ``col`` (1-based)."""
    text = lines[line - 1] if 0 < line <= len(lines) else ""
    end = r"\b" if name[-1:].isalnum() or name[-1:] == "_" else ""
    for m in re.finditer(rf"(?<![\w.]){re.escape(name)}{end}", text):
        if m.start() >= col - 1:
            return Span(file, line - 1, m.start(), m.end())
    return Span(file, line - 1, max(0, col - 1), max(0, col - 1) + len(name))


def _walk(obj, out: list) -> None:
    """Every model node under ``obj`` (dataclasses, lists, dicts), depth first."""
    stack = [obj]
    while stack:
        o = stack.pop()
        if isinstance(o, list | tuple):
            stack.extend(reversed(o))
        elif isinstance(o, dict):
            stack.extend(reversed(list(o.values())))
        elif is_dataclass(o) and not isinstance(o, type):
            out.append(o)
            stack.extend(reversed([getattr(o, f.name) for f in fields(o) if f.name != "loc"]))


def all_states(region: Region | None) -> list[State]:
    out: list[State] = []
    todo = [region] if region else []
    while todo:
        r = todo.pop(0)
        for s in r.states.values():
            out.append(s)
            todo.extend(s.regions)
    return out


def _index_machine(a: Analysis, m: Machine, imports: set[str]) -> None:
    file = m.loc.file
    lines = _lines(a, file)
    occ = a.occurrences
    occ.append(Occurrence("machine", m.name, "", _word_span(lines, file, m.loc.line, m.loc.col,
                                                              m.name), True, m))
    a.events.update(getattr(m, "events", []) or [])
    variables: dict[str, Var] = {}
    for v in m.params + m.inputs + m.outputs + m.vars:
        variables.setdefault(v.name, v)
        occ.append(Occurrence("var", v.name, m.name,
                              _word_span(lines, file, v.loc.line, v.loc.col, v.name), True, v))
    states = {s.name: s for s in all_states(m.body)}
    for s in states.values():
        occ.append(Occurrence("state", s.name, m.name,
                              _word_span(lines, file, s.loc.line, s.loc.col, s.name), True, s))
    nodes: list = []
    _walk(m, nodes)
    for n in nodes:
        if isinstance(n, Name) and n.name in variables:
            occ.append(Occurrence("var", n.name, m.name,
                                  _word_span(lines, file, n.loc.line, n.loc.col, n.name)))
        elif isinstance(n, Transition):
            tl = n.__dict__.get("_target_loc", n.loc)
            col = tl.col
            for target in (n.targets or [n.target]) + ([n.history_of] if n.history_of else []):
                if target in states:
                    sp = _word_span(lines, file, tl.line, col, target)
                    occ.append(Occurrence("state", target, m.name, sp))
                    col = sp.end + 1
            if n.event:
                a.events.add(n.event)
                occ.append(Occurrence("event", n.event, "",
                                      _word_span(lines, file, tl.line, tl.col, n.event)))
        elif isinstance(n, Start):
            if n.var and n.var in variables:
                occ.append(Occurrence("var", n.var, m.name,
                                      _word_span(lines, file, n.loc.line, n.loc.col, n.var)))
            sp = _word_span(lines, file, n.loc.line, n.loc.col, n.machine)
            occ.append(Occurrence("machine", n.machine, "", sp))
        elif isinstance(n, Emit):
            a.events.add(n.event)
            occ.append(Occurrence("event", n.event, "",
                                  _word_span(lines, file, n.loc.line, n.loc.col, n.event)))
        elif isinstance(n, InState) and n.state in states:
            occ.append(Occurrence("state", n.state, m.name,
                                  _word_span(lines, file, n.loc.line, n.loc.col, n.state)))
        elif isinstance(n, Call):
            occ.append(Occurrence("call", n.func, "",
                                  _word_span(lines, file, n.loc.line, n.loc.col, n.func),
                                  target=n))


def analyse(text: str, file: str, primitives: set[str] | None = None,
            host: dict | None = None) -> Analysis:
    """Compile ``text`` (as the file ``file``) and index every name in it and in the
    files it imports."""
    from hpts.compiler import _build, _Loader

    a = Analysis(file=file, text=text)
    # one reading of the file and its imports serves the checks and the index
    loader = _Loader()
    try:
        loader.load_root(Path(file), text=text, display=file)
        program = _build(loader, primitives, host)
        a.diagnostics = list(program.warnings)
    except CompileError as e:
        a.diagnostics = list(e.diagnostics)
    except RecursionError:
        a.diagnostics = [Diagnostic(Loc(file, 1, 1), "input nested too deeply to compile")]
    a.sources = dict(loader.sources)
    a.sources[file] = text
    a.ok = not any(d.is_error for pf in loader.parsed if pf.filename == file
                   for d in pf.diagnostics)
    import_paths: set[str] = set()
    for pf in loader.parsed:
        for m in pf.machines:
            a.machines.setdefault(m.name, m)
            if pf.filename == file:
                a.own.append(m)
    for pf in loader.parsed:
        for m in pf.machines:
            if a.machines.get(m.name) is m:
                _index_machine(a, m, import_paths)
    own = next((pf for pf in loader.parsed if pf.filename == file), None)
    lines = text.splitlines()
    for rel, loc in (own.imports if own is not None else []):
        target = (Path(file).parent / rel).resolve()
        line = lines[loc.line - 1] if 0 < loc.line <= len(lines) else ""
        q = line.find('"' + rel)
        start = q + 1 if q >= 0 else loc.col - 1
        a.occurrences.append(Occurrence("import", rel, "", Span(file, loc.line - 1, start,
                                                                start + len(rel)),
                                        target=str(target)))
    return a


# --------------------------------------------------------------------------
# Queries (positions are 0-based line / column, in ``analysis.file``)
# --------------------------------------------------------------------------


def occurrence_at(a: Analysis, line: int, col: int, file: str | None = None) -> Occurrence | None:
    file = file or a.file
    best = None
    for o in a.occurrences:
        if o.span.contains(file, line, col):
            if best is None or (o.definition and not best.definition):
                best = o
    return best


def definition_of(a: Analysis, o: Occurrence) -> Occurrence | None:
    if o.definition:
        return o
    for d in a.occurrences:
        if d.definition and d.kind == o.kind and d.name == o.name and d.scope == o.scope:
            return d
    return None


def references_of(a: Analysis, o: Occurrence, include_declaration: bool = True) -> list[Span]:
    if o.kind == "import":
        return [x.span for x in a.occurrences if x.kind == "import" and x.target == o.target]
    out = [x.span for x in a.occurrences
           if x.kind == o.kind and x.name == o.name and x.scope == o.scope
           and (include_declaration or not x.definition)]
    return sorted(set(out), key=lambda s: (s.file, s.line, s.start))


def machine_at(a: Analysis, line: int) -> Machine | None:
    """The machine of this file whose text holds the 0-based ``line``."""
    found = None
    for m in a.own:
        if m.loc.line - 1 <= line:
            found = m
    return found


def _format_transition(t: Transition) -> str:
    from hpts.pretty import format_actions, format_duration, format_expr

    if t.internal:
        target = "internal"
    elif t.history or t.history_of or t.target == "resume":
        target = " ".join(w for w in ("resume", t.history, t.history_of,
                                      "keep" if t.keep_time else None) if w)
    else:
        target = ", ".join(t.targets or [t.target])
    text = f"-> {target}"
    if t.event:
        text += f" on {t.event}"
    if t.timeout:
        text += " on timeout"
    if t.done is not None:
        text += " on done" + (f"({t.done})" if t.done else "")
    if t.guard is not None:
        text += f" when {format_expr(t.guard)}"
    if t.after is not None:
        text += f" after {format_duration(t.after)}"
    if t.preference is not None:
        text += f" prefer {format_expr(t.preference)}"
    if t.actions:
        text += f" do {format_actions(t.actions)}"
    return text


def hover_text(a: Analysis, o: Occurrence, host: dict | None) -> str | None:
    from hpts.compiler import BUILTINS
    from hpts.pretty import format_duration, format_expr

    d = definition_of(a, o)
    if o.kind == "call":
        prim = _primitives(host).get(o.name)
        if prim is not None:
            return primitive_doc(prim)
        if o.name in BUILTINS:
            lo, hi, res = BUILTINS[o.name]
            n = str(lo) if lo == hi else f"{lo}..{hi if hi is not None else ''}"
            return f"built-in `{o.name}`: {n} argument(s)" + (f" -> {res}" if res else "")
        if o.name in ("free", "wanted"):
            return (f"`{o.name}(resource)`: " + ("I can take the resource now" if o.name == "free"
                    else "a stronger machine wants the resource I hold"))
        return f"host primitive `{o.name}`" + ("" if host else " (no host given: not checked)")
    if d is None:
        return None
    t = d.target
    if isinstance(t, State):
        mods = [w for w, on in (("initial", t.initial), ("final", t.final),
                                ("adaptation", t.adaptation),
                                ("uninterruptible", t.uninterruptible)) if on]
        head = " ".join(mods + ["state", t.name])
        lines = [f"```hpts\n{head}\n```"]
        if t.uses:
            lines.append(f"uses **{', '.join(t.uses)}**")
        if t.min_duration is not None or t.max_duration is not None:
            lo, hi = format_duration(t.min_duration), format_duration(t.max_duration)
            lines.append(f"for {lo}..{hi}")
        if t.regions and not (len(t.regions) == 1 and t.regions[0].name == t.name):
            lines.append("regions: " + ", ".join(r.name for r in t.regions))
        if t.transitions:
            lines.append("transitions:\n" + "\n".join(f"- `{_format_transition(x)}`"
                                                       for x in t.transitions))
        else:
            lines.append("no transitions")
        return "\n\n".join(lines)
    if isinstance(t, Machine):
        params = ", ".join(v.name + (f": {v.type}" if v.type else "")
                           + (f" = {format_expr(v.default)}" if v.default is not None else "")
                           for v in t.params)
        lines = [f"```hpts\nmachine {t.name}({params})\n```", f"defined in {t.loc.file}"]
        if t.resources:
            lines.append(f"resources **{', '.join(t.resources)}**")
        for label, vs in (("inputs", t.inputs), ("outputs", t.outputs)):
            if vs:
                lines.append(f"{label}: " + ", ".join(v.name for v in vs))
        return "\n\n".join(lines)
    if isinstance(t, Var):
        m = a.machines.get(d.scope)
        kind = "var"
        if m is not None:
            kind = ("parameter" if t in m.params else "input" if t in m.inputs
                    else "output" if t in m.outputs else "var")
        text = f"{kind} {t.name}" + (f": {t.type}" if t.type else "")
        if t.default is not None:
            text += f" = {format_expr(t.default)}"
        return f"```hpts\n{text}\n```\n\nof machine {d.scope}"
    if o.kind == "import":
        return f"imports `{o.target}`"
    return None


def _primitives(host: dict | None) -> dict[str, dict]:
    return {p["name"]: p for p in (host or {}).get("primitives", []) if "name" in p}


def completions(a: Analysis, line: int, col: int, host: dict | None) -> list[dict]:
    """Completion items as dicts (label, kind, detail, insert_text, snippet)."""
    from hpts.compiler import BUILTINS

    text_line = a.text.splitlines()[line] if line < len(a.text.splitlines()) else ""
    before = text_line[:col]
    m = machine_at(a, line)
    m = a.machines.get(m.name) if m is not None else None
    items: list[dict] = []

    def add(label, kind, detail="", insert=None, snippet=False, doc=None):
        items.append({"label": label, "kind": kind, "detail": detail,
                      "insert_text": insert, "snippet": snippet, "doc": doc})

    states = [s.name for s in all_states(m.body)] if m is not None else []
    variables = [v for v in (m.params + m.inputs + m.outputs + m.vars)] if m else []
    if re.search(r"->\s*[A-Za-z_0-9]*$", before):
        for s in states:
            add(s, "state", f"state of {m.name}")
        add("resume", "keyword", "back to the configuration left")
        return items
    if re.search(r"\bstart\s+[A-Za-z_0-9]*$", before):
        for name, mm in sorted(a.machines.items()):
            add(name, "machine", f"machine {name}({', '.join(v.name for v in mm.params)})")
        return items
    if re.search(r"(^|[^.\w])on\s+[A-Za-z_0-9]*$", before) or re.search(r"\bemit\s+\w*$", before):
        for e in sorted(a.events | {e.get("name") for e in (host or {}).get("events", [])
                                    if e.get("name")}):
            add(e, "event", "event")
        if "emit" not in before.split()[-1:] and re.search(r"\bon\s+\w*$", before):
            for w in ("enter", "exit", "timeout", "done"):
                add(w, "keyword")
        return items
    if re.search(r"\.\s*[A-Za-z_0-9]*$", before):
        for f in TASK_FIELDS + [x for x in CHILD_FIELDS if x not in TASK_FIELDS]:
            add(f, "field", "handle field")
        for mm in a.machines.values():
            for v in mm.inputs + mm.outputs:
                add(v.name, "field", f"{'input' if v in mm.inputs else 'output'} of {mm.name}")
        return items
    for k in KEYWORDS:
        add(k, "keyword")
    for s in states:
        add(s, "state", f"state of {m.name}")
    for v in variables:
        add(v.name, "variable", f"{v.type or 'any'} ({m.name})")
    if m is not None:
        for r in m.resources:
            add(r, "resource", "resource")
    for name in sorted(a.machines):
        add(name, "machine", "machine")
    for name, (lo, hi, _res) in sorted(BUILTINS.items()):
        add(name, "function", f"built-in, {lo}..{hi if hi is not None else 'n'} arguments",
            insert=f"{name}($1)", snippet=True)
    for name in ("free", "wanted"):
        add(name, "function", "resource predicate", insert=f"{name}(${{1:resource}})",
            snippet=True)
    for name, p in sorted(_primitives(host).items()):
        required = [x for x in p.get("params", []) if "default" not in x]
        args = ", ".join(f"${{{i + 1}:{x.get('name')}}}" for i, x in enumerate(required))
        add(name, "primitive", _signature(p), insert=f"{name}({args})", snippet=True,
            doc=primitive_doc(p))
    return items


def signature_at(a: Analysis, line: int, col: int, host: dict | None) -> dict | None:
    """The call around the cursor: {"label", "doc", "params": [label...], "active"} for a
    host primitive, a built-in or ``start Machine(``; None elsewhere."""
    from hpts.compiler import BUILTINS

    lines = a.text.splitlines()
    before = lines[line][:col] if line < len(lines) else ""
    # forward scan: open brackets (position, commas so far), strings skipped
    stack: list[list] = []
    quote = False
    for k, ch in enumerate(before):
        if quote:
            quote = not (ch == '"' and before[k - 1] != "\\")
        elif ch == '"':
            quote = True
        elif ch in "([":
            stack.append([k, ch, 0])
        elif ch in ")]":
            if stack:
                stack.pop()
        elif ch == "," and stack:
            stack[-1][2] += 1
    if quote or not stack or stack[-1][1] != "(":
        return None
    i, _, commas = stack[-1]
    m = re.search(r"(start\s+)?([A-Za-z_][A-Za-z_0-9]*)\s*$", before[:i])
    if not m:
        return None
    name = m.group(2)
    if m.group(1):
        mm = a.machines.get(name)
        if mm is None:
            return None
        params = [v.name + (f": {v.type}" if v.type else "") for v in mm.params]
        return {"label": f"start {name}({', '.join(params)})", "doc": f"machine {name}",
                "params": params, "active": commas}
    prim = _primitives(host).get(name)
    if prim is not None:
        params = [f"{x.get('name')}: {x.get('kind', 'any')}"
                  + (f" = {json.dumps(x['default'])}" if "default" in x else "")
                  for x in prim.get("params", [])]
        return {"label": _signature(prim), "doc": prim.get("doc", ""), "params": params,
                "active": commas}
    if name in BUILTINS:
        lo, hi, _ = BUILTINS[name]
        params = [f"x{k + 1}" for k in range(hi if hi is not None else max(lo, 1))]
        return {"label": f"{name}({', '.join(params)})", "doc": "built-in", "params": params,
                "active": commas}
    return None


def symbols(a: Analysis) -> list[dict]:
    """The outline: machines -> variables, states (-> regions -> states)."""
    lines = a.text.splitlines()

    def block_end(line0: int) -> int:
        if line0 >= len(lines):
            return line0
        ind = len(lines[line0]) - len(lines[line0].lstrip())
        end = line0
        for k in range(line0 + 1, len(lines)):
            s = lines[k]
            if not s.strip() or s.lstrip().startswith("#"):
                continue
            if len(s) - len(s.lstrip()) <= ind:
                break
            end = k
        return end

    def sym(name, kind, loc, children=()):
        sp = _word_span(lines, a.file, loc.line, loc.col, name)
        end = block_end(loc.line - 1)
        return {"name": name, "kind": kind, "selection": sp,
                "range": (loc.line - 1, end, len(lines[end]) if end < len(lines) else 0),
                "children": list(children)}

    def state_sym(s: State) -> dict:
        kids = []
        if len(s.regions) == 1 and s.regions[0].name == s.name:
            kids = [state_sym(x) for x in s.regions[0].states.values()]
        else:
            for r in s.regions:
                kids.append(sym(r.name, "region", r.loc,
                                [state_sym(x) for x in r.states.values()]))
        return sym(s.name, "state", s.loc, kids)

    out = []
    for m in a.own:
        kids = [sym(v.name, "variable", v.loc) for v in m.inputs + m.outputs + m.vars]
        kids += [state_sym(s) for s in (m.body.states.values() if m.body else [])]
        out.append(sym(m.name, "machine", m.loc, kids))
    return out


def diagnostic_spans(a: Analysis) -> list[tuple[Span, Diagnostic, str]]:
    """(span, diagnostic, message) for this file; a diagnostic of an imported file
    is placed on the import line that brings it in."""
    lines = a.text.splitlines()
    out = []
    imports = [o for o in a.occurrences if o.kind == "import"]
    for d in a.diagnostics:
        if d.loc.file == a.file:
            text = lines[d.loc.line - 1] if 0 < d.loc.line <= len(lines) else ""
            c = max(0, d.loc.col - 1)
            mm = _WORD.match(text, c)
            end = mm.end() if mm else min(len(text), c + 1)
            if end <= c:
                end = c + 1
            out.append((Span(a.file, max(0, d.loc.line - 1), c, end), d, d.message))
        else:
            where = imports[0].span if imports else Span(a.file, 0, 0, 1)
            for o in imports:
                if Path(cast(str, o.target)) == Path(d.loc.file).resolve():
                    where = o.span
            out.append((where, d, f"in {d.loc}: {d.message}"))
    return out


# --------------------------------------------------------------------------
# The server (pygls)
# --------------------------------------------------------------------------


def build_server(host: dict | None = None):
    from lsprotocol import types as T
    from pygls.lsp.server import LanguageServer
    from pygls.uris import from_fs_path, to_fs_path

    from hpts.fmt import FormatError, format_source

    server = LanguageServer("hpts", "1.0")
    cache: dict[str, Analysis] = {}
    primitives = {p["name"] for p in host.get("primitives", [])} if host else None

    def path_of(uri: str) -> str:
        return to_fs_path(uri) or uri

    def rng(sp: Span) -> T.Range:
        return T.Range(T.Position(sp.line, sp.start), T.Position(sp.line, sp.end))

    def loc(sp: Span) -> T.Location:
        return T.Location(from_fs_path(sp.file) or sp.file, rng(sp))

    def refresh(uri: str) -> None:
        doc = server.workspace.get_text_document(uri)
        a = analyse(doc.source, path_of(uri), primitives, host)
        if a.ok or uri not in cache:
            cache[uri] = a
        else:  # keep the last index that parsed, with the new diagnostics
            cache[uri].diagnostics = a.diagnostics
            cache[uri].text = a.text
        diags = []
        for sp, d, msg in diagnostic_spans(a):
            sev = T.DiagnosticSeverity.Error if d.is_error else T.DiagnosticSeverity.Warning
            diags.append(T.Diagnostic(range=rng(sp), message=msg, severity=sev, source="hpts"))
        server.text_document_publish_diagnostics(
            T.PublishDiagnosticsParams(uri=uri, diagnostics=diags, version=doc.version))

    def get(uri: str) -> Analysis:
        if uri not in cache:
            refresh(uri)
        return cache[uri]

    @server.feature(T.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls, params: T.DidOpenTextDocumentParams) -> None:
        refresh(params.text_document.uri)

    @server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(ls, params: T.DidChangeTextDocumentParams) -> None:
        refresh(params.text_document.uri)

    @server.feature(T.TEXT_DOCUMENT_DID_SAVE)
    def did_save(ls, params: T.DidSaveTextDocumentParams) -> None:
        refresh(params.text_document.uri)

    @server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls, params: T.DidCloseTextDocumentParams) -> None:
        cache.pop(params.text_document.uri, None)
        server.text_document_publish_diagnostics(
            T.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[]))

    kinds = {"keyword": T.CompletionItemKind.Keyword, "state": T.CompletionItemKind.Class,
             "machine": T.CompletionItemKind.Module, "variable": T.CompletionItemKind.Variable,
             "function": T.CompletionItemKind.Function, "primitive": T.CompletionItemKind.Method,
             "event": T.CompletionItemKind.Event, "field": T.CompletionItemKind.Field,
             "resource": T.CompletionItemKind.Constant}

    @server.feature(T.TEXT_DOCUMENT_COMPLETION,
                    T.CompletionOptions(trigger_characters=[".", ">", " "]))
    def completion(ls, params: T.CompletionParams) -> T.CompletionList:
        a = get(params.text_document.uri)
        doc = server.workspace.get_text_document(params.text_document.uri)
        view = Analysis(**{**a.__dict__, "text": doc.source})
        out = []
        for it in completions(view, params.position.line, params.position.character, host):
            ci = T.CompletionItem(label=it["label"], kind=kinds.get(it["kind"]),
                                  detail=it["detail"] or None)
            if it["insert_text"]:
                ci.insert_text = it["insert_text"]
                ci.insert_text_format = (T.InsertTextFormat.Snippet if it["snippet"]
                                         else T.InsertTextFormat.PlainText)
            if it["doc"]:
                ci.documentation = T.MarkupContent(kind=T.MarkupKind.Markdown, value=it["doc"])
            out.append(ci)
        return T.CompletionList(is_incomplete=False, items=out)

    @server.feature(T.TEXT_DOCUMENT_HOVER)
    def hover(ls, params: T.HoverParams) -> T.Hover | None:
        a = get(params.text_document.uri)
        o = occurrence_at(a, params.position.line, params.position.character)
        if o is None:
            return None
        text = hover_text(a, o, host)
        if not text:
            return None
        return T.Hover(contents=T.MarkupContent(kind=T.MarkupKind.Markdown, value=text),
                       range=rng(o.span))

    @server.feature(T.TEXT_DOCUMENT_DEFINITION)
    def definition(ls, params: T.DefinitionParams) -> list[T.Location] | None:
        a = get(params.text_document.uri)
        o = occurrence_at(a, params.position.line, params.position.character)
        if o is None:
            return None
        if o.kind == "import":
            path = cast(str, o.target)  # an import's target: the resolved file path
            uri = from_fs_path(path) or path
            return [T.Location(uri, T.Range(T.Position(0, 0), T.Position(0, 0)))]
        d = definition_of(a, o)
        return [loc(d.span)] if d is not None else None

    @server.feature(T.TEXT_DOCUMENT_REFERENCES)
    def references(ls, params: T.ReferenceParams) -> list[T.Location] | None:
        a = get(params.text_document.uri)
        o = occurrence_at(a, params.position.line, params.position.character)
        if o is None:
            return None
        inc = params.context.include_declaration if params.context else True
        return [loc(sp) for sp in references_of(a, o, inc)]

    @server.feature(T.TEXT_DOCUMENT_SIGNATURE_HELP,
                    T.SignatureHelpOptions(trigger_characters=["(", ","]))
    def signature_help(ls, params: T.SignatureHelpParams) -> T.SignatureHelp | None:
        a = get(params.text_document.uri)
        doc = server.workspace.get_text_document(params.text_document.uri)
        view = Analysis(**{**a.__dict__, "text": doc.source})
        sig = signature_at(view, params.position.line, params.position.character, host)
        if sig is None:
            return None
        info = T.SignatureInformation(
            label=sig["label"], documentation=sig["doc"] or None,
            parameters=[T.ParameterInformation(label=p) for p in sig["params"]])
        active = min(sig["active"], max(0, len(sig["params"]) - 1))
        return T.SignatureHelp(signatures=[info], active_signature=0, active_parameter=active)

    @server.feature(T.TEXT_DOCUMENT_RENAME)
    def rename(ls, params: T.RenameParams) -> T.WorkspaceEdit | None:
        a = get(params.text_document.uri)
        o = occurrence_at(a, params.position.line, params.position.character)
        if o is None or o.kind not in ("state", "var", "machine", "event"):
            return None
        if not _WORD.fullmatch(params.new_name) or params.new_name in KEYWORDS:
            raise ValueError(f"{params.new_name!r} is not a name")
        changes: dict[str, list[T.TextEdit]] = {}
        for sp in references_of(a, o):
            u = from_fs_path(sp.file) or sp.file
            changes.setdefault(u, []).append(T.TextEdit(range=rng(sp),
                                                        new_text=params.new_name))
        return T.WorkspaceEdit(changes=changes)

    skinds = {"machine": T.SymbolKind.Class, "variable": T.SymbolKind.Variable,
              "state": T.SymbolKind.Enum, "region": T.SymbolKind.Namespace}

    @server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def document_symbol(ls, params: T.DocumentSymbolParams) -> list[T.DocumentSymbol]:
        a = get(params.text_document.uri)

        def conv(s: dict) -> T.DocumentSymbol:
            l0, l1, c1 = s["range"]
            sel = rng(s["selection"])
            full = T.Range(T.Position(l0, 0), T.Position(l1, c1))
            if not (full.start.line <= sel.start.line and sel.end.line <= full.end.line):
                full = sel
            return T.DocumentSymbol(name=s["name"], kind=skinds[s["kind"]], range=full,
                                    selection_range=sel,
                                    children=[conv(c) for c in s["children"]])

        return [conv(s) for s in symbols(a)]

    @server.feature(T.TEXT_DOCUMENT_FORMATTING)
    def formatting(ls, params: T.DocumentFormattingParams) -> list[T.TextEdit] | None:
        doc = server.workspace.get_text_document(params.text_document.uri)
        try:
            new, errors = format_source(doc.source, path_of(params.text_document.uri))
        except FormatError:
            return None
        if new is None or new == doc.source:
            return []
        lines = doc.source.splitlines()
        end = T.Position(len(lines), 0)
        return [T.TextEdit(range=T.Range(T.Position(0, 0), end), new_text=new)]

    return server


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def add_parser(sub) -> None:
    """``hpts lsp [--host NAME|FILE.json]`` (wired by :mod:`hpts.cli`)."""
    p = sub.add_parser("lsp", help="run the language server on stdin/stdout")
    p.add_argument("--host", metavar="NAME|FILE.json",
                   help="primitive signatures: a registered host or a JSON file")
    p.set_defaults(func=run)


def run(ns) -> int:
    import sys

    try:
        host = load_host(ns.host)
    except HostError as e:
        print(f"hpts: error: {e}", file=sys.stderr)
        return 2
    build_server(host).start_io()
    return 0
