"""Kochanek–Bartels splines and travelling along them (thesis Annex C)."""

import numpy as np
import pytest

from servo.spline import EaseInOut, Linear, SplineTravel, TCBSpline

KEYS = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [3.0, 1.0, 0.0]])


def test_curve_passes_through_every_key():
    for durations in ("chord", "uniform"):
        sp = TCBSpline(KEYS, tension=0.3, continuity=-0.2, bias=0.4, durations=durations)
        np.testing.assert_allclose(sp.evaluate(sp.knots), KEYS, atol=1e-12)


def test_catmull_rom_tangents_by_hand():
    # t = c = b = 0: DS_i = DD_i = (P_{i+1} − P_{i−1}) / 2 (eq C.2, C.3)
    sp = TCBSpline(KEYS, durations="uniform")
    ds, dd = sp.tangents()
    np.testing.assert_allclose(dd[1], [0.5, 0.5, 0.0])
    np.testing.assert_allclose(ds[2], [1.0, 0.5, 0.0])
    # three uniform segments: s runs 3x faster than each segment's u
    np.testing.assert_allclose(sp.derivative(1 / 3 + 1e-12), [1.5, 1.5, 0.0], atol=1e-9)


def test_tension_one_gives_straight_segments():
    sp = TCBSpline(KEYS, tension=1.0, durations="uniform")
    mid = sp.evaluate(1 / 6)  # middle of segment 0
    np.testing.assert_allclose(mid, [0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(sp.derivative(1 / 3), 0.0, atol=1e-9)


def test_bias_and_continuity_by_hand():
    # b = 1: both tangents = (1 − t)(P_i − P_{i−1}) (the incoming chord)
    sp = TCBSpline(KEYS, bias=1.0, durations="uniform")
    ds, dd = sp.tangents()
    np.testing.assert_allclose(ds[2], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(dd[2], [0.0, 1.0, 0.0])
    # c = −1: DS_i = incoming chord, DD_i = outgoing chord → a corner at the key
    sp = TCBSpline(KEYS, continuity=-1.0, durations="uniform")
    ds, dd = sp.tangents()
    np.testing.assert_allclose(ds[1], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(dd[1], [0.0, 1.0, 0.0])


def test_kochanek_rescaling_removes_speed_jumps():
    keys = np.array([[0.0, 0, 0], [0.2, 0, 0], [4.0, 0.5, 0], [5.0, 3.0, 0]])
    fixed = TCBSpline(keys, speed_correction=True)
    raw = TCBSpline(keys, speed_correction=False)
    for k in fixed.knots[1:-1]:
        a, b = fixed.derivative(k - 1e-9), fixed.derivative(k + 1e-9)
        np.testing.assert_allclose(a, b, rtol=1e-6)
    k = raw.knots[1]
    ratio = np.linalg.norm(raw.derivative(k + 1e-9)) / np.linalg.norm(raw.derivative(k - 1e-9))
    assert ratio < 0.2  # without the correction the speed collapses after the short segment


def test_arc_length_of_a_closed_circle():
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    sp = TCBSpline(np.c_[2 * np.cos(ang), 2 * np.sin(ang), np.zeros(16)], closed=True)
    assert sp.length == pytest.approx(4 * np.pi, rel=2e-3)
    np.testing.assert_allclose(sp.evaluate(1.0), sp.evaluate(0.0), atol=1e-12)


def test_arclength_travel_has_constant_speed_on_uneven_keys():
    keys = np.array([[0.0, 0, 0], [0.3, 0.1, 0], [0.5, 0.4, 0], [5.0, 1.0, 0], [6.0, 4.0, 1.0]])
    times = np.linspace(0, 10, 201)

    def speeds(by_arclength, durations="chord"):
        sp = TCBSpline(keys, durations=durations)
        tr = SplineTravel(sp, 10.0, by_arclength=by_arclength)
        p = np.array([tr.position(t) for t in times])
        return np.linalg.norm(np.diff(p, axis=0), axis=1)

    even = speeds(True)
    assert np.ptp(even) < 0.01 * even.mean()
    raw = speeds(False, "uniform")
    assert np.ptp(raw) > even.mean()  # the spline's own parameter crawls on short segments


def test_ease_in_out_starts_and_stops_smoothly():
    tr = SplineTravel(TCBSpline(KEYS), 8.0, EaseInOut(0.25, 0.25))
    np.testing.assert_allclose(tr.velocity(0.0), 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.velocity(8.0), 0.0, atol=1e-9)
    v_mid = np.linalg.norm(tr.velocity(4.0))
    assert v_mid == pytest.approx(tr.spline.length / 8.0 / (1 - 0.25), rel=0.02)
    np.testing.assert_allclose(tr.position(8.0), KEYS[-1], atol=1e-9)
    # the velocity is the time derivative of the position
    t, h = 1.3, 1e-4
    fd = (tr.position(t + h) - tr.position(t - h)) / (2 * h)
    np.testing.assert_allclose(tr.velocity(t), fd, rtol=0.02, atol=1e-3)
    assert Linear()(0.3) == 0.3


def test_changing_the_travel_time_while_running_does_not_jump():
    tr = SplineTravel(TCBSpline(KEYS), 10.0, EaseInOut(0.2, 0.2))
    before = tr.position(4.0)
    v_before = np.linalg.norm(tr.velocity(4.0))
    tr.set_duration(20.0, 4.0)
    np.testing.assert_allclose(tr.position(4.0), before, atol=1e-12)
    assert tr.end_time == pytest.approx(20.0)
    assert np.linalg.norm(tr.velocity(4.0)) == pytest.approx(v_before * 6 / 16, rel=1e-6)
    np.testing.assert_allclose(tr.position(20.0), KEYS[-1], atol=1e-9)
    with pytest.raises(ValueError, match="elapsed"):
        tr.set_duration(3.0, 5.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"points": [[0, 0, 0]]}, "n ≥ 2"),
        ({"points": KEYS, "tension": [0, 0]}, "one value per key"),
        ({"points": KEYS, "bias": 2.0}, r"\[-1, 1\]"),
        ({"points": [[0, 0, 0], [0, 0, 0]]}, "coincide"),
        ({"points": KEYS, "durations": [1, -1, 1]}, "positive"),
        ({"points": [[0, 0, np.nan], [1, 0, 0]]}, "finite"),
    ],
)
def test_bad_splines_are_refused_clearly(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TCBSpline(**kwargs)


def test_bad_travel_times_are_refused():
    with pytest.raises(ValueError, match="positive"):
        SplineTravel(TCBSpline(KEYS), 0.0)
    with pytest.raises(ValueError):
        EaseInOut(0.7, 0.6)


def test_one_parameter_float_path_has_numpys_bits():
    """evaluate / point of one float, parameter_at_length of one float and the timings
    run in plain float arithmetic: the same bits as numpy's array path (einsum,
    np.interp, np.clip) on random 3-D curves, at the knots, the ends and outside."""
    rng = np.random.default_rng(7)
    for trial in range(40):
        keys = rng.normal(size=(int(rng.integers(2, 7)), 3)) * rng.choice([0.01, 1.0, 50.0])
        kw = ({"tension": float(rng.uniform(-1, 1)), "continuity": float(rng.uniform(-1, 1)),
               "bias": float(rng.uniform(-1, 1))} if trial % 2 else {})
        if trial % 3 == 0:  # a loop (an object's looping path), uniform or timed segments
            kw["closed"] = True
            kw["durations"] = "uniform" if trial % 2 else list(rng.uniform(0.5, 3.0, len(keys)))
        sp = TCBSpline(keys, **kw)
        ss = np.concatenate([rng.random(60), sp.knots, [0.0, -0.0, 1.0, -0.3, 1.7]])
        ref = sp.evaluate(ss)  # the array path
        for s, want in zip(ss.tolist(), ref):
            assert sp.evaluate(s).tobytes() == want.tobytes()
            assert np.array(sp.point(s)).tobytes() == want.tobytes()
        lengths = np.concatenate([rng.uniform(-0.1, 1.1 * sp.length, 60), [0.0, sp.length]])
        ref = sp.parameter_at_length(lengths)
        for x, want in zip(lengths.tolist(), ref):
            assert np.float64(sp.parameter_at_length(x)).tobytes() == want.tobytes()
    for timing in (Linear(), EaseInOut()):
        for tau in (-0.0, 0.0, -1e-300, 1e-300, 0.3, 0.7, 1.0, 1.0 + 1e-16, 2.0, float("nan")):
            clipped = np.clip(np.float64(tau), 0.0, 1.0)
            assert np.float64(Linear()(tau)).tobytes() == clipped.tobytes()
            assert np.isnan(timing(tau)) == np.isnan(tau)
    travel = SplineTravel(TCBSpline(KEYS), 2.0, EaseInOut(), start_time=1.0)
    for t in np.arange(0.0, 3.2, 0.04).tolist():
        assert travel.position(t).tolist() == travel.position_f(t)


@pytest.mark.parametrize("timing", [EaseInOut(0.25, 0.3), EaseInOut(0.0, 0.0), Linear()])
@pytest.mark.parametrize("by_arclength", [True, False])
def test_position_f_is_the_chain_of_its_steps_bit_for_bit(timing, by_arclength):
    tr = SplineTravel(TCBSpline(KEYS), 7.0, timing, start_time=0.5, by_arclength=by_arclength)
    for t in np.linspace(-1.0, 9.0, 801).tolist():
        u = tr.timing(tr.progress(t))  # the arclength parameter of eased progress u
        s = float(tr.spline.parameter_at_length(u * tr.spline.length)) if by_arclength else u
        chain = tr.spline.point(s)
        assert np.array(tr.position_f(t)).tobytes() == np.array(chain).tobytes()
