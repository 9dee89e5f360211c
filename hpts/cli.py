"""``hpts`` command line: check, draw and run behaviour files.

    hpts check FILE...                       # every error, file:line:col + caret
    hpts graph FILE [--machine M] --format dot|mermaid [-o OUT]
    hpts run FILE... --machine M [--arg k=v]... --duration S [--dt D]
             [--event NAME@T]... [--seed N] [--trace out.jsonl] [--explain] [--watch]

``hpts run`` runs without the 3D engine: host primitives are answered by the
**stub host** (:mod:`hpts.stubhost`): every primitive call returns a task that
is done after ``--task-time`` seconds (default 2), or as ``--task NAME=RULE``
says, or early on the events ``task_done`` / ``task_impossible``.

``--duration S`` is inclusive: the run ticks up to the first tick at or after
``S`` (``ceil(S / dt) + 1`` ticks), so an event ``@S`` is delivered.

Exit status: 0 ok, 1 the behaviour is wrong (compile or runtime error), 2 the
command line is wrong (unknown machine, bad ``--event``, missing file, a trace
file that cannot be written...).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from hpts.budget import MAX_TICKS
from hpts.diagnostics import CompileError
from hpts.errors import HptsError, HptsInternalError, did_you_mean
from hpts.expr import HptsRuntimeError

EXAMPLES = """\
examples:
  hpts check stories/behaviours/*.hpts
  hpts graph stories/behaviours/director.hpts --format mermaid -o director.mmd
  hpts run stories/behaviours/director.hpts --machine Director --duration 30 \\
      --event dialogue_start@5 --event dialogue_end@15 --trace trace.jsonl
"""

RUN_HELP = """\
Host primitives are answered by the STUB HOST (no 3D engine): any primitive
call returns a task handle that becomes 'done' after --task-time seconds
(default 2 s), or follows --task NAME=RULE (NAME=3s, NAME=impossible,
NAME=impossible@1.5s, NAME=never), or finishes early on the events task_done /
task_impossible (--event task_done@4; with arguments naming primitives,
e.g. --event 'task_done("look_at")@4', only those).
"""


class UsageError(HptsError):
    """A mistake on the command line (exit status 2)."""


class _TraceFailed(Exception):
    """Writing the trace file failed (disk full, device gone...): the OSError inside."""


def _guarded(writer):
    """The trace writer as a listener whose write errors become :class:`_TraceFailed`
    (so they are told apart from any other error raised during a tick)."""

    def listen(record: dict) -> None:
        try:
            writer(record)
        except OSError as e:
            raise _TraceFailed(e) from None

    return listen


class _StdoutFailed(Exception):
    """Writing the timeline to stdout failed (disk full, file size limit...)."""


def _print_out(text: str) -> None:
    """``print`` to stdout whose write errors become :class:`_StdoutFailed`."""
    try:
        print(text)
    except BrokenPipeError:
        raise
    except OSError as e:
        raise _StdoutFailed(e) from None


def _stdout_failed(e: OSError) -> UsageError:
    """The usage error for a failed stdout; stdout is pointed at the null device so
    the interpreter's final flush of what is left in its buffer cannot fail again."""
    import os

    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError):
        pass
    return UsageError(f"cannot write stdout: {e.strerror or e}")


def ticks_for(duration: float, dt: float) -> int:
    """How many ticks ``hpts run --duration S`` runs: every tick up to the first at or
    after ``S`` -- ``S`` inclusive, so an event stamped ``@S`` (delivered at the tick
    ``ceil(S / dt)``, see ``Runtime.post``) is delivered: ``ceil(S / dt) + 1`` ticks."""
    ratio = duration / dt
    if not math.isfinite(ratio) or ratio > MAX_TICKS:
        raise UsageError(f"--duration {duration:g} at --dt {dt:g} would run more than "
                         f"{MAX_TICKS} ticks (the resource budget)")
    return math.ceil(ratio - 1e-9) + 1


def parse_value(text: str) -> object:
    """An ``--arg`` value: JSON (numbers, true/false, null, lists, "strings"),
    else the text itself as a string."""
    t = text.strip()
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    try:
        v = json.loads(t)
    except (ValueError, RecursionError):
        return text
    if isinstance(v, float) and not math.isfinite(v):
        raise UsageError(f"not a finite number: {text!r}")
    if isinstance(v, dict):
        raise UsageError(f"objects are not behaviour values: {text!r}")
    from hpts.budget import check_value

    why = check_value(v)  # the same limits as a value stored by a behaviour
    if why is not None:
        shown = t if len(t) <= 40 else t[:37] + "..."
        raise UsageError(f"{shown!r} is {why} (the resource budget)")
    return v


def parse_arg(text: str) -> tuple[str, object]:
    if "=" not in text:
        raise UsageError(f"bad --arg {text!r}: expected NAME=VALUE")
    k, v = text.split("=", 1)
    k = k.strip()
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k):
        raise UsageError(f"bad --arg {text!r}: {k!r} is not a parameter name")
    try:
        return k, parse_value(v)
    except UsageError as e:
        raise UsageError(f"bad --arg {k}: {e}") from None


_EVENT = re.compile(
    r"^\s*([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)\s*(?:\((.*)\))?\s*@\s*([^@]+?)\s*$")


def _split_args(text: str) -> list[str]:
    out, depth, cur, quote = [], 0, "", False
    for ch in text:
        if ch == '"' and not cur.endswith("\\"):
            quote = not quote
        if not quote:
            if ch in "[(":
                depth += 1
            elif ch in "])":
                depth -= 1
            elif ch == "," and depth == 0:
                out.append(cur)
                cur = ""
                continue
        cur += ch
    if cur.strip():
        out.append(cur)
    return out


def parse_event(text: str) -> tuple[str, list, float]:
    """``NAME@T`` or ``NAME(arg, ...)@T`` -> (name, args, seconds)."""
    mt = _EVENT.match(text)
    if not mt:
        raise UsageError(f"bad --event {text!r}: expected NAME@SECONDS, e.g. dialogue_start@5")
    name, args, when = mt.groups()
    try:
        t = float(when.rstrip("s"))
    except ValueError:
        raise UsageError(f"bad --event {text!r}: {when!r} is not a time in seconds") from None
    if not math.isfinite(t) or t < 0:
        raise UsageError(f"bad --event {text!r}: the time must be a finite number >= 0")
    try:
        values = [parse_value(a) for a in _split_args(args)] if args else []
    except UsageError as e:
        raise UsageError(f"bad --event {name}: {e}") from None
    return name, values, t


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= v < 2**63:
        raise argparse.ArgumentTypeError(f"a seed is 0 <= SEED < 2**63, got {text}")
    return v


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number: {text!r}")
    return v


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0: {text!r}")
    return v


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # exit 2 with a one-line message, no traceback
        self.print_usage(sys.stderr)
        raise UsageError(message)


_OWN_COMMANDS = ("check", "graph", "run")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The command line; the tool commands (import-scxml, fmt, lsp) are imported
    and added unless ``argv`` names one of hpts' own commands (``hpts check``
    then imports nothing it does not use: start-up time)."""
    p = _Parser(prog="hpts", description="Behaviour files: hierarchical parallel state "
                "machines with time and resources (HPTS).", epilog=EXAMPLES,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="{check,graph,run,import-scxml,fmt,lsp}",
                           parser_class=_Parser)
    c = sub.add_parser("check", help="compile files and report every error")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument("--host", metavar="NAME|FILE.json",
                   help="check primitive calls (names, arity, argument kinds) and events "
                        "against a host's signatures (an hpts.hosts entry point, e.g. "
                        "director, or a JSON file)")
    g = sub.add_parser("graph", help="draw machines as Graphviz dot or Mermaid")
    g.add_argument("file", metavar="FILE")
    g.add_argument("--machine", "-m", metavar="M")
    g.add_argument("--format", "-f", choices=("dot", "mermaid"), default="dot")
    g.add_argument("-o", "--output", metavar="OUT")
    r = sub.add_parser("run", help="run a machine with the stub host", epilog=RUN_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("files", nargs="+", metavar="FILE")
    r.add_argument("--machine", "-m", required=True, metavar="M")
    r.add_argument("--arg", "-a", action="append", default=[], metavar="K=V",
                   help="machine parameter (JSON numbers/bools/lists, else a string)")
    r.add_argument("--duration", "-d", type=_non_negative, required=True, metavar="S",
                   help="seconds to run, inclusive (an event @S is delivered)")
    r.add_argument("--dt", type=_positive, default=0.04, metavar="D", help="tick (s)")
    r.add_argument("--event", "-e", action="append", default=[], metavar="NAME@T")
    r.add_argument("--host", metavar="NAME|FILE.json",
                   help="the stub host offers exactly these primitives (signatures)")
    r.add_argument("--seed", type=_seed, default=0, help="the RNG seed, 0 <= SEED < 2**63")
    r.add_argument("--trace", metavar="OUT.jsonl", help="write the JSON-lines trace")
    r.add_argument("--trace-vars", action="store_true",
                   help="also trace every variable write (values cut at 200 characters)")
    r.add_argument("--explain", action="store_true",
                   help="print the scheduler's decisions of every tick with a bid")
    r.add_argument("--watch", action="store_true",
                   help="hot reload: recompile and swap when a source file changes")
    r.add_argument("--task-time", type=_non_negative, default=2.0, metavar="S",
                   help="stub host: seconds before a task is done (default 2)")
    r.add_argument("--task", action="append", default=[], metavar="NAME=RULE",
                   help="stub host: per-primitive rule (3s, impossible[@T], never)")
    r.add_argument("--min-hold", type=_non_negative, default=0.0, metavar="S",
                   help="hysteresis: a resource held less than S seconds is not taken away")
    r.add_argument("--margin", type=_non_negative, default=0.0, metavar="P",
                   help="hysteresis: a request must beat the holder's priority by P")
    r.add_argument("--quiet", "-q", action="store_true", help="no timeline on stdout")
    r.add_argument("--realtime", action="store_true",
                   help="pace the ticks on the wall clock (useful with --watch)")
    # hpts-tools' commands (import-scxml, fmt, lsp): each module adds its own
    # subparser and handler (ns.func)
    words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
    if not words or words[0] not in _OWN_COMMANDS:
        from hpts import fmt, lsp, scxml

        for tool in (scxml, fmt, lsp):
            tool.add_parser(sub)
    return p


def _load(files: list[str], host: dict | None = None):
    from hpts.compiler import compile_files
    from hpts.files import file_problem

    for f in files:
        problem = file_problem(f)
        if problem is not None:
            raise UsageError(f"{f!r}: {problem}" if "\x00" in f else f"{f}: {problem}")
    return compile_files(files, host=host)


def cmd_check(ns) -> int:
    from hpts.compiler import check_files
    from hpts.files import file_problem

    for f in ns.files:
        problem = file_problem(f)
        if problem is not None:
            raise UsageError(f"{f!r}: {problem}" if "\x00" in f else f"{f}: {problem}")
    return check_files(ns.files, host=_host(ns))


def _host(ns) -> dict | None:
    from hpts.signatures import SignatureError, load_host

    if not getattr(ns, "host", None):
        return None
    try:
        return load_host(ns.host)
    except SignatureError as e:
        raise UsageError(str(e)) from None


def cmd_graph(ns) -> int:
    from hpts.graph import GraphError, to_dot, to_mermaid

    program = _load([ns.file])
    try:
        text = (to_dot if ns.format == "dot" else to_mermaid)(program, ns.machine)
    except GraphError as e:
        raise UsageError(str(e)) from None
    if ns.output:
        out = Path(ns.output)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text, encoding="utf-8")
        except OSError as e:
            raise UsageError(f"cannot write {out}: {e.strerror or e}") from None
        print(f"wrote {out}")
    else:
        sys.stdout.write(text)
    return 0


def cmd_run(ns) -> int:
    from hpts.reload import Watcher
    from hpts.runtime import Hysteresis, Runtime
    from hpts.stubhost import StubHost, parse_task_rule
    from hpts.trace import TraceWriter, timeline_line

    n_ticks = ticks_for(ns.duration, ns.dt)  # refused before anything is built
    args = dict(parse_arg(a) for a in ns.arg)
    events = [parse_event(e) for e in ns.event]
    for (_name, _a, t), text in zip(events, ns.event, strict=True):
        if t > ns.duration:
            raise UsageError(f"bad --event {text if len(text) <= 60 else text[:57] + '...'}: "
                             f"{t:g} s is after the end of the run (--duration {ns.duration:g})")
    rules = {}
    for text in ns.task:
        try:
            name, rule = parse_task_rule(text)
        except ValueError as e:
            raise UsageError(str(e)) from None
        rules[name] = rule
    signatures = _host(ns)
    program = _load(ns.files, signatures)
    if ns.machine not in program.machines:
        known = ", ".join(sorted(program.machines)) or "none"
        raise UsageError(f"no machine {ns.machine!r} in {', '.join(ns.files)} (machines: {known})")
    _warn_unheard(program, events)
    mach = program.machines[ns.machine]
    names = {v.name for v in mach.params} | {v.name for v in mach.inputs}
    for k in args:
        if k not in names:
            raise UsageError(f"{ns.machine} has no parameter {k!r} (parameters: "
                             f"{', '.join(v.name for v in mach.params) or 'none'})")
    from hpts.lowering import TYPES

    for v in list(mach.params) + list(mach.inputs):
        if v in mach.params and v.default is None and v.name not in args:
            raise UsageError(f"{ns.machine} needs --arg {v.name}=VALUE")
        if v.name in args and v.type in TYPES and not TYPES[v.type](args[v.name]):
            raise UsageError(f"--arg {v.name}: {ns.machine}'s {v.name} is a {v.type}, "
                             f"got {json.dumps(args[v.name])}")
    listeners = []
    writer = None
    trace_error: OSError | None = None
    stdout_error: OSError | None = None
    status = 0
    if ns.trace:
        try:
            writer = TraceWriter(ns.trace)
        except OSError as e:
            raise UsageError(f"cannot write the trace {ns.trace}: {e.strerror or e}") from None
        listeners.append(_guarded(writer))
    if not ns.quiet:
        listeners.append(lambda r: _print_out(timeline_line(r)))
    host = StubHost(task_time=ns.task_time, rules=rules, signatures=signatures)
    try:
        rt = Runtime(program, host, dt=ns.dt, seed=ns.seed, listeners=listeners,
                     hysteresis=Hysteresis(ns.min_hold, ns.margin), trace_vars=ns.trace_vars)
        for w in rt.warnings:
            print(w, file=sys.stderr)
        shown = len(rt.warnings)
        for name, eargs, t in events:
            rt.post(name, eargs, at=t)
        rt.launch(ns.machine, args)
        watcher = Watcher(ns.files, program) if ns.watch else None
        n = n_ticks
        t0 = None
        last_explain = ""
        for _ in range(n):
            if watcher is not None:
                res = watcher.poll(rt)
                if res is not None:
                    _report_reload(res)
            if ns.realtime:
                import time as _time

                t0 = t0 if t0 is not None else _time.monotonic()
                delay = t0 + rt.tick * ns.dt - _time.monotonic()
                if delay > 0:
                    _time.sleep(delay)
            rt.step()
            if ns.explain:
                text = rt.explain() if rt.explanation() else ""
                body = text.split("\n", 1)[1] if "\n" in text else ""
                if body and body != last_explain:  # repeated decisions are printed once
                    _print_out(text)
                last_explain = body
    except _TraceFailed as e:
        trace_error = e.args[0]
    except _StdoutFailed as e:
        stdout_error = e.args[0]
    except HptsRuntimeError as e:
        print(f"hpts: runtime error at t={rt.time if 'rt' in locals() else 0:.2f}s: {e}",
              file=sys.stderr)
        status = 1
    finally:
        if writer is not None:
            try:
                writer.close()
            except OSError as e:
                trace_error = trace_error or e
    if "rt" in locals():
        for w in rt.warnings[shown:]:  # durations computed while running
            print(w, file=sys.stderr)
    if trace_error is not None:
        raise UsageError(f"cannot write the trace {ns.trace}: "
                         f"{trace_error.strerror or trace_error}")
    if stdout_error is not None:
        raise _stdout_failed(stdout_error)
    if status == 0 and not ns.quiet:
        last = (rt.tick - 1) * ns.dt
        try:
            _print_out(f"{last:8.2f}s  end ({rt.tick} ticks of {ns.dt:g} s)")
            sys.stdout.flush()
        except (_StdoutFailed, OSError) as e:
            err = e.args[0] if isinstance(e, _StdoutFailed) else e
            raise _stdout_failed(err) from None
    return status


def listened_events(program) -> set[str]:
    """Every event name or pattern (``call.*``) some transition of the program
    listens to."""
    out: set[str] = set()
    todo = [m.body for m in program.machines.values() if m.body is not None]
    while todo:
        region = todo.pop()
        for st in region.states.values():
            out.update(t.event for t in st.transitions if t.event)
            todo.extend(st.regions)
    return out


def _warn_unheard(program, events) -> None:
    """``--event NAME@T`` of an event no machine listens to: a warning (a typo?)."""
    from hpts.stubhost import STUB_EVENTS

    heard = listened_events(program)
    for name, _args, t in events:
        if name in heard or name in STUB_EVENTS or any(
                h.endswith(".*") and (name == h[:-2] or name.startswith(h[:-1]))
                for h in heard):
            continue
        print(f"hpts: warning: --event {name}@{t:g}: no machine listens to '{name}'"
              f"{did_you_mean(name, heard)}",
              file=sys.stderr)


def _report_reload(res) -> None:
    if res.ok:
        print(f"reload: {', '.join(res.changed)} swapped in")
        for n in res.notes:
            print(f"reload:   {n}")
    else:
        print(f"reload: {', '.join(res.changed)} has errors; still running the old version",
              file=sys.stderr)
        print(res.report, file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser(argv)
    try:
        ns = parser.parse_args(argv)
        if ns.command is None:
            parser.print_help()
            return 2
        if getattr(ns, "func", None) is not None:
            return ns.func(ns)
        return {"check": cmd_check, "graph": cmd_graph, "run": cmd_run}[ns.command](ns)
    except UsageError as e:
        print(f"hpts: error: {e}", file=sys.stderr)
        return 2
    except CompileError as e:
        print(str(e), file=sys.stderr)
        n = len(e.errors)
        print(f"{n} error{'s' if n != 1 else ''}", file=sys.stderr)
        return 1
    except HptsInternalError as e:  # hpts's own check of its work failed: a bug
        return internal_error(e)
    except HptsError as e:  # any other error about the user's files
        print(f"hpts: error: {e}", file=sys.stderr)
        return 1
    except SystemExit as e:  # --help
        return int(e.code or 0) if isinstance(e.code, int) else 0
    except KeyboardInterrupt:
        print("hpts: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except MemoryError:
        return internal_error(MemoryError("out of memory"))
    except Exception as e:  # a bug of ours, never the user's: exit 70 (contract 3)
        return internal_error(e)


EXIT_OK, EXIT_USER, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 70  # contract 3 of the brief


def internal_error(exc: BaseException) -> int:
    """Report an unexpected exception as one line and write its traceback to a log
    file (in the temporary directory): ``internal error: <summary>, please report
    (traceback: PATH)``; exit status 70."""
    import tempfile
    import traceback

    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    summary = f"{type(exc).__name__}: {exc}".splitlines()[0][:200] if str(exc) else \
        type(exc).__name__
    try:
        fd, path = tempfile.mkstemp(prefix="hpts-internal-", suffix=".log")
        with open(fd, "w", encoding="utf-8") as f:
            f.write(f"hpts {' '.join(sys.argv[1:])}\n\n{text}")
    except OSError:
        path = "(could not be written)"
    print(f"internal error: {summary}, please report (traceback: {path})", file=sys.stderr)
    return EXIT_INTERNAL


if __name__ == "__main__":  # python -m hpts.cli
    sys.exit(main())
