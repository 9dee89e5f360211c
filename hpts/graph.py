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
  the AST (:mod:`hpts.pretty`); ``-> resume`` goes to a history node ``H``
  (``-> resume [shallow|deep] X``: a node inside composite ``X``, ``H``
  shallow, ``H*`` deep, as in UML); a transition to a state of another region
  (leaving a composite, or into a nested state) is drawn between the two, one
  arrow per target of ``-> A, B``; an internal transition is a loop labelled
  ``internal``.
"""

from __future__ import annotations

from hpts.errors import HptsError
from hpts.model import RESUME, Machine, Program, Region, State, Transition, Var
from hpts.pretty import format_actions, format_duration, format_expr


class GraphError(HptsError, ValueError):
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
        self.where: dict[str, tuple[str, Region]] = {}  # state -> (its region's path, region)
        self.late: list[tuple] = []  # edges between regions, drawn after the machine
        self.history: dict[str, dict[str, str]] = {}  # path -> history node -> label

    def line(self, depth: int, text: str) -> None:
        self.out.append("    " * depth + text)

    def machine(self, m: Machine) -> None:
        self.where, self.late, self.history = {}, [], {}
        if m.body is not None:
            self.index(m.body, m.name)
        for name, (path, r) in self.where.items():  # history nodes, before any is drawn
            for t in r.states[name].transitions:
                if t.target == RESUME:
                    self.history_node(t, path)
        self.line(1, f"subgraph {_q('cluster_' + m.name)} {{")
        self.line(2, f"label={_label(machine_title(m))}; labeljust=l; style=rounded;")
        if m.body is not None:
            self.region(m.body, m.name, 2)
        self.line(1, "}")
        for a, b, label, tail, head in self.late:
            self.edge(1, a, b, label, tail=tail, head=head)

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
        for s in r.states.values():
            self.state(s, path, depth)
        for s in r.states.values():
            for t in s.transitions:
                self.transition(s, t, path, r, depth)
        for node, label in self.history.get(path, {}).items():
            self.line(depth, f'{_q(node)} [shape=circle, label={_q(label)}, width=0.3];')

    def transition(self, s: State, t: Transition, path: str, r: Region, depth: int) -> None:
        """The edges of one transition: to a state of this region (drawn here), to a
        state of another region (drawn at the top level, so no cluster swallows
        the far node), one edge per target of a multi-target one, a loop for an
        internal one, to a history node for ``-> resume``."""
        src, tail, label = self.node_id(path, s.name, r), self.cluster(path, s), transition_label(t)
        if t.internal:
            self.edge(depth, src, src, ("internal " + label).strip(), tail=tail, head=tail)
            return
        if t.target == RESUME:
            node = self.history_node(t, path)
            self.edge(depth, src, node, label, tail=tail)
            return
        for target in t.targets or [t.target]:
            if target in r.states:
                self.edge(depth, src, self.node_id(path, target, r), label, tail=tail,
                          head=self.cluster(path, r.states[target]))
            elif target in self.where:  # another region of the machine: drawn at top level
                tpath, tr = self.where[target]
                self.late.append((src, self.node_id(tpath, target, tr), label, tail,
                                  self.cluster(tpath, tr.states[target])))

    def history_node(self, t: Transition, path: str) -> str:
        """The history node ``-> resume`` goes to: the region's own ``H`` (the
        configuration left for the adaptation state), or inside composite ``X``
        for ``-> resume [shallow|deep] X``: ``H`` shallow, ``H*`` deep (UML)."""
        if t.history_of is None or t.history_of not in self.where:
            node, home, label = f"{path}/H", path, "H"
        else:
            xpath, xr = self.where[t.history_of]
            x = xr.states[t.history_of]
            home = f"{xpath}/{x.name}"
            label = "H*" if t.history == "deep" else "H"
            node = f"{home}/{label}"
        self.history.setdefault(home, {})[node] = label
        return node

    def index(self, r: Region, path: str) -> None:
        """Where each state of the machine is drawn (state names are unique in it)."""
        for s in r.states.values():
            self.where[s.name] = (path, r)
            if s.regions:
                sub = f"{path}/{s.name}"
                implicit = len(s.regions) == 1 and s.regions[0].name == s.name
                for rr in s.regions:
                    self.index(rr, sub if implicit else f"{sub}/{rr.name}")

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
        if not implicit:  # `-> resume X` history nodes of X (an implicit region drew them)
            for node, label in self.history.get(sub, {}).items():
                self.line(depth + 1, f'{_q(node)} [shape=circle, label={_q(label)}, width=0.3];')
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
        self.where: dict[str, tuple[str, Region]] = {}  # state -> (its region's prefix, region)
        self.late: list[str] = []  # transitions between regions, written after the machine
        self.history: dict[str, dict[str, str]] = {}  # prefix -> history node -> label

    def line(self, depth: int, text: str) -> None:
        self.out.append("    " * depth + text)

    def machine(self, m: Machine) -> None:
        mid = f"{m.name}"
        self.where, self.late, self.history = {}, [], {}
        if m.body is not None:
            self.index(m.body, mid)
        for name, (prefix, r) in self.where.items():  # history nodes, before any is drawn
            for t in r.states[name].transitions:
                if t.target == RESUME:
                    self.history_node(t, prefix)
        self.line(1, f'state "{"<br/>".join(_m(x) for x in machine_title(m))}" as {mid}')
        self.line(1, f"state {mid} {{")
        if m.body is not None:
            self.region(m.body, mid, 2)
        for text in self.late:
            self.line(2, text)
        self.line(1, "}")

    def index(self, r: Region, prefix: str) -> None:
        for s in r.states.values():
            self.where[s.name] = (prefix, r)
            sid = self.sid(prefix, s.name)
            for rr in s.regions:
                self.index(rr, f"{sid}__{rr.name}" if len(s.regions) > 1 else sid)

    def history_node(self, t: Transition, prefix: str) -> str:
        """As :meth:`_Dot.history_node`: the region's ``H``, or ``H`` / ``H*``
        (shallow / deep) inside composite ``X`` for ``-> resume [..] X``."""
        if t.history_of is None or t.history_of not in self.where:
            node, home, label = f"{prefix}__H", prefix, "H"
        else:
            home = self.sid(self.where[t.history_of][0], t.history_of)
            deep = t.history == "deep"
            label = "H*" if deep else "H"
            node = f"{home}__{'Hdeep' if deep else 'H'}"
        self.history.setdefault(home, {})[node] = label
        return node

    def region(self, r: Region, prefix: str, depth: int) -> None:
        for s in r.states.values():
            self.state(s, prefix, depth)
        if r.initial is not None:
            self.line(depth, f"[*] --> {self.sid(prefix, r.initial)}")
        for s in r.states.values():
            src = self.sid(prefix, s.name)
            for t in s.transitions:
                label = transition_label(t)
                if t.internal:
                    label = ("internal " + label).strip()
                suffix = f" : {_m(label)}" if label else ""
                if t.internal:
                    self.line(depth, f"{src} --> {src}{suffix}")
                    continue
                if t.target == RESUME:
                    self.line(depth, f"{src} --> {self.history_node(t, prefix)}{suffix}")
                    continue
                for target in t.targets or [t.target]:
                    if target in r.states:
                        self.line(depth, f"{src} --> {self.sid(prefix, target)}{suffix}")
                    elif target in self.where:  # another region: after the machine's states
                        far = self.sid(self.where[target][0], target)
                        self.late.append(f"{src} --> {far}{suffix}")
            if s.final:
                self.line(depth, f"{src} --> [*]")
        for node, label in self.history.get(prefix, {}).items():
            self.line(depth, f'state "{label}" as {node}')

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
        if len(s.regions) > 1:  # `-> resume X` history nodes of X (one region drew them)
            for node, label in self.history.get(sid, {}).items():
                self.line(depth + 1, f'state "{label}" as {node}')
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
