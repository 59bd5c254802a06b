"""The exact continuous ideal loop against independent answers.

(a) unsaturated law I against the closed-loop matrix exponential; (b) saturated law II against a
brute-force integration of ``x' = A x + B sat(...)`` that knows nothing of switches; (c) the
sampled loop converging to it at first order in the sample period; (d) law II with zero gains
against the exact open-loop response. Both engines (exact exponentials and DOP853) are checked.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import slewopt.loop.continuous as continuous
from slewopt.loop.continuous import simulate_continuous
from slewopt.loop.laws import Gains, exact_reference, fixed_point_reference, rigid_reference
from slewopt.loop.lyapunov import simulate_law_i_continuous
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, SimulationError, simulate_loop
from slewopt.model import build_model, truncate
from slewopt.problem.spec import BeamSpec, HubBeamStructure
from slewopt.references import BangBangProfile, TorqueShapedProfile
from slewopt.references.response import open_loop_response

BEAMS = BeamSpec(4, 0.1409, 1.2972, 23.56, 1.2958, 1.7104)
ANGLE, U_MAX = 0.7, 2.8


@pytest.fixture(scope="module")
def mesh():
    return build_model(HubBeamStructure(0.5, BEAMS), 6)


@pytest.fixture(scope="module")
def small(mesh):
    """Rigid + 3 modes (up to 27 Hz): cheap enough for DOP853 and the brute force."""
    return truncate(mesh, 3)


@pytest.fixture(scope="module")
def full():
    """Every mode of a 5-element mesh (up to 614 Hz)."""
    model = build_model(HubBeamStructure(0.5, BEAMS), 5)
    return truncate(model, model.n_dof - 1)


def law_ii(modal, alpha=0.1):
    prof = TorqueShapedProfile(ANGLE, U_MAX, modal.model.rigid_inertia, alpha)
    return prof, rigid_reference(prof, BEAMS.inertia_about_hub)


def scaled_error(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ---------------------------------------------------------------- (a) unsaturated law I
@pytest.mark.parametrize("method", ["expm", "dop853"])
@pytest.mark.parametrize("g3", [0.0, 2.0, -3.0])
def test_unsaturated_law_i_matches_the_matrix_exponential(request, method, g3):
    modal = request.getfixturevalue("full" if method == "expm" else "small")
    gains = Gains(4.0, 6.0, g3)
    t = np.linspace(0.0, 1.5, 301)
    x0 = modal.rest_state(0.0)
    exact = simulate_law_i_continuous(modal, gains, x0, ANGLE, t)
    h = simulate_continuous(modal, fixed_point_reference(ANGLE), gains, x0, duration=1.5,
                            t_eval=t, method=method, store_states=True)
    assert scaled_error(h.x[0], exact.x) < 1e-8
    assert scaled_error(h.torque[0], exact.u) < 1e-8
    np.testing.assert_allclose(h.theta[0], exact.theta, rtol=0, atol=1e-8 * ANGLE)
    assert h.events == 0 and not h.stuck.any()


# ---------------------------------------------------------------- (b) saturated law II
def smooth_sign(t, alpha, tf):
    """Eq 13 written out: bang-bang with smoothstep blends of width dt = alpha tf."""
    def h(s):
        return s * s * (3 - 2 * s)
    dt = alpha * tf
    t1, t2, t3 = tf / 2 - dt, tf / 2 + dt, tf - dt
    if t < 0 or t > tf:
        return 0.0
    if t < dt:
        return h(t / dt)
    if t < t1:
        return 1.0
    if t < t2:
        return 1.0 - 2.0 * h((t - t1) / (2 * dt))
    if t < t3:
        return -1.0
    return -1.0 + h((t - t3) / dt)


def brute_force(modal, prof, jb, g, u_max, T, t):
    """Integrate the plant and the rigid reference (theta_r'' = u_ref / I, u_ref from Eq 13)
    together, ``x' = A x + B u`` with ``u`` the solution of
    ``u = sat(u_ref - [g1 (th - th_r) + g2 (w - w_r) + g3 (C x + D u - J_b u_ref / I)])``,
    found by trying the three candidates: no events, no knowledge of the switches."""
    k, n = modal.n_modes, modal.n_states
    a = modal.Phi.T @ modal.model.slewed
    i = modal.output_index("root_quantity")
    C, D = modal.C[i], modal.D[i, 0]
    A, B = modal.A, modal.B[:, 0]
    inertia = prof.inertia

    def u_ref(tt):
        return math.copysign(prof.u_max, prof.angle) * smooth_sign(tt, prof.alpha, prof.tf)

    def command(tt, y):  # the law is u = sat(v - g3 D u)
        x, th_r, w_r = y[:n], y[n], y[n + 1]
        ur = u_ref(tt)
        return (ur - g[0] * (x[:k] @ a - th_r) - g[1] * (x[k:] @ a - w_r)
                - g[2] * (C @ x - jb * ur / inertia))

    def torque(tt, y):
        v = command(tt, y)
        for u in (v / (1 + g[2] * D), u_max, -u_max):
            if abs(u - min(u_max, max(-u_max, v - g[2] * D * u))) <= 1e-12 * u_max:
                return u
        raise AssertionError("no solution of the implicit law")

    def rhs(tt, y):
        return np.concatenate([A @ y[:n] + B * torque(tt, y), [y[n + 1], u_ref(tt) / inertia]])

    y0 = np.concatenate([modal.rest_state(0.0), [prof.start, 0.0]])
    sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", rtol=1e-12, atol=1e-14, max_step=5e-3,
                    t_eval=t, dense_output=True)
    assert sol.success
    u = np.array([torque(tt, y) for tt, y in zip(sol.t, sol.y.T, strict=True)])

    def margin(tt):  # > 0 while saturated
        return abs(command(tt, sol.sol(tt)) / (1 + g[2] * D)) - u_max

    grid = np.linspace(0.0, T, 2001)
    m = np.array([margin(tt) for tt in grid])
    flips = np.flatnonzero(np.sign(m[1:]) != np.sign(m[:-1]))
    switches = [brentq(margin, grid[j], grid[j + 1], xtol=1e-14) for j in flips]
    return sol.y[:n].T, u, np.array(switches)


@pytest.fixture(scope="module")
def saturated_case(small):
    prof, ref = law_ii(small)
    g = np.array([21.0, 5.6, 1.5])
    T = 2.5
    t = np.linspace(0.0, T, 501)
    return ref, g, T, t, brute_force(small, prof, BEAMS.inertia_about_hub, g, U_MAX, T, t)


@pytest.mark.parametrize("method", ["expm", "dop853"])
def test_saturated_law_ii_matches_a_brute_force_integration(small, saturated_case, method):
    ref, g, T, t, (x_bf, u_bf, switches_bf) = saturated_case
    h = simulate_continuous(small, ref, g, small.rest_state(0.0), u_max=U_MAX, duration=T,
                            t_eval=t, method=method, store_states=True)
    # The reference command exceeds the limit once the feedback adds to it: it saturates and
    # comes back (twice here), so the switch logic is exercised.
    assert switches_bf.size == 2 and h.events == 2
    # The switch times are first-order sensitive (the state only to second order, u being
    # continuous across a switch): the brute force locates them from its dense output to
    # ~ its state error / |du/dt| ~ 1e-12 s.
    np.testing.assert_allclose(h.switch_times[0], switches_bf, rtol=0, atol=1e-8)
    # DOP853 at rtol 1e-12 (max_step 5 ms; its steps shrink around the two kinks) is good to
    # ~1e-12 of the state scale (observed: 1e-13 against the exponential engine); 1e-9 leaves
    # room for the continuous run's own rtol 1e-10, and is 10^7 below a 1-ms-hold error.
    assert scaled_error(h.x[0], x_bf) < 1e-9
    assert np.max(np.abs(h.torque[0] - u_bf)) < 1e-8 * U_MAX
    assert np.max(np.abs(h.torque)) <= U_MAX
    sat = np.abs(u_bf) >= U_MAX * (1 - 1e-12)
    assert 0.05 < sat.mean() < 0.5  # saturated for a real part of the run


def test_engines_agree_and_batches_are_members_run_alone(small):
    _, ref = law_ii(small)
    g = np.array([[21.0, 5.6, 1.5], [10.0, 3.0, 0.0]])
    x0 = small.rest_state(0.0)
    kw = dict(u_max=U_MAX, duration=2.2, t_eval=0.01, store_states=True)
    batch = simulate_continuous(small, ref, g, x0, **kw)
    again = simulate_continuous(small, ref, g, x0, **kw)
    np.testing.assert_array_equal(batch.x, again.x)  # deterministic
    for p in range(2):
        alone = simulate_continuous(small, ref, g[p], x0, **kw)
        np.testing.assert_array_equal(batch.x[p], alone.x[0])
        assert batch.switch_times[p].size == alone.events
    dop = simulate_continuous(small, ref, g, x0, method="dop853", **kw)
    assert scaled_error(dop.x, batch.x) < 1e-9
    assert batch.events == dop.events == sum(s.size for s in batch.switch_times) > 0
    assert batch.t.size == 221 and batch.h == pytest.approx(0.01)
    m = slew_metrics(batch, small, 0.0, ANGLE, u_max=U_MAX)
    assert np.all(m.saturation_time > 0) and np.all(m.peak_torque <= U_MAX)


def test_a_brief_excursion_past_the_limit_is_found_between_scan_points(small):
    """Limit 1e-6 below the unsaturated peak: saturated for ~0.6 ms, less than one scan step
    of the exponential engine (an eighth of the 27 Hz mode's period, 4.6 ms); the cubic Hermite
    test must flag it. The first switch is where the unsaturated command (flown by the other
    engine) first reaches the limit; the run is the unsaturated one until then."""
    _, ref = law_ii(small)
    g = np.array([21.0, 5.6, 1.5])
    x0 = small.rest_state(0.0)
    fine = np.linspace(1.76, 1.79, 3001)  # around the peak of the unsaturated command
    free = simulate_continuous(small, ref, g, x0, duration=1.8, t_eval=np.r_[0.0, fine],
                               method="dop853")
    u = free.torque[0, 1:]
    i = int(np.argmax(u))
    limit = u[i] * (1 - 1e-6)
    h = simulate_continuous(small, ref, g, x0, u_max=limit, duration=1.8, t_eval=0.1)
    assert h.events == 2
    on, off = h.switch_times[0]
    j = np.flatnonzero(u >= limit)[0]  # first sample past the limit; interpolate the crossing
    first = fine[j - 1] + (limit - u[j - 1]) / (u[j] - u[j - 1]) * (fine[j] - fine[j - 1])
    # the crossing is shallow (du/dt ~ 0.02 N m/s): linear interpolation on the 10 us grid is
    # good to ~4e-8 s, DOP853's 1e-10 torque error moves it by ~1.5e-8 s
    assert on == pytest.approx(first, abs=1e-7)
    assert 1e-4 < off - on < 1e-3
    assert on < fine[i] < off


# ---------------------------------------------------------------- (c) the sampled loop converges
def test_sampled_loop_converges_at_first_order_to_the_continuous_loop(small):
    _, ref = law_ii(small)
    g = np.array([21.0, 5.6, 1.5])
    T = 3.0
    t_common = np.arange(0, round(T * 250) + 1) / 250.0
    cont = simulate_continuous(small, ref, g, small.rest_state(0.0), u_max=U_MAX, duration=T,
                               t_eval=t_common)
    assert cont.events >= 2
    plant = FrictionPlant(small)
    errors = []
    rates = (250.0, 500.0, 1000.0, 2000.0)
    for f in rates:
        cfg = LoopConfig(sample_rate=f, substeps=1, duration=T, u_max=U_MAX)
        h = simulate_loop(plant, ref, g, small.rest_state(0.0), cfg, store_outputs=False)
        step = round(f / 250)
        errors.append(np.max(np.abs(h.theta[0, ::step] - cont.theta[0])))
    errors = np.array(errors)
    order = np.log2(errors[:-1] / errors[1:])
    assert np.all((order > 0.85) & (order < 1.15)), (errors, order)
    assert errors[-1] < 1e-3 * ANGLE  # the 2 kHz loop is within 0.1 % of the slew


# ---------------------------------------------------------------- (d) open loop
@pytest.mark.parametrize(("method", "alpha"), [("expm", 0.1), ("expm", 0.0), ("dop853", 0.0)])
def test_law_ii_with_zero_gains_is_the_open_loop_response(small, method, alpha):
    """alpha = 0 is the bang-bang profile: the torque jumps at the breakpoints."""
    J = small.model.rigid_inertia
    prof = (TorqueShapedProfile(ANGLE, U_MAX, J, alpha) if alpha else
            BangBangProfile(ANGLE, U_MAX, J))
    ref = rigid_reference(prof, BEAMS.inertia_about_hub)
    T = prof.tf + 1.0
    t = np.linspace(0.0, T, 401)
    h = simulate_continuous(small, ref, np.zeros(3), small.rest_state(0.0), u_max=1e9,
                            duration=T, t_eval=t, method=method, store_states=True)
    ol = open_loop_response(small, prof, times=t)
    assert scaled_error(h.x[0], ol.x) < 1e-9
    assert scaled_error(h.outputs["root_moment"][0], ol.output("root_moment")) < 1e-9
    np.testing.assert_allclose(h.x_final[0], ol.x[-1], rtol=0, atol=1e-9 * np.max(np.abs(ol.x)))
    # the breakpoints are the profile's segment boundaries and tf
    ends = sorted({s.t1 for s in prof.segments()})
    np.testing.assert_allclose(h.breakpoints, ends, rtol=1e-15)


def test_exact_reference_is_rebuilt_from_its_profile(small, mesh):
    """Eq 20 with the plant as the design model: zero gains again give the open loop (not the
    reference's samples held); a reference made with another model is refused without it."""
    prof, _ = law_ii(small)
    grid = np.linspace(0.0, prof.tf, 11)  # a coarse grid: its interpolant would be far off
    ref = exact_reference(prof, small, grid)
    T = prof.tf + 0.5
    t = np.linspace(0.0, T, 201)
    h = simulate_continuous(small, ref, np.zeros(3), small.rest_state(0.0), duration=T,
                            t_eval=t, store_states=True)
    ol = open_loop_response(small, prof, times=t)
    assert scaled_error(h.x[0], ol.x) < 1e-9
    # with feedback, the tracking error of the exact law on the plant it was made for stays 0
    g = Gains(21.0, 5.6, 1.5)
    h = simulate_continuous(small, ref, g, small.rest_state(0.0), duration=T, t_eval=t,
                            store_states=True)
    assert scaled_error(h.x[0], ol.x) < 1e-9
    other = truncate(mesh, 2)
    with pytest.raises(ValueError, match="design="):
        simulate_continuous(other, ref, g, other.rest_state(0.0), duration=T)
    h2 = simulate_continuous(other, ref, g, other.rest_state(0.0), duration=T, t_eval=t,
                             design=small)
    assert np.max(np.abs(h2.theta[0] - ol.output("theta"))) > 1e-6  # a different plant moves


# ---------------------------------------------------------------- failing loudly
def test_ill_posed_law_and_bad_arguments_are_refused(small):
    d = small.D[small.output_index("root_quantity"), 0]
    g3 = -1.0 / d - 1.0  # 1 + g3 D < 0
    bad = Gains(1.0, 1.0, g3, allow_unstable=True)
    ref = fixed_point_reference(ANGLE)
    with pytest.raises(ValueError, match=r"1 \+ g3 D_rq"):
        simulate_continuous(small, ref, bad, small.rest_state(0.0), duration=1.0)
    x0 = small.rest_state(0.0)
    with pytest.raises(ValueError, match="duration"):
        simulate_continuous(small, ref, np.zeros(3), x0, duration=-1.0)
    with pytest.raises(ValueError, match="u_max"):
        simulate_continuous(small, ref, np.zeros(3), x0, duration=1.0, u_max=0.0)
    with pytest.raises(ValueError, match="method"):
        simulate_continuous(small, ref, np.zeros(3), x0, duration=1.0, method="euler")
    with pytest.raises(ValueError, match="t_eval"):
        simulate_continuous(small, ref, np.zeros(3), x0, duration=1.0, t_eval=[0.0, 2.0])
    with pytest.raises(ValueError, match="x0"):
        simulate_continuous(small, ref, np.zeros(3), x0[:-1], duration=1.0)


def test_a_failing_integrator_raises_with_its_message(small, monkeypatch):
    def broken(*args, **kwargs):
        sol = solve_ivp(lambda t, y: -y, (0.0, 1.0), [1.0])
        sol.status, sol.message = -1, "Required step size is less than spacing between numbers."
        return sol

    monkeypatch.setattr(continuous, "solve_ivp", broken)
    with pytest.raises(SimulationError, match="Required step size"):
        simulate_continuous(small, fixed_point_reference(ANGLE), Gains(1.0, 1.0),
                            small.rest_state(0.0), duration=1.0, method="dop853")


def test_unsaturated_rigid_loop_closed_form():
    """Rigid hub, law I, no limit: J th'' + g2 th' + g1 (th - f) = 0 in closed form."""
    model = build_model(HubBeamStructure(0.5, BEAMS), 3)
    rigid = truncate(model, 0)
    J = model.rigid_inertia
    g1, g2 = 2.0, 3.0
    t = np.linspace(0.0, 4.0, 81)
    h = simulate_continuous(rigid, fixed_point_reference(ANGLE), Gains(g1, g2),
                            rigid.rest_state(0.0), duration=4.0, t_eval=t)
    s = np.roots([J, g2, g1])  # distinct real or complex roots
    c = np.linalg.solve(np.array([[1, 1], s]), [-ANGLE, 0.0])
    theta = ANGLE + np.real(c[0] * np.exp(s[0] * t) + c[1] * np.exp(s[1] * t))
    np.testing.assert_allclose(h.theta[0], theta, rtol=0, atol=1e-12)
    assert math.isclose(h.torque[0, 0], g1 * ANGLE, rel_tol=1e-14)


# ---------------------------------------------------------------- wired into run_problem
def test_ideal_run_problem_is_the_continuous_loop():
    from slewopt.loop.continuous import ContinuousHistory
    from slewopt.loop.experiment import (
        IDEAL_RATE,
        IdealLoopConfig,
        loop_config,
        make_reference,
        run_problem,
    )
    from slewopt.problem import load_problem

    p = load_problem("problems/tamu1991.toml")
    modal = truncate(build_model(p, 8), 2)
    g = Gains(21.0, 5.6, 0.0)
    run = run_problem(p, modal, "exact", g, ideal=True, duration=6.0, output_step=2e-3)
    h = run.history
    assert isinstance(h, ContinuousHistory) and isinstance(run.config, IdealLoopConfig)
    np.testing.assert_allclose(h.t, np.linspace(0.0, 6.0, 3001), rtol=0, atol=1e-15)
    assert h.h == pytest.approx(2e-3)
    ref = make_reference(p, modal, "exact", run.config)
    # Eq 20 on its own design model from the reference's initial state tracks it exactly: the
    # command is the reference torque, which rides on the limit through the bang phases (the
    # saturation logic must not drift off it), and the run is the open-loop response
    ol = open_loop_response(modal, ref.profile, times=h.t)
    for method in ("expm", "dop853"):
        alone = simulate_continuous(modal, ref, g, modal.rest_state(p.maneuver.start),
                                    u_max=p.maneuver.torque_limit, duration=6.0, t_eval=2e-3,
                                    design=modal, method=method)
        assert np.max(np.abs(alone.theta[0] - ol.output("theta"))) < 1e-9 * abs(p.maneuver.angle)
        if method == "expm":
            np.testing.assert_array_equal(h.theta, alone.theta)
    assert np.max(np.abs(h.torque)) <= p.maneuver.torque_limit
    assert np.max(np.abs(h.torque[0] - ol.u)) < 1e-9 * p.maneuver.torque_limit
    # the same config still drives the sampled loop (the tuner's batched stand-in, 2 kHz)
    cfg = loop_config(p, ideal=True, duration=1.0)
    assert cfg.sample_rate == IDEAL_RATE and cfg.sensors.ideal
    sampled = simulate_loop(FrictionPlant(modal), ref, g.as_array(),
                            modal.rest_state(p.maneuver.start), cfg, store_outputs=False)
    k = np.searchsorted(h.t, 1.0)
    assert abs(sampled.theta[0, -1] - h.theta[0, k]) < 1e-3 * abs(p.maneuver.angle)
    with pytest.raises(ValueError, match="output_step"):
        loop_config(p, ideal=True, output_step=0.0)
