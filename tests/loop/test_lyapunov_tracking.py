"""The tracking Lyapunov function of Eq 18 and its rates, Eqs 19-21, along continuous runs.

Eq 19 is Eq 9 applied to the error state (exact for the complete discretized model, as Eq 9 is);
Eq 20's law turns it into ``-a4 delta theta'^2``, law II into Eq 21, negative wherever
``|delta theta'|`` exceeds mu of Eq 22.
"""

import numpy as np
import pytest

from slewopt.loop.continuous import simulate_continuous
from slewopt.loop.laws import Gains, exact_reference, rigid_reference
from slewopt.loop.lyapunov import (
    lyapunov_rate_eq9,
    lyapunov_rate_eq19,
    lyapunov_rate_eq21,
    lyapunov_u,
    lyapunov_u_tracking,
    mu_history,
)
from slewopt.model import build_model, truncate
from slewopt.problem.spec import BeamSpec, HubBeamStructure
from slewopt.references import TorqueShapedProfile
from slewopt.references.response import open_loop_response

BEAMS = BeamSpec(4, 0.1409, 1.2972, 23.56, 1.2958, 1.7104)
GAINS = Gains(21.0, 5.6, 1.0)  # g3 != 0: the N (a3 - a1) term counts
T = 3.0


@pytest.fixture(scope="module")
def full_modal():
    """Every mode of a small mesh: the hub equation, hence Eqs 9 and 19, hold exactly."""
    model = build_model(HubBeamStructure(0.5, BEAMS), 5)
    return truncate(model, model.n_dof - 1)


@pytest.fixture(scope="module")
def case(full_modal):
    prof = TorqueShapedProfile(0.7, 2.8, full_modal.model.rigid_inertia, 0.2)
    t = np.linspace(0.0, T, 30001)
    x_r = open_loop_response(full_modal, prof, times=t)  # the design model is the plant
    return prof, t, x_r


def hub_rate(modal, x):
    a = modal.Phi.T @ modal.model.slewed
    return x[..., modal.n_modes:] @ a


def test_eq18_is_eq8_on_the_error_and_eq19_is_an_identity(full_modal):
    """Off any trajectory: U of Eq 18 is Eq 8's U of x - x_r, and its rate along the plant
    equations (x driven by u, x_r by u_ref) is Eq 19, for arbitrary states and torques."""
    rng = np.random.default_rng(3)
    n = full_modal.n_states
    x, x_r = rng.normal(size=n) * 1e-2, rng.normal(size=n) * 1e-2
    u, u_ref = 0.37, -0.21
    U = lyapunov_u_tracking(full_modal, GAINS, x, x_r)
    assert U == pytest.approx(float(lyapunov_u(full_modal, GAINS, x - x_r, 0.0)), rel=1e-14)
    assert U > 0
    dt = 1e-6
    A, B = full_modal.A, full_modal.B[:, 0]
    xd, xrd = A @ x + B * u, A @ x_r + B * u_ref
    U0 = lyapunov_u_tracking(full_modal, GAINS, x - 0.5 * dt * xd, x_r - 0.5 * dt * xrd)
    U1 = lyapunov_u_tracking(full_modal, GAINS, x + 0.5 * dt * xd, x_r + 0.5 * dt * xrd)
    rate = float(lyapunov_rate_eq19(full_modal, GAINS, x, x_r, u, u_ref))
    assert (U1 - U0) / dt == pytest.approx(rate, rel=1e-6)
    # and it is Eq 9 on the error state, driven by u - u_ref, about theta_f = 0
    eq9 = float(lyapunov_rate_eq9(full_modal, GAINS, x - x_r, u - u_ref, 0.0))
    assert rate == pytest.approx(eq9, rel=1e-12)
    # a1 scales U and its rate
    assert lyapunov_u_tracking(full_modal, GAINS, x, x_r, a1=2.5) == pytest.approx(2.5 * U)


def test_exact_law_makes_u_fall_at_rate_a4_delta_rate_squared(full_modal, case):
    prof, t, x_r = case
    ref = exact_reference(prof, full_modal, t)
    x0 = full_modal.rest_state(0.1)  # start off the reference (it starts at rest at 0)
    h = simulate_continuous(full_modal, ref, GAINS, x0, duration=T, t_eval=t, design=full_modal,
                            store_states=True)
    x, u = h.x[0], h.torque[0]
    U = lyapunov_u_tracking(full_modal, GAINS, x, x_r.x)
    eq19 = lyapunov_rate_eq19(full_modal, GAINS, x, x_r.x, u, x_r.u)
    dw = hub_rate(full_modal, x - x_r.x)
    a4 = GAINS.lyapunov_weights()[3]
    scale = np.max(np.abs(eq19))
    assert scale > 0
    np.testing.assert_allclose(eq19, -a4 * dw**2, rtol=0, atol=1e-10 * scale)
    # the numerical derivative of U along the trajectory (central differences, h = 0.1 ms,
    # error ~ (omega h)^2 / 6 on the weakly excited high modes) agrees with the formula
    dU = np.gradient(U, t, edge_order=2)
    inner = slice(5, -5)
    np.testing.assert_allclose(dU[inner], eq19[inner], rtol=0, atol=1e-4 * scale)
    assert np.all(np.diff(U) <= 1e-12 * U[0])  # U never increases
    assert U[-1] < 0.5 * U[0]


def test_law_ii_rate_is_eq21_and_u_falls_outside_mu(full_modal, case):
    prof, t, x_r = case
    ref = rigid_reference(prof, BEAMS.inertia_about_hub)
    x0 = full_modal.rest_state(0.1)
    h = simulate_continuous(full_modal, ref, GAINS, x0, duration=T, t_eval=t, store_states=True)
    x, u = h.x[0], h.torque[0]
    U = lyapunov_u_tracking(full_modal, GAINS, x, x_r.x)
    dU = np.gradient(U, t, edge_order=2)
    eq19 = lyapunov_rate_eq19(full_modal, GAINS, x, x_r.x, u, x_r.u)
    eq21 = lyapunov_rate_eq21(full_modal, GAINS, x, x_r.x, ref, t)
    scale = np.max(np.abs(eq21))
    # Eq 21 is Eq 19 with law II's torque substituted; both are the derivative of U
    np.testing.assert_allclose(eq21, eq19, rtol=0, atol=1e-10 * scale)
    inner = slice(5, -5)
    np.testing.assert_allclose(dU[inner], eq21[inner], rtol=0, atol=1e-4 * scale)
    # where |delta theta'| > mu (Eq 22), U decreases
    mu, _ = mu_history(full_modal, prof, GAINS, BEAMS.inertia_about_hub, t)
    dw = np.abs(hub_rate(full_modal, x - x_r.x))
    outside = (dw > mu) & (np.arange(t.size) > 5) & (np.arange(t.size) < t.size - 5)
    clear = outside & (dw > 1.05 * mu + 1e-3 * dw.max())
    assert 0.3 < outside.mean() < 0.99 and clear.sum() > 1000
    assert np.all(eq21[outside] <= 0)
    assert np.all(dU[clear] < 0)
    # ... and only there can it grow: it does, somewhere inside the band
    assert np.any(eq21 > 1e-6 * scale) and np.all(dw[eq21 > 0] <= mu[eq21 > 0] * (1 + 1e-9))
