"""Features: values from geometry, interaction matrices against finite differences,
the twist convention, degenerate poses (never NaN) and SE(3) helpers."""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

import servo
import servo.tasks  # noqa: F401  (registers the "X onto Y" tasks for the check below)
from servo.features import (
    Circle,
    Feature,
    Line,
    Point,
    Points,
    Segment,
    Sphere,
    Stack,
    object_twist_in_camera,
    point_interaction,
    registered_features,
    wrap_angle,
)
from servo.se3 import (
    adjoint,
    exp_se3,
    from_translation_thetau,
    inv,
    inverse_transform_points,
    log_se3,
    look_at,
    look_at_pose,
    skew,
    transform_points,
)

RNG_SEED = 20031203


def random_poses(n: int, seed: int = RNG_SEED):
    """Camera poses 1.5–2.5 m in front of the object origin, tilted by up to ~30°."""
    rng = np.random.default_rng(seed)
    return [
        from_translation_thetau(rng.uniform(-0.3, 0.3, 3) + [0, 0, 2.0], rng.uniform(-0.5, 0.5, 3))
        for _ in range(n)
    ]


def features_under_test():
    return {
        "point": Point([0.1, 0.2, 0.3]),
        "line": Line([0.1, -0.2, 0.1], [1.0, 0.3, 0.2]),
        "sphere": Sphere([0.1, 0.1, 0.2], 0.3),
        "circle": Circle([0.1, 0.0, 0.2], [0.2, 0.3, 1.0], 0.25),
        "segment": Segment([0.1, 0.1, 0.0], [-0.2, 0.3, 0.1]),
        "stack": Stack(
            [
                Points([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]),
                Line([0, 0, 0], [0, 1, 0]),
                Sphere([0, 0, 0.5], 0.1),
                Segment([0, 0, 0], [0.2, 0, 0]),
            ]
        ),
    }


def finite_difference_interaction(f, cMo, h=1e-6):
    """Central differences of value() when the camera moves by the twist e_j (convention of
    servo.se3: cMo ← exp_se3(−T, dt) cMo); angle differences wrapped."""
    L = np.zeros((f.size, 6))
    for j in range(6):
        T = np.zeros(6)
        T[j] = 1.0
        d = f.value(exp_se3(-T, h) @ cMo) - f.value(exp_se3(T, h) @ cMo)
        for i in f.angular:
            d[i] = wrap_angle(d[i])
        L[:, j] = d / (2 * h)
    return L


def registered_examples():
    """Every example of every feature type of servo that registered itself (features and
    "X onto Y" tasks): no hand-kept list, a new feature is checked once defined -- every
    servo module imported first (a feature defined in servo.humanoid registers too,
    whichever tests ran before)."""
    for mod in pkgutil.walk_packages(servo.__path__, "servo."):
        importlib.import_module(mod.name)
    out = {}
    for key, cls in registered_features().items():
        if key.startswith("servo."):
            for name, f in cls.examples().items():
                out[f"{cls.__name__}:{name}"] = f
    return out


def test_every_registered_feature_gives_examples():
    keys = registered_features()
    assert {"servo.features.Cylinder", "servo.tasks.CylinderOnLines"} <= set(keys)
    for key, cls in keys.items():
        if key.startswith("servo."):
            ex = cls.examples()
            assert ex and all(isinstance(f, cls) for f in ex.values()), key
    assert "OntoTask" not in {c.__name__ for c in keys.values()}  # abstract base


def test_a_new_feature_registers_itself_and_must_give_examples():
    class Blob(Feature):
        size = 2

    assert registered_features()[f"{__name__}.{Blob.__qualname__}"] is Blob
    with pytest.raises(NotImplementedError, match="finite-difference check"):
        Blob.examples()


@pytest.mark.parametrize("name", sorted(registered_examples()))
def test_interaction_matches_finite_differences(name):
    f = registered_examples()[name]
    for cMo in random_poses(6):
        assert f.degeneracy(cMo) is None
        L = f.interaction(cMo)
        assert L.shape == (f.size, 6)
        np.testing.assert_allclose(L, finite_difference_interaction(f, cMo), atol=1e-6, rtol=0)
        s, L2, bad, _ = f.evaluate(cMo)  # the servo's one-call path agrees
        assert bad is None
        np.testing.assert_allclose(s, f.value(cMo), rtol=0, atol=1e-14)
        np.testing.assert_allclose(L2, L, rtol=0, atol=1e-14)


def test_line_theta_wrap_is_handled_across_pi():
    # A vertical line seen so that θ sits at ±π: the value jumps by 2π, the error wraps.
    f = Line([0.2, 0.0, 2.0], [0.0, 1.0, 0.0])
    rho, theta = f.value(np.eye(4))
    assert abs(abs(theta) - np.pi) < 1e-12 or abs(theta) < 1e-12
    cMo = from_translation_thetau([0, 0, 0], [0, 0, 1e-9])
    e = f.error(f.value(cMo), f.value(np.eye(4)))
    assert np.all(np.abs(e) < 1e-6)
    np.testing.assert_allclose(
        f.interaction(np.eye(4)), finite_difference_interaction(f, np.eye(4)), atol=1e-6
    )


def test_twist_convention_first_order():
    """ṡ = L T with T the camera twist in the camera frame: moving the camera by
    exp_se3(T, dt) changes s by L T dt + O(dt²)."""
    rng = np.random.default_rng(7)
    feats = features_under_test()
    for cMo in random_poses(3, seed=11):
        T = rng.normal(size=6) * [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]
        for f in feats.values():
            L = f.interaction(cMo)
            res = []
            for dt in (1e-3, 1e-4):
                ds = f.error(f.value(exp_se3(-T, dt) @ cMo), f.value(cMo))
                res.append(np.max(np.abs(ds - L @ T * dt)))
            assert res[1] < 1e-6
            assert res[1] <= res[0] / 50 + 1e-13  # second order: ÷100 when dt ÷10


def test_point_value_is_the_pinhole_projection():
    cMo = random_poses(1)[0]
    P = np.array([0.3, -0.2, 0.1])
    X, Y, Z = cMo[:3, :3] @ P + cMo[:3, 3]
    np.testing.assert_allclose(Point(P).value(cMo), [X / Z, Y / Z], atol=1e-15)


def test_points_closed_form_is_eq_2_6():
    pts = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0.05], [0.1, 0.1, 0], [-0.1, 0.1, -0.02]])
    for cMo in random_poses(3):
        P = pts @ cMo[:3, :3].T + cMo[:3, 3]
        rows = []
        for X, Y, Z in P:
            x, y = X / Z, Y / Z
            rows += [
                [-1 / Z, 0, x / Z, x * y, -(1 + x * x), y],
                [0, -1 / Z, y / Z, 1 + y * y, -x * y, -x],
            ]
        np.testing.assert_allclose(Points(pts).interaction(cMo), rows, atol=1e-14)
        np.testing.assert_allclose(
            point_interaction(P[:, 0] / P[:, 2], P[:, 1] / P[:, 2], P[:, 2]), rows, atol=1e-14
        )


def test_line_value_visp_convention_holds_for_projected_points():
    f = Line([0.1, -0.2, 0.1], [1.0, 0.3, 0.2])
    for cMo in random_poses(4):
        rho, theta = f.value(cMo)
        for lam in (-0.5, 0.0, 0.7):
            x, y = Point(f.point + lam * f.direction).value(cMo)
            assert abs(x * np.cos(theta) + y * np.sin(theta) - rho) < 1e-12
        assert -np.pi < theta <= np.pi


def _ellipse_residuals(s, pts):
    """(p − c)ᵀ N⁻¹ (p − c) for image points: 4 on the ellipse with moments n_ij = μ_ij/area."""
    c = s[:2]
    N = np.array([[s[2], s[3]], [s[3], s[4]]])
    d = pts - c
    return np.einsum("ni,ij,nj->n", d, np.linalg.inv(N), d)


def test_circle_ellipse_passes_through_projected_circle_points():
    f = Circle([0.1, 0.0, 0.2], [0.2, 0.3, 1.0], 0.25)
    a = np.cross(f.normal, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(f.normal, a)
    t = np.linspace(0, 2 * np.pi, 17)
    P3 = f.center + f.radius * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)
    for cMo in random_poses(4):
        pts = Points(P3).value(cMo).reshape(-1, 2)
        np.testing.assert_allclose(_ellipse_residuals(f.value(cMo), pts), 4.0, atol=1e-9)


def test_sphere_ellipse_is_its_limb_circle_and_disc_moments_are_r2_over_4():
    for cMo in random_poses(4):
        sph = Sphere([0.1, 0.1, 0.2], 0.3)
        C = sph.camera_center(cMo)
        dist2 = C @ C
        # the limb: circle of tangency of the rays from the optical centre
        limb_c = C * (1 - sph.radius**2 / dist2)
        limb_r = sph.radius * np.sqrt(dist2 - sph.radius**2) / np.sqrt(dist2)
        limb = Circle(limb_c, C, limb_r)
        np.testing.assert_allclose(sph.value(cMo), limb.value(np.eye(4)), atol=1e-12)
    # on the optical axis the image is a disc of radius r, r² = R²/(Z² − R²): n20 = r²/4
    Z, R = 2.0, 0.5
    s = Sphere([0, 0, Z], R).value(np.eye(4))
    r2 = R**2 / (Z**2 - R**2)
    np.testing.assert_allclose(s, [0, 0, r2 / 4, 0, r2 / 4], atol=1e-15)


def test_segment_value_from_its_end_points():
    f = Segment([0.1, 0.1, 0.0], [-0.2, 0.3, 0.1])
    cMo = random_poses(1)[0]
    x1, y1 = Point([0.1, 0.1, 0.0]).value(cMo)
    x2, y2 = Point([-0.2, 0.3, 0.1]).value(cMo)
    np.testing.assert_allclose(
        f.value(cMo),
        # ViSP vpFeatureSegment: α = atan2(y1 − y2, x1 − x2)
        [(x1 + x2) / 2, (y1 + y2) / 2, np.hypot(x2 - x1, y2 - y1), np.arctan2(y1 - y2, x1 - x2)],
    )


def test_stacked_rectangle_has_full_rank():
    f = Points([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])
    L = f.interaction(from_translation_thetau([0, 0, 1], [0, 0, 0]))
    assert L.shape == (8, 6)
    assert np.linalg.matrix_rank(L) == 6
    assert np.linalg.matrix_rank(Sphere([0, 0, 0], 0.1).interaction(random_poses(1)[0])) == 3


def test_object_motion_moves_features_by_dsdt_object():
    """(∂s/∂t)_object: the target moving by its twist V (camera frame) for dt changes s
    by dsdt_object·dt to first order."""
    rng = np.random.default_rng(3)
    feats = features_under_test()
    cMw = random_poses(1, seed=5)[0]
    V = object_twist_in_camera(
        cMw, velocity=[0.3, -0.1, 0.2], angular=[0.1, 0.2, -0.3], point=[0.1, 0.0, 0.2]
    )
    dt = 1e-5
    moved = exp_se3(V, dt) @ cMw  # points move as Ṗ = v + ω × P in the camera frame
    for f in feats.values():
        ds = f.error(f.value(moved), f.value(cMw))
        np.testing.assert_allclose(ds / dt, f.dsdt_object(cMw, V), atol=1e-4)
    # a pure world translation of a point target matches moving the point by hand
    u = rng.normal(size=3)
    p = np.array([0.1, 0.2, 0.3])
    V = object_twist_in_camera(cMw, velocity=u)
    ds = (Point(p + u * dt).value(cMw) - Point(p).value(cMw)) / dt
    np.testing.assert_allclose(ds, Point(p).dsdt_object(cMw, V), atol=1e-5)


def test_degenerate_poses_stay_finite_and_say_why():
    at_zero_depth = Point([0.2, 0.1, 0.0])
    eye = np.eye(4)
    for f, word in (
        (at_zero_depth, "behind"),
        (Point([0.0, 0.0, -1.0]), "behind"),
        (Line([0, 0, 1], [0, 0, 1]), "optical centre"),
        (Segment([0, 0, 1], [0, 0, 2]), "coincide"),
        (Sphere([0, 0, 0.2], 0.5), "image plane"),
        (Circle([0, 0, 1], [1, 0, 0], 0.2), "edge-on"),
    ):
        assert np.all(np.isfinite(f.value(eye))), f
        assert np.all(np.isfinite(f.interaction(eye))), f
        assert word in f.degeneracy(eye)
    zero_sphere = Sphere([0, 0, 2], 0.0)
    assert np.all(np.isfinite(zero_sphere.interaction(eye)))
    assert zero_sphere.degeneracy(eye) is None
    np.testing.assert_allclose(zero_sphere.value(eye), 0.0)
    zero_circle = Circle([0.1, 0.2, 2.0], [0.1, 0.2, 1.0], 0.0)  # a point: the centre, N = 0
    assert zero_circle.degeneracy(eye) is None
    np.testing.assert_allclose(zero_circle.value(eye), [0.05, 0.1, 0, 0, 0], atol=1e-15)
    assert np.linalg.matrix_rank(zero_circle.interaction(eye)) == 2
    coincident = Points([[0.1, 0.1, 1.0]] * 4)
    assert np.all(np.isfinite(coincident.interaction(eye)))
    assert np.linalg.matrix_rank(coincident.interaction(eye)) == 2


def test_bad_input_gives_clear_errors():
    with pytest.raises(ValueError, match="Points"):
        Points([1.0, 2.0])
    with pytest.raises(ValueError, match="radius"):
        Sphere([0, 0, 1], -1.0)
    with pytest.raises(ValueError, match="direction"):
        Line([0, 0, 1], [0, 0, 0])
    with pytest.raises(ValueError, match="4x4"):
        Point([0, 0, 1]).value(np.eye(3))
    with pytest.raises(ValueError, match="Stack"):
        Stack([])


# --------------------------------------------------------------------------- se3
def test_exp_se3_is_the_matrix_exponential_and_log_inverts_it():
    rng = np.random.default_rng(1)
    for _ in range(5):
        T = rng.normal(size=6)
        hat = np.zeros((4, 4))
        hat[:3, :3] = skew(T[3:])
        hat[:3, 3] = T[:3]
        np.testing.assert_allclose(exp_se3(T, 0.3), expm(0.3 * hat), atol=1e-12)
        np.testing.assert_allclose(log_se3(exp_se3(T, 0.3)), 0.3 * T, atol=1e-9)
    np.testing.assert_allclose(exp_se3(np.r_[1, 2, 3, 0, 0, 0], 0.5)[:3, 3], [0.5, 1, 1.5])


def test_inverse_transform_points_undoes_transform_points():
    """Rᵀ (p − t): transform_points(inv(M), ·) to rounding, R.T @ (p - t) bit for bit on
    one point (the inline forms it replaced), and the inverse of transform_points."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        M = exp_se3(rng.normal(size=6) * 2.0)
        P = rng.normal(size=(7, 3)) * 4.0
        Q = inverse_transform_points(M, P)
        np.testing.assert_allclose(Q, transform_points(inv(M), P), atol=1e-12)
        np.testing.assert_allclose(transform_points(M, Q), P, atol=1e-12)
        p = P[0]
        q = inverse_transform_points(M, p)
        assert q.shape == (3,)
        assert q.tobytes() == (M[:3, :3].T @ (p - M[:3, 3])).tobytes()


def test_from_translation_thetau_inv_adjoint():
    tu = np.radians([10, -10, 50])
    M = from_translation_thetau([0.15, -0.1, 1.0], tu)
    np.testing.assert_allclose(M[:3, :3], Rotation.from_rotvec(tu).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(inv(M) @ M, np.eye(4), atol=1e-14)
    # adjoint maps a body twist to the same motion seen from another frame
    T_b = np.array([0.1, -0.2, 0.3, 0.4, 0.1, -0.2])
    lhs = M @ exp_se3(T_b, 1e-3) @ inv(M)
    np.testing.assert_allclose(lhs, exp_se3(adjoint(M) @ T_b, 1e-3), atol=1e-12)
    np.testing.assert_allclose(transform_points(M, [[0, 0, 0]]), [M[:3, 3]])


def test_look_at_centres_the_target_with_no_roll():
    eye, target = np.array([3.0, -2.0, 1.5]), np.array([0.0, 0.5, 0.8])
    cMw = look_at(eye, target)
    R = cMw[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) > 0
    np.testing.assert_allclose(Point(target).value(cMw), [0, 0], atol=1e-14)
    assert Point(target).depth(cMw) == pytest.approx(np.linalg.norm(target - eye))
    assert abs(R[0] @ [0, 0, 1]) < 1e-14  # x (right) parallel to the ground
    assert R[1] @ [0, 0, 1] < 0  # y points down
    np.testing.assert_allclose(transform_points(cMw, eye), 0, atol=1e-14)
    # straight down: still a valid rotation (the degenerate rule: see the next test)
    R2 = look_at([0, 0, 5], [0, 0, 0])[:3, :3]
    np.testing.assert_allclose(R2 @ R2.T, np.eye(3), atol=1e-14)
    with pytest.raises(ValueError, match="coincide"):
        look_at([1, 1, 1], [1, 1, 1])


def test_look_at_is_look_at_pose_inverted_with_one_degenerate_rule():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(200):
        eye, target = rng.normal(size=3) * 3, rng.normal(size=3) * 3
        wMc, ok = look_at_pose(eye, target)
        cMw = look_at(eye, target)
        assert ok and np.array_equal(cMw[:3, :3], wMc[:3, :3].T)
        np.testing.assert_allclose(cMw, inv(wMc), rtol=0, atol=1e-14)
    # looking straight down or up: the side is previous_right when given (made
    # orthogonal to the front), else world -y: a camera facing +x tilted onto the vertical
    for target_z in (-2.0, 2.0):
        eye = np.array([0.5, 0.2, 1.0])
        target = eye + [0.0, 0.0, target_z]
        wMc, ok = look_at_pose(eye, target)
        assert not ok
        np.testing.assert_allclose(wMc[:3, 0], [0, -1, 0], atol=1e-15)
        np.testing.assert_allclose(wMc[:3, 2], [0, 0, np.sign(target_z)], atol=1e-15)
        np.testing.assert_allclose(look_at(eye, target), inv(wMc), atol=1e-14)  # same rule
        tilted, ok_tilted = look_at_pose(eye, eye + [1e-6, 0.0, target_z])  # facing +x
        assert ok_tilted
        np.testing.assert_allclose(tilted[:3, :3], wMc[:3, :3], atol=1e-6)
        previous = np.array([1.0, 1.0, 0.3])
        wMc_p, ok_p = look_at_pose(eye, target, previous_right=previous)
        assert not ok_p
        np.testing.assert_allclose(wMc_p[:3, 0], [2 ** -0.5, 2 ** -0.5, 0], atol=1e-15)
        R = wMc_p[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) > 0
    # eye == target: the front is world +x (so the side is -y, as above), ok False
    wMc, ok = look_at_pose([1, 2, 3], [1, 2, 3])
    assert not ok
    np.testing.assert_allclose(wMc[:3, :3], [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-15)
    np.testing.assert_array_equal(wMc[:3, 3], [1, 2, 3])


def _visp_sphere_projection(x0, y0, z0, r):
    """ViSP's vpSphere::projection closed form (Chaumette 1990 eq 2.72 with n_ij = μ_ij/a):
    the ellipse's half-axes A, B and slope E of its main axis."""
    s = z0 * z0 - r * r
    if abs(x0) > 1e-6:
        e = y0 / x0
        b = r / np.sqrt(s)
        a = r * np.sqrt(x0 * x0 + y0 * y0 + z0 * z0 - r * r) / s
        E, A, B = (e, a, b) if abs(e) <= 1.0 else (-1.0 / e, b, a)
    else:
        E, A, B = 0.0, r / np.sqrt(s), r * np.sqrt(y0 * y0 + z0 * z0 - r * r) / s
    det = 4 * (1 + E * E)
    return np.array(
        [
            x0 * z0 / s,
            y0 * z0 / s,
            (A * A + (B * E) ** 2) / det,
            (A * A - B * B) * E / det,
            (B * B + (A * E) ** 2) / det,
        ]
    )


def test_sphere_matches_visp_projection():
    for C in ([0.3, 0.2, 2.0], [0.0, 0.5, 1.5], [-0.4, 0.9, 2.5], [0.5, -2.0, 2.0]):
        np.testing.assert_allclose(
            Sphere(C, 0.3).value(np.eye(4)), _visp_sphere_projection(*C, 0.3), atol=1e-15
        )


def test_points_error_norm_is_the_numpy_forms_bit_for_bit():
    from servo.se3 import exp_se3

    rng = np.random.default_rng(17)
    for k in range(3000):
        P = Points(rng.normal(size=(4, 3)) * 0.5)
        cMo = exp_se3(rng.normal(size=6), 1.0)
        if k % 3 == 0:  # points in front; else some behind or near the image plane
            cMo[2, 3] += 3.0
        if k % 100 == 0:
            cMo[2, 3] = -(cMo[2, :3] @ P.points[0])  # a point on the image plane: Z = 0
        s_star = rng.normal(size=8) * 0.3
        e = P.value(cMo) - s_star
        assert P.error_norm(cMo, s_star) == float(np.sqrt(e @ e))


def test_mean_normal_equations_of_point_rows_are_the_full_sums_bit_for_bit():
    """normal_equations_mean(point_rows=True) leaves out the products of L*'s zeros: the
    same floats wherever e2 is finite (else the law falls back and reads none of them);
    ``values`` are project_rows' floats."""
    import pickle

    from servo.se3 import exp_se3, inv, look_at_pose

    rng = np.random.default_rng(23)
    for k in range(2000):
        P = Points(rng.normal(size=(4, 3)) * 0.3)
        wMc, _ = look_at_pose(rng.normal(size=3) * 0.5 + [0, 0, -2.5], rng.normal(size=3) * 0.05)
        cMo = inv(wMc) if k % 10 else exp_se3(rng.normal(size=6), 1.0)
        if k % 97 == 0:
            cMo = cMo.copy()
            cMo[0, 3] = 1e200  # a non-finite e2
        wMd, _ = look_at_pose(rng.normal(size=3) * 0.3 + [0, 0, -2.0], [0, 0, 0])
        s_star, L_star = P.value_and_interaction(inv(wMd))
        L_rows = L_star.tolist()
        assert Points.point_rows_of(L_rows)
        args = (cMo.tolist(), s_star.tolist(), L_rows, (0.8, 0.6))
        full = P.normal_equations_mean(*args)
        values: list = []
        short = P.normal_equations_mean(*args, values=values, point_rows=True)
        if full is None:
            assert short is None
        elif not np.isfinite(full[2]):
            assert not np.isfinite(short[2])
        else:
            assert pickle.dumps(full) == pickle.dumps(short)
            assert pickle.dumps(values) == pickle.dumps(P.project_rows(args[0]))
    L = np.ones((8, 6))
    assert not Points.point_rows_of(L.tolist())  # a given L* without the zeros: all sums
