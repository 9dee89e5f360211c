"""``director`` command line: play a story, replay a run.

::

    director run STORY [--out DIR] [--no-render] [--size WxH] [--fps N] [--live]
                       [--duration S] [--events FILE]
    director replay DIR [--view cut|camera:NAME|top|eyes:ACTOR] [--out FILE] [--overlay]
                        [--size WxH] [--fps N] [--contact-sheet] [--plots]
    director report DIR [--json] [--png]        (the film report: director.report)
    director report DIR --gaze [--json]         (the gaze report: director.gaze_report)

``run`` simulates the story into a run folder (default ``runs/<story folder>``), then
renders the director's cut to ``DIR/film.mp4``.  ``--live`` paces the simulation at
real time and reads event names typed on stdin (one per line, then Enter): each is
stamped at the current simulation time, delivered to the behaviours and recorded in
``DIR/events.json``; ``--events DIR/events.json`` replays those events exactly.

``replay`` re-renders any view of a run to MP4 / GIF / a folder of PNG frames
(``--out``; default ``DIR/<view>.mp4``), a contact sheet (``DIR/contact_sheet.png``)
and thesis-style plots (``DIR/plots/*.png``).

Exit status (the same for ``python -m director``; README "Exit codes"):

- 0 -- done;
- 1 -- the user's files have errors: a story with mistakes, a behaviour that does not
  compile or fails while the story plays (``story.yaml:LINE: ...``,
  ``file.hpts:line:col: ...``);
- 2 -- usage or input errors: a bad flag or value, a missing or damaged run folder
  or events file, an unknown view, an output that cannot be written (its path named);
- 70 -- an internal error (a bug of the director): one line ``director: internal
  error: SUMMARY, please report (traceback: PATH)``, the traceback written to
  ``PATH`` (``DIR/director-error.log`` in the run folder when there is one, else a
  temporary file);
- 130 -- interrupted (^C).

Never a traceback on the terminal.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from director.errors import DirectorError

EXIT_OK, EXIT_FILES, EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 70, 130


class UserError(DirectorError):
    """A mistake of the user's, reported in one clean message with exit ``code``:
    1 for errors in the user's files (story, behaviours), 2 for usage or input."""

    def __init__(self, message: str, code: int = EXIT_USAGE):
        super().__init__(message)
        self.code = code


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="director", description="Play and replay stories.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="simulate a story, then render the director's cut")
    r.add_argument("story", help="story folder or its story.yaml")
    r.add_argument("--out", help="run folder (default runs/<story folder>)")
    r.add_argument("--no-render", action="store_true", help="simulate only")
    r.add_argument("--size", help="film size WxH (default: the story's render size)")
    r.add_argument("--fps", type=float, help="film frames per second (default: the story's)")
    r.add_argument("--msaa", type=int, choices=(0, 2, 4, 8),
                   help="film anti-aliasing samples per pixel (default: story render.msaa, 4)")
    r.add_argument("--live", action="store_true",
                   help="real-time pace; type event names + Enter to trigger them")
    r.add_argument("--duration", type=float, help="play only the first S seconds")
    r.add_argument("--events", help="user events to replay (a run's events.json)")
    r.add_argument("--event", action="append", default=[], metavar="NAME@T",
                   help="post a user event at T seconds (repeatable), e.g. phone_ring@30")
    r.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a story parameter (repeatable); --param help lists them")
    p = sub.add_parser("replay", help="re-render a view of a run folder")
    p.add_argument("folder", help="run folder (made by director run)")
    p.add_argument("--view", default="cut", help="cut | camera:NAME | grid | top | eyes:ACTOR")
    p.add_argument("--out", help="output .mp4, .gif or folder of PNG frames")
    p.add_argument("--overlay", action="store_true", help="draw current and desired features")
    p.add_argument("--size", help="WxH (default: the story's render size)")
    p.add_argument("--fps", type=float, help="frames per second (default: the story's)")
    p.add_argument("--msaa", type=int, choices=(0, 2, 4, 8),
                   help="anti-aliasing samples per pixel (default: the story's render.msaa, 4)")
    p.add_argument("--contact-sheet", action="store_true", help="one PNG of key frames")
    p.add_argument("--plots", action="store_true", help="thesis-style plots (PNG)")
    p.add_argument("--rerun", metavar="FILE.rrd",
                   help="write the run for the Rerun viewer (world, cameras and their images, "
                        "skeletons, gaze, features, task errors, holders, events)")
    p.add_argument("--rerun-spawn", action="store_true",
                   help="also open the Rerun viewer on it (when one is installed)")
    p.add_argument("--rerun-size", default="192x108",
                   help="size of the camera images in the Rerun file (default 192x108)")
    p.add_argument("--rerun-fps", type=float, default=5.0,
                   help="camera images per simulated second in the Rerun file (default 5)")
    s = sub.add_parser("sweep", help="run a story for every parameter set and event time "
                                     "(Dask distributed)")
    s.add_argument("story", help="story file (YAML) or its folder")
    s.add_argument("--param", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="values of a story parameter (repeatable)")
    s.add_argument("--event", action="append", default=[],
                   metavar="NAME@T|NAME@T1,T2|NAME@uniform(A,B)",
                   help="a user event and its time(s) (repeatable)")
    s.add_argument("--runs", type=int, help="N random draws instead of the full grid")
    s.add_argument("--render", action="store_true", help="also render each run's film")
    s.add_argument("--duration", type=float, help="play only the first S seconds of each run")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler (tcp://HOST:8786); default: a LocalCluster here")
    s.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
    s.add_argument("--retries", type=int, default=1, help="retries of a failed run (default 1)")
    s.add_argument("--seed", type=int, default=0, help="seed of the random draws (default 0)")
    s.add_argument("--out", required=True, help="sweep folder (results.csv, results.parquet)")
    f = sub.add_parser("report", help="the film report of a run folder (director.report)")
    f.add_argument("folder", help="run folder (made by director run)")
    f.add_argument("--json", action="store_true", help="end with one JSON line")
    f.add_argument("--png", action="store_true", help="write RUN/film_report.png")
    f.add_argument("--gaze", action="store_true",
                   help="the characters' gaze instead (director.gaze_report)")
    return ap


def cmd_sweep(args) -> int:
    from director.sweep import SweepError, parse_event, parse_param, sweep

    try:
        story = story_file(args.story)
        if not story.is_file():
            raise UserError(f"{args.story}: no such story file")
        if not 1 <= args.workers <= 64:
            raise UserError(f"--workers must be in [1, 64], got {args.workers}")
        if not 0 <= args.retries <= 10:
            raise UserError(f"--retries must be in [0, 10], got {args.retries}")
        params = [parse_param(p) for p in args.param]
        events = [parse_event(e) for e in args.event]
        rows = sweep(story, args.out, params, events, runs=args.runs, render=args.render,
                     scheduler=args.scheduler, workers=args.workers, retries=args.retries,
                     seed=args.seed, duration=args.duration,
                     log=lambda m: print(m, file=sys.stderr))
    except SweepError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        raise UserError(f"cannot write{where}: {exc.strerror or exc}") from None
    return 0 if all(r["status"] == "ok" for r in rows) else 1


def main(argv: list[str] | None = None) -> int:
    """The ``director`` entry point: never raises, never prints a traceback; returns
    the exit status (module docstring)."""
    args = None
    try:
        ap = _parser()
        try:
            args = ap.parse_args(argv)
        except SystemExit as exc:  # --help (0) or a usage error argparse printed (2)
            return exc.code if isinstance(exc.code, int) else EXIT_USAGE
        if args.cmd == "run":
            return cmd_run(args)
        if args.cmd == "sweep":
            return cmd_sweep(args)
        if args.cmd == "report" and args.gaze:
            from director.gaze_report import run as cmd_gaze

            return cmd_gaze(args)
        if args.cmd == "report":
            from director.report import run as cmd_report

            return cmd_report(args)
        return cmd_replay(args)
    except UserError as exc:
        print(f"director: {exc}", file=sys.stderr)
        return exc.code
    except DirectorError as exc:  # any other mistake of the user's: a usage error
        print(f"director: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("director: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stderr/stdout closed by the reader (| head)
        return EXIT_OK
    except BaseException as exc:  # noqa: BLE001 - the last line of defence: see docstring
        if isinstance(exc, SystemExit):
            return exc.code if isinstance(exc.code, int) else EXIT_INTERNAL
        return internal_error(exc, _run_folder(args))


def _run_folder(args) -> Path | None:
    """The run folder a command works in (for the internal-error log), if it exists."""
    if args is None:
        return None
    try:
        folder = getattr(args, "folder", None) or getattr(args, "out", None)
        if folder is None and getattr(args, "cmd", None) == "run":
            folder = str(Path("runs") / Path(args.story).resolve().parent.name)
        p = Path(folder) if folder else None
        return p if p is not None and p.is_dir() else None
    except (OSError, ValueError):
        return None


def internal_error(exc: BaseException, folder: Path | None = None,
                   prog: str = "director") -> int:
    """Report an unexpected exception in one line, its traceback in a log file
    (``folder/director-error.log``, else a temporary file); returns 70."""
    import tempfile
    import traceback

    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    path = None
    if folder is not None:
        try:
            path = folder / f"{prog}-error.log"
            path.write_text(text, encoding="utf-8")
        except OSError:
            path = None
    if path is None:
        try:
            fd, name = tempfile.mkstemp(prefix=f"{prog}-error-", suffix=".log")
            with open(fd, "w", encoding="utf-8") as f:
                f.write(text)
            path = Path(name)
        except OSError:
            path = None
    summary = f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else \
        type(exc).__name__
    if len(summary) > 200:
        summary = summary[:197] + "..."
    where = str(path) if path is not None else "not written: no writable folder"
    try:
        print(f"{prog}: internal error: {summary}, please report (traceback: {where})",
              file=sys.stderr)
    except (OSError, ValueError):
        pass
    return EXIT_INTERNAL


def _usage_errors():
    """Errors about the command's input (exit 2), as opposed to the user's story and
    behaviour files (exit 1).  ``director.replay.ReplayError`` is a ``DirectorError``:
    not imported here, since importing ``director.replay`` pulls in the renderer
    (pyrender, trimesh, scipy.spatial: ≈ 1 s) that ``run --no-render`` never needs."""
    from director.errors import DirectorError
    from director.events_file import EventsFileError
    from director.recording import RecordingError
    from director.video import VideoError

    return (EventsFileError, RecordingError, VideoError, DirectorError)


#: frames per second accepted on the command line (a GIF frame lasts at most 655 s)
FPS_RANGE = (0.1, 240.0)


def story_file(arg: str) -> Path:
    """A story given as its folder or its YAML file: the folder's ``story.yaml``."""
    p = Path(arg)
    return p / "story.yaml" if p.is_dir() else p


def _rerun(rp, folder: Path, args) -> bool:
    import shutil
    import subprocess

    from director.replay import parse_size
    from director.rerun_export import RerunExportError, export

    out = Path(args.rerun) if args.rerun else folder / "run.rrd"
    try:
        s = export(rp, out, parse_size(args.rerun_size), args.rerun_fps)
    except RerunExportError as exc:
        raise UserError(str(exc)) from None
    print(f"director: rerun {out} ({s['ticks']} ticks, {len(s['entities'])} entities, "
          f"t = {s['time_range'][0]:g}..{s['time_range'][1]:g} s)", file=sys.stderr)
    if args.rerun_spawn:
        viewer = shutil.which("rerun")
        if viewer is None:
            print("director: --rerun-spawn: no Rerun viewer on PATH (pip's rerun-sdk ships "
                  "`rerun`; on a machine without a screen open the file elsewhere)",
                  file=sys.stderr)
        else:
            subprocess.Popen([viewer, str(out)])
    return True


def _fps(v):
    lo, hi = FPS_RANGE
    if v is not None and not (lo <= v <= hi):
        raise UserError(f"--fps must be in [{lo:g}, {hi:g}], got {v:g}")
    return v


def _cannot_write(exc: OSError) -> UserError:
    where = f" {exc.filename}" if exc.filename else ""
    if isinstance(exc, FileExistsError):  # mkdir of an --out that is a file or a device
        return UserError(f"cannot create the folder{where}: it exists and is not a folder")
    return UserError(f"cannot write{where}: {exc.strerror or exc}")


def cmd_run(args) -> int:
    from director import safe_io

    try:  # at once, before the engine's imports: a FIFO must not wait for them
        safe_io.check_regular(str(story_file(args.story)))
        if args.events:
            safe_io.check_regular(args.events)
    except OSError as exc:
        what = ("the story" if exc.filename in (args.story, str(story_file(args.story)))
                else "the events file")
        raise UserError(f"cannot read {what} {exc}") from None
    from director.engine import Engine, EngineError, prepare_run_folder
    from director.errors import AgentError, BridgeError, did_you_mean
    from director.events_file import read_events
    from director.story import StoryError, load_story
    from director.story_params import help_text, parse_assignments, resolve, specs
    from director.video import parse_size

    usage = _usage_errors()
    try:
        story = load_story(story_file(args.story))
        if args.param == ["help"]:
            print(f"{story.file.name}: parameters\n{help_text(specs(story))}")
            return 0
        params = parse_assignments(args.param)
        resolve(specs(story), params)  # before the (slow) engine: a typo fails at once
        size = parse_size(args.size) if args.size else None
        fps = _fps(args.fps)
        if args.duration is not None and not (story.dt <= args.duration <= story.duration):
            raise UserError(f"--duration must be in [{story.dt:g}, {story.duration:g}] s "
                            "(at least one tick, at most the story)")
        events = []
        if args.events:
            events = read_events(args.events, declared=[e.event for e in story.interactive])
        declared = {e.event for e in story.interactive}
        for e in args.event:
            t, name = _timed_event(e, story)
            if name not in declared:
                raise UserError(f"--event {e!r}: the story declares no event {name!r}"
                                f"{did_you_mean(name, sorted(declared))} (its interactive "
                                f"events: {', '.join(sorted(declared)) or 'none'})")
            events.append((t, name))
        out = Path(args.out) if args.out else Path("runs") / story.folder.name
        source = None
        pace = None
        live = None
        if args.live:
            live = _live(story)
            source, pace = live.source, live.pace
        # actor bodies are only posed by the render pass: not built for --no-render
        engine = Engine(story, duration=args.duration, user_events=events,
                        event_source=source, bodies=not args.no_render, params=params)
        try:
            prepare_run_folder(out)  # the story is good: now the previous run may go
        except EngineError as exc:
            raise UserError(str(exc)) from None
        if args.live:
            engine.listeners.append(live_printer)
        print(f"director: playing {story.file.name} ({engine.duration:g} s, "
              f"{engine.n_ticks} ticks) into {out}/", file=sys.stderr)
        res = engine.run(out, progress=not args.live, pace=pace)
        print(f"director: simulated {res.duration:g} s in {res.wall:.1f} s "
              f"({res.duration / max(res.wall, 1e-9):.1f}x real time)", file=sys.stderr)
        late = [f"{n}@{t:g}" for t, n in engine.user_events if t > res.duration + 1e-9]
        if late and live is None:  # never delivered: the story ended before them
            print(f"director: warning: {', '.join(late)} after the run ended at "
                  f"{res.duration:g} s: ignored", file=sys.stderr)
        if live is not None:
            print(live.summary(), file=sys.stderr)
        from director.subtitles import Subtitles

        subs = Subtitles.from_run(out)
        if subs.cues:
            subs.write_srt(out / "film.srt")
        if not args.no_render:
            from director.replay import render_cut

            t0 = time.perf_counter()
            film = render_cut(out, size, fps, progress=True, msaa=args.msaa)
            print(f"director: film {film} rendered in {time.perf_counter() - t0:.1f} s",
                  file=sys.stderr)
    except UserError:
        raise
    except (StoryError, EngineError, AgentError, BridgeError) as exc:  # the user's files
        raise UserError(str(exc), EXIT_FILES) from None
    except OSError as exc:  # an --out that is a file, no permission, disk full...
        raise _cannot_write(exc) from None  # (safe_io.UnsafeFileError: a DirectorError too)
    except usage as exc:
        raise UserError(str(exc)) from None
    return 0


def _timed_event(text: str, story) -> tuple[float, str]:
    """``NAME@T`` (``--event phone_ring@30``) -> (30.0, "phone_ring")."""
    import math

    name, sep, at = text.rpartition("@")
    try:
        t = float(at)
    except ValueError:
        t = float("nan")
    if not sep or not name or not math.isfinite(t):
        raise UserError(f"--event {text!r}: expected NAME@SECONDS, e.g. phone_ring@30")
    if not 0 <= t <= story.duration:
        raise UserError(f"--event {text!r}: {t:g} s is outside the story (0 .. "
                        f"{story.duration:g} s)")
    if any(c.isspace() for c in name):
        raise UserError(f"--event {text!r}: an event name has no spaces")
    return t, name


def _live(story):
    """stdin reader thread + real-time pacing for ``--live`` (``director.live``)."""
    from director.live import LiveClock

    known = {e.event for e in story.interactive}
    clock = LiveClock(known, story.dt)
    clock.read_stdin()
    if known:
        print("director: live -- type an event and Enter: " + ", ".join(sorted(known)),
              file=sys.stderr)
    else:
        print("director: live -- this story declares no interactive events", file=sys.stderr)
    return clock


def live_printer(rec: dict) -> None:
    """Print the hpts trace's state changes and events as they happen (live runs)."""
    t = rec.get("t", 0.0)
    if "machine" in rec and "to" in rec:
        why = f" ({rec['why']})" if rec.get("why") else ""
        print(f"director: {t:5.1f} s  {rec.get('path', rec['machine'])}: {rec.get('from')} -> "
              f"{rec['to']}{why}", file=sys.stderr, flush=True)
    elif "event" in rec:
        print(f"director: {t:5.1f} s  event {_event_text(rec['event'], rec.get('args'))}",
              file=sys.stderr, flush=True)


def _event_text(name: str, args) -> str:
    """``scene(shop_walk)``, ``line(jean, Good evening. Just these, please., ...)``: an
    event with its arguments, each cut at 40 characters (the live printer's line)."""
    if not args:
        return str(name)
    items = args if isinstance(args, list) else [args]
    parts = [str(a) if len(str(a)) <= 40 else str(a)[:39] + "…" for a in items]
    return f"{name}({', '.join(parts)})"


def cmd_replay(args) -> int:
    from director.replay import Replay
    from director.video import parse_size

    usage = _usage_errors()
    try:
        folder = Path(args.folder)
        rp = Replay(folder, msaa=args.msaa)
        if not rp.rec.complete:  # a run stopped by an error: say so, replay what it has
            print(f"director: warning: {folder}: the run did not finish; replaying its "
                  f"{len(rp.rec)} recorded ticks", file=sys.stderr)
        size = parse_size(args.size) if args.size else (rp.story.render.width,
                                                         rp.story.render.height)
        fps = _fps(args.fps) or rp.story.render.fps
        rp.check_view(args.view)
        did = False
        if args.contact_sheet:
            out = rp.contact_sheet(folder / "contact_sheet.png", args.view)
            print(f"director: contact sheet {out}", file=sys.stderr)
            did = True
        if args.plots:
            from director.plots import write_plots

            outs = write_plots(rp.rec, folder / "plots")
            print(f"director: plots {', '.join(str(p) for p in outs)}", file=sys.stderr)
            did = True
        if args.rerun or args.rerun_spawn:
            did = _rerun(rp, folder, args) or did
        if args.out or not did:
            name = args.view.replace(":", "_")
            out = Path(args.out) if args.out else folder / f"{name}.mp4"
            n = rp.render(args.view, out, size, fps, args.overlay, progress=True)
            print(f"director: {n} frames of view {args.view} -> {out}", file=sys.stderr)
        rp.world.close()
    except UserError:
        raise
    except OSError as exc:  # an --out that is a file, no permission, disk full...
        raise _cannot_write(exc) from None  # (safe_io.UnsafeFileError: a DirectorError too)
    except usage as exc:
        raise UserError(str(exc)) from None
    return 0


if __name__ == "__main__":
    sys.exit(main())
