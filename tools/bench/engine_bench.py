"""Engine benchmark (issue 5 §7): simulation speed and director's-cut render speed.

``NAME_sim_speed`` -- simulated seconds per wall second of each story of
:data:`SIM_STORIES` (``museum`` >= 50x real time, issue 12; ``dialogue`` >= 20x, issue 8;
``street`` >= 5x with its two attentive characters' eye renders and saliency maps at 5 Hz,
issue 9; ``night_grocery`` >= 5x, issue 10), no rendering, recording written; beside it
``NAME_sim_speed_cpu`` (per CPU second: what a shared machine can compare),
``NAME_cpu_s_per_sim_s`` and ``NAME_tick_ms`` (the per-phase breakdown, below).
``--stories`` picks some of them.  ``sim_speed`` / ``sim_speed_dialogue`` are the
museum's and the dialogue's (the keys of the first version); peer of the museum in the
same process: the same behaviours on hpts's stub host (no servo, no humanoid), i.e. the
cost of hpts alone (``hpts_only_speed``).

``render_fps`` -- frames per second of the museum's director's cut at 640x360 (the
live camera, actors posed from the recording; target >= 25); peers in the same
process: the same frames with the actors hidden (the cost of the humans), and the
same frames through pyrender's own renderer as shipped (4x MSAA, depth read back,
uniforms looked up per draw: ``Renderer(lean=False)``), i.e. what
``director.render.LeanPyrenderer`` saves.

``film_fps`` -- the same cut rendered **and encoded** to MP4 (``--film-seconds`` of
it), frames per wall second, with the MP4 writer in its background thread; peer:
the writer in the rendering thread (``FrameWriter(threaded=False)``).

``night_grocery_render_fps`` (``--grocery``, or ``--grocery-render`` alone) -- the
night grocery's cut at 640x360 (issue 10: >= 25 fps), its story's 4x MSAA, per wall
and per CPU second (``_cpu``); peers in the same process: single-sample (``_msaa0``)
and pyrender's own renderer (``_pyrender``); ``night_grocery_film_fps`` (``_msaa0``):
its first ``--film-seconds`` rendered and encoded to MP4.

Each measure is the best of ``--repeat`` runs (the machine is shared: the load
average before and after is printed and put in the JSON).

    .venv/bin/python tools/bench/engine_bench.py [--json] [--frames 200] [--repeat 3]
                                                 [--sim-only] [--stories museum ...]

The simulation's tick is broken down by phase (``director.engine.PHASES``: world,
hpts, quality -- the shot-quality perception of every camera --, recording -- the
tick's snapshot and the recording writer --, cameras, actors, bridge, perception), ms
per tick and share, timed by the engine itself (``Engine(profile=True)``), and put in
the JSON as ``NAME_tick_ms``;
``--cpu-phases`` times them in CPU time (``Engine.phase_clock = time.process_time``).

``--live`` -- the street and the night grocery played live (``--live-seconds`` each,
real-time pacing by ``director.live.LiveClock``, the phone typed in at 20 s): ticks
per second held, late ticks (more than one tick behind real time) and the worst lag.

``--quality`` -- the cost of the shot-quality perception of every camera
(``director/shot_quality.py``, issue 8): CPU seconds of the museum and the dialogue
(``--quality-seconds`` of each, recording included) with it, peer in the same process:
the same ticks with it switched off; the ratio must stay well above 0.5 (four cameras
of quality perception must not halve the speed).

With ``--json`` the last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
MUSEUM = ROOT / "stories" / "museum" / "story.yaml"
DIALOGUE = ROOT / "stories" / "dialogue" / "story.yaml"  # issue 8: three cameras, two actors


#: the stories the simulation is measured on: JSON key prefix -> (story file, Engine
#: keywords, target in x real time from the issues).  The night grocery plays its longest
#: path (the phone ringing at 74 s, the chat's last line, with the mistress calling); the
#: street runs its two attentive characters' eye renders and saliency maps at 5 Hz each
#: (issue 9).
SIM_STORIES = {
    "museum": (MUSEUM, {}, 50.0),  # issue 12 (issue 8: >= 20)
    "dialogue": (DIALOGUE, {}, 20.0),  # issue 8
    "street": (ROOT / "stories" / "street" / "story.yaml", {}, 5.0),  # issue 9
    "night_grocery": (ROOT / "stories" / "night_grocery" / "story.yaml",
                      {"params": {"mistress": True}, "user_events": [(74.0, "phone_ring")]},
                      5.0),  # issue 10
}


def sim_speed(story, folder: Path, repeat: int, cpu_phases: bool = False,
              **engine_kw) -> tuple[float, float, dict]:
    """(sim_speed, wall seconds, per-phase ms per tick) of the best run, recording
    included (actor bodies are posed only by the render pass, so the simulation does
    not build them).  The phases (``director.engine.PHASES``) are timed by the
    engine itself (``Engine(profile=True)``: a few clock reads per tick); ``cpu_s`` in
    the phases is the best run's CPU time (``time.process_time``), load included
    (the engine is built before the clock starts: loading is not simulating)."""
    from director.engine import Engine

    best, phases = None, {}
    for k in range(repeat):
        eng = Engine(story, bodies=False, profile=True, **engine_kw)  # bodies: only for films
        if cpu_phases:  # the phases in CPU seconds (a loaded machine inflates wall time)
            eng.phase_clock = time.process_time
        t0, c0 = time.perf_counter(), time.process_time()
        simulated = eng.run(folder / f"run{k}").duration  # film.end_on may end it early
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if best is None or wall < best:
            best = wall
            phases = {p: 1000 * s / max(1, eng.tick) for p, s in eng.phases.items()}
            phases["cpu_s"] = cpu
            phases["simulated_s"] = simulated
    return phases["simulated_s"] / best, best, phases


def sim_all(names, folder: Path, repeat: int, cpu_phases: bool = False) -> dict:
    """Every story of ``names`` (keys of :data:`SIM_STORIES`): prints its speed (wall and
    per CPU second), CPU seconds per simulated second and the per-phase breakdown of a
    tick; returns the JSON keys ``NAME_sim_speed`` (simulated s per wall s, best run),
    ``NAME_sim_speed_cpu`` (per CPU s), ``NAME_cpu_s_per_sim_s``, ``NAME_tick_ms``."""
    from director.story import load_story

    res = {}
    for name in names:
        path, kw, target = SIM_STORIES[name]
        story = load_story(path)
        speed, wall, phases = sim_speed(story, folder / name, repeat, cpu_phases, **kw)
        cpu = phases.pop("cpu_s")
        simulated = phases.pop("simulated_s")
        tick_ms = sum(phases.values())
        print(f"{name:<14} {speed:6.1f}x real time ({simulated:g} s in {wall:.2f} s), "
              f"{simulated / cpu:6.1f}x per CPU s ({cpu / simulated:.3f} CPU s per "
              f"simulated s); target >= {target:g}")
        print(f"    per tick {tick_ms:.2f} ms of {1000 * story.dt:g} ms simulated "
              f"({len(story.actors)} actors, {len(story.cameras)} cameras): " + ", ".join(
                  f"{p} {ms:.2f} ({100 * ms / max(tick_ms, 1e-12):.0f} %)"
                  for p, ms in phases.items()))
        res.update({f"{name}_sim_speed": speed, f"{name}_sim_speed_cpu": simulated / cpu,
                    f"{name}_cpu_s_per_sim_s": cpu / simulated,
                    f"{name}_sim_wall_s": wall, f"{name}_tick_ms": phases,
                    f"{name}_target": target})
    return res


def stub_speed(story, repeat: int) -> float:
    """The peer: the story's behaviours on the stub host (hpts alone)."""
    from hpts.compiler import compile_files
    from hpts.runtime import Runtime
    from hpts.stubhost import StubHost

    prog = compile_files(sorted({b.file for b in story.behaviours}))
    best = None
    for _ in range(repeat):
        rt = Runtime(prog, StubHost(), story.dt, seed=story.seed)
        for b in story.behaviours:
            args = dict(b.args)
            params = [p.name for p in prog.machines[b.machine].params]
            if b.agent and params[0] not in args:
                args[params[0]] = b.agent
            rt.launch(b.machine, args)
        t0 = time.perf_counter()
        for _ in range(story.ticks):
            rt.step()
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    return story.duration / best


def render_fps(folder: Path, frames: int, repeat: int, hide_actors: bool = False,
               lean: bool = True) -> float:
    return render_speed(folder, frames, repeat, hide_actors, lean)[0]


def render_speed(folder: Path, frames: int, repeat: int, hide_actors: bool = False,
                 lean: bool = True, msaa: int | None = None) -> tuple[float, float]:
    """(frames per wall second, frames per CPU second) of the cut at 640x360, ``frames``
    frames spread over the film, best of ``repeat``; ``msaa`` default the story's."""
    from director.render import Renderer, set_renderer
    from director.replay import Replay

    rp = Replay(folder, msaa=msaa)
    if not lean:  # the peer: pyrender's own renderer (set before the world's first frame)
        set_renderer(rp.world, Renderer(rp.world, lean=False))
    idx = rp.frame_indices(25.0)
    step = max(1, len(idx) // frames)
    sel = idx[::step][:frames]
    if hide_actors:
        for o in rp.world.objects.values():
            if o.kind == "actor":
                o.visible = False
    rp.frame("cut", sel[0], (640, 360))
    best = best_cpu = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        for i in sel:
            if hide_actors:
                rp.set_tick(i)
                for o in rp.world.objects.values():
                    if o.kind == "actor":
                        o.visible = False
            rp.frame("cut", i, (640, 360))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best = wall if best is None else min(best, wall)
        best_cpu = cpu if best_cpu is None else min(best_cpu, cpu)
    rp.world.close()
    return len(sel) / best, len(sel) / best_cpu


def film_fps(folder: Path, seconds: float, repeat: int, threaded: bool = True,
             msaa: int | None = None) -> float:
    """Frames per wall second of the cut rendered and encoded to MP4 (first
    ``seconds`` of the film), as ``Replay.render`` does."""
    from director.replay import Replay
    from director.video import FrameWriter

    rp = Replay(folder, msaa=msaa)
    idx = rp.frame_indices(25.0, end=seconds)
    rp.frame("cut", idx[0], (640, 360))
    best = None
    for k in range(repeat):
        t0 = time.perf_counter()
        with FrameWriter(folder / f"film{k}.mp4", 25.0, threaded=threaded) as fw:
            for i in idx:
                fw.append(rp.frame("cut", i, (640, 360)))
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    rp.world.close()
    return len(idx) / best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cpu-phases", action="store_true",
                    help="time the per-phase breakdown in CPU time (time.process_time)")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--film-seconds", type=float, default=8.0)
    ap.add_argument("--sim-only", action="store_true",
                    help="the simulation and its per-phase breakdown only (no rendering)")
    ap.add_argument("--stories", nargs="+", choices=list(SIM_STORIES),
                    default=list(SIM_STORIES),
                    help="the stories whose simulation is measured (default: all four)")
    ap.add_argument("--street", action="store_true",
                    help="also the street story's perception (street_perception)")
    ap.add_argument("--quality", action="store_true",
                    help="only the cost of the shot-quality perception (museum, dialogue)")
    ap.add_argument("--quality-seconds", type=float, default=8.0)
    ap.add_argument("--grocery", action="store_true",
                    help="also the night grocery (issue 10): sim speed and cut fps")
    ap.add_argument("--grocery-render", action="store_true",
                    help="only the night grocery's cut (issue 10): render fps (story msaa, "
                         "single-sample, pyrender's own renderer) and film fps")
    ap.add_argument("--live", action="store_true",
                    help="only the live runs (real-time pacing, the phone typed in): the "
                         "street and the night grocery, late ticks and worst lag")
    ap.add_argument("--live-seconds", type=float, default=40.0,
                    help="seconds of each story played live (default 40)")
    a = ap.parse_args(argv)
    if a.frames < 1 or a.repeat < 1 or not a.film_seconds > 0:
        ap.error("--frames and --repeat must be >= 1, --film-seconds > 0")
    from director.story import load_story

    load_before = os.getloadavg()[0]
    if a.grocery_render:
        res = {**grocery_render(a.frames, a.repeat, a.film_seconds),
               "load_before": load_before, "load_after": os.getloadavg()[0]}
        print(f"load average (1 min) before {load_before:.1f}, after {res['load_after']:.1f} "
              f"on {os.cpu_count()} cores")
        if a.json:
            print(json.dumps(res))
        return 0
    if a.live:
        res = {"live": {n: live_hold(n, a.live_seconds) for n in ("street", "night_grocery")},
               "load_before": load_before, "load_after": os.getloadavg()[0]}
        if a.json:
            print(json.dumps(res))
        return 0
    if a.quality:
        res = {"quality": quality_cost(a.quality_seconds, a.repeat),
               "load_before": load_before, "load_after": os.getloadavg()[0]}
        if a.json:
            print(json.dumps(res))
        return 0
    story = load_story(MUSEUM)
    names = list(a.stories) if a.sim_only else list(dict.fromkeys(["museum"] + a.stories))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sims = sim_all(names, tmp, a.repeat, a.cpu_phases)
        # the keys of the first version of this benchmark (museum, dialogue)
        legacy = {}
        if "museum" in names:
            stub = stub_speed(story, a.repeat)
            legacy = {"sim_speed": sims["museum_sim_speed"],
                      "sim_wall_s": sims["museum_sim_wall_s"],
                      "sim_cpu_s": sims["museum_cpu_s_per_sim_s"] * story.duration,
                      "tick_ms": sims["museum_tick_ms"], "hpts_only_speed": stub}
            print(f"museum peer hpts-only (its behaviours on hpts's stub host): {stub:.0f}x, "
                  f"ratio engine/hpts {sims['museum_sim_speed'] / stub:.3f}")
        if "dialogue" in names:
            legacy.update({"sim_speed_dialogue": sims["dialogue_sim_speed"],
                           "sim_wall_s_dialogue": sims["dialogue_sim_wall_s"]})
        if a.sim_only:
            load_after = os.getloadavg()[0]
            print(f"load average (1 min) before {load_before:.1f}, after {load_after:.1f} "
                  f"on {os.cpu_count()} cores")
            res = {**sims, **legacy, "load_before": load_before, "load_after": load_after,
                   # the legacy key names the museum only when it was measured
                   "story": ("stories/museum/story.yaml" if "museum" in names
                             else str(SIM_STORIES[names[0]][0].relative_to(ROOT))),
                   "stories": [str(SIM_STORIES[n][0].relative_to(ROOT)) for n in names]}
            if a.json:
                print(json.dumps(res))
            return 0
        fps = render_fps(tmp / "museum" / "run0", a.frames, a.repeat)
        fps_bare = render_fps(tmp / "museum" / "run0", a.frames, a.repeat, hide_actors=True)
        fps_stock = render_fps(tmp / "museum" / "run0", a.frames, a.repeat, lean=False)
        print(f"render_fps {fps:7.1f} fps at 640x360 (target >= 25)   peers: without actors "
              f"{fps_bare:.1f} fps (ratio {fps / fps_bare:.2f}), pyrender's own renderer "
              f"{fps_stock:.1f} fps (speed-up {fps / fps_stock:.2f}x)")
        film = film_fps(tmp / "museum" / "run0", a.film_seconds, a.repeat)
        film_sync = film_fps(tmp / "museum" / "run0", a.film_seconds, a.repeat, threaded=False)
        print(f"film_fps   {film:7.1f} fps rendered + encoded to MP4   peer writer in the "
              f"render thread: {film_sync:.1f} fps  ratio {film / film_sync:.2f}")
    extra = grocery(sims["museum_sim_speed"], a.frames, a.repeat) if a.grocery else {}
    load_after = os.getloadavg()[0]
    print(f"load average (1 min) before {load_before:.1f}, after {load_after:.1f} "
          f"on {os.cpu_count()} cores")
    res = {**extra, **sims, **legacy,
           "render_fps": fps, "render_fps_no_actors": fps_bare,
           "render_fps_pyrender": fps_stock, "film_fps": film,
           "film_fps_sync_writer": film_sync, "frames": a.frames,
           "load_before": load_before, "load_after": load_after,
           "story": "stories/museum/story.yaml", "size": [640, 360]}
    if a.street:
        res["street"] = street_perception(repeat=a.repeat)
    if a.json:
        print(json.dumps(res))
    return 0


def quality_cost(seconds: float, repeat: int) -> dict:
    """CPU seconds of ``seconds`` of the museum and the dialogue with and without the
    shot-quality perception (best of ``repeat``, alternated), and their ratio."""
    from director.engine import Engine
    from director.story import load_story

    out = {}
    for name, path in (("museum", MUSEUM), ("dialogue", DIALOGUE)):
        story = load_story(path)
        best = {True: None, False: None}
        for _ in range(repeat):
            for on in (True, False):
                eng = Engine(story, duration=seconds, bodies=False)
                if not on:
                    eng.quality.step = lambda t, dt: {}
                c0 = time.process_time()
                for _k in range(eng.n_ticks):
                    eng.step()
                cpu = time.process_time() - c0
                best[on] = cpu if best[on] is None else min(best[on], cpu)
        ratio = best[False] / best[True]
        print(f"quality    {name:<9} {seconds / best[True]:6.1f}x real time per CPU s with "
              f"shot quality on {len(story.cameras)} cameras, peer without: "
              f"{seconds / best[False]:.1f}x  speed ratio {ratio:.3f}")
        out[name] = {"cpu_s_with": best[True], "cpu_s_without": best[False],
                     "speed_ratio": ratio, "cameras": len(story.cameras)}
    return out


def street_perception(duration: float = 12.0, repeat: int = 1) -> dict:
    """The street story (issue 9 §Performance): simulated seconds per wall second with
    its two attentive characters computing eye renders and saliency maps at 5 Hz each
    (target >= 5x), peer in the same process: the same story with perception off; and
    the refixation rate (fixations of an object fixated in the last 10 s / fixations)
    with and without visual memory: the share of saliency maps whose strongest
    fixation is an object the actor looked at less than 10 s before."""
    from director.engine import Engine
    from director.story import load_story

    story = load_story(ROOT / "stories" / "street" / "story.yaml")

    def play(perception: bool = True, memory: bool = True):
        best, stats = None, {}
        for _ in range(repeat):
            eng = Engine(story, duration=duration, bodies=False)
            if not perception:
                eng.perception.visions.clear()
            if not memory:
                for v in eng.perception.visions.values():
                    v.memory = None
            t0 = time.perf_counter()
            for _k in range(eng.n_ticks):
                eng.step()
            wall = time.perf_counter() - t0
            eng.perception.close()
            best = wall if best is None else min(best, wall)
            stats = {n: (v.n_maps, v.n_map_refix)
                     for n, v in eng.perception.visions.items()}
        fx = sum(a for a, _ in stats.values())
        rf = sum(b for _, b in stats.values())
        return duration / best, (rf / fx if fx else None), eng.perception.captures

    on, refix_mem, captures = play()
    off, _, _ = play(perception=False)
    _, refix_nomem, _ = play(memory=False)
    print(f"street     {on:7.2f}x real time with perception ({captures} eye renders + maps, "
          f"target >= 5)   peer without perception: {off:.2f}x  ratio {on / off:.2f}; "
          f"refixation rate with memory {refix_mem}, without {refix_nomem}")
    return {"street_speed": on, "street_speed_no_perception": off, "eye_captures": captures,
            "refixation_rate_memory": refix_mem, "refixation_rate_no_memory": refix_nomem,
            "duration": duration}
GROCERY = ROOT / "stories" / "night_grocery" / "story.yaml"


def live_hold(name: str, seconds: float, phone_at: float = 20.0) -> dict:
    """``director run --live`` of a story for ``seconds`` (issue 9: the street holds
    real time; issue 10: the night grocery holds 25 ticks a second with the phone
    typed in): the engine paced by :class:`director.live.LiveClock`, the story's first
    interactive event (``phone_ring``) typed ``phone_at`` wall seconds after the first
    tick by a typist thread; returns the clock's stats (late ticks: more than one tick
    behind real time) and the simulated time the event was stamped at."""
    import threading

    from director.engine import Engine
    from director.live import LiveClock
    from director.story import load_story

    story = load_story(ROOT / "stories" / name / "story.yaml")
    known = [e.event for e in story.interactive]
    clock = LiveClock(known, story.dt, say=lambda msg: None)
    eng = Engine(story, duration=min(seconds, story.duration), bodies=False,
                 event_source=clock.source)
    if known:
        def typist():
            while clock.start is None:
                time.sleep(0.005)
            time.sleep(max(0.0, clock.start + phone_at - time.perf_counter()))
            clock.type(known[0])

        threading.Thread(target=typist, daemon=True).start()
    with tempfile.TemporaryDirectory() as tmp:
        eng.run(Path(tmp) / "live", pace=clock.pace)
        stamped = [t for t, _n in eng.user_events]
    st = clock.stats()
    st["typed"] = known[0] if known else None
    st["stamped"] = stamped
    print(f"live       {name:<13} {st['ticks']} ticks at {st['tick_rate']:.2f}/s (story "
          f"{st['target_rate']:g}/s), {st['late_ticks']} late by more than a tick, worst "
          f"{st['max_behind_ms']:.0f} ms behind" + (f"; {known[0]} typed at {phone_at:g} s"
                                                    if known else ""))
    return st


def grocery(museum_speed: float, frames: int, repeat: int) -> dict:
    """The night grocery (issue 10: >= 5x real time without rendering, the cut at
    >= 25 fps at 640x360), the phone ringing at 74 s with the mistress calling (its
    longest path), side by side with the museum's speed measured above."""
    from director.engine import Engine
    from director.story import load_story

    story = load_story(GROCERY)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        best = None
        for k in range(repeat):
            eng = Engine(story, bodies=False, params={"mistress": True},
                         user_events=[(74.0, "phone_ring")])
            t0 = time.perf_counter()
            simulated = eng.run(tmp / f"g{k}").duration  # film.end_on may end it early
            wall = time.perf_counter() - t0
            best = wall if best is None else min(best, wall)
        speed = simulated / best
        fps = render_fps(tmp / "g0", frames, repeat)
        cut = grocery_cut(tmp / "g0", frames, repeat, film_seconds=8.0)
    print(f"grocery    {speed:7.1f}x real time  ({simulated:g} s in {best:.2f} s; target "
          f">= 5)   ratio grocery/museum {speed / museum_speed:.2f}; cut {fps:.1f} fps at "
          f"640x360 (target >= 25)")
    return {"grocery_sim_speed": speed, "grocery_sim_wall_s": best, "grocery_render_fps": fps,
            **cut}


def grocery_render(frames: int, repeat: int, film_seconds: float) -> dict:
    """``--grocery-render``: the night grocery played once (default parameters, the
    phone ringing at 73 s, as ``make demo``), then its cut measured (:func:`grocery_cut`)."""
    from director.engine import Engine
    from director.story import load_story

    story = load_story(GROCERY)
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "g0"
        Engine(story, bodies=False, user_events=[(73.0, "phone_ring")]).run(run)
        return grocery_cut(run, frames, repeat, film_seconds)


def grocery_cut(run: Path, frames: int, repeat: int, film_seconds: float) -> dict:
    """The night grocery's director's cut at 640x360 (issue 10: >= 25 fps):
    ``night_grocery_render_fps`` (the story's msaa, 4x), per wall and per CPU second,
    side by side with the same frames single-sample (``_msaa0``) and through pyrender's
    own renderer as shipped (``_pyrender``: every light everywhere, 4x MSAA); and
    ``night_grocery_film_fps``, its first ``film_seconds`` rendered and encoded to MP4."""
    fps, cpu = render_speed(run, frames, repeat)
    fps0, cpu0 = render_speed(run, frames, repeat, msaa=0)
    stock, stock_cpu = render_speed(run, frames, repeat, lean=False)
    film = film_fps(run, film_seconds, repeat)
    film0 = film_fps(run, film_seconds, repeat, msaa=0)
    print(f"grocery cut {fps:6.1f} fps at 640x360, 4x MSAA ({cpu:.1f} per CPU second; "
          f"target >= 25)   single-sample {fps0:.1f} ({cpu0:.1f} per CPU s)   pyrender's own "
          f"{stock:.1f} ({stock_cpu:.1f} per CPU s; speed-up {fps / stock:.2f}x)")
    print(f"grocery film {film:6.1f} fps rendered + encoded to MP4, 4x MSAA   "
          f"single-sample {film0:.1f}")
    return {"night_grocery_render_fps": fps, "night_grocery_render_fps_cpu": cpu,
            "night_grocery_render_fps_msaa0": fps0, "night_grocery_render_fps_msaa0_cpu": cpu0,
            "night_grocery_render_fps_pyrender": stock,
            "night_grocery_render_fps_pyrender_cpu": stock_cpu,
            "night_grocery_film_fps": film, "night_grocery_film_fps_msaa0": film0}


if __name__ == "__main__":
    sys.exit(main())
