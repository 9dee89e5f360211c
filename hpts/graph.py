"""Graphs of compiled machines: Graphviz DOT and Mermaid ``stateDiagram-v2``.

``hpts graph FILE [--machine M] --format dot|mermaid`` prints one of these.
What is drawn, in both formats:

* a machine is a box (a cluster) titled with its signature, its **priority**
  expression and its **resources**;
* a state shows its name, ``uses``, duration bounds ``for 2s..10s``,
  ``every`` period and its entry / during / exit actions; the **initial**
  state is entered from a black dot, a **final** state has a double border
  (DOT) or an arrow to ``[*]`` (Mermaid), an **adaptation** state is dashed,
  an **uninterruptible** state is bold;
* a composite state is a nested cluster holding one cluster per **region**
  (regions run in parallel; Mermaid separates them with ``--``);
* a transition is labelled ``on EVENT when GUARD after 2s timeout prefer P /
  ACTIONS`` (only the parts it has), guards and actions pretty-printed from
  the AST (:mod:`hpts.pretty`); ``-> resume`` goes to a history node ``H``.
"""

from __future__ import annotations

from hpts.model import RESUME, Machine, Program, Region, State, Transition, Var
from hpts.pretty import format_actions, format_duration, format_expr


class GraphError(ValueError):
    """A graph was asked of a machine the program does not define."""


def _machines(program: Program, machine: str | None) -> list[Machine]:
    if machine is None:
        return list(program.machines.values())
    if machine not in program.machines:
        known = ", ".join(program.machines) or "none"
        raise GraphError(f"no machine '{machine}' (machines: {known})")
    return [program.machines[machine]]


def _var(v: Var) -> str:
    text = v.name
    if v.type:
        text += f": {v.type}"
    if v.default is not None:
        text += f" = {format_expr(v.default)}"
    return text


def machine_title(m: Machine) -> list[str]:
    """The lines naming a machine: signature, priority, resources, variables."""
    lines = [
        f"machine {m.name}" + (f"({', '.join(_var(p) for p in m.params)})" if m.params else "")
    ]
    lines.append(f"priority {format_expr(m.priority) if m.priority is not None else '1.0'}")
    if m.resources:
        lines.append("resources " + ", ".join(m.resources))
    for word, group in (("input", m.inputs), ("output", m.outputs), ("var", m.vars)):
        if group:
            lines.append(f"{word} " + ", ".join(_var(v) for v in group))
    return lines


def state_lines(s: State) -> list[str]:
    """The lines describing a state (its name first)."""
    marks = [w for w, on in (("uninterruptible", s.uninterruptible),) if on]
    if s.adaptation:
        marks.append(
            "adaptation" + (f" for {', '.join(s.adaptation_for)}" if s.adaptation_for else "")
        )
    lines = [s.name] + [f"«{m}»" for m in marks]
    timing = []
    if s.uses:
        timing.append("uses " + ", ".join(s.uses))
    if s.min_duration is not None or s.max_duration is not None:
        lo = format_duration(s.min_duration) if s.min_duration is not None else ""
        hi = format_duration(s.max_duration) if s.max_duration is not None else ""
        timing.append(f"for {lo}..{hi}")
    if s.every is not None:
        timing.append(f"every {format_duration(s.every)}")
    if timing:
        lines.append(" ".join(timing))
    for word, actions in (("enter", s.entry), ("during", s.during), ("exit", s.exit)):
        if actions:
            lines.append(f"{word}: {format_actions(actions)}")
    return lines


def transition_label(t: Transition) -> str:
    """``on E when G after 2s timeout prefer P / actions`` -- the parts it has."""
    parts = []
    if t.event is not None:
        parts.append(f"on {t.event}")
    if t.guard is not None:
        parts.append(f"when {format_expr(t.guard)}")
    if t.after is not None:
        parts.append(f"after {format_duration(t.after)}")
    if t.timeout:
        parts.append("timeout")
    if t.preference is not None:
        parts.append(f"prefer {format_expr(t.preference)}")
    if t.actions:
        parts.append("/ " + format_actions(t.actions))
    return " ".join(parts)


# --------------------------------------------------------------------------
# DOT
# --------------------------------------------------------------------------


def _q(text: str) -> str:
    """A DOT quoted string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _label(lines: list[str]) -> str:
    return _q("\n".join(lines))


class _Dot:
    def __init__(self) -> None:
        self.out: list[str] = []

    def line(self, depth: int, text: str) -> None:
        self.out.append("    " * depth + text)

    def machine(self, m: Machine) -> None:
        self.line(1, f"subgraph {_q('cluster_' + m.name)} {{")
        self.line(2, f"label={_label(machine_title(m))}; labeljust=l; style=rounded;")
        if m.body is not None:
            self.region(m.body, m.name, 2)
        self.line(1, "}")

    def region(self, r: Region, path: str, depth: int) -> None:
        if r.initial is not None:
            start = f"{path}/[*]"
            self.line(depth, f'{_q(start)} [shape=point, width=0.12, label=""];')
            self.edge(
                depth,
                start,
                self.node_id(path, r.initial, r),
                "",
                head=self.cluster(path, r.states[r.initial]),
            )
        history = False
        for s in r.states.values():
            self.state(s, path, depth)
        for s in r.states.values():
            for t in s.transitions:
                if t.target == RESUME:
                    history = True
                    self.edge(
                        depth,
                        self.node_id(path, s.name, r),
                        f"{path}/H",
                        transition_label(t),
                        tail=self.cluster(path, s),
                    )
                elif t.target in r.states:
                    self.edge(
                        depth,
                        self.node_id(path, s.name, r),
                        self.node_id(path, t.target, r),
                        transition_label(t),
                        tail=self.cluster(path, s),
                        head=self.cluster(path, r.states[t.target]),
                    )
        if history:
            self.line(depth, f'{_q(path + "/H")} [shape=circle, label="H", width=0.3];')

    def cluster(self, path: str, s: State) -> str | None:
        return f"cluster_{path}/{s.name}" if s.regions else None

    def node_id(self, path: str, name: str, r: Region) -> str:
        s = r.states[name]
        return f"{path}/{name}" + ("/" if s.regions else "")

    def state(self, s: State, path: str, depth: int) -> None:
        styles = ["rounded"]
        attrs = []
        if s.adaptation:
            styles.append("dashed")
        if s.uninterruptible:
            styles.append("bold")
        if s.final:
            attrs.append("peripheries=2")
        if not s.regions:
            attrs = [f"label={_label(state_lines(s))}", f"style={_q(','.join(styles))}", *attrs]
            self.line(depth, f"{_q(path + '/' + s.name)} [{', '.join(attrs)}];")
            return
        sub = f"{path}/{s.name}"
        self.line(depth, f"subgraph {_q('cluster_' + sub)} {{")
        self.line(depth + 1, f"label={_label(state_lines(s))}; style={_q(','.join(styles))};")
        # an invisible anchor: edges into / out of the composite end on its border
        self.line(depth + 1, f'{_q(sub + "/")} [shape=point, style=invis, width=0.01, label=""];')
        implicit = len(s.regions) == 1 and s.regions[0].name == s.name
        for r in s.regions:
            if implicit:
                self.region(r, sub, depth + 1)
                continue
            rpath = f"{sub}/{r.name}"
            self.line(depth + 1, f"subgraph {_q('cluster_' + rpath)} {{")
            self.line(depth + 2, f"label={_q('region ' + r.name)}; style=dotted;")
            self.region(r, rpath, depth + 2)
            self.line(depth + 1, "}")
        self.line(depth, "}")

    def edge(
        self,
        depth: int,
        a: str,
        b: str,
        label: str,
        tail: str | None = None,
        head: str | None = None,
    ) -> None:
        attrs = [f"label={_q(label)}"] if label else []
        if tail:
            attrs.append(f"ltail={_q(tail)}")
        if head:
            attrs.append(f"lhead={_q(head)}")
        suffix = f" [{', '.join(attrs)}]" if attrs else ""
        self.line(depth, f"{_q(a)} -> {_q(b)}{suffix};")


def to_dot(program: Program, machine: str | None = None) -> str:
    """The machines of ``program`` (or only ``machine``) as a Graphviz digraph."""
    d = _Dot()
    d.line(0, "digraph hpts {")
    d.line(1, "compound=true; rankdir=LR;")
    d.line(1, 'node [shape=box, fontname="Helvetica", fontsize=11];')
    d.line(1, 'edge [fontname="Helvetica", fontsize=9];')
    for m in _machines(program, machine):
        d.machine(m)
    d.line(0, "}")
    return "\n".join(d.out) + "\n"


# --------------------------------------------------------------------------
# Mermaid
# --------------------------------------------------------------------------

_MERMAID_ESCAPES = {
    "#": "#35;",
    ";": "#59;",
    '"': "#quot;",
    "<": "#lt;",
    ">": "#gt;",
    "{": "#123;",
    "}": "#125;",
}


def _m(text: str) -> str:
    """Text safe inside a Mermaid label (entity codes for its special characters)."""
    return "".join(_MERMAID_ESCAPES.get(ch, ch) for ch in text)


class _Mermaid:
    def __init__(self) -> None:
        self.out: list[str] = []
        self.classes: dict[str, list[str]] = {"adaptation": [], "uninterruptible": []}

    def line(self, depth: int, text: str) -> None:
        self.out.append("    " * depth + text)

    def machine(self, m: Machine) -> None:
        mid = f"{m.name}"
        self.line(1, f'state "{"<br/>".join(_m(x) for x in machine_title(m))}" as {mid}')
        self.line(1, f"state {mid} {{")
        if m.body is not None:
            self.region(m.body, mid, 2)
        self.line(1, "}")

    def region(self, r: Region, prefix: str, depth: int) -> None:
        history = False
        for s in r.states.values():
            self.state(s, prefix, depth)
        if r.initial is not None:
            self.line(depth, f"[*] --> {self.sid(prefix, r.initial)}")
        for s in r.states.values():
            for t in s.transitions:
                label = transition_label(t)
                suffix = f" : {_m(label)}" if label else ""
                if t.target == RESUME:
                    history = True
                    target = f"{prefix}__H"
                elif t.target in r.states:
                    target = self.sid(prefix, t.target)
                else:  # pragma: no cover - the compiler refuses unknown targets
                    continue
                self.line(depth, f"{self.sid(prefix, s.name)} --> {target}{suffix}")
            if s.final:
                self.line(depth, f"{self.sid(prefix, s.name)} --> [*]")
        if history:
            self.line(depth, f'state "H" as {prefix}__H')

    def sid(self, prefix: str, name: str) -> str:
        return f"{prefix}__{name}"

    def state(self, s: State, prefix: str, depth: int) -> None:
        sid = self.sid(prefix, s.name)
        self.line(depth, f'state "{"<br/>".join(_m(x) for x in state_lines(s))}" as {sid}')
        if s.adaptation:
            self.classes["adaptation"].append(sid)
        if s.uninterruptible:
            self.classes["uninterruptible"].append(sid)
        if not s.regions:
            return
        self.line(depth, f"state {sid} {{")
        for i, r in enumerate(s.regions):
            if i:
                self.line(depth + 1, "--")
            self.region(r, f"{sid}__{r.name}" if len(s.regions) > 1 else sid, depth + 1)
        self.line(depth, "}")


def to_mermaid(program: Program, machine: str | None = None) -> str:
    """The machines of ``program`` (or only ``machine``) as a Mermaid state diagram."""
    g = _Mermaid()
    g.line(0, "stateDiagram-v2")
    g.line(1, "direction LR")
    for m in _machines(program, machine):
        g.machine(m)
    g.line(1, "classDef adaptation stroke-dasharray: 5 5")
    g.line(1, "classDef uninterruptible stroke-width: 3px")
    for name, ids in g.classes.items():
        if ids:
            g.line(1, f"class {','.join(ids)} {name}")
    return "\n".join(g.out) + "\n"
