"""Explanations: who bid for what at a tick, with which weights, who won
(``Runtime.explanation()``, ``hpts run --explain``)."""

from __future__ import annotations

from hpts import scheduler as sched


def _option_label(o: sched.Option) -> str:
    if o.label:
        return o.label
    if o.kind == "stay":
        return "stay"
    if o.kind == "preempt":
        pre = o.moves[0]
        return f"{pre.source.name} -> {pre.target.name} (forced)"
    return " + ".join(_move_label(q) for q in o.moves)


def _move_label(p) -> str:
    tr = p.tr
    if tr.internal:
        return f"{tr.source.name} (internal)"
    to = tr.target.name if tr.target is not None else "resume"
    return f"{tr.source.name} -> {to}"



def _num(x: float) -> str:
    """A weight for people: one decimal (``2.0``) unless that would hide a difference."""
    text = f"{x:.1f}"
    return text if abs(float(text) - x) < 1e-9 else f"{x:.4g}"



def format_explain(records: list[dict], tick: int, dt: float) -> str:
    """Human-readable form of one tick's scheduling decisions."""
    t = max(tick, 0) * dt
    if not records:
        return f"t={t:.2f}s: no transition proposed"
    lines = [f"t={t:.2f}s:"]
    for r in records:
        if "component" in r:
            mode = "exact search" if r["exact"] else "greedy (large component)"
            lines.append(f"  resource decision ({mode}):")
            for p in r["component"]:
                lines.append(f"    {p['machine']} (priority {p['priority']:.3g}) -> "
                             f"{p['chosen']}")
                for label, w, holds in p["options"]:
                    mark = "*" if label == p["chosen"] else " "
                    res = f" holds {{{', '.join(holds)}}}" if holds else ""
                    lines.append(f"      {mark} {label}: weight {w:.3g}{res}")
                kinds = {label for label, _w, _h in p["options"]}
                if not any(k.endswith("(forced)") for k in kinds) and any(
                        h for _l, _w, h in p["options"] if _l == "stay"):
                    lines.append("        (cannot be sent to an adaptation state: keeps what "
                                 "it holds)")
        else:
            lines.append(f"  {r['machine']}: {r['bid']} (weight {r['weight']:.3g}) "
                         f"{r['result']}")
    return "\n".join(lines)

