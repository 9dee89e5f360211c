"""The humanoid model: real Pinocchio, real example-robot-data URDFs (thesis §3.2)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from servo.humanoid.model import (
    HUMAN_CHAINS,
    HUMAN_GAZE_RANGES_DEG,
    HumanoidError,
    load_humanoid,
    robots_dir,
)

TALOS = "talos_data/robots/talos_reduced.urdf"


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


@pytest.fixture(scope="module")
def talos():
    return load_humanoid(TALOS, head_link="head_2_link", eye_offset=(0.08, 0.0, 0.1))


def random_q(h, rng, chain="13dof"):
    q = h.q_neutral.copy()
    c = h.chain(chain)
    lo = np.maximum(c.lower, -1.0)
    hi = np.minimum(c.upper, 1.0)
    q[c.q_index] = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
    return q


def urdf_limits(path, joint):
    root = ET.parse(path).getroot()
    for j in root.iter("joint"):
        if j.get("name") == joint:
            lim = j.find("limit")
            return float(lim.get("lower")), float(lim.get("upper")), float(lim.get("velocity"))
    raise KeyError(joint)


def test_robots_dir_is_found_from_the_installed_package():
    d = robots_dir()
    assert (d / "human_description/robots/human.urdf").is_file()
    assert (d / TALOS).is_file()


def test_eyes_frame_is_optical_and_in_front_of_the_head(human):
    q = human.q_neutral
    oMe = human.eyes_pose(q)
    R = oMe[:3, :3]
    # human.urdf: X forward, Y up, Z right.  Optical: z forward, x right, y down.
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(R[:, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(R[:, 1], [0, -1, 0], atol=1e-12)
    head = human.frame_pose(q, "middle_head")
    d = oMe[:3, 3] - head[:3, 3]
    assert d[0] > 0.05 and d[1] > 0.05  # eyes in front of and above the neck joint


def test_eye_joint_signs(human):
    q = human.q_neutral.copy()
    q[human.q_index("eye_yaw")] = 0.3
    z = human.eyes_pose(q)[:3, 2]
    assert z[2] < -0.25  # positive yaw looks left (-Z in human.urdf)
    q = human.q_neutral.copy()
    q[human.q_index("eye_pitch")] = 0.3
    z = human.eyes_pose(q)[:3, 2]
    assert z[1] > 0.25  # positive pitch looks up (+Y)


@pytest.mark.parametrize("level", ["middle_lumbar", "middle_thoracic", "middle_cervical"])
def test_trunk_and_neck_joint_signs_by_forward_kinematics(human, level):
    """The convention of servo.humanoid.model, by Pinocchio FK on human.urdf: ``*_Z``
    positive is flexion -- the gaze pitches down and the eyes go forward and down;
    ``*_X`` positive bends to the right (+Z); ``*_Y`` positive turns the face left."""
    q0 = human.q_neutral.copy()
    M0 = human.eyes_pose(q0)
    for axis in "ZXY":
        if f"{level}_{axis}" not in human.joint_names:
            continue  # the lumbar level has no axial rotation in human.urdf
        q = q0.copy()
        q[human.q_index(f"{level}_{axis}")] = np.radians(20.0)
        M = human.eyes_pose(q)
        z, d = M[:3, 2], M[:3, 3] - M0[:3, 3]
        if axis == "Z":
            assert np.degrees(np.arcsin(z[1])) == pytest.approx(-20.0, abs=1e-6)  # down
            assert d[0] > 0.02 and d[1] < -0.02  # the eyes forward and lower
        elif axis == "X":
            assert d[2] > 0.02 and abs(z[1]) < 1e-9  # to the right, no pitch
        else:
            assert z[2] < -0.3 and abs(z[1]) < 1e-9  # face to the left (-Z), level


def test_the_human_gaze_ranges_bend_the_trunk_little_and_the_neck_humanly(human):
    """HUMAN_GAZE_RANGES_DEG, in the sign convention above: the trunk flexes at most
    15 deg forward in all (the URDF allows 180 deg at the lumbar alone), the neck 45
    forward and 60 back, so a look down is mostly the neck's and the eyes'."""
    R = HUMAN_GAZE_RANGES_DEG
    assert set(R) == set(HUMAN_CHAINS["10dof"][:-2])
    trunk_fwd = R["middle_lumbar_Z"][1] + R["middle_thoracic_Z"][1]
    assert 10.0 <= trunk_fwd <= 20.0
    assert R["middle_cervical_Z"] == (-60.0, 45.0)  # extension 60 (negative), flexion 45
    for name, (lo, hi) in R.items():
        i = human.q_index(name)
        urdf_lo, urdf_hi = np.degrees(human.model.lowerPositionLimit[i]), np.degrees(
            human.model.upperPositionLimit[i])
        assert urdf_lo <= lo < 0.0 < hi <= urdf_hi, name  # within the URDF, upright inside
    # the sign matters: the lumbar URDF range is (-45, 180), forward is the big side
    assert np.degrees(human.model.upperPositionLimit[human.q_index("middle_lumbar_Z")]) > 90


def test_eye_limits_are_the_thesis_28_degrees_and_settable():
    h = load_humanoid(eye_limits_deg=(35, 20))
    c = h.chain("5dof")
    i, j = c.joint_names.index("eye_yaw"), c.joint_names.index("eye_pitch")
    assert c.upper[i] == pytest.approx(np.deg2rad(35)) and c.lower[i] == pytest.approx(
        -np.deg2rad(35)
    )
    assert c.upper[j] == pytest.approx(np.deg2rad(20))
    with pytest.raises(HumanoidError, match="eye limits"):
        load_humanoid(eye_limits_deg=(0, 20))


def test_default_eye_limits(human):
    c = human.chain("5dof")
    np.testing.assert_allclose(c.upper[-2:], np.deg2rad([28, 28]))


@pytest.mark.parametrize("name, n", [("5dof", 5), ("10dof", 10), ("13dof", 13)])
def test_chains_have_the_thesis_sizes_and_urdf_limits(human, name, n):
    c = human.chain(name)
    assert c.n == n and len(c.q_index) == n
    assert c.joint_names[-2:] == ("eye_yaw", "eye_pitch")
    for k, jn in enumerate(c.joint_names):
        if jn.startswith(("eye_", "root_")):
            continue
        lo, hi, vel = urdf_limits(human.urdf_path, jn)
        assert (c.lower[k], c.upper[k], c.velocity_limit[k]) == pytest.approx((lo, hi, vel))
    if name == "13dof":
        assert c.joint_names[:3] == ("root_x", "root_y", "root_z")


def test_root_translation_moves_the_eyes_along_world_axes(human):
    q = human.q_neutral.copy()
    p0 = human.eyes_pose(q)[:3, 3]
    q[human.q_index("root_x")] = 0.5
    q[human.q_index("root_z")] = -0.2
    np.testing.assert_allclose(human.eyes_pose(q)[:3, 3] - p0, [0.5, 0, -0.2], atol=1e-12)


def fd_jacobian(h, q, eps=1e-6):
    """Central differences of eyes_pose through the model, twist in the eyes frame."""
    M0 = pin.SE3(h.eyes_pose(q))
    J = np.zeros((6, h.model.nv))
    for k in range(h.model.nv):
        dq = np.zeros(h.model.nv)
        dq[k] = eps
        Mp = pin.SE3(h.eyes_pose(pin.integrate(h.model, q, dq)))
        Mm = pin.SE3(h.eyes_pose(pin.integrate(h.model, q, -dq)))
        J[:, k] = (pin.log6(M0.inverse() * Mp).vector - pin.log6(M0.inverse() * Mm).vector) / (
            2 * eps
        )
    return J


@pytest.mark.parametrize("which", ["human", "talos"])
def test_eyes_jacobian_matches_finite_differences(which, request):
    h = request.getfixturevalue(which)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = random_q(h, rng)
        J = h.eyes_jacobian(q)
        assert J.shape == (6, h.model.nv)
        np.testing.assert_allclose(J, fd_jacobian(h, q), atol=1e-6)


@pytest.mark.parametrize("which", ["human", "talos"])
def test_fast_pose_and_jacobian_agree_with_forward_kinematics(which, request):
    h = request.getfixturevalue(which)
    rng = np.random.default_rng(8)
    c = h.chain("13dof")
    for _ in range(5):
        q = random_q(h, rng)
        q[h.q_index("root_yaw")] = rng.uniform(-3, 3)
        oMe, J = h.eyes_pose_and_jacobian(q)
        np.testing.assert_allclose(oMe, h.eyes_pose(q), atol=1e-12)
        oMe2, Jc = c.pose_and_jacobian(q)
        np.testing.assert_allclose(oMe2, oMe, atol=1e-12)
        np.testing.assert_array_equal(Jc, J[:, c.v_index])


def test_fused_eyes_pose_follows_q_in_the_humanoid_and_in_a_copy(human):
    """The gaze's fused tick reads the eyes' pose through a kept reference into the
    Pinocchio data: it follows every q, also in a deep copy (which has its own data)."""
    import copy

    rng = np.random.default_rng(9)
    human.eyes_rows_and_jacobian(random_q(human, rng))  # the reference is kept
    twin = copy.deepcopy(human)
    for h in (human, twin, human):
        for _ in range(3):
            q = random_q(h, rng)
            rows, J = h.eyes_rows_and_jacobian(q)
            np.testing.assert_allclose(np.array(rows), h.eyes_pose(q), atol=1e-12)
            np.testing.assert_array_equal(J, h.eyes_pose_and_jacobian(q)[1])


def test_chain_jacobian_is_the_full_columns_and_resynchronised(human):
    rng = np.random.default_rng(4)
    c = human.chain("10dof")
    q = random_q(human, rng)
    np.testing.assert_array_equal(c.jacobian(q), human.eyes_jacobian(q)[:, c.v_index])
    # Another motion moves a joint the chain shares (the neck): the chain sees it at once.
    # (The eyes' LOCAL Jacobian does not depend on the first joint of a serial chain,
    # so we move one further up.)
    q2 = q.copy()
    q2[human.q_index("middle_cervical_X")] += 0.3
    assert not np.allclose(c.jacobian(q2), c.jacobian(q))
    np.testing.assert_allclose(c.jacobian(q2), fd_jacobian(human, q2)[:, c.v_index], atol=1e-6)
    # set/get round trip touches only the chain's joints
    q3 = c.set(q, np.zeros(c.n))
    assert np.all(c.get(q3) == 0)
    other = np.setdiff1d(np.arange(human.model.nq), c.q_index)
    np.testing.assert_array_equal(q3[other], q[other])


@pytest.mark.parametrize("which,chain", [("human", "5dof"), ("human", "10dof"), ("talos", "10dof")])
def test_reduced_model_jacobian_equals_the_column_selection(which, chain, request):
    """A chain as a Pinocchio reduced model (others locked) has the same eyes pose and
    Jacobian as the full model's columns the servo selects, at several configurations
    — including ones where the locked joints (root, legs, arms) are moved."""
    h = request.getfixturevalue(which)
    c = h.chain(chain)
    rng = np.random.default_rng(11)
    for k in range(4):
        q = random_q(h, rng)
        if k % 2:  # move every joint of the body, not only the gaze chain's
            lo = np.maximum(h.model.lowerPositionLimit, -0.5)
            hi = np.minimum(h.model.upperPositionLimit, 0.5)
            q = rng.uniform(lo, hi)
        red = c.reduced_model(q)
        assert red.model.nq == c.n and red.model.nv == c.n
        assert sorted(red.model.names[1:]) == sorted(c.joint_names)
        oMe_red, J_red = red.eyes_pose_and_jacobian(c.get(q))
        oMe, J = c.pose_and_jacobian(q)
        assert J_red.shape == (6, c.n)
        np.testing.assert_allclose(J_red, J, atol=1e-12)
        np.testing.assert_allclose(oMe_red, oMe, atol=1e-12)
        # and away from the build configuration, moving only the chain's joints
        q2 = c.set(q, c.get(q) + rng.uniform(-0.05, 0.05, c.n))
        np.testing.assert_allclose(
            red.eyes_pose_and_jacobian(c.get(q2))[1], c.jacobian(q2), atol=1e-12
        )
    # locked joints are baked in: once they move, the reduced model is stale (why the
    # servo selects columns of the full model, re-synchronised every tick)
    q3 = q.copy()
    q3[h.q_index(h.chain("13dof").joint_names[0])] += 0.5  # root x: pose changes
    assert not np.allclose(red.eyes_pose_and_jacobian(c.get(q3))[0], c.pose_and_jacobian(q3)[0])


def test_second_humanoid_talos_with_named_head_link(talos):
    assert talos.chain("5dof").joint_names == (
        "head_1_joint",
        "head_2_joint",
        "eye_yaw",
        "eye_pitch",
    )
    assert talos.chain("10dof").joint_names[:2] == ("torso_1_joint", "torso_2_joint")
    R = talos.eyes_pose(talos.q_neutral)[:3, :3]
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-12)  # REP 103: X forward, Z up
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=1e-12)


def test_model_stays_depth_first_so_dynamics_work(human):
    # appendModel inserts the eyes right after the head; CRBA relies on that ordering.
    q = random_q(human, np.random.default_rng(5))
    M = pin.crba(human.model, human.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    v = np.random.default_rng(6).normal(size=human.model.nv)
    tau = pin.rnea(human.model, human.data, q, np.zeros(human.model.nv), v)
    g = pin.rnea(human.model, human.data, q, np.zeros(human.model.nv), np.zeros(human.model.nv))
    np.testing.assert_allclose(M @ v, tau - g, atol=1e-9)


def test_bad_input_gives_clear_errors(human):
    with pytest.raises(HumanoidError, match="no link named 'nose'"):
        load_humanoid(head_link="nose")
    with pytest.raises(HumanoidError, match="URDF not found"):
        load_humanoid("nowhere/robot.urdf")
    with pytest.raises(HumanoidError, match="unknown chain"):
        human.chain("7dof")
    with pytest.raises(HumanoidError, match="no joint named"):
        human.chain(["middle_cervical_Y", "tail"])
    with pytest.raises(HumanoidError, match="shape"):
        human.eyes_pose(np.zeros(3))
    q = human.q_neutral.copy()
    q[0] = np.nan
    with pytest.raises(HumanoidError, match="NaN"):
        human.eyes_jacobian(q)


def test_visual_geometry_binds_to_the_model(human):
    vm = human.visual_model
    assert vm.ngeoms > 10
    names = {human.model.frames[g.parentFrame].name for g in vm.geometryObjects}
    assert "middle_head" in names


# -- the model's facts the director asks for (it never reads Pinocchio's objects:
# tests/test_architecture.py::test_the_director_never_reaches_into_pinocchio_objects)


@pytest.mark.parametrize("which", ["human", "talos"])
def test_support_q_indices_are_exactly_the_entries_that_move_the_eyes(which, request):
    h = request.getfixturevalue(which)
    idx = h.support_q_indices("eyes")
    assert list(idx) == sorted(set(idx.tolist()))
    assert {h.q_index(n) for n in ("eye_yaw", "eye_pitch")} <= set(idx.tolist())
    rng = np.random.default_rng(5)
    q = random_q(h, rng)
    base = h.eyes_pose(q)
    for i in range(h.model.nq):  # each entry moved alone: the eyes move iff it supports them
        q2 = q.copy()
        q2[i] += 0.3
        moved = not np.allclose(h.eyes_pose(q2), base, atol=1e-12)
        assert moved == (i in set(idx.tolist())), (i, h.model.names[i + 1])
    with pytest.raises(HumanoidError, match="no frame named"):
        h.support_q_indices("no_such_frame")


def test_q_limits_by_name_and_the_joint_parents(human):
    lo, hi = human.q_limits(("eye_pitch", "eye_yaw"))
    assert np.allclose(lo, np.radians([-28.0, -28.0])) and np.allclose(hi, np.radians([28, 28]))
    lo[0] = 5.0  # a copy: the model's limits stay
    assert human.q_limits(("eye_pitch",))[0][0] == pytest.approx(np.radians(-28.0))
    with pytest.raises(HumanoidError, match="no joint named"):
        human.q_limits(("no_such_joint",))
    parents = human.joint_parents
    assert len(parents) == len(human.joint_names) + 1 and parents[0] == 0
    assert all(0 <= p < j for j, p in enumerate(parents) if j > 0)  # depth-first
    assert human.joint_names[parents[human.joint_id("eye_pitch")] - 1] == "eye_yaw"


def test_the_eyes_centre_ignores_the_eye_joints_on_the_human_and_on_talos(human, talos):
    for h in (human, talos):
        assert h.eyes_centre_ignores_eye_joints()
        q = h.q_neutral.copy()
        centre = h.eyes_pose(q)[:3, 3]
        q[h.q_index("eye_yaw")], q[h.q_index("eye_pitch")] = 0.4, -0.3
        assert h.eyes_pose(q)[:3, 3].tobytes() == centre.tobytes()
