"""Benchmark: µs per step of the 4-point IBVS task, ``servo`` vs machinevision-toolbox and ViSP C++.

Peer 1: Peter Corke's machinevision-toolbox-python ``IBVS`` on its standard RVC3
example (Sec. 15.2.2): ``CentralCamera.Default`` (f = 8 mm, 10 µm pixels → 800 px,
1000×1000, principal point (500, 500)) at pose ``Trans(1, 1, −3)·Rz(0.6)``, four
points ``mkgrid(2, side=0.5, pose=Tz(3))``, desired image points ±200 px around
the principal point, λ = 0.08, exact depths.

Peer 2: ViSP C++ (``vpServo``, eye-in-hand, current interaction matrix, four
``vpFeaturePoint`` built from ``vpPoint::track``, the camera moved by
``vpExponentialMap::direct``) on the same problem: ``tools/bench/visp_ibvs.cpp``,
compiled on the fly (once, cached in the temp folder) when ``libvisp-dev``
(``pkg-config visp``) and a C++ compiler are present; otherwise the bench says so
and ``visp_ratio`` is null.  On Debian: ``apt-get install libvisp-dev``.

Ours solves the same problem with the public API: ``VisualTask(Points(P), s*,
gain=0.08)`` + ``Servo.compute`` + the pose update ``cMw ← move_camera(cMw, T, 1)``
(``= exp_se3(−T, 1)·cMw``, as ViSP's ``vpSimulatorCamera``; the toolbox applies
``pose ← pose·Delta(v)``, its first-order exponential), with the field-of-view
check on (image half-extent 500/800).  The laws are the same in normalised vs pixel
units, so the trajectories agree; the benchmark checks it.
All three run in the same process (ViSP: a child process timing itself), interleaved
run by run; each step is timed in process CPU time (on a shared machine wall-clock
time mostly measures the neighbours), the median over all steps is reported.
``corke_ratio`` = Corke's time / ours (higher is better), ``visp_ratio`` = our time /
ViSP's (lower is better).

    .venv/bin/python tools/bench/servo_bench.py [--runs 10] [--steps 200] [--json]
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bench_common import parse, parser, report  # noqa: E402

from servo.features import Points  # noqa: E402
from servo.law import Servo, VisualTask  # noqa: E402
from servo.se3 import inv, move_camera  # noqa: E402

F_PX = 800.0
PP = np.array([500.0, 500.0])
LAMBDA = 0.08


def corke_setup():
    from machinevisiontoolbox import IBVS, CentralCamera, mkgrid
    from spatialmath import SE3

    camera = CentralCamera.Default(pose=SE3.Trans(1, 1, -3) * SE3.Rz(0.6))
    P = mkgrid(2, side=0.5, pose=SE3.Tz(3))
    pd = 200 * np.array([[-1, -1, 1, 1], [-1, 1, 1, -1]]) + np.c_[camera.pp]
    ibvs = IBVS(camera, P=P, p_d=pd, lmbda=LAMBDA, graphics=False)
    return ibvs, P, pd, camera.pose.A.copy()


def corke_run(ibvs, steps):
    """Per-step wall times (s), camera positions, pixel error norms."""
    ibvs.init()
    times, pos, err = [], [], []
    with contextlib.redirect_stdout(io.StringIO()):
        for k in range(steps):
            t0 = time.process_time_ns()
            ibvs.step(k)
            times.append(1e-9 * (time.process_time_ns() - t0))
            pos.append(ibvs.camera.pose.t.copy())
            err.append(ibvs.history[-1].enorm)
    return np.array(times), np.array(pos), np.array(err)


def ours_setup(P, pd):
    s_star = ((np.asarray(pd, dtype=float).T - PP) / F_PX).reshape(-1)
    half = 500.0 / F_PX
    task = VisualTask(Points(np.asarray(P).T), s_star, gain=LAMBDA, image=(half, half))
    return Servo(task)


def ours_run(servo, wMc0, steps):
    cMw = inv(wMc0)
    times, pos, err = [], [], []
    for _ in range(steps):
        t0 = time.process_time_ns()
        r = servo.compute(cMw)
        cMw = move_camera(cMw, r.twist, 1.0)  # exp(−T·1) · cMw
        times.append(1e-9 * (time.process_time_ns() - t0))
        pos.append(inv(cMw)[:3, 3])
        err.append(F_PX * r.error_norm)  # pixels, as the toolbox reports it
    return np.array(times), np.array(pos), np.array(err)


VISP_SOURCE = Path(__file__).resolve().parent / "visp_ibvs.cpp"


def visp_binary() -> tuple[Path | None, str]:
    """The compiled ViSP peer and how it was found, or (None, why it is absent)."""
    cxx = shutil.which("c++") or shutil.which("g++") or shutil.which("clang++")
    if cxx is None:
        return None, "no C++ compiler (c++, g++ or clang++) on PATH"
    if shutil.which("pkg-config") is None:
        return None, "pkg-config is missing (needed to find libvisp-dev)"
    cfg = subprocess.run(
        ["pkg-config", "--cflags", "--libs", "visp"], capture_output=True, text=True
    )
    if cfg.returncode != 0:
        return None, "libvisp-dev is not installed (pkg-config visp failed)"
    flags = cfg.stdout.split()
    key = hashlib.sha256(VISP_SOURCE.read_bytes() + " ".join(flags).encode()).hexdigest()[:16]
    exe = Path(tempfile.gettempdir()) / f"servo_bench_visp_ibvs_{key}"
    if not exe.exists():
        tmp = exe.with_name(exe.name + f".{id(exe)}.tmp")
        build = subprocess.run(
            [cxx, "-O2", str(VISP_SOURCE), *flags, "-o", str(tmp)], capture_output=True, text=True
        )
        if build.returncode != 0:
            return None, "compiling visp_ibvs.cpp failed: " + build.stderr.strip()[-300:]
        tmp.replace(exe)
    return exe, "compiled"


def visp_run(exe: Path, wMc0, P, s_star, steps: int) -> dict:
    """One run of the ViSP peer (it times its own steps, in process CPU time)."""
    numbers = [LAMBDA, *np.asarray(wMc0)[:3].ravel(), *np.asarray(P).T.ravel(), *s_star]
    text = f"1 {int(steps)} " + " ".join(repr(float(v)) for v in numbers)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def run(runs: int = 10, steps: int = 200, visp: bool = True) -> dict:
    ibvs, P, pd, wMc0 = corke_setup()
    servo = ours_setup(P, pd)
    exe, visp_status = visp_binary() if visp else (None, "not requested (--no-visp)")
    ours_t, corke_t, visp_t = [], [], []
    vr = None
    for _ in range(runs):  # interleaved: all see the same machine load
        t, pos_c, err_c = corke_run(ibvs, steps)
        corke_t.append(t)
        t, pos_o, err_o = ours_run(servo, wMc0, steps)
        ours_t.append(t)
        if exe is not None:
            vr = visp_run(exe, wMc0, P, servo.task.s_star, steps)
            visp_t.append(vr["us_per_step"])
    us = float(np.median(np.concatenate(ours_t)) * 1e6)
    us_c = float(np.median(np.concatenate(corke_t)) * 1e6)
    us_v = float(np.median(visp_t)) if visp_t else None

    def first_below(err, tol=0.5):
        idx = np.nonzero(err < tol)[0]
        return int(idx[0]) if idx.size else None

    return {
        "us_per_step": round(us, 2),
        "corke_us_per_step": round(us_c, 2),
        "corke_ratio": round(us_c / us, 2),
        "runs": runs,
        "steps": steps,
        "ours_steps_to_0.5px": first_below(err_o),
        "corke_steps_to_0.5px": first_below(err_c),
        # Delta(v) (first order) vs the exact exponential differ on the large first steps;
        # both laws end at the same pose
        "final_camera_position_gap_m": float(np.linalg.norm(pos_o[-1] - pos_c[-1])),
        "visp_us_per_step": None if us_v is None else round(us_v, 2),
        "visp_ratio": None if us_v is None else round(us / us_v, 2),
        "visp_steps_to_0.5px": None if vr is None else vr["steps_to_0.5px"],
        "visp_final_camera_position_gap_m": None
        if vr is None
        else float(np.linalg.norm(pos_o[-1] - np.array(vr["final_camera_position"]))),
        "visp_version": None if vr is None else vr["visp_version"],
        "visp_status": visp_status,
    }


def main(argv=None) -> int:
    ap = parser(__doc__, runs=10, steps=200)
    ap.add_argument("--no-visp", action="store_true", help="do not measure ViSP C++")
    args = parse(ap, argv, positive=("runs", "steps"))
    res = run(args.runs, args.steps, visp=not args.no_visp)
    print(f"servo             : {res['us_per_step']:8.2f} µs/step")
    print(f"machinevision IBVS: {res['corke_us_per_step']:8.2f} µs/step")
    if res["visp_ratio"] is None:
        print(f"ViSP C++          : not measured -- {res['visp_status']}")
    else:
        print(f"ViSP {res['visp_version']} C++    : {res['visp_us_per_step']:8.2f} µs/step")
    print(f"corke_ratio       : {res['corke_ratio']:.1f}x faster than Corke's toolbox")
    if res["visp_ratio"] is not None:
        ratio = res["visp_ratio"]
        print(f"visp_ratio        : {ratio:.2f}x ViSP's time per step (lower is better)")
    gap = res["final_camera_position_gap_m"]
    print(
        f"same trajectory   : steps to 0.5 px {res['ours_steps_to_0.5px']} vs "
        f"{res['corke_steps_to_0.5px']} (Corke), final camera gap {gap:.1e} m"
    )
    if res["visp_ratio"] is not None:
        print(
            f"                    {res['visp_steps_to_0.5px']} (ViSP), final camera gap "
            f"{res['visp_final_camera_position_gap_m']:.1e} m"
        )
    report(res, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
