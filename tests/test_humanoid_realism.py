"""Realism (thesis §3.6): rest posture, eye–head coordination with the VOR, human
saccade statistics and speed caps — on the real human.urdf under Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_experiment

from servo.humanoid.gaze import GazeServo, look_at_point
from servo.humanoid.model import load_humanoid
from servo.humanoid.realism import (
    EyeHeadCoordinator,
    HumanSpeedLimits,
    RestPosture,
    SaccadeParams,
    cap_speeds,
    fit_main_sequence,
    gaze_direction,
    head_share,
    human_paced_step,
    saccade_durations,
)
from servo.law import TaskStatus

DT = 0.001  # saccades last tens of ms: 1 ms ticks


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


@pytest.fixture(scope="module")
def human35():
    """Eyes with the human ±35° oculomotor range."""
    return load_humanoid(eye_limits_deg=(35.0, 35.0))


def target_at(h, q, yaw_deg, dist=2.0, pitch_deg=0.0):
    """A point seen at (yaw, pitch) from the eyes; yaw > 0 = to the left (−Z)."""
    c = h.eyes_pose(q)[:3, 3]
    a, b = np.radians(yaw_deg), np.radians(pitch_deg)
    return c + dist * np.array([np.cos(a) * np.cos(b), np.sin(b), -np.sin(a) * np.cos(b)])


def gaze_shift(h, yaw_deg, seconds=0.6, pitch_deg=0.0):
    co = EyeHeadCoordinator(h, "5dof")
    q = h.q_neutral.copy()
    co.look_at(target_at(h, q, yaw_deg, pitch_deg=pitch_deg), q, 0.0)
    ey, nk = h.q_index("eye_yaw"), h.q_index("middle_cervical_Y")
    rows = []
    g0 = gaze_direction(h.eyes_pose(q))
    for k in range(int(round(seconds / DT))):
        q, info = co.step(q, DT, k * DT)
        rows.append((np.degrees(q[ey]), np.degrees(q[nk]), np.degrees(info.gaze_error_rad)))
        g = gaze_direction(h.eyes_pose(q))
        rows[-1] += tuple(g)
    rows = np.array(rows)
    t = (np.arange(len(rows)) + 1) * DT
    dirs = np.vstack([g0, rows[:, 3:6]])
    return np.r_[0.0, t], rows[:, 0], rows[:, 1], rows[:, 2], dirs, info


# ----------------------------------------------------------------- rest posture
def test_rest_is_mid_range_of_the_urdf_limits(human):
    c10 = human.chain("10dof")
    rest = RestPosture(alpha=2.0).rest_of(c10)
    k = c10.joint_names.index("middle_lumbar_Z")
    # human.urdf: middle_lumbar_Z in [-0.785398, 3.14159]
    assert rest[k] == pytest.approx((-0.785398 + 3.14159) / 2)
    q = human.q_neutral[c10.q_index].copy()
    g = RestPosture(alpha=2.0).gradient(q, c10)
    assert g[k] == pytest.approx(2.0 * (0.0 - rest[k]))
    # root translations are never pulled to a "rest"
    c13 = human.chain("13dof")
    g13 = RestPosture(alpha=1.0).gradient(np.full(c13.n, 5.0), c13)
    assert np.all(g13[:3] == 0.0)


def test_long_tracking_drifts_without_rest_posture_and_not_with_it(human):
    mod = load_experiment("rest_posture")
    res = mod.run(ticks=900)  # three periods of the figure-of-eight
    without = res["without"]["distance_at_period_ends_rad"]
    with_ = res["with"]["distance_at_period_ends_rad"]
    # same image (target dead ahead at each period end), different postures
    assert without[-1] > 0.3  # drifted: > 17° away from rest while looking ahead
    assert max(with_[1:]) < 0.05  # back at rest each time
    assert res["with"]["mean_image_error"] < 2e-3  # the task is still done


def test_rest_posture_does_not_disturb_the_visual_task(human):
    chain = human.chain("5dof")
    q0 = human.q_neutral.copy()
    tgt = target_at(human, q0, 25.0, pitch_deg=10.0)
    errs = {}
    for key, sec in (("plain", ()), ("rest", (RestPosture(alpha=1.0),))):
        servo = GazeServo(human, chain, look_at_point(tgt), gain=4.0, secondary=sec)
        q = q0.copy()
        trace = []
        for k in range(150):
            q, status, info = servo.step(q, 0.02, k * 0.02)
            trace.append(info.error_norm)
        errs[key] = np.array(trace)
    # null-space projection: the error decays the same way (first order)
    assert np.max(np.abs(errs["plain"] - errs["rest"])) < 0.05 * errs["plain"][0]
    assert errs["rest"][-1] < 1e-3


# ----------------------------------------------------------------- eye–head
def test_eyes_lead_then_recentre_while_the_head_carries_the_gaze(human35):
    t, eye, neck, gaze_err, dirs, info = gaze_shift(human35, 30.0, seconds=0.8)
    k_eye = int(np.argmax(eye))
    assert eye[k_eye] > 20.0  # eyes do most of the shift first (Robinson 1964)
    assert neck[k_eye] < 0.5 * eye[k_eye]  # head lags behind
    assert k_eye * DT < 0.2  # eye peak within the saccade's time scale
    # VOR: afterwards the eyes come back toward centre, the head takes over…
    assert abs(eye[-1]) < 0.3 * eye[k_eye]
    assert neck[-1] > 20.0
    # …and the gaze stays on target while the head moves
    after = gaze_err[int(0.2 / DT) :]
    assert np.max(after) < 0.5  # degrees
    assert np.max(neck[int(0.2 / DT) :]) - neck[int(0.2 / DT)] > 5.0  # head still moving


def test_small_shift_is_eyes_only_during_the_saccade_large_one_uses_the_head(human35):
    t, eye, neck, err, dirs, info = gaze_shift(human35, 10.0, seconds=0.1)
    assert info.head_share == 0.0
    n_sacc = int(info.duration_s / DT)
    assert abs(neck[n_sacc - 1]) < 0.5  # head still during a 10° saccade
    assert err[n_sacc + 2] < 0.5  # the eyes alone landed on target
    t, eye, neck, err, dirs, info = gaze_shift(human35, 55.0, seconds=0.3)
    n_sacc = int(info.duration_s / DT)
    assert np.max(np.abs(eye)) <= 35.0 + 1e-6  # eye-in-head within ±35°
    assert neck[n_sacc] > 15.0  # the head carried part of the shift itself
    assert err[n_sacc + 5] < 1.0


def test_head_share_grows_above_twenty_degrees():
    p = SaccadeParams()
    shares = [head_share(a, p) for a in (5, 10, 20, 30, 40, 60, 80)]
    assert shares[:3] == [0.0, 0.0, 0.0]
    assert all(b > a for a, b in zip(shares[2:], shares[3:]))
    assert (1 - head_share(80, p)) * 80 <= p.eye_range_deg + 1e-9


def test_main_sequence_is_in_the_human_range(human35):
    amps = [5.0, 10.0, 15.0, 20.0, 30.0, 40.0]
    durs = []
    for a in amps:
        t, eye, neck, err, dirs, info = gaze_shift(human35, a, seconds=0.25)
        d = saccade_durations(t, dirs, threshold_deg_s=30.0)
        durs.append(d[0])  # the first movement is the saccade
    intercept_ms, slope_ms_per_deg = fit_main_sequence(amps, durs)
    assert 20.0 <= intercept_ms <= 30.0
    assert 2.2 <= slope_ms_per_deg <= 2.7


def test_angular_speeds_are_capped_at_human_limits(human35):
    t, eye, neck, err, dirs, info = gaze_shift(human35, 60.0, seconds=0.4)
    eye_speed = np.max(np.abs(np.diff(eye))) / DT
    neck_speed = np.max(np.abs(np.diff(neck))) / DT
    caps = HumanSpeedLimits()
    assert eye_speed <= caps.eye_deg_s + 1e-6
    assert neck_speed <= caps.neck_deg_s + 1e-6
    assert eye_speed > 300.0  # a real saccade, not a slow drift
    v = cap_speeds(np.array([10.0, 1.0]), np.array([5.0, 5.0]))
    assert v == pytest.approx([5.0, 0.5])  # scaled as a whole: direction kept


def test_gaze_shift_is_deterministic(human35):
    a = gaze_shift(human35, 33.0, seconds=0.15)
    b = gaze_shift(human35, 33.0, seconds=0.15)
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])


def test_bad_inputs_are_clear_errors(human):
    co = EyeHeadCoordinator(human, "5dof")
    q = human.q_neutral.copy()
    with pytest.raises(ValueError, match="look_at"):
        co.step(q, DT, 0.0)
    with pytest.raises(ValueError, match="finite"):
        co.look_at([np.nan, 0, 0], q, 0.0)
    with pytest.raises(ValueError, match="eye joints"):
        EyeHeadCoordinator(human, human.chain(["middle_cervical_Y"]))
    with pytest.raises(ValueError, match="alpha"):
        RestPosture(alpha=-1)
    with pytest.raises(ValueError, match="rest"):
        RestPosture(rest="comfy")
    with pytest.raises(ValueError, match="SaccadeParams"):
        SaccadeParams(intercept_s=float("nan"))


def test_unreachable_target_behind_is_impossible_not_nan(human35):
    # neck yaw (±90°) + eyes (±35°): a target right behind is out of reach
    chain = human35.chain(["middle_cervical_Y", "eye_yaw", "eye_pitch"])
    co = EyeHeadCoordinator(human35, chain)
    q = human35.q_neutral.copy()
    behind = human35.eyes_pose(q)[:3, 3] - np.array([2.0, 0.0, 0.0])  # exactly behind
    assert co.look_at(behind, q, 0.0) == pytest.approx(180.0)
    statuses = []
    for k in range(1000):
        q, info = co.step(q, DT, k * DT)
        assert np.all(np.isfinite(q))
        statuses.append(info.status)
    assert statuses[-1] == TaskStatus.IMPOSSIBLE and "limit" in info.reason
    # it turned (about the vertical, not over the top) as far as it could first
    assert np.degrees(q[human35.q_index("middle_cervical_Y")]) > 85.0
    assert np.degrees(q[human35.q_index("eye_yaw")]) > 30.0


def test_gaze_shift_reports_converged_once_settled(human35):
    co = EyeHeadCoordinator(human35, "5dof")
    q = human35.q_neutral.copy()
    co.look_at(target_at(human35, q, 15.0), q, 0.0)
    for k in range(int(1.5 / DT)):
        q, info = co.step(q, DT, k * DT)
    assert info.status == TaskStatus.CONVERGED


def test_vor_rest_term_in_the_gaze_servo_recentres_the_eyes(human35):
    """Thesis §3.6.3: a rest posture on the eyes only, in GazeServo's null space."""
    chain = human35.chain("5dof")
    q = human35.q_neutral.copy()
    tgt = target_at(human35, q, 30.0, pitch_deg=8.0)
    ey = human35.q_index("eye_yaw")
    runs = {}
    for key, sec in (("plain", ()), ("vor", (RestPosture.vor(alpha=2.0),))):
        servo = GazeServo(human35, chain, look_at_point(tgt), gain=4.0, secondary=sec)
        qq = q.copy()
        for k in range(200):
            qq, status, info = human_paced_step(servo, qq, 0.01, k * 0.01)
        runs[key] = (qq, info.error_norm)
    assert runs["vor"][1] < 1e-3 and runs["plain"][1] < 1e-3  # both look at it
    # without VOR the eyes keep their share of the shift; with it they come back
    assert abs(np.degrees(runs["plain"][0][ey])) > 5.0
    assert abs(np.degrees(runs["vor"][0][ey])) < 0.3 * abs(np.degrees(runs["plain"][0][ey]))


def test_human_paced_step_caps_the_servo_speeds(human):
    chain = human.chain("5dof")
    q = human.q_neutral.copy()
    tgt = target_at(human, q, 60.0)
    servo = GazeServo(human, chain, look_at_point(tgt), gain=50.0)  # absurdly fast
    q1, _, fast = servo.step(q, 0.01, 0.0)
    q2, _, slow = human_paced_step(servo, q, 0.01, 0.0)
    caps = HumanSpeedLimits().for_chain(chain)
    assert np.any(np.abs(fast.qdot) > caps)
    assert np.all(np.abs(slow.qdot) <= caps + 1e-9)
    # same direction of motion: only the gain was reduced
    cos = fast.qdot @ slow.qdot / np.linalg.norm(fast.qdot) / np.linalg.norm(slow.qdot)
    assert cos == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [float("nan"), 0.0, -5.0, float("inf")])
def test_speed_limits_must_be_finite_and_positive(bad):
    # a NaN or zero cap would silently switch the cap off (0/0, NaN comparisons)
    with pytest.raises(ValueError, match="finite number > 0"):
        HumanSpeedLimits(neck_deg_s=bad)


def test_paced_step_on_floats_is_the_numpy_step_bit_for_bit(human):
    """human_paced_step's float path (every head tick of an actor) gives the numpy
    path's configuration and velocity, bit for bit, tick by tick: a large gaze shift,
    the speed caps binding."""
    import servo.humanoid.realism as realism

    chain = human.chain("10dof")
    slow = HumanSpeedLimits(eye_deg_s=60.0, neck_deg_s=20.0, trunk_deg_s=10.0)
    runs = []
    for floats in (True, False):
        q = human.q_neutral.copy()
        servo = GazeServo(human, chain, look_at_point(target_at(human, q, 70.0, pitch_deg=-20.0)),
                          gain=6.0)
        out, capped = [], 0
        for k in range(120):
            if not floats:
                realism.clear_float_caps()  # the numpy path
            q, status, info = human_paced_step(servo, q, 0.04, 0.04 * k, slow)
            out.append((q.tobytes(), np.asarray(info.qdot).tobytes(), status))
            capped += bool(np.abs(info.qdot).max() > 0.999 * np.radians(10.0))
        runs.append(out)
        if floats:
            assert realism.float_caps_cached(), "the float path was not taken"
            assert capped > 5  # the caps bind
    assert runs[0] == runs[1]


def test_paced_point_and_line_tick_is_the_numpy_step_bit_for_bit(human):
    """The head's tick (a point and the vertical through it, a rest term in the null
    space: the servo's lean point-and-line path, asked by human_paced_step without its
    configuration) gives the numpy path's configuration and velocity bit for bit, tick
    by tick, and reports the chain's joint values before and after it."""
    import servo.humanoid.realism as realism
    from servo.humanoid.gaze import look_with_axis

    chain = human.chain("10dof").with_limits()  # a chain of its own: its caps fresh
    slow = HumanSpeedLimits(eye_deg_s=60.0, neck_deg_s=20.0, trunk_deg_s=10.0)
    idx = chain.q_index.tolist()
    runs = []
    for floats in (True, False):
        q = human.q_neutral.copy()
        task = look_with_axis(target_at(human, q, 50.0, pitch_deg=-15.0), (0.0, 1.0, 0.0))
        servo = GazeServo(human, chain, task, gain=6.0,
                          secondary=[RestPosture(alpha=1.0, rest="zero")])
        out, known = [], 0
        for k in range(100):
            if not floats:
                realism.clear_float_caps()  # the numpy path
            q0 = q
            q, status, info = human_paced_step(servo, q, 0.04, 0.04 * k, slow)
            out.append((q.tobytes(), np.asarray(info.qdot).tobytes(), status))
            moved = getattr(info, "joint_values", lambda: None)()
            if moved is not None:
                known += 1
                assert list(moved[0]) == q0[idx].tolist() and list(moved[1]) == q[idx].tolist()
        runs.append(out)
        if floats:
            assert realism.float_caps_cached(), "the float path was not taken"
            assert servo.lean_ticks > 50 and known == servo.lean_ticks
        else:
            assert known == 0
    assert runs[0] == runs[1]
