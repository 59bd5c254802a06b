"""Tests of the versine-blended bang-bang reference.

Independent answers: a literal scalar transcription of the piecewise definition (``f_lit``),
adaptive quadrature (``scipy.integrate.quad``, nested for the shape factor) split at the
breakpoints, finite differences, ODE integration of ``I theta'' = u`` and the bang-bang profile.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from slewopt.references import (
    VERSINE_ALPHA_MAX,
    BangBangProfile,
    Profile,
    TorqueShapedProfile,
    VersineProfile,
    versine_maneuver_time,
    versine_shape_factor,
    versine_sign,
    versine_sign_double_integral,
    versine_sign_integral,
)

ALPHAS = [0.0, 0.05, 0.1, 0.2, 0.249, 0.25]
SMOOTH_ALPHAS = [0.03, 0.1, 0.2, 0.249, 0.25]
TF = 3.7  # an arbitrary maneuver time [s]
U_MAX = 1.75  # N m
INERTIA = 8.65  # kg m^2
ANGLE = 0.9  # rad


def f_lit(t: float, alpha: float, tf: float) -> float:
    """The piecewise definition, transcribed literally, one scalar at a time."""
    dt = alpha * tf
    t1, t2, t3 = tf / 2 - dt, tf / 2 + dt, tf - dt
    if t < 0 or t > tf:
        return 0.0
    if dt == 0.0:
        return 1.0 if t < tf / 2 else -1.0
    if t <= dt:
        return (1 - math.cos(math.pi * t / dt)) / 2
    if t <= t1:
        return 1.0
    if t <= t2:
        return 1 - (1 - math.cos(math.pi * (t - t1) / (2 * dt)))
    if t <= t3:
        return -1.0
    return -1 + (1 - math.cos(math.pi * (t - t3) / dt)) / 2


def _points(alpha: float, tf: float) -> list[float]:
    dt = alpha * tf
    return sorted({dt, tf / 2 - dt, tf / 2, tf / 2 + dt, tf - dt} - {0.0, tf})


def _piecewise_quad(fun: Callable[..., float], t: float, alpha: float, tf: float) -> float:
    """``int_0^t fun`` by Gauss-Kronrod quadrature on each smooth piece of ``f`` separately."""
    if t <= 0.0:
        return 0.0
    edges = [0.0, *(p for p in _points(alpha, tf) if 0 < p < t), t]
    return math.fsum(
        quad(fun, a, b, args=(alpha, tf), epsabs=1e-15, epsrel=5e-14, limit=200)[0]
        for a, b in itertools.pairwise(edges)
    )


def F_quad(t: float, alpha: float, tf: float) -> float:
    """``F(t) = int_0^t f`` by adaptive quadrature."""
    return _piecewise_quad(f_lit, t, alpha, tf)


def G_quad(t: float, alpha: float, tf: float) -> float:
    """``G(t) = int_0^t F`` by nested adaptive quadrature."""
    return _piecewise_quad(F_quad, t, alpha, tf)


# ----------------------------------------------------------------------------- shape factor
@pytest.mark.parametrize("alpha", ALPHAS)
def test_shape_factor_matches_nested_quadrature(alpha: float) -> None:
    assert versine_shape_factor(alpha) == pytest.approx(G_quad(1.0, alpha, 1.0), abs=1e-12)


@pytest.mark.parametrize("alpha", [0.1, 0.2])
def test_shape_factor_scales_with_tf_squared(alpha: float) -> None:
    assert versine_shape_factor(alpha) * TF**2 == pytest.approx(G_quad(TF, alpha, TF), rel=1e-12)


def test_shape_factor_end_values_and_monotone() -> None:
    assert versine_shape_factor(0.0) == 0.25
    a = np.linspace(0.0, 0.2499999, 400)
    c = np.array([versine_shape_factor(x) for x in a])
    assert np.all(np.diff(c) < 0.0)
    assert c[-1] == pytest.approx(1 / 8 + (6 / math.pi**2 - 0.5) / 16, abs=1e-7)


@pytest.mark.parametrize("alpha", SMOOTH_ALPHAS)
def test_versine_between_bang_bang_and_cubic_blend(alpha: float) -> None:
    # the versine blend starts faster than the smoothstep, so it covers more angle per tf^2
    vp = VersineProfile(ANGLE, U_MAX, INERTIA, alpha)
    assert BangBangProfile(ANGLE, U_MAX, INERTIA).tf < vp.tf
    assert vp.tf < TorqueShapedProfile(ANGLE, U_MAX, INERTIA, alpha).tf


@pytest.mark.parametrize("alpha", ALPHAS)
def test_maneuver_time_reaches_the_angle(alpha: float) -> None:
    tf = versine_maneuver_time(-ANGLE, U_MAX, INERTIA, alpha)
    assert (U_MAX / INERTIA) * G_quad(tf, alpha, tf) == pytest.approx(ANGLE, rel=1e-11)
    assert VersineProfile(-ANGLE, U_MAX, INERTIA, alpha).tf == tf


# ------------------------------------------------------------------- f and its integrals
@pytest.mark.parametrize("alpha", ALPHAS)
def test_sign_function_matches_literal_definition(alpha: float) -> None:
    t = np.linspace(-0.5, TF + 0.5, 1201)
    expected = np.array([f_lit(x, alpha, TF) for x in t])
    np.testing.assert_allclose(versine_sign(t, alpha, TF), expected, rtol=0, atol=1e-14)
    assert isinstance(versine_sign(0.3, alpha, TF), float)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_integrals_match_quadrature(alpha: float) -> None:
    for t in [0.3 * alpha * TF, 0.7, TF / 2 - 0.01, TF / 2, 2.1, TF - 0.05, TF]:
        assert versine_sign_integral(t, alpha, TF) == pytest.approx(F_quad(t, alpha, TF), abs=1e-12)
        assert versine_sign_double_integral(t, alpha, TF) == pytest.approx(
            G_quad(t, alpha, TF), abs=1e-12
        )


@pytest.mark.parametrize("alpha", SMOOTH_ALPHAS)
def test_peak_rate_formula(alpha: float) -> None:
    dt = alpha * TF
    peak = TF / 2 - (1.5 - 2 / math.pi) * dt
    assert F_quad(TF / 2, alpha, TF) == pytest.approx(peak, abs=1e-12)
    t = np.linspace(0, TF, 4001)
    assert np.max(versine_sign_integral(t, alpha, TF)) == pytest.approx(peak, abs=1e-12)


def test_integrals_constant_outside() -> None:
    a = 0.1
    assert versine_sign_integral([-np.inf, -1.0, TF + 1, np.inf], a, TF) == pytest.approx(
        [0.0, 0.0, 0.0, 0.0], abs=1e-15
    )
    g = versine_sign_double_integral([TF, TF + 1, np.inf], a, TF)
    np.testing.assert_allclose(g, versine_shape_factor(a) * TF**2, rtol=1e-15, atol=0)


# ------------------------------------------------------------------------------- profile
@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("angle", [ANGLE, -1.3])
def test_boundary_conditions(alpha: float, angle: float) -> None:
    p = VersineProfile(angle, U_MAX, INERTIA, alpha, start=0.4)
    assert isinstance(p, Profile) and p.name == "versine"
    # (alpha = 0: the torque jumps on at t = 0, so only the angle and rate are at rest there)
    assert p.states(0.0)[:2] == (0.4, 0.0)
    assert p.states(0.0)[2] == (0.0 if alpha > 0 else math.copysign(U_MAX / INERTIA, angle))
    assert p.states(-5.0) == (0.4, 0.0, 0.0)
    assert p.states(p.tf) == (0.4 + angle, 0.0, 0.0)
    assert p.states(np.inf) == (0.4 + angle, 0.0, 0.0)
    # and the closed form itself gets there continuously
    th, w, _ = p.states(p.tf * (1 - 1e-12))
    assert th == pytest.approx(0.4 + angle, abs=1e-12)
    assert w == pytest.approx(0.0, abs=1e-11)
    assert p.torque(-1.0) == 0.0 and p.torque(p.tf + 1.0) == 0.0
    assert np.max(np.abs(p.torque(np.linspace(0, p.tf, 2001)))) <= U_MAX


@pytest.mark.parametrize("alpha", [0.05, 0.2])
def test_states_match_ode_integration(alpha: float) -> None:
    p = VersineProfile(-ANGLE, U_MAX, INERTIA, alpha, start=0.2)
    cuts = p.breakpoints
    y = np.array([0.2, 0.0])
    t_all, y_all = [], []
    for a, b in itertools.pairwise(cuts):
        te = np.linspace(a, b, 7)
        sol = solve_ivp(
            lambda t, s: [s[1], float(p.torque(t)) / INERTIA],
            (a, b),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            t_eval=te,
        )
        t_all.append(sol.t)
        y_all.append(sol.y)
        y = sol.y[:, -1]
    t = np.concatenate(t_all)
    ys = np.concatenate(y_all, axis=1)
    th, w, acc = p.states(t)
    np.testing.assert_allclose(th, ys[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(w, ys[1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(acc, np.asarray(p.torque(t)) / INERTIA, rtol=0, atol=1e-15)
    assert y[0] == pytest.approx(p.final, abs=1e-10) and y[1] == pytest.approx(0.0, abs=1e-10)


@pytest.mark.parametrize("alpha", SMOOTH_ALPHAS)
def test_torque_is_c1(alpha: float) -> None:
    p = VersineProfile(ANGLE, U_MAX, INERTIA, alpha)
    dt = p.delta_t
    h = 1e-7 * dt
    for b in p.breakpoints:
        um, u0, up = (float(p.torque(x)) for x in (b - h, b, b + h))
        assert abs(up - um) <= 1e-6 * U_MAX  # continuous: jump only O(h) from the slope
        slope_left, slope_right = (u0 - um) / h, (up - u0) / h
        assert abs(slope_right - slope_left) <= 1e-5 * U_MAX / dt
    # and a steep blend in the middle: the check would see a kink if there were one
    mid = float(p.breakpoints[1]) / 2
    assert (float(p.torque(mid + h)) - float(p.torque(mid))) / h > 0.5 * U_MAX / dt


def test_bang_bang_fails_the_c1_check() -> None:
    """Sanity: the continuity check above does detect a discontinuous torque."""
    p = VersineProfile(ANGLE, U_MAX, INERTIA, 0.0)
    h = 1e-9
    b = p.tf / 2
    assert abs(float(p.torque(b + h)) - float(p.torque(b - h))) > U_MAX


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("angle", [ANGLE, -ANGLE])
def test_segments_reproduce_torque(alpha: float, angle: float) -> None:
    p = VersineProfile(angle, U_MAX, INERTIA, alpha)
    segs = p.segments()
    assert len(segs) == (2 if alpha == 0.0 else 3 if alpha == 0.25 else 5)  # 1/4: no coasts
    assert segs[0].t0 == 0.0 and segs[-1].t1 == p.tf
    for s0, s1 in itertools.pairwise(segs):
        assert s1.t0 == s0.t1
    for s in segs:
        t = np.linspace(s.t0, s.t1, 101)
        if alpha == 0.0:
            t = t[1:-1]  # the bang-bang jumps are resolved by torque() one way
        np.testing.assert_allclose(s(t), p.torque(t), rtol=0, atol=1e-12 * U_MAX)
    rise = segs[0]
    k = math.copysign(U_MAX, angle)
    if alpha > 0.0:
        assert rise.poly == (0.5 * k,) and rise.cos_amp == -0.5 * k
        assert rise.nu == pytest.approx(math.pi / p.delta_t, rel=1e-15)


def test_alpha_zero_is_bang_bang() -> None:
    v = VersineProfile(-ANGLE, U_MAX, INERTIA, 0.0, start=0.1)
    b = BangBangProfile(-ANGLE, U_MAX, INERTIA, start=0.1)
    assert v.tf == pytest.approx(b.tf, rel=1e-15)
    t = np.linspace(-0.1, b.tf + 0.1, 999)
    np.testing.assert_allclose(v.torque(t), b.torque(t), rtol=0, atol=1e-15)
    for xv, xb in zip(v.states(t), b.states(t), strict=True):
        np.testing.assert_allclose(xv, xb, rtol=0, atol=1e-14)


def test_frozen_and_shapes() -> None:
    p = VersineProfile(ANGLE, U_MAX, INERTIA, 0.1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.alpha = 0.2  # type: ignore[misc]
    assert isinstance(p.torque(1.0), float)
    th, w, a = p.states(np.zeros((3, 4)))
    assert np.shape(th) == np.shape(w) == np.shape(a) == (3, 4)
    assert p.breakpoints[0] == 0.0 and p.breakpoints[-1] == p.tf
    assert p.delta_t == pytest.approx(0.1 * p.tf)
    assert p.direction == 1.0 and p.accel_max == U_MAX / INERTIA


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"alpha": -0.01}, "alpha"),
        ({"alpha": VERSINE_ALPHA_MAX + 1e-4}, "alpha"),
        ({"alpha": math.nan}, "alpha"),
        ({"angle": 0.0}, "angle"),
        ({"angle": math.inf}, "angle"),
        ({"u_max": 0.0}, "u_max"),
        ({"inertia": -1.0}, "inertia"),
        ({"start": math.nan}, "start"),
    ],
)
def test_validation(kwargs: dict[str, float], word: str) -> None:
    args = {"angle": ANGLE, "u_max": U_MAX, "inertia": INERTIA, "alpha": 0.1, **kwargs}
    with pytest.raises(ValueError, match=word):
        VersineProfile(**args)


def test_function_validation() -> None:
    with pytest.raises(ValueError, match="alpha"):
        versine_shape_factor(0.3)
    with pytest.raises(ValueError, match="tf"):
        versine_sign(0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="NaN"):
        versine_sign_integral(math.nan, 0.1, 1.0)
