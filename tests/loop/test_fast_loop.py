"""Fast paths of the batched loop against independent answers (matrix exponentials, an ODE
solver, closed forms) and against the reference event locator."""

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from slewopt.loop.laws import fixed_point_reference
from slewopt.loop.plant import FrictionPlant, PlantBatch
from slewopt.loop.sensors import Sensors, lowpass
from slewopt.loop.simulate import (
    LoopConfig,
    resolve_batch,
    resolve_events,
    resolve_one,
    simulate_loop,
)
from slewopt.model import build_model, truncate
from slewopt.problem.spec import BeamSpec, HubBeamStructure, LumpedStructure

BEAMS = BeamSpec(4, 0.1409, 1.2972, 23.56, 1.2958, 1.7104)


def flexible_plant(hub=0.06, c1=0.15, c2=1e-4, modes=4, zeta=0.02):
    modal = truncate(build_model(HubBeamStructure(hub, BEAMS, damping_ratio=zeta), 10), modes)
    return FrictionPlant(modal, c1, c2)


def augmented(plant, stuck):
    n = plant.n
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = plant.A_stuck if stuck else plant.A_slide
    if not stuck:
        aug[:n, n] = plant.B
    return aug


def test_batch_steps_are_matrix_exponentials():
    plant = flexible_plant()
    h, m = 1 / 750, 10
    bs = PlantBatch(plant, h).steps(m)
    n = plant.n
    rng = np.random.default_rng(0)
    assert bs.taylor_ok.all()
    for ph, stuck in ((0, False), (1, True)):
        aug = augmented(plant, stuck)
        for j in (1, 4, m):
            E = scipy.linalg.expm(aug * j * h)[:n]
            np.testing.assert_allclose(bs.S[ph, 0, (j - 1) * n:j * n], E, rtol=1e-12,
                                       atol=1e-13 * np.abs(E).max())
        for j in (1, 3, bs.n_scan):
            E = scipy.linalg.expm(aug * j * bs.width)[:n]
            np.testing.assert_allclose(bs.E[ph, 0, (j - 1) * n:j * n], E, rtol=1e-12,
                                       atol=1e-13 * np.abs(E).max())
        T = bs.T[ph, 0].reshape(bs.n_terms, n, n + 1)
        for t in rng.uniform(0, 1, 5):
            E = scipy.linalg.expm(aug * t * bs.width)[:n]
            series = np.tensordot(t ** bs.powers, T, 1)
            assert np.abs(series - E).max() <= 1e-14 * np.abs(E).max()
            np.testing.assert_allclose(t ** bs.powers @ bs.R[ph, 0], bs.guard[ph, 0] @ E,
                                       rtol=1e-12, atol=1e-14 * np.abs(E).max())


def random_substeps(plant, n_cases, seed):
    """Substep starts that cross a phase change: sliding near a rate reversal, stuck near
    break-away, at rest on the boundary (with a hub rate exactly zero: a rate of round-off
    size would make the reference's own branch, wrong-way hold or an event at tau ~ 0,
    depend on its sign)."""
    rng = np.random.default_rng(seed)
    k = plant.modal.n_modes
    cases = []
    for i in range(n_cases):
        x = np.zeros(plant.n)
        x[1:k] = rng.normal(0, 1e-3, k - 1)
        x[k + 1:] = rng.normal(0, 5e-3, k - 1)
        kind = i % 3
        if kind == 0:  # sliding, slowing down (small vibration: it can also stick)
            x *= 1e-2
            mode = rng.choice([-1.0, 1.0])
            x[k] = mode * rng.uniform(0, 2e-3) / plant.a[0]
            x[k:] -= plant.a * ((x[k:] @ plant.a) - mode * rng.uniform(0, 2e-3)) / (
                plant.a @ plant.a)
            w = -mode * rng.uniform(0, 2 * plant.c1)  # below c1: it sticks; above: reverses
        elif kind == 1:  # stuck, torque near the break-away level
            x = plant.stop_rate(x)
            mode = 0.0
            w = rng.choice([-1, 1]) * plant.c1 * rng.uniform(0.9, 1.1) - x @ plant.hold_row
        else:  # at rest exactly (every rate zero, beams deformed), about to slide
            x[k:] = 0.0
            mode = rng.choice([-1.0, 1.0])
            w = mode * plant.c1 * rng.uniform(1.0, 1.5)
        cases.append((x, float(mode), float(w)))
    return cases


@pytest.mark.parametrize("seed", [1, 2])
def test_fast_event_location_matches_the_matrix_exponential_reference(seed):
    plant = flexible_plant()
    h = 1 / 750
    pb = PlantBatch(plant, h)
    bs = pb.steps(10)
    cases = random_substeps(plant, 90, seed)
    a, a2, hold, c1 = pb.a, float(pb.a_norm2), pb.hold, float(pb.c1)
    ref = [resolve_events(plant, x, m, w, h, 50, 0.0) for x, m, w in cases]
    one = [resolve_one(bs, 0, x, m, w, c1, a, a2, hold, h, 50, 0.0) for x, m, w in cases]
    N = len(cases)
    X = np.array([c[0] for c in cases])
    xb, mb, nb = resolve_batch(bs, np.zeros(N, dtype=np.intp), X,
                                np.array([c[1] for c in cases]), np.array([c[2] for c in cases]),
                                np.full(N, c1), np.tile(a, (N, 1)), np.full(N, a2),
                                np.tile(hold, (N, 1)), h, 50, np.zeros(N))
    assert sum(r[2] for r in ref) > N / 2  # phase changes were exercised
    scale = max(np.abs(r[0]).max() for r in ref)
    for i, r in enumerate(ref):
        assert one[i][1] == r[1] and mb[i] == r[1]
        assert one[i][2] == r[2] and nb[i] == r[2]
        assert np.abs(one[i][0] - r[0]).max() <= 1e-13 * scale
        assert np.abs(xb[i] - r[0]).max() <= 1e-13 * scale


@pytest.mark.parametrize("per_member", [False, True])
def test_substeps_of_a_period_match_an_ode_solver(per_member):
    """No friction: every substep state of the block against DOP853 with the held torque."""
    plant = flexible_plant(c1=0.0, c2=0.0, zeta=0.01)
    gains = np.array([[4.0, 6.0, 0.0], [9.0, 3.0, 0.0]])
    cfg = LoopConfig(sample_rate=40.0, substeps=7, duration=0.5, u_max=1.5)
    plants = [plant, plant] if per_member else plant
    hist = simulate_loop(plants, fixed_point_reference(0.5), gains, plant.modal.rest_state(0.0),
                         cfg)
    modal = plant.modal
    for i, g in enumerate(gains):
        x = modal.rest_state(0.0)
        for k in range(cfg.n_samples):
            th, rate = x @ plant.c_theta, x @ plant.c_rate
            u = np.clip(-(g[0] * (th - 0.5) + g[1] * rate), -1.5, 1.5)
            ts = k * cfg.dt + np.arange(1, cfg.substeps + 1) * hist.h
            sol = solve_ivp(lambda _t, y, u=u: modal.A @ y + modal.B[:, 0] * u,
                            (k * cfg.dt, ts[-1]), x, method="DOP853", rtol=1e-12, atol=1e-14,
                            t_eval=ts)
            j = k * cfg.substeps + 1
            np.testing.assert_allclose(hist.theta[i, j:j + cfg.substeps], sol.y.T @ plant.c_theta,
                                       rtol=1e-9, atol=1e-12)
            x = sol.y[:, -1]


def test_skipping_the_gauge_chain_when_g3_is_zero_changes_nothing():
    """g3 = 0 skips the filter; a tiny g3 runs it: the control cannot tell the difference."""
    plant = flexible_plant()
    sens = Sensors(encoder_resolution=1e-4, gauge=lowpass(400.0, 20.0), gauge_substeps=8,
                   gauge_noise=0.01)
    cfg = LoopConfig(sample_rate=50.0, substeps=8, duration=2.0, u_max=2.0, sensors=sens,
                     disturbance_sigma=0.05, seed=3)
    ref = fixed_point_reference(0.2)
    skip = simulate_loop(plant, ref, np.array([3.0, 1.0, 0.0]), plant.modal.rest_state(0.0), cfg)
    run = simulate_loop(plant, ref, np.array([3.0, 1.0, 1e-300]), plant.modal.rest_state(0.0),
                        cfg)
    assert skip.events > 0
    np.testing.assert_array_equal(skip.theta, run.theta)
    np.testing.assert_array_equal(skip.stuck, run.stuck)
    for name in skip.peaks:
        np.testing.assert_array_equal(skip.peaks[name], run.peaks[name])


def test_impulse_mid_period_on_a_stuck_hub():
    """A rigid hub at rest takes an angular impulse H at the start of the substep holding its
    time; Coulomb friction stops it after H / c1, J theta = H^2 / (2 c1) further on."""
    J, c1, H = 2.0, 0.5, 0.3
    s = LumpedStructure(np.eye(2) * J / 2, np.array([[1.0, -1.0], [-1.0, 1.0]]) * 1e6,
                        [1.0, 0.0], [1.0, 0.0])
    plant = FrictionPlant(truncate(build_model(s), 0), c1)
    cfg = LoopConfig(sample_rate=10.0, substeps=4, duration=2.0, impulses=((0.33, H),))
    h = simulate_loop(plant, fixed_point_reference(0.0), np.zeros(3), np.zeros(2), cfg)
    t_hit = 0.325  # the substep [0.325, 0.35) contains 0.33
    t_stop = t_hit + H / c1
    assert h.events == 1
    assert h.theta[0, -1] == pytest.approx(H**2 / (2 * J * c1), rel=1e-12)
    moving = (h.t > t_hit) & (h.t < t_stop)
    np.testing.assert_allclose(h.rate[0, moving], (H - c1 * (h.t[moving] - t_hit)) / J,
                               rtol=1e-12)
    assert np.all(h.stuck[0, h.t <= t_hit]) and np.all(h.stuck[0, h.t > t_stop])
    assert not np.any(h.stuck[0, moving])


def test_plants_whose_series_would_not_converge_use_the_reference_locator(monkeypatch):
    import slewopt.loop.simulate as sim

    calls = []
    reference = sim.resolve_events

    def counting(*args, **kwargs):
        calls.append(args[5])
        return reference(*args, **kwargs)

    monkeypatch.setattr(sim, "resolve_events", counting)
    plant = flexible_plant(c1=0.05)
    ref = fixed_point_reference(0.2)
    g = np.array([3.0, 1.0, 0.0])
    fine = LoopConfig(sample_rate=50.0, substeps=8, duration=1.0, u_max=2.0,
                      disturbance_sigma=0.05)
    h = simulate_loop(plant, ref, g, plant.modal.rest_state(0.0), fine)
    assert h.events > 0 and not calls
    sticky = flexible_plant(c1=0.3)
    assert PlantBatch(sticky, 1 / 4).steps(1).taylor_ok.tolist() == [False]  # omega w >> 1
    coarse = LoopConfig(sample_rate=4.0, substeps=1, duration=6.0, u_max=2.0,
                        disturbance_sigma=0.3)
    h = simulate_loop([sticky, sticky], ref, g, sticky.modal.rest_state(0.0), coarse)
    assert 0 < len(calls) <= h.events  # a call locates every phase change of its substep


def test_per_member_plants_fly_the_shared_plants_run():
    """The two product paths (one shared plant; one plant per member) give the same run to
    rounding, with impulses cutting periods into segments and bearing events in them."""
    plant = flexible_plant()
    gains = np.array([[4.0, 6.0, 0.0], [9.0, 3.0, 0.0]])
    cfg = LoopConfig(sample_rate=40.0, substeps=7, duration=3.0, u_max=1.5,
                     impulses=((0.31, 0.05), (1.234, -0.08), (2.0, 0.02)),
                     disturbance_sigma=0.05, common_noise=True)
    x0 = plant.modal.rest_state(0.0)
    a = simulate_loop(plant, fixed_point_reference(0.5), gains, x0, cfg)
    b = simulate_loop([plant, plant], fixed_point_reference(0.5), gains, x0, cfg)
    assert a.events == b.events > 20 and np.array_equal(a.stuck, b.stuck)
    for name in ("theta", "rate", "torque"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-13)
    for name, y in a.outputs.items():
        np.testing.assert_allclose(b.outputs[name], y, rtol=0, atol=1e-13 * np.abs(y).max())
        assert b.peaks[name] == pytest.approx(a.peaks[name], rel=1e-12)
    np.testing.assert_allclose(b.x_final, a.x_final, rtol=0, atol=1e-13)
