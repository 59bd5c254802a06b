"""The closed loop on the nonlinear (large-slew) plant: against the linear loop, perturbation
theory, the geometric stiffness, closed-form stick-slip, and its own seed."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from slewopt.loop.experiment import loop_config, make_reference, plant_problem
from slewopt.loop.laws import Reference, fixed_point_reference
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.nonlinear import (
    NonlinearHistory,
    nonlinear_plant,
    run_problem_nonlinear,
    simulate_loop_nonlinear,
)
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, SimulationHistory, simulate_loop
from slewopt.model import build_model, truncate
from slewopt.model.symbolic import symbolic_model
from slewopt.problem import load_problem

OZIN = 0.27801385095378125 * 0.0254  # N m per ozf*in
PAPER_GAINS = {"I": np.array([600 * OZIN, 800 * OZIN, 0.0]),
               "II": np.array([3000 * OZIN, 800 * OZIN, 0.0])}
N_ELEMENTS = 4  # few elements keep these runs short; every mode of the mesh is kept


@pytest.fixture(scope="module")
def paper():
    """The paper's problem as modelled (undamped structure)."""
    return load_problem("problems/tamu1991.toml")


@pytest.fixture(scope="module")
def realistic(paper):
    """The closed-loop plant of the realistic runs (5 % modal damping)."""
    return plant_problem(paper)


@pytest.fixture(scope="module")
def model(realistic):
    return build_model(realistic, N_ELEMENTS)


@pytest.fixture(scope="module")
def friction(realistic):
    e = realistic.experiment
    return e.friction_coulomb, e.friction_viscous


def _open_loop(t, torque):
    """A law-I style reference that only commands the torque ``torque(t)`` (zero gains)."""
    t = np.asarray(t, float)
    z = np.zeros(t.size)
    return Reference("I", t, np.asarray(torque, float), z, z, z)


# --- (1) without the large-slew terms it is the linear loop --------------------------------------
@pytest.mark.parametrize(("law", "method"), [("I", "split"), ("II", "split"), ("II", "direct")])
def test_without_hot_terms_it_is_the_linear_loop(realistic, model, friction, law, method):
    """HOT off, all modes of the mesh: the 75 Hz loop with friction, rate filter, gauges, noise,
    disturbance and an impulse gives the linear loop's run.

    Tolerance: CVODES at rtol 1e-10 on states of size <= 1 errs by ~1e-10 per integration; a
    few hundred of them through a stable loop stay below 1e-8 rad (measured: ~1e-11 rad). The
    encoder is exact here: rounding is discontinuous, so two correct runs could differ by a count.
    """
    c1, c2 = friction
    cfg = loop_config(realistic, duration=6.0, seed=3)
    cfg = dataclasses.replace(cfg, impulses=((2.5, 0.05),),
                              sensors=dataclasses.replace(cfg.sensors, encoder_resolution=0.0))
    assert cfg.sensors.gauge_noise > 0 and cfg.disturbance_sigma > 0
    modal = truncate(model, model.n_dof - 1)
    ref = make_reference(realistic, modal, law, cfg)
    gains = PAPER_GAINS[law]
    lin = simulate_loop(FrictionPlant(modal, c1, c2), ref, gains, modal.rest_state(0.0), cfg)
    plant = nonlinear_plant(model, hot=False, c1=c1, c2=c2, method=method)
    nl = simulate_loop_nonlinear(plant, ref, gains, plant.rest_state(0.0), cfg)
    assert isinstance(nl, SimulationHistory) and isinstance(nl, NonlinearHistory)
    assert lin.events >= 5  # stick-slip was exercised
    assert nl.events == lin.events
    np.testing.assert_array_equal(nl.stuck, lin.stuck)
    np.testing.assert_allclose(nl.theta, lin.theta, rtol=0, atol=1e-8)
    np.testing.assert_allclose(nl.rate, lin.rate, rtol=0, atol=1e-6)
    np.testing.assert_allclose(nl.torque, lin.torque, rtol=0, atol=1e-5 * cfg.u_max)
    for name, y in lin.outputs.items():
        np.testing.assert_allclose(nl.outputs[name], y, rtol=0, atol=1e-6 * np.max(np.abs(y)),
                                   err_msg=name)
    m_lin = slew_metrics(lin, modal, 0.0, realistic.maneuver.final, u_max=cfg.u_max).member()
    m_nl = slew_metrics(nl, plant.modal, 0.0, realistic.maneuver.final, u_max=cfg.u_max).member()
    for key, v in m_lin.items():
        assert m_nl[key] == pytest.approx(v, rel=1e-6, abs=1e-8), key


# --- (2) the large-slew terms: small, and of the size theory says --------------------------------
def _perturbation_theta(plant, model, ref, gains, cfg, n_rk=2):
    """Independent first-order estimate of the HOT effect on the hub angle, at the substeps.

    The linear loop and its first variation are integrated together (classical RK4, ``n_rk``
    steps per substep) with the HOT forces of the Lagrangian evaluated on the linear motion:
    ``f = theta'^2 S eta - 2 a theta' eta^T S eta' - a (eta^T S eta) theta''``;
    the control varies by ``-g1 dtheta - g2 dtheta'`` unless saturated.
    """
    modal = plant.modal
    k = modal.n_modes
    A, B = np.asarray(modal.A), np.asarray(modal.B[:, 0])
    a = modal.Phi.T @ model.slewed
    S = modal.Phi.T @ model.S @ modal.Phi

    def rhs(y, u, du):
        x, dx = y[:2 * k], y[2 * k:]
        e, ev = x[:k], x[k:]
        xd = A @ x + B * u
        rate = a @ ev
        Se = S @ e
        f = rate**2 * Se - 2 * a * rate * (Se @ ev) - a * (e @ Se) * (a @ xd[k:])
        dxd = A @ dx + B * du
        dxd[k:] += f
        return np.concatenate([xd, dxd])

    y = np.concatenate([modal.rest_state(0.0), np.zeros(2 * k)])
    step = cfg.dt / cfg.substeps / n_rk
    out = [0.0]
    refs = ref.at(np.arange(cfg.n_samples) * cfg.dt)
    for i in range(cfg.n_samples):
        u_r, th_r, w_r, _ = (v[i] for v in refs)
        u_cmd = u_r - gains[0] * (a @ y[:k] - th_r) - gains[1] * (a @ y[k:2 * k] - w_r)
        u = np.clip(u_cmd, -cfg.u_max, cfg.u_max)
        du = (-(gains[0] * (a @ y[2 * k:3 * k]) + gains[1] * (a @ y[3 * k:]))
              if abs(u_cmd) < cfg.u_max else 0.0)
        for _ in range(cfg.substeps):
            for _ in range(n_rk):
                k1 = rhs(y, u, du)
                k2 = rhs(y + 0.5 * step * k1, u, du)
                k3 = rhs(y + 0.5 * step * k2, u, du)
                k4 = rhs(y + step * k3, u, du)
                y = y + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            out.append(a @ y[2 * k:3 * k])  # dtheta = a . d(eta)
    return np.array(out)


def test_hot_effect_on_the_40_deg_law_ii_slew_is_first_order_perturbation(realistic, model):
    """The paper's 40 deg slew (law II, paper gains, 400 ozf*in saturation, 75 Hz, exact
    sensors, no friction): the HOT terms move the hub angle by ~1e-5 rad, and by what the
    first variation of the linear loop under the HOT forces predicts.

    The neglected terms are of relative size |dtheta| / |theta| ~ 1e-5, plus the samples where
    the perturbation flips a saturation decision; 1 % is ample and still fails for a HOT force
    off by a few percent (integrator error ~1e-11 rad is 1e-6 of the effect).
    """
    cfg = LoopConfig(sample_rate=75.0, substeps=10, duration=6.0,
                     u_max=realistic.maneuver.torque_limit)
    hot = nonlinear_plant(model, n_flexible=3, hot=True)
    lin = nonlinear_plant(model, n_flexible=3, hot=False)
    ref = make_reference(realistic, hot.modal, "II", cfg)
    g = PAPER_GAINS["II"]
    h_hot = simulate_loop_nonlinear(hot, ref, g, hot.rest_state(0.0), cfg)
    h_lin = simulate_loop_nonlinear(lin, ref, g, lin.rest_state(0.0), cfg)
    assert np.max(h_lin.theta) == pytest.approx(realistic.maneuver.final, rel=0.05)
    effect = h_hot.theta[0] - h_lin.theta[0]
    size = np.max(np.abs(effect))
    assert 1e-6 < size < 1e-4  # small but nonzero (1e-5 of the 0.7 rad slew)
    predicted = _perturbation_theta(hot, model, ref, g, cfg)
    np.testing.assert_allclose(effect, predicted, rtol=0, atol=0.01 * size)


def test_centrifugal_stiffening_at_the_peak_rate_matches_geometric_stiffness(paper):
    """Spinning at the peak rate of the 40 deg law II reference, the first flexible frequency
    of the nonlinear plant rises by what the linearization ``(K - Omega^2 S) psi = w^2 M psi``
    predicts (+0.09 %); without the HOT terms it does not move.

    The frequency is measured from the zero crossings of the tip deflection (0.1 mm, pure mode
    of the spinning linearization; linear interpolation is exact to O(h^3) at an inflection).
    The amplitude-dependent HOT terms are ~1e-8 of the frequency at 0.1 mm (~2e-6 at 1 mm: the
    light hub swings with mode 1), so the shift, 9e-4 of it, is checked to 1e-4 of itself.
    """
    model = build_model(paper, N_ELEMENTS)  # undamped: a clean sinusoid
    plant = nonlinear_plant(model, hot=True)
    flat = nonlinear_plant(model, hot=False)
    cfg = loop_config(paper)
    Omega = float(np.max(np.abs(make_reference(paper, plant.modal, "II", cfg).rate)))
    assert 0.2 < Omega < 0.4

    def predicted(W):
        lam, V = scipy.linalg.eigh(model.K - W**2 * model.S, model.M)
        return np.sqrt(lam[1]), V[:, 1]

    def measured(pl, W, shape_rate=None):
        _, psi = predicted(W if shape_rate is None else shape_rate)
        psi = psi * 1e-4 / (model.output("tip_deflection").Cq @ psi)
        k = pl.modal.n_modes
        x0 = np.zeros(2 * k)
        x0[:k] = pl.modal.Phi.T @ model.M @ psi
        x0[k] = W / (model.slewed @ pl.modal.Phi[:, 0])
        run = simulate_loop_nonlinear(pl, fixed_point_reference(0.0), np.zeros(3), x0,
                                      LoopConfig(sample_rate=75.0, substeps=10, duration=3.0))
        y, t = run.outputs["tip_deflection"][0], run.t
        i = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
        crossings = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
        return np.pi / np.polyfit(np.arange(crossings.size), crossings, 1)[0]

    w_rest, w_spin = measured(plant, 0.0), measured(plant, Omega)
    p_rest, p_spin = predicted(0.0)[0], predicted(Omega)[0]
    assert p_spin - p_rest > 5e-4 * p_rest  # a stiffening, and not a negligible one
    assert w_rest == pytest.approx(p_rest, rel=1e-7)
    assert (w_spin - w_rest) == pytest.approx(p_spin - p_rest, rel=1e-4)
    # the linear plant's modes ignore the spin
    assert measured(flat, Omega, shape_rate=0.0) == pytest.approx(p_rest, rel=1e-7)


# --- (3) stick-slip ---------------------------------------------------------------------------
def test_held_hub_dynamics_of_the_nonlinear_model_are_the_linear_ones(realistic):
    """With the hub held (theta' = 0) the HOT terms vanish: the nonlinear model's own dynamics
    (symbolic.dynamics with the torque that keeps theta'' = 0) are the beams on a clamped hub,
    computed here in physical coordinates, M_ww w'' = -K_ww w - D_ww w', u_hold = M_tw w''.
    With the hub turning, they are not the linear ones."""
    model = build_model(realistic, 3)
    plant = nonlinear_plant(model, hot=True)
    modal = plant.modal
    k = modal.n_modes
    Phi = modal.Phi
    Dphys = model.M @ Phi @ np.diag(2 * modal.zeta * modal.omega) @ Phi.T @ model.M
    w = slice(1, None)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = np.concatenate([[0.3], 0.05 * rng.normal(size=model.n_dof - 1)])  # ~5 cm, large
        qd = np.concatenate([[0.0], 0.5 * rng.normal(size=model.n_dof - 1)])
        x = np.concatenate([Phi.T @ model.M @ q, Phi.T @ model.M @ qd])
        assert plant.rate(x) == pytest.approx(0.0, abs=1e-13)  # round-off of Phi^T M
        xdot, u_hold = plant.held_hub(x)
        qdd = Phi @ xdot[k:]
        wdd = np.linalg.solve(model.M[w, w], -model.K[w, w] @ q[w] - Dphys[w, w] @ qd[w])
        assert qdd[0] == pytest.approx(0.0, abs=1e-12 * np.max(np.abs(wdd)))
        np.testing.assert_allclose(qdd[w], wdd, rtol=1e-9, atol=1e-12 * np.max(np.abs(wdd)))
        assert u_hold == pytest.approx(model.M[0, w] @ wdd, rel=1e-9)
        assert plant.holding_torque(x, 0.2) == pytest.approx(u_hold - 0.2, rel=1e-9)
        spinning = x.copy()
        spinning[k] += 2.0 / (model.slewed @ Phi[:, 0])  # 2 rad/s
        lin = modal.A @ spinning + modal.B[:, 0] * 0.1
        diff = np.max(np.abs(plant.xdot(spinning, 0.1) - lin)) / np.max(np.abs(lin))
        assert diff > 1e-4


def test_constant_torque_below_c1_holds_the_hub_and_above_it_breaks_away(model):
    """At rest and undeformed the holding torque is minus the applied torque exactly: below c1
    nothing moves at all; above it the hub breaks away at once, and sticks again when the
    beams, lagging behind the light hub, have brought its rate back to zero (when the exact
    linear solution says: the rates are below 1e-3 rad/s, the HOT terms negligible); a ramp
    breaks it away at the first control sample whose held torque exceeds c1."""
    c1, c2 = 0.1, 1e-4
    plant = nonlinear_plant(model, hot=True, c1=c1, c2=c2)
    cfg = LoopConfig(sample_rate=75.0, substeps=10, duration=0.5)
    x0 = plant.rest_state(0.0)
    t = np.array([0.0, 10.0])
    stay = simulate_loop_nonlinear(plant, _open_loop(t, [0.9 * c1] * 2), np.zeros(3), x0, cfg)
    assert np.all(stay.stuck) and np.all(stay.theta == 0.0)
    assert np.all(stay.outputs["tip_deflection"] == 0.0)
    assert stay.bearing_events == ()

    go = simulate_loop_nonlinear(plant, _open_loop(t, [1.1 * c1] * 2), np.zeros(3), x0, cfg)
    assert go.bearing_events[0].time == 0.0 and go.bearing_events[0].mode == 1.0
    lin = FrictionPlant(truncate(model, model.n_dof - 1), c1, c2)

    def rate(tau):  # sliding from rest with the net torque 1.1 c1 - c1 (viscous inside)
        return lin.c_rate @ lin.exact_state(lin.modal.rest_state(0.0), 0.1 * c1, tau, False)

    grid = np.linspace(1e-6, 0.3, 3001)
    first = np.flatnonzero(np.array([rate(s) for s in grid]) < 0)[0]
    t_stick = scipy.optimize.brentq(rate, grid[first - 1], grid[first], xtol=1e-15)
    # the HOT terms move it by ~1.4e-9 s, CVODES by ~2e-10 s; leaving out the viscous
    # friction (8e-8 N m against the net 1e-2 N m) would move it by ~1e-6 s
    assert go.event_times(0, mode=0.0)[0] == pytest.approx(t_stick, abs=1e-8)
    sliding = (go.t > 0) & (go.t < t_stick)
    assert not np.any(go.stuck[0, sliding]) and np.all(go.rate[0, sliding] > 0)

    ramp = simulate_loop_nonlinear(plant, _open_loop(t, [0.0, 10.0]), np.zeros(3), x0, cfg)
    k_break = int(np.floor(c1 * cfg.sample_rate)) + 1  # first k with 1 N m/s * k / 75 > c1
    t_break = k_break / cfg.sample_rate
    before = ramp.t <= t_break + 1e-12
    assert np.all(ramp.stuck[0, before]) and np.all(ramp.theta[0, before] == 0.0)
    assert ramp.event_times(0)[0] == pytest.approx(t_break, abs=1e-12)
    assert ramp.bearing_events[0].mode == 1.0
    assert not np.any(ramp.stuck[0, (ramp.t > t_break + 1e-9) & (ramp.t < t_break + 0.05)])


def test_vibrating_beams_break_the_held_hub_away_when_the_holding_torque_reaches_c1(paper):
    """Hub held, beams swinging in their first clamped mode: the holding torque is
    lambda(t) = -w_c v0 (M_tw phi_c) sin(w_c t) (undamped cantilevers, HOT terms zero with the
    rate), so with c1 = |lambda|max / 2 the hub breaks away at t* = (pi / 6) / w_c, in the
    direction the beams pull it."""
    model = build_model(paper, N_ELEMENTS)
    w = slice(1, None)
    lam, V = scipy.linalg.eigh(model.K[w, w], model.M[w, w])
    w_c, phi = np.sqrt(lam[0]), V[:, 0]
    phi = phi / (model.output("tip_deflection").Cq[w] @ phi)  # unit tip deflection
    v0 = 0.05  # tip speed [m/s]
    coupling = model.M[0, w] @ phi
    lam_max = w_c * v0 * abs(coupling)
    c1 = 0.5 * lam_max
    plant = nonlinear_plant(model, hot=True, c1=c1)
    k = plant.modal.n_modes
    x0 = np.zeros(2 * k)
    x0[k:] = plant.modal.Phi.T @ model.M @ np.concatenate([[0.0], v0 * phi])
    run = simulate_loop_nonlinear(plant, fixed_point_reference(0.0), np.zeros(3), x0,
                                  LoopConfig(sample_rate=75.0, substeps=10, duration=0.3))
    t_star = (np.pi / 6) / w_c
    assert 0.02 < t_star < 0.25
    # x0's hub rate is round-off (~1e-16 rad/s) of the modal transform: the bearing takes it
    # at once (as simulate_loop does), then holds the hub until t*
    events = [e for e in run.bearing_events if e.mode != 0]
    assert len(events) == 1 and all(e.time < 1e-12 for e in run.bearing_events[:-1])
    assert events[0].time == pytest.approx(t_star, abs=1e-10)
    direction = -np.sign(-w_c * v0 * coupling)  # the bearing held lambda; it slides against it
    assert events[0].mode == direction
    before = (run.t > 0) & (run.t < t_star)
    assert np.all(run.stuck[0, before]) and np.all(np.abs(run.theta[0, before]) < 1e-14)
    after = (run.t > t_star) & (run.t < t_star + 0.01)
    assert not np.any(run.stuck[0, after]) and np.all(run.rate[0, after] * direction > 0)


# --- (4) reproducibility ----------------------------------------------------------------------
def test_a_seed_reproduces_a_noisy_run_bit_for_bit(realistic, model, friction):
    """Everything on (encoder counts, rate filter, gauge noise and filter with g3 != 0,
    disturbance, impulse, stick-slip, HOT terms): the same seed gives the same run exactly, and
    another seed another run."""
    c1, c2 = friction
    plant = nonlinear_plant(model, n_flexible=4, hot=True, c1=c1, c2=c2)
    cfg = dataclasses.replace(loop_config(realistic, duration=2.0, seed=21),
                              impulses=((1.0, 0.05),))
    ref = make_reference(realistic, plant.modal, "II", cfg)
    g = PAPER_GAINS["II"] + np.array([0.0, 0.0, 0.5])
    runs = [simulate_loop_nonlinear(plant, ref, g, plant.rest_state(0.0), c) for c in
            (cfg, cfg, dataclasses.replace(cfg, seed=22))]
    a, b, other = runs
    for field in ("theta", "rate", "torque", "stuck", "x_final"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    for name in a.outputs:
        np.testing.assert_array_equal(a.outputs[name], b.outputs[name])
    assert a.bearing_events == b.bearing_events and a.events == b.events
    assert not np.array_equal(a.torque, other.torque)


# --- the plumbing -----------------------------------------------------------------------------
def test_problem_runner_and_batches(realistic):
    """``run_problem_nonlinear`` gives a ClosedLoopRun whose metrics use the plant's modal
    model; a batch is its members run alone."""
    run = run_problem_nonlinear(realistic, "I", PAPER_GAINS["I"], n_elements=2, n_flexible=2,
                                duration=0.6)
    assert run.modal.n_modes == 3 and run.history.theta.shape == (1, 451)
    assert run.metrics.peak_torque[0] == pytest.approx(realistic.maneuver.torque_limit)
    plant = nonlinear_plant(realistic, n_elements=2, hot=True)
    cfg = LoopConfig(sample_rate=75.0, substeps=3, duration=0.4, u_max=1.0)
    g = np.array([[2.0, 3.0, 0.0], [5.0, 2.0, 0.0]])
    both = simulate_loop_nonlinear(plant, fixed_point_reference(0.3), g, plant.rest_state(0), cfg)
    one = simulate_loop_nonlinear(plant, fixed_point_reference(0.3), g[1], plant.rest_state(0),
                                  cfg)
    np.testing.assert_array_equal(both.theta[1], one.theta[0])


def test_invalid_arguments_are_refused(realistic):
    model = build_model(realistic, 2)
    with pytest.raises(ValueError, match="method = 'rk4'"):
        nonlinear_plant(model, method="rk4")
    with pytest.raises(ValueError, match="c1 = -1"):
        nonlinear_plant(model, c1=-1.0)
    with pytest.raises(ValueError, match="n_flexible = 9"):
        nonlinear_plant(model, n_flexible=9)
    with pytest.raises(ValueError, match="coordinates = 'physical'"):
        nonlinear_plant(symbolic_model(model, None, parameters=[], hot=True))
    with pytest.raises(ValueError, match="SymbolicModel already fixes"):
        nonlinear_plant(symbolic_model(model, 2, parameters=[]), hot=True)
    plant = nonlinear_plant(model)
    cfg = LoopConfig(duration=0.1)
    with pytest.raises(ValueError, match="x0 has shape"):
        simulate_loop_nonlinear(plant, fixed_point_reference(0.1), np.zeros(3), np.zeros(3), cfg)
    with pytest.raises(ValueError, match="gains has shape"):
        simulate_loop_nonlinear(plant, fixed_point_reference(0.1), np.zeros(2),
                                plant.rest_state(0.0), cfg)
