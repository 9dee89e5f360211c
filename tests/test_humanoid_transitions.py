"""Transitions between tasks and chains (thesis §3.4), on the real human.urdf."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_experiment

from servo.features import Point, Points, Sphere
from servo.humanoid.gaze import (
    GazeServo,
    look_at_point,
    look_at_rectangle,
    look_from_distance,
    look_with_axis,
)
from servo.humanoid.limits import GradientLimits, PerAxisLimits, violation
from servo.humanoid.model import HumanoidError, load_humanoid
from servo.humanoid.transitions import (
    BodyFrame,
    ChainSwitch,
    PolarTargetTransition,
    blend_weight,
    in_front_of_image_plane,
    morph,
    morph_velocity,
    point_as_points,
    point_as_sphere,
    points_interaction,
    polar_interpolate,
    to_body_polar,
)
from servo.law import TaskStatus


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def cMw_of(oMe):
    M = np.eye(4)
    M[:3, :3] = oMe[:3, :3].T
    M[:3, 3] = -oMe[:3, :3].T @ oMe[:3, 3]
    return M


def test_sigmoid_goes_from_one_to_zero_smoothly_over_tau():
    ts = np.linspace(-1.0, 3.0, 4001)
    a = np.array([blend_weight(t, 0.0, 2.0) for t in ts])
    assert a[0] == 1.0 and a[-1] == 0.0
    assert blend_weight(0.0, 0.0, 2.0) == 1.0 and blend_weight(2.0, 0.0, 2.0) == 0.0
    assert blend_weight(1.0, 0.0, 2.0) == pytest.approx(0.5)
    assert np.all(np.diff(a) <= 1e-15)  # monotone
    # S-shaped: slow at both ends, fast in the middle
    da = -np.diff(a)
    inside = (ts[1:] > 0) & (ts[1:] < 2)
    mid = np.argmax(da)
    assert abs(ts[mid] - 1.0) < 0.01
    assert da[inside][0] < 0.1 * da[mid]
    assert blend_weight(5.0, 5.0, 0.0) == 1.0 and blend_weight(5.1, 5.0, 0.0) == 0.0  # a cut


def test_chain_switch_blends_shared_joints_and_fades_the_others(human):
    c10, c5 = human.chain("10dof"), human.chain("5dof")
    sw = ChainSwitch(c10, c5, t_start=1.0, tau=1.0)
    nv = human.model.nv
    q1 = np.arange(1.0, 11.0)
    q2 = -np.arange(1.0, 6.0)
    mid = sw.blend(q1, q2, 1.5, nv)
    a = sw.alpha(1.5)
    assert a == pytest.approx(0.5)
    neck = human.v_index("middle_cervical_Y")
    lumbar = human.v_index("middle_lumbar_Z")
    arm = human.v_index("left_elbow_Z")
    assert mid[neck] == pytest.approx(0.5 * q1[7] + 0.5 * q2[2])
    assert mid[lumbar] == pytest.approx(0.5 * q1[0])  # only chain 1 has it: fades out
    assert mid[arm] == 0.0  # in neither chain
    end = sw.blend(q1, q2, 2.5, nv)
    assert end[lumbar] == 0.0 and end[neck] == pytest.approx(q2[2])
    literal = ChainSwitch(c10, c5, 1.0, 1.0, keep_unshared=True).blend(q1, q2, 1.5, nv)
    assert literal[lumbar] == pytest.approx(q1[0])  # thesis' literal ⊕


def test_switching_chain_during_a_look_keeps_the_error_decreasing(human):
    """10-DoF → 5-DoF in the middle of a gaze task: the blend solves the task too."""
    q = human.q_neutral.copy()
    eye = human.eyes_pose(q)[:3, 3]
    tgt = eye + np.array([1.5, 0.4, -1.2])
    s10 = GazeServo(human, "10dof", look_at_point(tgt), gain=3.0)
    s5 = GazeServo(human, "5dof", look_at_point(tgt), gain=3.0)
    sw = ChainSwitch(s10.chain, s5.chain, t_start=0.2, tau=0.5)
    dt, errs, lumbar_speed = 0.02, [], []
    for k in range(60):
        t = k * dt
        _, _, i10 = s10.step(q, dt, t)
        _, _, i5 = s5.step(q, dt, t)
        v = sw.blend(i10.qdot, i5.qdot, t, human.model.nv)
        q = q + v * dt  # all joints here are 1-DoF: q and v indices coincide
        errs.append(i10.error_norm)
        lumbar_speed.append(abs(v[human.v_index("middle_thoracic_Y")]))
    errs = np.array(errs)
    assert np.all(np.diff(errs) < 0)  # never goes up through the switch
    # exponential decrease at the servo's rate, switch or not (ė = −λe)
    assert errs[-1] < errs[0] * np.exp(-3.0 * dt * 59) * 1.5
    assert lumbar_speed[5] > 1e-3 and lumbar_speed[-1] == 0.0  # torso used, then released


def test_morph_is_barycentric_and_refuses_mixed_types():
    a, b = np.array([1.0, 2.0]), np.array([3.0, 6.0])
    assert morph(a, b, 1.0) == pytest.approx(a)
    assert morph(a, b, 0.0) == pytest.approx(b)
    assert morph(a, b, 0.25) == pytest.approx([2.5, 5.0])
    with pytest.raises(ValueError, match="embed"):
        morph(np.zeros(2), np.zeros(5), 0.5)
    with pytest.raises(ValueError, match="alpha"):
        morph(a, b, 1.5)


def test_point_as_four_points_is_rank_two_then_spreads_to_rank_six():
    s, L, z = point_as_points((0.1, -0.05), 2.0, 4)
    assert np.linalg.matrix_rank(L) == 2
    assert L[:2] == pytest.approx(L[6:8])
    # the same rows as the library's point feature (eq 2.6)
    cam = np.array([0.2, -0.1, 2.0])
    assert L[:2] == pytest.approx(Point(cam).interaction(np.eye(4)))
    corners = np.array([[-0.3, -0.2, 2.0], [0.3, -0.2, 2.0], [0.3, 0.2, 2.0], [-0.3, 0.2, 2.0]])
    s2, L2 = Points(corners).value_and_interaction(np.eye(4))
    s_half = morph(s, s2, 0.5)
    z_half = morph(z, corners[:, 2], 0.5)
    assert np.linalg.matrix_rank(points_interaction(s_half, z_half)) == 6


def test_point_as_sphere_of_radius_zero_matches_the_sphere_feature(human):
    q = human.q_neutral.copy()
    cMw = cMw_of(human.eyes_pose(q))
    c = human.eyes_pose(q)[:3, 3] + np.array([2.0, 0.3, -0.4])
    xy = Point(c).value(cMw)
    z = float((cMw[:3, :3] @ c + cMw[:3, 3])[2])
    s, L = point_as_sphere(xy, z, 5)
    sph = Sphere(c, 0.0)
    assert s == pytest.approx(sph.value(cMw))
    assert L == pytest.approx(sph.interaction(cMw), abs=1e-12)
    assert np.linalg.matrix_rank(L) == 2


def test_morph_velocity_is_eq_3_20(human):
    chain = human.chain("5dof")
    q = human.q_neutral.copy()
    oMe, J = chain.pose_and_jacobian(q)
    cMw = cMw_of(oMe)
    p = oMe[:3, 3] + np.array([2.0, 0.2, 0.3])
    s, L = Point(p).value_and_interaction(cMw)
    qdot = morph_velocity(L, J, s, np.zeros(2), 2.0)
    # applying it reduces the error at rate λ to first order
    dt = 1e-4
    q2 = chain.set(q, chain.get(q) + qdot * dt)
    s2 = Point(p).value(cMw_of(human.eyes_pose(q2)))
    assert (s2 - s) / dt == pytest.approx(-2.0 * s, rel=1e-3)


def test_polar_interpolation_circles_the_body_instead_of_crossing_it():
    body = BodyFrame.make((0, 0, 0), up=(0, 1, 0), forward=(1, 0, 0))
    p1 = np.array([0.0, 0.0, -1.0])  # left (Z is right)
    p2 = np.array([0.0, 0.0, 1.0])  # right
    mid = polar_interpolate(p1, p2, 0.5, body)
    assert np.linalg.norm(mid) == pytest.approx(1.0)  # same radius all the way
    assert abs(mid[0]) == pytest.approx(1.0)  # goes around, not through the centre
    linear_mid = 0.5 * (p1 + p2)
    assert np.linalg.norm(linear_mid) < 1e-12
    # azimuth the short way round, angles positive to the left
    rae = to_body_polar([np.cos(0.3), 0.0, -np.sin(0.3)], body)
    assert rae[1] == pytest.approx(0.3)
    a = polar_interpolate([1, 0, -0.1], [-1, 0, -0.1], 0.5, body)  # left-front → left-back
    assert a[2] < 0  # passes on the left side, the short way


def test_polar_target_transition_keeps_the_target_in_front_of_the_eyes(human):
    q = human.q_neutral.copy()
    eye = human.eyes_pose(q)
    body = BodyFrame.make(eye[:3, 3] - np.array([0.2, 0.0, 0.0]), human.up, human.forward)
    p1 = eye[:3, 3] + np.array([1.0, 0.0, -0.8])
    p2 = eye[:3, 3] + np.array([1.0, 0.0, 0.8])
    tr = PolarTargetTransition(p1, p2, 0.0, 1.0, body, r1=0.0, r2=0.2)
    radii, valid = [], []
    for t in np.linspace(0, 1, 21):
        c, r = tr.target(t)
        radii.append(r)
        valid.append(in_front_of_image_plane(eye, c, r))
    assert all(valid)
    assert radii[0] == 0.0 and radii[-1] == 0.2 and np.all(np.diff(radii) >= 0)
    behind = eye[:3, 3] - np.array([0.5, 0.0, 0.0])
    assert not in_front_of_image_plane(eye, behind)
    # a sphere straddling the image plane is not valid either
    assert not in_front_of_image_plane(eye, eye[:3, 3] + np.array([0.1, 0, 0]), radius=0.2)


def test_three_balls_error_small_and_constant_during_polar_transitions():
    mod = load_experiment("transitions")
    polar = mod.three_balls(dt=0.04)
    linear = mod.three_balls(dt=0.04, linear=True)
    assert polar["ball3_behind_image_plane_at_start"]  # reachable only by moving targets
    assert polar["all_targets_valid"] and polar["impossible_ticks"] == 0
    for k in (1, 2):
        assert polar[f"mean_error_transition{k}"] < 0.25 * polar["initial_error"]
        assert polar[f"spread_transition{k}"] < 0.1  # nearly constant lag
    assert polar["closest_approach_m"] > 1.0  # never near the body
    assert linear["closest_approach_m"] < 0.5  # the straight line cuts through it
    assert polar["final_error"] < 1e-3


def test_bad_inputs_are_clear_errors(human):
    with pytest.raises(ValueError, match="tau"):
        blend_weight(0.0, 0.0, -1.0)
    with pytest.raises(ValueError, match="depth"):
        point_as_points((0, 0), -1.0)
    with pytest.raises(ValueError, match="centre"):
        to_body_polar((0, 0, 0), BodyFrame.make((0, 0, 0), (0, 1, 0), (1, 0, 0)))
    with pytest.raises(ValueError, match="parallel"):
        BodyFrame.make((0, 0, 0), (0, 1, 0), (0, 2, 0))
    with pytest.raises(TypeError, match="v_index"):
        ChainSwitch("5dof", "10dof", 0.0, 1.0)
    sw = ChainSwitch(human.chain("5dof"), human.chain("10dof"), 0.0, 1.0)
    with pytest.raises(ValueError, match="chain 1"):
        sw.blend(np.zeros(3), np.zeros(10), 0.5, human.model.nv)


# -- transitions run by the servo (GazeServo.transition_to, inside step()) ------------


def _run(servo, q, ticks, dt, at=None, chain_for_limits=None):
    """Step ``servo``; ``at`` = {tick: callable(servo)}; returns q, per-tick full-body
    velocities, infos, statuses and the worst limit violation on ``chain_for_limits``."""
    at = at or {}
    vs, infos, statuses, worst = [], [], [], 0.0
    for k in range(ticks):
        if k in at:
            at[k](servo)
        q_new, st, info = servo.step(q, dt, k * dt)
        vs.append((q_new - q) / dt)
        q = q_new
        infos.append(info)
        statuses.append(st)
        if chain_for_limits is not None:
            c = chain_for_limits
            worst = max(worst, float(violation(c.get(q), c.lower, c.upper).max()))
    return q, np.array(vs), infos, statuses, worst


def test_servo_chain_switch_5dof_to_10dof_mid_task_has_no_velocity_jump(human):
    """5-DoF → 10-DoF in the middle of a look (eq 3.16 inside step()): the torso joins in
    smoothly; an instant set_chain makes the velocities jump."""
    q0 = human.q_neutral.copy()
    tgt = human.eyes_pose(q0)[:3, 3] + np.array([1.5, 0.4, -1.2])
    c10 = human.chain("10dof")
    lumbar = human.q_index("middle_lumbar_Z")
    dt, k_switch = 0.01, 30
    runs = {}
    for how in ("transition", "instant"):
        servo = GazeServo(human, "5dof", look_at_point(tgt), gain=3.0, limits=PerAxisLimits())

        def switch(s, how=how):
            s.transition_to(chain="10dof", tau=0.5) if how == "transition" else s.set_chain("10dof")

        runs[how] = _run(servo, q0, 120, dt, {k_switch: switch}, c10)
    q, v, infos, sts, worst = runs["transition"]
    jumps = np.abs(np.diff(v, axis=0)).max(axis=1)
    hard_jumps = np.abs(np.diff(runs["instant"][1], axis=0)).max(axis=1)
    assert hard_jumps.max() > 0.1  # the instant switch jumps...
    assert jumps.max() < 0.1 * hard_jumps.max()  # ...the transition does not
    assert worst == 0.0 and runs["instant"][4] == 0.0
    assert all(st is not TaskStatus.IMPOSSIBLE for st in sts)
    assert infos[k_switch].alpha == 1.0 and infos[-1].alpha is None  # α 1 → done
    assert 0.0 < infos[k_switch + 25].alpha < 1.0
    assert np.all(v[:k_switch, lumbar] == 0.0)  # the 5-DoF chain never moves the pelvis
    assert abs(v[-1, lumbar]) > 1e-4  # the 10-DoF chain does, once switched
    errs = np.array([i.error_norm for i in infos])
    assert np.all(np.diff(errs) < 0)  # the look goes on through the switch
    assert infos[-1].chain == "10dof"


def test_servo_point_to_painting_embeds_four_points_and_reaches_rank_6(human):
    """Look at a point, then at a painting (4 corners) through a morph: the point is
    embedded as 4 coincident points (rank 2, eq 3.21–3.22) that spread (rank 6); the
    painting task converges, seen upright from the front."""
    q0 = human.q_neutral.copy()
    eye = human.eyes_pose(q0)[:3, 3]
    c = eye + np.array([1.8, 0.0, 0.0])
    w, hh = 0.4, 0.3  # human.urdf: X forward, Y up, Z right; corners TL, TR, BR, BL
    corners = np.array([c + [0, hh, -w], c + [0, hh, w], c + [0, -hh, w], c + [0, -hh, -w]])
    painting = look_at_rectangle(corners, 1.8)
    servo = GazeServo(
        human,
        "10dof",
        look_at_point(c + np.array([0, 0.4, -0.6])),
        gain=5.0,
        limits=PerAxisLimits(),
    )
    c10 = servo.chain
    q, v, infos, sts, worst = _run(
        servo, q0, 150, 0.02, {50: lambda s: s.transition_to(painting, tau=1.0)}, c10
    )
    ranks = [i.rank for i in infos]
    assert ranks[49] == 2 and infos[50].error.shape == (8,)
    assert ranks[50] == 2  # α = 1: four coincident points
    assert ranks[-1] == 6 and max(ranks) == 6
    assert sts[-1] is TaskStatus.CONVERGED and worst == 0.0
    # the eyes really see the painting as desired (measured independently)
    s = Points(corners).value(cMw_of(human.eyes_pose(q)))
    assert np.abs(s - painting.desired).max() < 1e-3
    jumps = np.abs(np.diff(v[45:], axis=0)).max()
    assert jumps < 0.05  # no velocity jump when the morph starts or ends


def test_servo_transition_starts_exactly_where_the_old_task_was(human):
    """At t_start α = 1: the first transition tick is the old task's tick, bit for bit
    (the embedding of a point in 4 points / a sphere changes nothing by itself)."""
    q0 = human.q_neutral.copy()
    eye = human.eyes_pose(q0)[:3, 3]
    p = eye + np.array([1.5, 0.3, -0.5])
    corners = eye + np.array(
        [[1.8, 0.3, -0.4], [1.8, 0.3, 0.4], [1.8, -0.3, 0.4], [1.8, -0.3, -0.4]]
    )
    ref = GazeServo(human, "10dof", look_at_point(p), gain=3.0).step(q0, 0.01, 0.0)[0]
    for new in (look_at_rectangle(corners, 1.8), look_from_distance(corners[0], 0.1, 2.0)):
        s = GazeServo(human, "10dof", look_at_point(p), gain=3.0)
        s.transition_to(new, tau=1.0)
        q1, st, info = s.step(q0, 0.01, 0.0)
        np.testing.assert_allclose(q1, ref, atol=1e-12)
        assert st is TaskStatus.RUNNING and info.alpha == 1.0


def test_servo_point_to_sphere_in_one_second_is_smooth_and_reaches_the_sphere(human):
    mod = load_experiment("transitions")
    smooth = mod.point_to_sphere(seconds=2.5)
    hard = mod.point_to_sphere(seconds=2.5, hard=True)
    assert smooth["final_sphere_error"] < 0.01 and smooth["impossible_ticks"] == 0
    assert smooth["max_velocity_jump_rad_s"] < 0.1 * hard["max_velocity_jump_rad_s"]


@pytest.mark.parametrize("method", ["per_axis", "gradient"])
def test_servo_transitions_never_violate_joint_limits(human, method):
    """A chain switch and a polar target transition on chains with the thesis's tight
    limits (eyes ±28°, body ±20°) pushed hard: limits hold on every tick, with the
    method alone (no hard-limit guard) too."""
    lim = np.deg2rad(
        [28.0 if n.startswith("eye_") else 20.0 for n in human.chain("10dof").joint_names]
    )
    c10 = human.chain("10dof").with_limits(-lim, lim)
    c5 = human.chain(list(human.chain("5dof").joint_names))
    c5 = c5.with_limits(-lim[-5:], lim[-5:])
    q0 = human.q_neutral.copy()
    eye = human.eyes_pose(q0)[:3, 3]
    body = BodyFrame.make(eye - np.array([0.1, 0.5, 0.0]), human.up, human.forward)
    far_left = eye + np.array([0.4, 0.2, -1.5])  # pushes the yaw axes into their zones
    for guard in (True, False):
        limits = PerAxisLimits() if method == "per_axis" else GradientLimits(beta=10.0)
        servo = GazeServo(
            human,
            c5,
            look_at_point(eye + [1.5, 0.2, -0.6]),
            gain=4.0,
            limits=limits,
            hard_limits=guard,
            stall_time=None,
        )
        at = {
            20: lambda s: s.transition_to(chain=c10, tau=0.6),
            60: lambda s: s.transition_to(
                look_at_point(far_left), tau=1.0, path="polar", body=body
            ),
        }
        q, _, infos, sts, worst = _run(servo, q0, 160, 0.02, at, c10)
        assert worst == 0.0, (method, guard)
        in_transition = [st for st, i in zip(sts, infos) if i.alpha is not None]
        assert len(in_transition) > 60
        assert all(st is TaskStatus.RUNNING for st in in_transition[:-1])
        assert (np.abs(c10.get(q)) >= 0.8 * lim - 1e-9).any()  # pushed into the critical zone
    # out of reach (behind, on the left), as the servo ships (guard on): still within
    # the limits; the per-axis method reports the task impossible instead of crossing
    limits = PerAxisLimits() if method == "per_axis" else GradientLimits(beta=10.0)
    servo = GazeServo(
        human, c5, look_at_point(eye + [1.5, 0.2, -0.6]), gain=4.0, limits=limits, stall_time=None
    )
    at = {
        20: lambda s: s.transition_to(chain=c10, tau=0.6),
        60: lambda s: s.transition_to(
            look_at_point(eye + [-0.3, 0.2, -1.5]), tau=1.0, path="polar", body=body
        ),
    }
    q, _, infos, sts, worst = _run(servo, q0, 160, 0.02, at, c10)
    assert worst == 0.0
    if method == "per_axis":
        assert sts[-1] is TaskStatus.IMPOSSIBLE and "impossible" in infos[-1].reason


def test_transition_to_bad_input_is_a_clear_error(human):
    eye = human.eyes_pose(human.q_neutral)[:3, 3]
    s = GazeServo(human, "5dof", look_at_point(eye + [2.0, 0, 0]))
    with pytest.raises(ValueError, match="task, a chain"):
        s.transition_to()
    with pytest.raises(ValueError, match="tau"):
        s.transition_to(chain="10dof", tau=-1.0)
    with pytest.raises(ValueError, match="tau"):
        s.transition_to(chain="10dof", tau=float("nan"))
    with pytest.raises(ValueError, match="embed"):
        s.transition_to(look_from_distance(eye + [2, 0, 0], 0.1, 2.0), embed="none")
    line = look_with_axis(eye + [2.0, 0, 0], (0, 1, 0))
    with pytest.raises(ValueError, match="cannot morph"):
        s.transition_to(line)
    with pytest.raises(ValueError, match="path"):
        s.transition_to(line, path="polar")
    with pytest.raises(HumanoidError, match="chain"):
        s.transition_to(chain="12dof")
    assert not s.in_transition and s.chain.name == "5dof"  # nothing changed


def test_servo_embedding_is_point_as_points_and_point_as_sphere(human):
    """The servo's embedding maps (``gaze.embedding``) are eq 3.21–3.24 as built by
    point_as_points / point_as_sphere: same s and same L."""
    from servo.humanoid.gaze import embedding

    cMw = cMw_of(human.eyes_pose(human.q_neutral))
    p = human.eyes_pose(human.q_neutral)[:3, 3] + np.array([2.0, 0.3, -0.4])
    s, L = Point(p).value_and_interaction(cMw)
    z = float((cMw[:3, :3] @ p + cMw[:3, 3])[2])
    for size, (s_ref, L_ref) in ((8, point_as_points(s, z, 4)[:2]), (5, point_as_sphere(s, z, 5))):
        E_point, E_other = embedding(2, size)
        assert E_other.shape == (size, size) and np.array_equal(E_other, np.eye(size))
        np.testing.assert_allclose(E_point @ s, s_ref, atol=1e-15)
        np.testing.assert_allclose(E_point @ L, L_ref, atol=1e-12)
        assert np.array_equal(embedding(size, 2)[1], E_point)  # either way round
