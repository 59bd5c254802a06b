"""Tests of the torque-shaped / bang-bang references (Junkins, Rahman & Bang 1991, Eqs 12-16).

The independent answers are: a literal transcription of Eq 13 (``f_paper``), adaptive
quadrature (``scipy.integrate.quad``) split at the breakpoints, the textbook bang-bang solution,
and hand-evaluated values of Eq 15.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from slewopt.references import (
    ALPHA_MAX,
    BangBangProfile,
    Profile,
    TorqueShapedProfile,
    maneuver_time,
    shape_factor,
    smooth_sign,
    smooth_sign_double_integral,
    smooth_sign_integral,
    solve_eq15,
)

ALPHAS = [0.0, 0.05, 0.1, 0.2, 0.249, 0.25]
SMOOTH_ALPHAS = [0.03, 0.1, 0.2, 0.249, 0.25]
TF = 3.7  # an arbitrary maneuver time [s]

# A TAMU-like rig: hub + 4 beams; the numbers only need to be plausible.
U_MAX = 1.75  # N m
INERTIA = 8.65  # kg m^2
ANGLE = 0.9  # rad


# ------------------------------------------------------------------------ independent tools
def f_paper(t: float, alpha: float, tf: float) -> float:
    """Eq 13 transcribed literally, one scalar at a time."""
    dt = alpha * tf
    t1, t2, t3 = tf / 2 - dt, tf / 2 + dt, tf - dt
    if t < 0 or t > tf:
        return 0.0
    if dt == 0.0:  # bang-bang sign function
        return 1.0 if t < tf / 2 else -1.0
    if t <= dt:
        x = t / dt
        return x**2 * (3 - 2 * x)
    if t <= t1:
        return 1.0
    if t <= t2:
        x = (t - t1) / (2 * dt)
        return 1 - 2 * (x**2 * (3 - 2 * x))
    if t <= t3:
        return -1.0
    x = (t - t3) / dt
    return -1 + x**2 * (3 - 2 * x)


def fprime_paper(t: float, alpha: float, tf: float) -> float:
    """Derivative of Eq 13, differentiated by hand (interior of each piece)."""
    dt = alpha * tf
    t1, t2, t3 = tf / 2 - dt, tf / 2 + dt, tf - dt
    if t < 0 or t > tf:
        return 0.0
    if t <= dt:
        x = t / dt
        return 6 * x * (1 - x) / dt
    if t <= t1:
        return 0.0
    if t <= t2:
        x = (t - t1) / (2 * dt)
        return -2 * 6 * x * (1 - x) / (2 * dt)
    if t <= t3:
        return 0.0
    x = (t - t3) / dt
    return 6 * x * (1 - x) / dt


def breaks(alpha: float, tf: float) -> list[float]:
    dt = alpha * tf
    return sorted({0.0, dt, tf / 2 - dt, tf / 2, tf / 2 + dt, tf - dt, tf})


def _segments(upper: float, alpha: float, tf: float) -> list[tuple[float, float]]:
    pts = [b for b in breaks(alpha, tf) if b < upper] + [min(upper, tf)]
    return [(a, b) for a, b in itertools.pairwise(pts) if b > a]


def F_quad(T: float, alpha: float, tf: float) -> float:
    """int_0^T f by quadrature on each smooth piece."""
    if T <= 0:
        return 0.0
    return sum(
        quad(f_paper, a, b, args=(alpha, tf), epsabs=1e-16, epsrel=1e-13, limit=200)[0]
        for a, b in _segments(T, alpha, tf)
    )


def G_quad(T: float, alpha: float, tf: float) -> float:
    """int_0^T int_0^tau f via Cauchy's formula int_0^T (T - tau) f(tau) dtau (for T <= tf f
    vanishes beyond; for T > tf the integrand (T - tau) f(tau) still only lives on [0, tf])."""
    if T <= 0:
        return 0.0
    return sum(
        quad(
            lambda s: (T - s) * f_paper(s, alpha, tf),
            a,
            b,
            epsabs=1e-16,
            epsrel=1e-13,
            limit=200,
        )[0]
        for a, b in _segments(T, alpha, tf)
    )


def bang_bang_states(t: np.ndarray, start: float, angle: float, a: float):
    """Textbook rest-to-rest bang-bang for theta'' = +-a."""
    tf = 2 * math.sqrt(abs(angle) / a)
    sg = math.copysign(1.0, angle)
    tc = np.clip(t, 0, tf)
    first = tc < tf / 2
    theta = np.where(first, start + sg * a * tc**2 / 2, start + angle - sg * a * (tf - tc) ** 2 / 2)
    rate = np.where(first, sg * a * tc, sg * a * (tf - tc))
    acc = np.where((t >= 0) & (t < tf / 2), sg * a, np.where((t >= tf / 2) & (t < tf), -sg * a, 0))
    return theta, rate, acc


# ------------------------------------------------------------------------------ Eq 13 itself
@pytest.mark.parametrize("alpha", ALPHAS)
def test_smooth_sign_matches_eq13(alpha: float) -> None:
    t = np.concatenate([np.linspace(-0.5, TF + 0.5, 1201), np.array(breaks(alpha, TF))])
    if alpha == 0.0:  # the jump points of the sign function are a convention; avoid them
        t = t[~np.isin(t, [0.0, TF / 2, TF])]
    expected = np.array([f_paper(x, alpha, TF) for x in t])
    np.testing.assert_allclose(smooth_sign(t, alpha, TF), expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("alpha", SMOOTH_ALPHAS)
def test_smooth_sign_and_derivative_continuous_at_breakpoints(alpha: float) -> None:
    dt = alpha * TF
    eps = 1e-9 * TF
    h = 1e-5 * TF
    for b in breaks(alpha, TF):
        fl = smooth_sign(b - eps, alpha, TF)
        fr = smooth_sign(b + eps, alpha, TF)
        # |f'| <= 3/(2 dt); a jump would be O(1)
        assert abs(fl - fr) < 1e-12 + 2 * eps * 1.5 / dt, (b, fl, fr)
        # one-sided second-order differences; a kink would make them differ by ~1/dt
        f0 = smooth_sign(b, alpha, TF)
        left = (3 * f0 - 4 * smooth_sign(b - h, alpha, TF) + smooth_sign(b - 2 * h, alpha, TF)) / (
            2 * h
        )
        right = (
            -3 * f0 + 4 * smooth_sign(b + h, alpha, TF) - smooth_sign(b + 2 * h, alpha, TF)
        ) / (2 * h)
        assert abs(left - right) < 1e-4 / dt, (b, left, right)
        # and both agree with the hand derivative (zero at every breakpoint of Eq 13; tf/2,
        # where f crosses zero, is included too)
        for side in (left, right):
            assert abs(side - fprime_paper(b, alpha, TF)) < 1e-4 / dt, (b, side)


@pytest.mark.parametrize("alpha", SMOOTH_ALPHAS)
def test_derivative_interior_matches_hand_derivative(alpha: float) -> None:
    # guards against a blend of the wrong width/shape that still meets the breakpoints flat
    t = np.linspace(0.0, TF, 997)[1:-1]
    h = 1e-6 * TF
    fd = (smooth_sign(t + h, alpha, TF) - smooth_sign(t - h, alpha, TF)) / (2 * h)
    expected = np.array([fprime_paper(x, alpha, TF) for x in t])
    np.testing.assert_allclose(fd, expected, rtol=0, atol=1e-5 / (alpha * TF))


# ---------------------------------------------------------------------------------- Eq 15
@pytest.mark.parametrize("alpha", [0.2, 0.1, 0.0, 0.249, 0.05, 0.25])
def test_eq15_against_nested_quadrature(alpha: float) -> None:
    pts = breaks(alpha, TF)
    inner = lambda tau: F_quad(tau, alpha, TF)  # noqa: E731
    G_nested = sum(
        quad(inner, a, b, epsabs=0.0, epsrel=1e-13, limit=200)[0]
        for a, b in itertools.pairwise(pts)
        if b > a
    )
    eq15 = (0.25 - alpha / 2 + alpha**2 / 10) * TF**2
    assert G_nested == pytest.approx(eq15, rel=1e-12, abs=0)
    assert shape_factor(alpha) * TF**2 == pytest.approx(G_nested, rel=1e-12, abs=0)
    assert smooth_sign_double_integral(TF, alpha, TF) == pytest.approx(G_nested, rel=1e-12, abs=0)
    # and via Cauchy's formula (a second, independent quadrature)
    assert G_quad(TF, alpha, TF) == pytest.approx(eq15, rel=1e-12, abs=0)


def test_shape_factor_hand_values() -> None:
    assert shape_factor(0.0) == 0.25
    assert shape_factor(0.2) == pytest.approx(0.154, rel=1e-15)
    assert shape_factor(0.1) == pytest.approx(0.201, rel=1e-15)
    # decreasing on [0, 1/4) towards 21/160
    a = np.linspace(0, 0.2499, 200)
    s = np.array([shape_factor(x) for x in a])
    assert np.all(np.diff(s) < 0)
    assert s[-1] > 21 / 160


# ------------------------------------------------------------------------ closed-form F, G
def _sample_times(alpha: float) -> np.ndarray:
    rng = np.random.default_rng(1991)
    return np.unique(
        np.concatenate(
            [
                np.linspace(-0.3, TF + 0.3, 41),
                rng.uniform(0, TF, 25),
                np.array(breaks(alpha, TF)),
                np.array(breaks(alpha, TF)) + 1e-7,
                np.array(breaks(alpha, TF)) - 1e-7,
            ]
        )
    )


@pytest.mark.parametrize("alpha", ALPHAS)
def test_single_integral_against_quadrature(alpha: float) -> None:
    t = _sample_times(alpha)
    expected = np.array([F_quad(x, alpha, TF) for x in t])
    got = smooth_sign_integral(t, alpha, TF)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14 * TF)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_double_integral_against_quadrature(alpha: float) -> None:
    t = _sample_times(alpha)
    expected = np.array([G_quad(x, alpha, TF) for x in t])
    got = smooth_sign_double_integral(t, alpha, TF)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14 * TF**2)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_integrals_continuous_at_breakpoints(alpha: float) -> None:
    eps = 1e-10 * TF
    for b in breaks(alpha, TF):
        for fn, scale in ((smooth_sign_integral, 1.0), (smooth_sign_double_integral, TF)):
            jump = abs(fn(b + eps, alpha, TF) - fn(b - eps, alpha, TF))
            assert jump <= 2.5 * eps * scale + 1e-15 * TF * scale, (fn.__name__, b, jump)


def test_integral_hand_values() -> None:
    alpha = 0.2
    dt = alpha * TF
    assert smooth_sign_integral(dt, alpha, TF) == pytest.approx(dt / 2, rel=1e-14)
    # peak rate: dt/2 + (tf/2 - 2 dt) + 2 dt int_0^1/2 (1 - 2 h) = tf/2 - 7 dt/8
    assert smooth_sign_integral(TF / 2, alpha, TF) == pytest.approx(TF / 2 - 7 * dt / 8, rel=1e-14)
    assert smooth_sign_integral(TF, alpha, TF) == pytest.approx(0.0, abs=1e-14)
    assert smooth_sign_double_integral(dt, alpha, TF) == pytest.approx(3 * dt**2 / 20, rel=1e-13)


# ------------------------------------------------------------------------ profile behaviour
@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("angle", [ANGLE, -ANGLE])
def test_boundary_conditions_eq14(alpha: float, angle: float) -> None:
    start = 0.3
    p = TorqueShapedProfile(angle, U_MAX, INERTIA, alpha, start=start)
    th0, w0, _ = p.states(0.0)
    assert th0 == start
    assert w0 == 0.0
    # approach tf from the left (t >= tf is clamped to the final state by construction)
    th1, w1, _ = p.states(p.tf * (1 - 1e-13))
    assert th1 == pytest.approx(start + angle, rel=1e-12, abs=1e-12)
    assert abs(w1) < 1e-11
    thf, wf, af = p.states(p.tf)
    assert (thf, wf, af) == (start + angle, 0.0, 0.0)
    # rate is one-signed (no overshoot) and peaks at tf/2 with (u/I) (tf/2 - 7 dt/8)
    t = np.linspace(0, p.tf, 2001)
    _, w, _ = p.states(t)
    assert np.all(np.sign(angle) * w >= 0)
    _, wmid, _ = p.states(p.tf / 2)
    peak = np.sign(angle) * U_MAX / INERTIA * (p.tf / 2 - 7 * p.delta_t / 8)
    assert wmid == pytest.approx(peak, rel=1e-13)
    assert np.max(np.abs(w)) == pytest.approx(abs(peak), rel=1e-6)
    if alpha > 0:
        assert p.torque(0.0) == 0.0
        assert abs(p.torque(p.tf)) < 1e-15
        assert abs(p.torque(p.tf * (1 - 1e-9))) < 1e-9 * U_MAX


@pytest.mark.parametrize("alpha", ALPHAS)
def test_states_are_rest_outside_and_consistent_inside(alpha: float) -> None:
    p = TorqueShapedProfile(-ANGLE, U_MAX, INERTIA, alpha, start=1.0)
    before = np.array([-10.0, -1e-3, -np.inf])
    after = np.array([p.tf + 1e-9, p.tf + 5.0, np.inf])
    for arr, val in ((before, p.start), (after, p.final)):
        th, w, a = p.states(arr)
        np.testing.assert_array_equal(th, val)
        np.testing.assert_array_equal(w, 0.0)
        np.testing.assert_array_equal(a, 0.0)
        np.testing.assert_array_equal(p.torque(arr), 0.0)
    # inside: accel = torque / I and theta, rate are its integrals (vs quadrature)
    t = np.linspace(0.05, 0.95, 7) * p.tf
    th, w, a = p.states(t)
    np.testing.assert_allclose(a, p.torque(t) / INERTIA, rtol=1e-15, atol=0)
    k = -U_MAX / INERTIA
    np.testing.assert_allclose(w, [k * F_quad(x, alpha, p.tf) for x in t], rtol=1e-12)
    np.testing.assert_allclose(th - 1.0, [k * G_quad(x, alpha, p.tf) for x in t], rtol=1e-12)
    assert float(np.max(np.abs(p.torque(np.linspace(0, p.tf, 5001))))) <= U_MAX


def test_tf_is_eq16() -> None:
    alpha = 0.2
    p = TorqueShapedProfile(ANGLE, U_MAX, INERTIA, alpha)
    expected = math.sqrt(ANGLE * INERTIA / (U_MAX * (0.25 - alpha / 2 + alpha**2 / 10)))
    assert p.tf == pytest.approx(expected, rel=1e-15)
    assert maneuver_time(-ANGLE, U_MAX, INERTIA, alpha) == p.tf
    assert p.name == "torque-shaped"
    assert p.breakpoints == pytest.approx(
        (
            0,
            alpha * p.tf,
            p.tf / 2 - alpha * p.tf,
            p.tf / 2 + alpha * p.tf,
            p.tf - alpha * p.tf,
            p.tf,
        )
    )


def test_negative_angle_mirrors_positive() -> None:
    start = -0.4
    pp = TorqueShapedProfile(ANGLE, U_MAX, INERTIA, 0.15, start=start)
    pn = TorqueShapedProfile(-ANGLE, U_MAX, INERTIA, 0.15, start=start)
    assert pn.tf == pp.tf
    t = np.linspace(-1, pp.tf + 1, 777)
    np.testing.assert_array_equal(pn.torque(t), -pp.torque(t))
    for xp, xn, off in zip(pp.states(t), pn.states(t), (start, 0.0, 0.0), strict=True):
        np.testing.assert_allclose(xn - off, -(xp - off), rtol=1e-14, atol=1e-15)
    assert pn.final == pytest.approx(start - ANGLE)
    assert np.all(pn.torque(np.linspace(0, pp.tf / 2, 50)) <= 0)


def test_vectorized_shapes_and_scalars() -> None:
    p = TorqueShapedProfile(ANGLE, U_MAX, INERTIA, 0.2)
    t = np.linspace(0, p.tf, 12).reshape(3, 4)
    assert p.torque(t).shape == (3, 4)
    assert all(x.shape == (3, 4) for x in p.states(t))
    assert isinstance(p.torque(0.5), float)
    assert all(isinstance(x, float) for x in p.states(0.5))
    assert isinstance(smooth_sign_double_integral(0.5, 0.2, 1.0), float)
    np.testing.assert_array_equal(p.torque([0.5, 1.0]), p.torque(np.array([0.5, 1.0])))
    with pytest.raises(ValueError, match="NaN"):
        p.states([0.0, float("nan")])


# ------------------------------------------------------------------------------- bang-bang
def test_bang_bang_profile_is_textbook() -> None:
    start = 0.25
    for angle in (ANGLE, -ANGLE):
        b = BangBangProfile(angle, U_MAX, INERTIA, start=start)
        assert b.name == "bang-bang"
        assert b.alpha == 0.0
        assert b.tf == pytest.approx(2 * math.sqrt(INERTIA * abs(angle) / U_MAX), rel=1e-15)
        assert b.switch_time == b.tf / 2
        t = np.linspace(-0.5, b.tf + 0.5, 4001)
        t = t[~np.isin(t, [0.0, b.tf / 2, b.tf])]
        for got, exp in zip(
            b.states(t), bang_bang_states(t, start, angle, U_MAX / INERTIA), strict=True
        ):
            np.testing.assert_allclose(got, exp, rtol=1e-13, atol=1e-13)
        # exactly one switch, at tf/2
        tin = np.linspace(0, b.tf, 1002)[1:-1]  # tf/2 is not a sample
        u = b.torque(tin)
        assert set(np.abs(u)) == {U_MAX}
        switches = np.flatnonzero(np.diff(np.sign(u)))
        assert len(switches) == 1
        k = switches[0]
        assert tin[k] < b.tf / 2 < tin[k + 1]
        assert np.sign(u[0]) == np.sign(angle)


def test_alpha_to_zero_recovers_bang_bang() -> None:
    a = U_MAX / INERTIA
    tf_bb = 2 * math.sqrt(INERTIA * ANGLE / U_MAX)
    assert maneuver_time(ANGLE, U_MAX, INERTIA, 0.0) == pytest.approx(tf_bb, rel=1e-15)
    t = np.linspace(-0.2, 1.3 * tf_bb, 3001)
    bb = bang_bang_states(t, 0.0, ANGLE, a)
    prev = [np.inf, np.inf, np.inf]
    for alpha in (0.1, 0.03, 0.01, 0.003, 0.001, 1e-4):
        p = TorqueShapedProfile(ANGLE, U_MAX, INERTIA, alpha)
        # tf = tf_bb / sqrt(1 - 2 alpha + 2 alpha^2 / 5) = tf_bb (1 + alpha + O(alpha^2))
        assert abs(p.tf / tf_bb - 1 - alpha) < 2 * alpha**2
        th, w, _ = p.states(t)
        errs = [float(np.max(np.abs(th - bb[0]))), float(np.max(np.abs(w - bb[1])))]
        # torque converges in L1 (not uniformly: the blends keep their height)
        du = np.abs(p.torque(t) / U_MAX - np.sign(bb[2]))
        errs.append(float(np.sum(du) * (t[1] - t[0]) / tf_bb))
        for k in range(3):
            assert errs[k] < prev[k]
            assert errs[k] < 10 * alpha * max(ANGLE, a * tf_bb, 1.0)
        prev = errs
    assert prev[0] < 1e-3 * ANGLE


# ------------------------------------------------------------------------------ solve_eq15
@pytest.mark.parametrize("alpha", [0.0, 1e-6, 0.1, 0.2, 0.249])
def test_solve_eq15_round_trips(alpha: float) -> None:
    accel = U_MAX / INERTIA
    tf = 4.2
    angle = solve_eq15(alpha=alpha, tf=tf, accel=accel)
    assert angle == pytest.approx(accel * (0.25 - alpha / 2 + alpha**2 / 10) * tf**2, rel=1e-15)
    assert solve_eq15(alpha=alpha, angle=angle, accel=accel) == pytest.approx(tf, rel=1e-13)
    assert solve_eq15(alpha=alpha, tf=tf, angle=-angle) == pytest.approx(accel, rel=1e-13)
    assert solve_eq15(tf=tf, angle=angle, accel=accel) == pytest.approx(alpha, rel=1e-9, abs=1e-12)
    # agrees with the profile's Eq 16
    p = TorqueShapedProfile(-angle, U_MAX, INERTIA, alpha)
    assert p.tf == pytest.approx(tf, rel=1e-13)


def test_solve_eq15_alpha_picks_admissible_root() -> None:
    tf, accel = 5.0, 0.3
    angle = accel * 0.18 * tf**2  # shape 0.18 <=> alpha^2 - 5 alpha + 0.7 = 0
    alpha = solve_eq15(tf=tf, angle=angle, accel=accel)
    assert alpha == pytest.approx((5 - math.sqrt(25 - 2.8)) / 2, rel=1e-13)
    assert 0 <= alpha <= ALPHA_MAX


def test_alpha_quarter_is_admissible_and_has_no_coast() -> None:
    """At alpha = 1/4 the coasts vanish: three blends meet at tf/4 and 3tf/4 (Fig 4), Eq 15's
    factor is 21/160, and solve_eq15 returns 1/4 for the longest admissible tf."""
    p = TorqueShapedProfile(ANGLE, U_MAX, INERTIA, 0.25)
    assert shape_factor(0.25) == pytest.approx(21 / 160, rel=1e-15)
    assert [(s.t0, s.t1) for s in p.segments()] == [(0.0, p.tf / 4), (p.tf / 4, 0.75 * p.tf),
                                                    (0.75 * p.tf, p.tf)]
    accel = U_MAX / INERTIA
    assert solve_eq15(tf=p.tf, angle=ANGLE, accel=accel) == pytest.approx(0.25, abs=1e-12)
    theta, rate, _ = p.states(p.tf * (1 - 1e-12))
    assert theta == pytest.approx(ANGLE, rel=1e-9) and abs(rate) < 1e-9


def test_solve_eq15_errors() -> None:
    accel, angle = 0.2, 1.0
    tf_bb = 2 * math.sqrt(angle / accel)
    with pytest.raises(ValueError, match="shorter than the bang-bang"):
        solve_eq15(tf=0.99 * tf_bb, angle=angle, accel=accel)
    with pytest.raises(ValueError, match="alpha > 1/4"):
        solve_eq15(tf=math.sqrt(angle / (accel * 21 / 160)) * 1.001, angle=angle, accel=accel)
    with pytest.raises(ValueError, match="exactly three"):
        solve_eq15(tf=1.0, angle=1.0)
    with pytest.raises(ValueError, match="exactly three"):
        solve_eq15(alpha=0.1, tf=1.0, angle=1.0, accel=1.0)
    with pytest.raises(ValueError, match="alpha"):
        solve_eq15(alpha=0.3, tf=1.0, accel=1.0)
    with pytest.raises(ValueError, match="tf"):
        solve_eq15(alpha=0.1, tf=-1.0, accel=1.0)
    with pytest.raises(ValueError, match="angle"):
        solve_eq15(alpha=0.1, angle=0.0, accel=1.0)
    with pytest.raises(ValueError, match="accel"):
        solve_eq15(alpha=0.1, angle=1.0, accel=float("inf"))


# -------------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "name", "shown"),
    [
        ({"alpha": -0.1}, "alpha", "-0.1"),
        ({"alpha": 0.2501}, "alpha", "0.2501"),
        ({"alpha": 0.3}, "alpha", "0.3"),
        ({"alpha": float("nan")}, "alpha", "nan"),
        ({"u_max": 0.0}, "u_max", "0.0"),
        ({"u_max": -1.0}, "u_max", "-1.0"),
        ({"u_max": float("inf")}, "u_max", "inf"),
        ({"inertia": 0.0}, "inertia", "0.0"),
        ({"inertia": -2.0}, "inertia", "-2.0"),
        ({"inertia": float("nan")}, "inertia", "nan"),
        ({"angle": 0.0}, "angle", "0.0"),
        ({"angle": float("inf")}, "angle", "inf"),
        ({"start": float("nan")}, "start", "nan"),
        ({"angle": "ninety"}, "angle", "ninety"),
    ],
)
def test_invalid_profile_inputs(kwargs: dict, name: str, shown: str) -> None:
    args = {"angle": ANGLE, "u_max": U_MAX, "inertia": INERTIA, "alpha": 0.2, "start": 0.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name) as info:
        TorqueShapedProfile(**args)
    msg = str(info.value)
    assert shown in msg
    allowed = {"alpha": "[0, 1/4]", "u_max": "(0, inf)", "inertia": "(0, inf)"}
    if name in allowed:
        assert allowed[name] in msg
    if name == "angle":
        assert "nonzero" in msg or "finite" in msg


def test_invalid_function_inputs() -> None:
    with pytest.raises(ValueError, match=r"alpha.*\[0, 1/4\].*0\.5"):
        smooth_sign(0.1, 0.5, 1.0)
    with pytest.raises(ValueError, match=r"tf.*\(0, inf\).*-1"):
        smooth_sign_integral(0.1, 0.1, -1.0)
    with pytest.raises(ValueError, match="tf"):
        smooth_sign_double_integral(0.1, 0.1, float("nan"))
    with pytest.raises(ValueError, match="alpha"):
        shape_factor(-1e-9)
    with pytest.raises(ValueError, match="angle"):
        maneuver_time(0.0, 1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="u_max"):
        maneuver_time(1.0, 0.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="inertia"):
        BangBangProfile(1.0, 1.0, -3.0)
    with pytest.raises(ValueError, match="NaN"):
        smooth_sign([0.1, float("nan")], 0.1, 1.0)


# ------------------------------------------------------------------- root quantity, interface
def test_root_quantity_ref_is_beam_inertia_times_accel() -> None:
    rho, lo, tip, m = 0.55, 0.12, 1.3, 0.16  # kg/m, m (root), m (tip radius l), kg
    jb = rho * (tip**3 - lo**3) / 3 + m * tip**2
    for angle in (ANGLE, -ANGLE):
        p = TorqueShapedProfile(angle, U_MAX, INERTIA, 0.2)
        t = np.linspace(-0.5, p.tf + 0.5, 513)
        got = p.root_quantity_ref(t, jb)
        np.testing.assert_allclose(got, jb * p.states(t)[2], rtol=1e-15, atol=0)
        expected = [jb * np.sign(angle) * U_MAX / INERTIA * f_paper(x, 0.2, p.tf) for x in t]
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
    with pytest.raises(ValueError, match="beam_inertia_about_hub_per_beam"):
        p.root_quantity_ref(t, 0.0)


def test_profile_interface() -> None:
    with pytest.raises(TypeError):
        Profile()  # type: ignore[abstract]
    p = TorqueShapedProfile(ANGLE, U_MAX, INERTIA, 0.1, start=2.0)
    b = BangBangProfile(ANGLE, U_MAX, INERTIA)
    assert isinstance(p, Profile) and isinstance(b, Profile)
    assert (p.u_max, p.inertia, p.start, p.angle, p.final) == (U_MAX, INERTIA, 2.0, ANGLE, 2.9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.tf = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        BangBangProfile(ANGLE, U_MAX, INERTIA, alpha=0.1)  # type: ignore[call-arg]


@pytest.mark.parametrize("alpha", [0.0, 0.1, 0.2, 0.2499])
def test_segments_reproduce_the_torque(alpha):
    """The piecewise description used by the exact response equals torque() everywhere."""
    prof = TorqueShapedProfile(angle=-0.7, u_max=2.0, inertia=3.0, alpha=alpha)
    segs = prof.segments()
    assert segs[0].t0 == 0.0 and segs[-1].t1 == pytest.approx(prof.tf, rel=1e-15)
    for a, b in itertools.pairwise(segs):
        assert a.t1 == pytest.approx(b.t0, rel=1e-15)
    for seg in segs:
        t = np.linspace(seg.t0, seg.t1, 41)[1:-1]
        np.testing.assert_allclose(seg(t), prof.torque(t), rtol=1e-12, atol=1e-12)
