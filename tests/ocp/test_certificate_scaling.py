"""A certificate that does not depend on the units of state and time (issue 25).

Independent answers: extremals built backwards. A final costate ``lam`` defines the switching
function and its extremal control ``u = -u_max sign(sigma)``; integrating that control backwards
from the rest target ``x_f = 0`` (each mode's transition matrix in closed form) gives the start
``x0`` it steers to the target in ``tf``. For a normal system that control is the unique
time-optimal one (Lee & Markus 1967, Ch. 2), so the certificate must accept it, whatever the
spread of the frequencies, and must refuse it, naming the reason, when the system is not normal
(a mode the input does not reach, two equal frequencies).
"""

from __future__ import annotations

import numpy as np
import pytest

from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.certificate import NORMALITY_TOL, certify, controllability
from slewopt.ocp.extremal import polish_switch_times, switching_zeros
from slewopt.ocp.modalflow import ModalFlow

# rigid mode plus flexible modes from 1e-2 to 1e4 rad/s (six decades), undamped
OMEGA = np.array([0.0, 1e-2, 0.3, 7.0, 150.0, 2.2e3, 1e4])
BETA = np.array([1.0, 0.6, -0.8, 0.5, -0.7, 0.4, 0.9])
TF = 1.0


def _modal(omega, beta):
    k = omega.size
    A = np.zeros((2 * k, 2 * k))
    A[:k, k:] = np.eye(k)
    A[k:, :k] = -np.diag(omega**2)
    return A, np.concatenate([np.zeros(k), beta])


def _backwards(omega, beta, lam, tf=TF, u_max=1.0):
    """The extremal control of ``lam`` (scaled so that H = 0) and the start it steers to 0."""
    A, b = _modal(omega, beta)
    first, zeros, _ = switching_zeros(A, b, lam, tf)
    bang = BangBang(u_max, first, tuple(zeros), tf)
    lam = lam / (u_max * abs(float(lam @ b)))  # H(tf) = 1 + lam^T b u(tf) = 0
    # x(tf) = Phi(tf) x0 + sum_j (u_j - u_(j-1)) F(tf - t_j) = 0, Phi(-tf) in closed form
    flow = ModalFlow.of(A, b)
    taus = tf - np.array([0.0, *bang.switch_times])
    jumps = np.concatenate([[bang.arc_values[0]], np.diff(bang.arc_values)])
    forced = jumps @ flow.step(taus)
    k = omega.size
    q, p = -forced[:k], -forced[k:]  # Phi(tf) x0; x0 = Phi(-tf) of it
    rigid = omega == 0
    w = np.where(rigid, 1.0, omega)
    c = np.where(rigid, 1.0, np.cos(omega * tf))
    s_w = np.where(rigid, tf, np.sin(omega * tf) / w)  # -Phi(-tf)_12
    w_s = np.where(rigid, 0.0, omega * np.sin(omega * tf))  # Phi(-tf)_21
    x0 = np.concatenate([c * q - s_w * p, w_s * q + c * p])
    return A, b, x0, np.zeros(2 * k), bang, lam


def _lam():
    """A costate whose rigid line crosses zero at tf / 2 and whose modes add small wiggles, so
    that sigma has a cluster of zeros around mid-slew (as a slew's optimum has)."""
    lq = np.array([2.0, 0.01, 0.004, 0.003, 0.002, 0.002, 0.003])  # rigid: beta_0 (2 tau - 1)
    lp = np.array([-1.0, 0.02, -0.01, 0.004, -0.003, 0.01, -0.02])
    assert lq.size == lp.size == OMEGA.size
    return np.concatenate([lq, lp])


def _old_pbh(A, b):
    """The test the certificate used before: min_mu sigma_min([A - mu I, b]) / |A, b|."""
    n = A.shape[0]
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(b))
    return min(np.linalg.svd(np.column_stack([A - mu * np.eye(n), b]), compute_uv=False)[-1]
               for mu in np.linalg.eigvals(A)) / scale


@pytest.fixture(scope="module")
def spread():
    return _backwards(OMEGA, BETA, _lam())


def test_backwards_construction_reaches_the_target(spread):
    A, b, x0, _, bang, _ = spread
    flow = ModalFlow.of(A, b)
    x_tf = flow.bang_bang(x0, bang)[0]
    assert np.max(np.abs(x_tf)) < 1e-12 * np.max(np.abs(x0))
    assert bang.n_switches >= 5  # a cluster, not just the rigid switch


def test_six_decades_of_frequencies_certify(spread):
    A, b, x0, xf, bang, lam = spread
    assert _old_pbh(A, b) < 1e-12  # the old test refused this controllable system
    assert controllability(A, b) is None
    cert = certify(A, b, x0, xf, bang, costate=lam)
    assert cert.certified, cert.reasons
    assert cert.argument == "Pontryagin"
    np.testing.assert_allclose(cert.sigma_zeros, bang.switch_times, atol=1e-12)


def test_the_verdict_does_not_depend_on_the_time_unit(spread):
    """s = c t with c = 1e3: omega / c, beta / c^2, velocities / c, costate (c lam_q,
    c^2 lam_p); the same slew in other units, and the same verdicts."""
    _, _, x0, xf, bang, lam = spread
    c = 1e3
    k = OMEGA.size
    As, bs = _modal(OMEGA / c, BETA / c**2)
    bang_s = BangBang(bang.u_max, bang.first_sign, tuple(c * np.array(bang.switch_times)),
                      c * bang.tf)
    assert controllability(As, bs) is None
    x0s = np.concatenate([x0[:k], x0[k:] / c])
    lam_s = np.concatenate([c * lam[:k], c**2 * lam[k:]])
    cert = certify(As, bs, x0s, xf, bang_s, costate=lam_s)
    assert cert.certified, cert.reasons
    beta = BETA.copy()
    beta[2] = 0.0
    assert "does not reach mode 3" in controllability(*_modal(OMEGA / c, beta / c**2))


def test_a_mode_the_input_does_not_reach_is_refused():
    beta = BETA.copy()
    beta[4] = 0.0
    A, b, x0, xf, bang, lam = _backwards(OMEGA, beta, _lam())
    why = controllability(A, b)
    assert why is not None and "does not reach mode 5" in why and "omega = 150" in why
    cert = certify(A, b, x0, xf, bang, costate=lam)
    assert not cert.certified
    assert any("does not reach mode 5" in r for r in cert.reasons)
    # a participation above the threshold is a mode the input reaches
    beta[4] = 1e3 * NORMALITY_TOL * np.max(np.abs(BETA))
    assert controllability(*_modal(OMEGA, beta)) is None


def test_two_equal_frequencies_are_refused():
    omega = OMEGA.copy()
    omega[3] = omega[4]
    A, b, x0, xf, bang, lam = _backwards(omega, BETA, _lam())
    cert = certify(A, b, x0, xf, bang, costate=lam)
    assert not cert.certified
    assert any("modes 4 and 5 have the same eigenvalue" in r for r in cert.reasons)
    # a relative gap well above the threshold is two modes
    omega[3] = omega[4] * (1 - 1e3 * NORMALITY_TOL)
    assert controllability(*_modal(omega, BETA)) is None


def test_two_rigid_modes_are_refused():
    omega = OMEGA.copy()
    omega[1] = 0.0
    why = controllability(*_modal(omega, BETA))
    assert why is not None and "2 rigid modes" in why


def test_zero_window_contains_every_zero(spread):
    """Outside ModalFlow.zero_window sigma has no zero: checked on a dense grid."""
    A, b, _, _, bang, lam = spread
    flow = ModalFlow.of(A, b)
    lo, hi = flow.zero_window(lam, TF)
    assert 0 < lo < min(bang.switch_times) and max(bang.switch_times) < hi < TF
    t = np.linspace(0, TF, 400001)
    sig = flow.impulse(TF - t) @ lam
    crossings = t[:-1][np.sign(sig[:-1]) != np.sign(sig[1:])]
    assert crossings.size == bang.n_switches
    assert np.all((crossings > lo) & (crossings < hi))


def test_polish_returns_perturbed_switches_to_the_extremal():
    """Rigid body plus one mode, 3 switches: 4 unknowns (switches and tf) for 4 states, so the
    Gauss-Newton polish must return a perturbed control to the extremal itself."""
    omega, beta = np.array([0.0, 40.0]), np.array([1.0, 0.7])
    lam = np.array([2.0, 0.0, -1.0, 0.2])
    A, b, x0, xf, bang, _ = _backwards(omega, beta, lam)
    assert bang.n_switches == 3
    rng = np.random.default_rng(0)
    moved = bang.with_times(np.array(bang.switch_times) + 1e-7 * rng.standard_normal(3),
                            bang.tf + 1e-7)
    polished, before, after, steps = polish_switch_times(A, b, x0, xf, moved)
    assert before > 1e-8 and after < 1e-13 and steps >= 2
    np.testing.assert_allclose(polished.switch_times, bang.switch_times, atol=1e-12)
    assert polished.tf == pytest.approx(bang.tf, abs=1e-12)


@pytest.mark.parametrize(("gap", "certified"), [(1e-6, True), (1e-8, False)])
def test_a_nearly_tangent_pair_of_zeros_is_refused(gap, certified):
    """sigma = 2 tau + c0 + 0.5 cos(20 tau) touching zero at a local maximum, lifted so that
    it has two zeros ``gap`` apart: at 1e-8 s the slopes there, |sigma''| gap / 2, are 7e-7 of
    max|sigma| / tf, below SLOPE_TOL, so the pair's position is rounding (refused); at 1e-6 it
    is a pair like any other (certified)."""
    w, a, c1 = 20.0, 0.5, 2.0
    tau = (np.arcsin(c1 / (a * w)) + 2 * np.pi) / w  # sigma' = c1 - a w sin(w tau) = 0
    d2 = -a * w**2 * np.cos(w * tau)
    c0 = -c1 * tau - a * np.cos(w * tau) - 0.5 * d2 * (gap / 2) ** 2
    A, b, x0, xf, bang, lam = _backwards(np.array([0.0, w]), np.array([1.0, 1.0]),
                                         np.array([c1, 0.0, c0, a]))
    assert bang.n_switches == 5
    assert np.diff(bang.switch_times)[-1] == pytest.approx(gap, rel=0.05)  # 1e-8: rounding
    cert = certify(A, b, x0, xf, bang, costate=lam)
    assert cert.certified == certified, cert.reasons
    if not certified:
        assert any("nearly tangent to zero at t = 0.67577283" in r for r in cert.reasons)
