"""Tests of the exact minimum-time bang-bang machinery (:mod:`slewopt.ocp.switching`).

Independent answers: the rigid bang-bang time ``2 sqrt(I |angle| / u_max)``; a closed form of
the undamped two-mass benchmark derived here (see :func:`two_mass_closed_form`); the fixed-grid
LP (a restriction of the continuous problem, so its time bounds the true one from above);
textbook double-integrator kinematics; finite differences; ordering of the truncated models'
minimum times; and the rigid and torque-shaped reference times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from slewopt.model import build_model, truncate
from slewopt.ocp.switching import (
    BangBang,
    SwitchRefinementError,
    certify,
    lp_min_time,
    propagate,
    refine_switch_times,
    terminal_jacobian,
)
from slewopt.problem import load_problem
from slewopt.references import TorqueShapedProfile

PROBLEMS = "/work/main/problems"


@pytest.fixture(scope="module")
def tamu():
    p = load_problem(f"{PROBLEMS}/tamu1991.toml")
    return p, build_model(p, 20)


def _setup(problem, model, n_flexible):
    modal = truncate(model, n_flexible)
    x0 = modal.rest_state(problem.maneuver.start)
    xf = modal.rest_state(problem.maneuver.final)
    return modal, x0, xf, problem.maneuver.torque_limit


@pytest.fixture(scope="module")
def tamu_solutions(tamu):
    """LP seed, refined solution and certificate of the tamu model with 1, 2, 3 modes (cached)."""
    p, model = tamu
    cache = {}

    def get(n):
        if n not in cache:
            modal, x0, xf, umax = _setup(p, model, n)
            grid = lp_min_time(modal.A, modal.B, x0, xf, umax, 2000, tf_guess=4.0)
            bang, info = refine_switch_times(modal.A, modal.B, x0, xf, umax, grid.first_sign,
                                             grid.switch_guess, grid.tf_feasible)
            cert = certify(modal.A, modal.B, x0, xf, bang)
            cache[n] = (modal, x0, xf, umax, grid, bang, info, cert)
        return cache[n]

    return get


# ------------------------------------------------------------------------------------------
# BangBang, propagate, terminal_jacobian
# ------------------------------------------------------------------------------------------


def test_bangbang_control_and_validation():
    bang = BangBang(2.0, -1, (1.0, 3.0), 4.0)
    t = np.array([-0.1, 0.0, 0.5, 1.0, 2.0, 3.0, 3.5, 4.0, 4.1])
    assert np.array_equal(bang.control(t), [0, -2, -2, 2, 2, -2, -2, -2, 0])
    assert bang.control(2.0) == 2.0 and isinstance(bang.control(2.0), float)
    assert bang.segments() == [(0.0, 1.0, -2.0), (1.0, 3.0, 2.0), (3.0, 4.0, -2.0)]
    with pytest.raises(ValueError, match="strictly increasing"):
        BangBang(1.0, 1, (2.0, 1.0), 4.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        BangBang(1.0, 1, (1.0, 4.0), 4.0)
    with pytest.raises(ValueError, match="first_sign"):
        BangBang(1.0, 0, (1.0,), 4.0)
    with pytest.raises(ValueError, match="u_max"):
        BangBang(-1.0, 1, (1.0,), 4.0)


def test_propagate_double_integrator_kinematics():
    """x'' = b u with u = +-u_max: closed-form kinematics arc by arc."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    b, umax = 0.7, 1.3
    bang = BangBang(umax, 1, (0.4, 1.1, 2.0), 2.5)
    pos, vel = 0.3, -0.2
    for t0, t1, u in bang.segments():
        h = t1 - t0
        pos, vel = pos + vel * h + 0.5 * b * u * h**2, vel + b * u * h
    x = propagate(A, [0.0, b], [0.3, -0.2], bang)
    np.testing.assert_allclose(x, [pos, vel], rtol=1e-14, atol=1e-14)


def test_terminal_jacobian_matches_finite_differences(tamu):
    p, model = tamu
    modal, x0, _, umax = _setup(p, model, 2)
    bang = BangBang(umax, 1, (0.7, 1.5, 1.9, 2.6, 3.1), 3.9)
    J = terminal_jacobian(modal.A, modal.B, x0, bang)
    z = np.array([*bang.switch_times, bang.tf])
    h = 1e-6
    for i in range(z.size):
        zp, zm = z.copy(), z.copy()
        zp[i] += h
        zm[i] -= h
        fd = (propagate(modal.A, modal.B, x0, bang.with_times(zp[:-1], zp[-1]))
              - propagate(modal.A, modal.B, x0, bang.with_times(zm[:-1], zm[-1]))) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-6, atol=1e-8 * np.abs(J).max())


# ------------------------------------------------------------------------------------------
# Rigid limit and the two-mass closed form
# ------------------------------------------------------------------------------------------


def test_rigid_limit(tamu):
    p, model = tamu
    modal, x0, xf, umax = _setup(p, model, 0)
    inertia = model.rigid_inertia
    tf_exact = 2 * math.sqrt(inertia * abs(p.maneuver.angle) / umax)
    bang, info = refine_switch_times(modal.A, modal.B, x0, xf, umax, 1, (0.3 * tf_exact,),
                                     1.2 * tf_exact)
    assert info.converged and info.residual < 1e-12
    assert bang.tf == pytest.approx(tf_exact, rel=1e-12)
    assert bang.switch_times == pytest.approx((tf_exact / 2,), rel=1e-12)
    cert = certify(modal.A, modal.B, x0, xf, bang)
    assert cert.certified, cert.reasons
    assert cert.costate_rank == 2


def two_mass_closed_form(omega: float, rigid_distance: float) -> tuple[float, float]:
    """``(t1, tf)`` of the symmetric 3-switch minimum-time slew of an undamped 1-flexible-mode
    system.

    Derivation. With ``T = tf / 2``, ``s = t - T`` and the switches ``t1, T, tf - t1`` (first
    arc ``+u_max``), the control is odd about ``T``: ``u/u_max = +1`` on ``0 < s < tau`` and
    ``-1`` on ``tau < s < T``, ``tau = T - t1``. Oddness makes every velocity condition
    ``int u = 0`` and the flexible one reduces to ``int_{-T}^{T} sin(omega s) u(s) ds = 0``:

        1 - 2 cos(omega tau) + cos(omega T) = 0.

    The rigid mode ``q'' = u / m_tot`` travels ``(u_max / m_tot) int (tf - t) u dt =
    (u_max / m_tot) (T^2 - 2 tau^2)``, so ``T^2 = 2 tau^2 + m_tot d / u_max``, with
    ``rigid_distance = m_tot d / u_max``. Substituting gives one equation in ``tau``; the
    minimum time is its smallest positive root.
    """
    def g(tau):
        return 1 - 2 * math.cos(omega * tau) + math.cos(
            omega * math.sqrt(rigid_distance + 2 * tau**2))

    taus = np.linspace(0.0, 5.0, 5001)
    vals = np.array([g(x) for x in taus])
    i = int(np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0])
    tau = brentq(g, taus[i], taus[i + 1], xtol=1e-15, rtol=1e-15)
    T = math.sqrt(rigid_distance + 2 * tau**2)
    return T - tau, 2 * T


def test_two_mass_closed_form():
    p = load_problem(f"{PROBLEMS}/two_mass.toml")
    modal, x0, xf, umax = _setup(p, build_model(p), 1)
    # M = I, K = [[1, -1], [-1, 1]]: omega = sqrt(2), total mass 2.
    assert modal.omega[1] == pytest.approx(math.sqrt(2), rel=1e-14)
    t1, tf = two_mass_closed_form(math.sqrt(2), 2.0 * p.maneuver.angle / umax)
    grid = lp_min_time(modal.A, modal.B, x0, xf, umax, 1000, tf_guess=3.0)
    assert len(grid.switch_guess) == 3
    bang, info = refine_switch_times(modal.A, modal.B, x0, xf, umax, grid.first_sign,
                                     grid.switch_guess, grid.tf_feasible)
    assert info.converged
    assert bang.first_sign == 1
    assert bang.tf == pytest.approx(tf, abs=1e-10)
    np.testing.assert_allclose(bang.switch_times, [t1, tf / 2, tf - t1], atol=1e-10)
    assert bang.tf == pytest.approx(4.2178665104510, abs=1e-9)
    cert = certify(modal.A, modal.B, x0, xf, bang)
    assert cert.certified, cert.reasons
    assert cert.terminal_error < 1e-10
    # the grid's time is an upper bound (up to the LP's tolerance), within O(dt^2): the
    # fractional steps at the switches emulate them to second order
    assert -1e-8 * tf <= grid.tf_feasible - bang.tf <= grid.dt**2 / tf


# ------------------------------------------------------------------------------------------
# The tamu structure with 1, 2, 3 flexible modes
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3])
def test_tamu_minimum_time_certified(tamu, tamu_solutions, n):
    p, model = tamu
    _, x0, _, umax, grid, bang, info, cert = tamu_solutions(n)
    assert bang.n_switches == 2 * n + 1
    assert info.converged and info.residual < 1e-12
    assert cert.certified, cert.reasons
    assert cert.terminal_error < 1e-10
    assert cert.max_switching_residual < 1e-10
    assert cert.hamiltonian_residual < 1e-8
    assert cert.costate_rank == x0.size
    # bounds: rigid bang-bang time < tf < torque-shaped time, both with the plant's inertia
    inertia = model.rigid_inertia
    angle = p.maneuver.angle
    tf_rigid = 2 * math.sqrt(inertia * abs(angle) / umax)
    tf_shaped = TorqueShapedProfile(angle, umax, inertia, p.maneuver.alpha).tf
    assert tf_rigid < bang.tf < tf_shaped
    # undamped: switches symmetric about tf / 2
    ts = np.array(bang.switch_times)
    np.testing.assert_allclose(ts + ts[::-1], bang.tf, atol=1e-10 * bang.tf)
    # the independent LP on a 2000-step grid: an upper bound, within O(dt^2)
    assert -1e-8 * bang.tf <= grid.tf_feasible - bang.tf <= grid.dt**2 / bang.tf


def test_tamu_times_increase_with_modes(tamu, tamu_solutions):
    """Each truncation's modes are a subset of the next one's, so its minimum time is lower."""
    p, model = tamu
    umax = p.maneuver.torque_limit
    tf0 = 2 * math.sqrt(model.rigid_inertia * abs(p.maneuver.angle) / umax)
    tfs = [tf0] + [tamu_solutions(n)[5].tf for n in (1, 2, 3)]
    assert np.all(np.diff(tfs) > 0)


# ------------------------------------------------------------------------------------------
# Rejections
# ------------------------------------------------------------------------------------------


def test_certificate_rejects_perturbed_switch(tamu_solutions):
    modal, x0, xf, _, _, bang, _, _ = tamu_solutions(2)
    ts = list(bang.switch_times)
    ts[1] += 1e-3 * bang.tf
    cert = certify(modal.A, modal.B, x0, xf, bang.with_times(ts, bang.tf))
    assert not cert.certified
    assert cert.terminal_error > 1e-3
    assert any("target is missed" in r for r in cert.reasons)
    # square costate system (5 switches + H = 0 for 6 unknowns): sigma is made to vanish at
    # the perturbed switches, so only the trajectory checks can (and do) catch it
    assert cert.max_switching_residual < 1e-10
    assert any("H = 1 + lambda" in r for r in cert.reasons)


def test_wrong_structure_two_switches_fewer(tamu, tamu_solutions):
    """The 1-mode structure (3 switches) on the 2-mode model: 4 unknowns, 6 equations."""
    p, model = tamu
    modal, x0, xf, umax = _setup(p, model, 2)
    bang1 = tamu_solutions(1)[5]
    args = (modal.A, modal.B, x0, xf, umax, 1, bang1.switch_times, bang1.tf)
    with pytest.raises(SwitchRefinementError, match="cannot meet the target"):
        refine_switch_times(*args)
    bang, info = refine_switch_times(*args, allow_residual=True)
    assert not info.converged and info.residual > 1e-6
    assert (info.n_equations, info.n_unknowns) == (6, 4)
    cert = certify(modal.A, modal.B, x0, xf, bang)
    assert not cert.certified
    assert cert.costate_rank < x0.size  # 3 switches + H = 0: the costate is not unique
    assert any("target is missed" in r for r in cert.reasons)


def test_one_switch_fewer_raises(tamu, tamu_solutions):
    """4 switches with first sign +1 end on +u_max: the refinement must refuse, naming them."""
    p, model = tamu
    modal, x0, xf, umax = _setup(p, model, 2)
    bang = tamu_solutions(2)[5]
    ts = bang.switch_times[:2] + bang.switch_times[3:]
    with pytest.raises(SwitchRefinementError, match=r"switch \d+ \(t = .*cross or collapse"):
        refine_switch_times(modal.A, modal.B, x0, xf, umax, 1, ts, bang.tf)


def test_certificate_rejects_non_optimal_extremal(tamu, tamu_solutions):
    """A far guess converges to a 3-switch control that does reach the target, later than the
    minimum time: the certificate must reject it on the switching sign."""
    p, model = tamu
    modal, x0, xf, umax = _setup(p, model, 1)
    bang, info = refine_switch_times(modal.A, modal.B, x0, xf, umax, 1, (1.0, 2.0, 3.0), 4.0)
    assert info.converged
    assert bang.tf > tamu_solutions(1)[5].tf + 0.5
    cert = certify(modal.A, modal.B, x0, xf, bang)
    assert cert.terminal_error < 1e-10  # it is feasible ...
    assert not cert.certified and not cert.sign_ok  # ... but not extremal
    assert cert.sign_margin < -1e-3
    assert any("wrong switching sign" in r for r in cert.reasons)


@pytest.mark.parametrize(
    ("first_sign", "guess", "tf_guess"),
    [(-1, (1.9, 1.95, 2.0), 3.9), (1, (0.1, 0.2, 0.3), 1.0)],
)
def test_bad_guesses_raise(tamu, first_sign, guess, tf_guess):
    p, model = tamu
    modal, x0, xf, umax = _setup(p, model, 1)
    with pytest.raises(SwitchRefinementError, match="cross or collapse") as err:
        refine_switch_times(modal.A, modal.B, x0, xf, umax, first_sign, guess, tf_guess)
    assert "3 switches" in str(err.value)


def test_invalid_guess_is_a_value_error(tamu):
    p, model = tamu
    modal, x0, xf, umax = _setup(p, model, 1)
    with pytest.raises(ValueError, match="strictly increasing"):
        refine_switch_times(modal.A, modal.B, x0, xf, umax, 1, (2.0, 1.0, 3.0), 4.0)


def test_certificate_requires_controllability():
    """A flexible mode the input does not reach: the rigid bang-bang satisfies the switching
    conditions it can see, but the sufficiency theorem does not apply."""
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[3, 1] = -4.0
    B = np.array([0.0, 0.0, 1.0, 0.0])
    x0, xf = np.zeros(4), np.array([1.0, 0.0, 0.0, 0.0])
    bang = BangBang(1.0, 1, (1.0,), 2.0)
    assert np.allclose(propagate(A, B, x0, bang), xf, atol=1e-14)
    cert = certify(A, B, x0, xf, bang)
    assert not cert.certified
    assert any("not controllable" in r for r in cert.reasons)


def test_certificate_rejects_extra_switches():
    """Two switches too many on the two-mass system: 6 unknowns for 4 equations, so the
    refinement finds *a* feasible control (minimum-norm steps), later than the minimum; the
    costate then cannot make sigma vanish at all 5 switches and H = 0 together."""
    p = load_problem(f"{PROBLEMS}/two_mass.toml")
    modal, x0, xf, umax = _setup(p, build_model(p), 1)
    _, tf_min = two_mass_closed_form(math.sqrt(2), 2.0 * p.maneuver.angle / umax)
    bang, info = refine_switch_times(modal.A, modal.B, x0, xf, umax, 1,
                                     (1.0, 1.5, 1.6, 2.1, 3.2), 4.3)
    assert info.converged and (info.n_equations, info.n_unknowns) == (4, 6)
    assert bang.tf > tf_min + 1e-3
    cert = certify(modal.A, modal.B, x0, xf, bang)
    assert cert.terminal_error < 1e-10
    assert not cert.certified
    assert cert.max_switching_residual > 1e-3
    assert any("does not vanish at the switches" in r for r in cert.reasons)
