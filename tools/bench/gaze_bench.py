"""Benchmark: µs per step of the 10-DoF look-at task with joint-limit avoidance, vs pink.

Case (the reference measured for issue 4): human.urdf, ``middle_cervical_Y`` (neck
yaw) starting at 1.40 rad, a target 2 m from the eyes at 110° yaw (to the left),
10° elevation; λ = 5 /s, dt = 10 ms, precision ‖s − s*‖ < 1e-3.

* **ours** — :class:`servo.humanoid.gaze.GazeServo` on the chain with the per-axis
  joint-limit method (eq 3.13–3.15) and the URDF's velocity limits;
* **plain** — the same servo, plain pseudo-inverse (no limits, no guard, no velocity
  scaling): how far it overshoots;
* **pink** — pin-pink's QP differential IK (solver daqp) with a custom
  ``pink.tasks.Task`` for the same image point (error s − s*, Jacobian H = L·J of the
  eyes frame, task gain α = λ·dt so both decrease the error at the same rate), its
  default configuration and velocity limits, on a Pinocchio model reduced to the
  chain's joints (every other joint locked).

Two chains: the 10-DoF one (lumbar 2, thorax 3, neck 3, eyes 2: the headline keys
``us_per_step``, ``pink_ratio``, ``steps``, ``max_violation_rad``,
``plain_pinv_violation_rad``) and the 8-DoF one with the eyes locked (the reference's
probe: there the neck must turn further and the plain pseudo-inverse crosses its limit
— ``plain_pinv_violation_rad_8dof``, 0.034 rad measured here, the issue says ≈ 0.05; on
10 DoF the eyes take part of the turn and the plain pseudo-inverse stays inside, 0.0).
``overshoot_case`` names the chain where the plain pseudo-inverse overshoots most; the
last lines printed say so.  Time per step includes the kinematics of the step (ours:
one pass over the eyes' supporting joints; pink: ``Configuration.update``).  It is the
process CPU time (``time.process_time_ns``) of each step: on a shared machine
wall-clock time mostly measures the neighbours.  Runs are interleaved; the median over
all steps of all runs is reported (``us_per_step``; ``us_per_step_best_run``: the
lowest median of one run).  A fixed reference is timed after each run in the same
process: Pinocchio's eyes Jacobian (``computeFrameJacobian``, LOCAL — the one kinematic
call of our step) in a loop, ``ref_us_per_call``; ``ref_ratio`` = ``us_per_step`` /
``ref_us_per_call``, the step as a number of those calls, which a shared machine's
load changes much less than the step time itself.

    .venv/bin/python tools/bench/gaze_bench.py [--runs 5] [--steps 300] [--json]
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import pinocchio as pin  # noqa: E402
from _bench_common import parse, parser, report  # noqa: E402

from servo.features import Point  # noqa: E402
from servo.humanoid.gaze import GazeServo, look_at_point  # noqa: E402
from servo.humanoid.limits import PerAxisLimits, violation  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.law import TaskStatus  # noqa: E402

LAMBDA = 5.0
DT = 0.01
PRECISION = 1e-3


def reference_case(h):
    q0 = h.q_neutral.copy()
    q0[h.q_index("middle_cervical_Y")] = 1.40
    p = h.eyes_pose(h.q_neutral)[:3, 3]
    y, e = np.deg2rad(110.0), np.deg2rad(10.0)  # human.urdf: X forward, Y up, Z right
    return q0, p + 2.0 * np.array([np.cos(e) * np.cos(y), np.sin(e), -np.cos(e) * np.sin(y)])


def image_error(h, q_full, target) -> float:
    """‖s − s*‖ of the image point, measured the same way for every contender."""
    return float(np.linalg.norm(Point(target).value(np.linalg.inv(h.eyes_pose(q_full)))))


def run_ours(h, chain, q0, target, steps, limits, plain=False):
    servo = GazeServo(
        h,
        chain,
        look_at_point(target, precision=PRECISION),
        gain=LAMBDA,
        limits=None if plain else limits,
        hard_limits=not plain,
        respect_velocity_limits=not plain,
        stall_time=None,
    )
    c = servo.chain
    q, times, worst, done = q0.copy(), [], 0.0, None
    for k in range(steps):
        t0 = time.process_time_ns()
        q, st, _ = servo.step(q, DT, k * DT)
        times.append(time.process_time_ns() - t0)
        worst = max(worst, float(violation(c.get(q), c.lower, c.upper).max()))
        if done is None and st is TaskStatus.CONVERGED:
            done = k + 1
        if st is TaskStatus.IMPOSSIBLE:
            break
    return {
        "times": times,
        "ref": reference_times(h, q0, steps),
        "worst": worst,
        "steps": done,
        "q": q,
        "error": image_error(h, q, target),
    }


def reference_times(h, q, n):
    """The fixed reference: ``n`` calls of Pinocchio's eyes Jacobian (LOCAL; the one
    kinematic call of our step), timed one by one in a loop, to read a step time as a
    number of those calls (a ratio that a neighbour's load changes much less)."""
    model, data, fid, local = h.model, h.data, h.eyes_frame_id, pin.LOCAL
    clock, out = time.process_time_ns, []
    for _ in range(n):
        t0 = clock()
        pin.computeFrameJacobian(model, data, q, fid, local)
        out.append(clock() - t0)
    return out


class ImagePointTask:
    """Factory of the pink task (pink imported lazily: it is a dev dependency)."""

    @staticmethod
    def make(target):
        import pink

        class _Task(pink.tasks.Task):
            """Image point of ``target`` in the eyes: e = s − s* (s* = 0), J = L·J_eyes."""

            def __init__(self, gain):
                super().__init__(cost=1.0, gain=gain)
                self.target = np.asarray(target, dtype=float)

            def _point(self, configuration):
                oMe = configuration.get_transform_frame_to_world("eyes").homogeneous
                R, p = oMe[:3, :3], oMe[:3, 3]
                return R.T @ (self.target - p)

            def compute_error(self, configuration):
                P = self._point(configuration)
                return P[:2] / P[2]

            def compute_jacobian(self, configuration):
                P = self._point(configuration)
                x, y, iz = P[0] / P[2], P[1] / P[2], 1.0 / P[2]
                L = np.array(
                    [
                        [-iz, 0.0, x * iz, x * y, -(1 + x * x), y],
                        [0.0, -iz, y * iz, 1 + y * y, -x * y, -x],
                    ]
                )
                return L @ configuration.get_frame_jacobian("eyes")

            def __repr__(self):
                return "ImagePointTask"

        return _Task(gain=LAMBDA * DT)


def pink_setup(h, chain, q0):
    keep = set(chain.joint_names)
    lock = [h.joint_id(n) for n in h.joint_names if n not in keep]
    red = pin.buildReducedModel(h.model, lock, q0)
    names = list(red.names[1:])
    order = np.array([h.q_index(n) for n in names])
    return red, order


def run_pink(h, chain, q0, target, steps):
    import pink

    # pink logs a warning on every step once a joint sits within 1e-6 rad past its limit
    logging.getLogger().setLevel(logging.ERROR)

    red, order = pink_setup(h, chain, q0)
    task = ImagePointTask.make(target)
    conf = pink.Configuration(red, red.createData(), q0[order].copy())
    lo, hi = red.lowerPositionLimit, red.upperPositionLimit
    q_full = q0.copy()
    times, worst, done = [], 0.0, None
    for k in range(steps):
        t0 = time.process_time_ns()
        v = pink.solve_ik(conf, [task], DT, solver="daqp", safety_break=False)
        conf.integrate_inplace(v, DT)
        times.append(time.process_time_ns() - t0)
        qr = conf.q
        worst = max(worst, float(violation(qr, lo, hi).max()))
        if done is None:
            q_full[order] = qr
            if image_error(h, q_full, target) < PRECISION:
                done = k + 1
    q_full[order] = conf.q
    return {"times": times, "worst": worst, "steps": done, "error": image_error(h, q_full, target)}


def run(runs: int = 5, steps: int = 300) -> dict:
    h = load_humanoid()
    q0, target = reference_case(h)
    chains = {
        "10dof": h.chain("10dof"),
        "8dof": h.chain(list(h.chain("10dof").joint_names[:8])),
    }
    out: dict = {}
    for label, chain in chains.items():
        ours_t, pink_t, ref_t, run_us = [], [], [], []
        ours = pk = None
        for _ in range(runs):  # interleaved
            ours = run_ours(h, chain, q0, target, steps, PerAxisLimits())
            pk = run_pink(h, chain, q0, target, steps)
            ours_t += ours["times"]
            ref_t += ours["ref"]
            pink_t += pk["times"]
            run_us.append(1e-3 * float(np.median(ours["times"])))
        plain = run_ours(h, chain, q0, target, steps, None, plain=True)
        us, pus = 1e-3 * float(np.median(ours_t)), 1e-3 * float(np.median(pink_t))
        rus = 1e-3 * float(np.median(ref_t))
        out[label] = {
            "dof": chain.n,
            "us_per_step": round(us, 2),
            "us_per_step_best_run": round(min(run_us), 2),
            "ref_us_per_call": round(rus, 2),
            "ref_ratio": round(us / rus, 2),
            "pink_us_per_step": round(pus, 2),
            "pink_ratio": round(pus / us, 2),
            "steps": ours["steps"],
            "pink_steps": pk["steps"],
            "max_violation_rad": round(ours["worst"], 6),
            "pink_max_violation_rad": round(pk["worst"], 6),
            "plain_pinv_violation_rad": round(plain["worst"], 6),
            "plain_steps": plain["steps"],
            "final_image_error": float(f"{ours['error']:.3g}"),
            "pink_final_image_error": float(f"{pk['error']:.3g}"),
        }
    # Headline = the 10-DoF case (the task).  Its plain pseudo-inverse does not
    # cross a limit (the eyes take part of the turn); the reference overshoot
    # (≈ 0.05 rad) is the 8-DoF case, eyes locked: reported next to it, never hidden.
    head = dict(out["10dof"])
    head["plain_pinv_violation_rad_8dof"] = out["8dof"]["plain_pinv_violation_rad"]
    head["max_violation_rad_8dof"] = out["8dof"]["max_violation_rad"]
    head["overshoot_case"] = max(out, key=lambda k: out[k]["plain_pinv_violation_rad"])
    head["chains"] = out
    return head


def main(argv=None) -> int:
    args = parse(parser(__doc__, runs=5, steps=300), argv, positive=("runs", "steps"))
    res = run(args.runs, args.steps)
    for label, r in res["chains"].items():
        print(f"{label} ({r['dof']} DoF)")
        print(
            f"  ours (per-axis limits): {r['us_per_step']:8.2f} µs/step, "
            f"{r['steps']} steps, worst violation {r['max_violation_rad']:.4f} rad"
        )
        print(
            f"  pink (daqp)           : {r['pink_us_per_step']:8.2f} µs/step, "
            f"{r['pink_steps']} steps, worst violation {r['pink_max_violation_rad']:.4f} rad"
        )
        print(
            f"  plain pseudo-inverse  : {r['plain_steps']} steps, "
            f"worst violation {r['plain_pinv_violation_rad']:.4f} rad"
        )
        print(f"  ratio                 : {r['pink_ratio']:.1f}x faster than pink")
        print(
            f"  reference             : {r['ref_us_per_call']:8.2f} µs per Pinocchio eyes "
            f"Jacobian call (a loop): a step costs {r['ref_ratio']:.1f} of them "
            f"(best run {r['us_per_step_best_run']:.2f} µs/step)"
        )
    case = res["overshoot_case"]
    o = res["chains"][case]
    print(
        f"headline (10dof): plain_pinv_violation_rad {res['plain_pinv_violation_rad']:.4f} "
        "(the eyes take part of the turn, no joint crosses its limit there)"
    )
    print(
        f"the overshoot the avoidance prevents shows on {case} ({o['dof']} DoF"
        + (", eyes locked" if case == "8dof" else "")
        + f"): plain pseudo-inverse {o['plain_pinv_violation_rad']:.4f} rad past the limit, "
        f"ours {o['max_violation_rad']:.4f} rad"
    )
    report(res, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
