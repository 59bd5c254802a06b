"""The digital side of the loop shared by the linear and the nonlinear plant: a member run alone
(as the nonlinear loop runs them) sees exactly what it sees inside the batch."""

import numpy as np
import pytest

from slewopt.loop.controller import ImpulseSchedule, SampledController
from slewopt.loop.laws import fixed_point_reference
from slewopt.loop.sensors import Sensors, lowpass, rate_filter
from slewopt.loop.simulate import LoopConfig


def _config(common: bool) -> LoopConfig:
    sens = Sensors(encoder_resolution=1e-4, rate=rate_filter(50.0, 8.0),
                   gauge=lowpass(200.0, 20.0), gauge_substeps=4, gauge_noise=0.05)
    return LoopConfig(sample_rate=50.0, substeps=4, duration=0.5, u_max=1.5, sensors=sens,
                      disturbance_sigma=0.2, seed=3, common_noise=common)


@pytest.mark.parametrize("common", [False, True])
def test_a_member_alone_sees_its_column_of_the_batch(common):
    cfg = _config(common)
    gains = np.array([[2.0, 1.0, 0.5], [3.0, 0.5, -1.0], [1.0, 2.0, 0.0]])
    ref = fixed_point_reference(0.7)
    theta0 = np.array([0.0, 0.01, -0.02])
    rq0 = np.array([0.1, 0.2, 0.3])
    batch = SampledController(cfg, gains, ref, theta0, rq0)
    alone = [SampledController(cfg, gains[p:p + 1], ref, theta0[p:p + 1], rq0[p:p + 1],
                               batch=3, member=p) for p in range(3)]
    rng = np.random.default_rng(0)
    for k in range(cfg.n_samples):
        theta, rate = rng.normal(size=3), rng.normal(size=3)
        u, w = batch.command(k, theta, rate)
        assert np.all(np.abs(u) <= cfg.u_max) and np.any(w != u)  # saturated, disturbed
        rq = rng.normal(size=(3, cfg.substeps))
        batch.read_gauges(rq)
        for p, c in enumerate(alone):
            up, wp = c.command(k, theta[p:p + 1], rate[p:p + 1])
            assert up[0] == u[p] and wp[0] == w[p]
            c.read_gauges(rq[p:p + 1])
            if gains[p, 2] != 0:  # alone, a member with g3 = 0 skips the gauge filter
                assert c.rq_meas[0] == batch.rq_meas[p]
    if common:  # one realization for every member
        assert len({float(v) for v in batch.d}) == 1


def test_the_law_before_saturation():
    """At the first sample, exact sensors: u = -g1 (theta - target) - g2 rate."""
    cfg = LoopConfig(sample_rate=10.0, substeps=1, duration=1.0)
    c = SampledController(cfg, np.array([[2.0, 3.0, 0.0]]), fixed_point_reference(1.0),
                          np.zeros(1), None)
    u, w = c.command(0, np.array([0.25]), np.array([0.5]))
    assert u[0] == pytest.approx(-2.0 * (0.25 - 1.0) - 3.0 * 0.5) and w[0] == u[0]


def test_impulses_cut_the_period_at_their_substep():
    s = ImpulseSchedule([(0.035, 2.0), (0.012, 1.0)], h=0.01)
    assert s.segment_end(0, 0, 10) == 1  # the impulse at 0.012 s hits substep 1
    assert s.pop_due(0.0) == [] and s.pop_due(0.01) == [1.0]
    assert s.segment_end(0, 1, 10) == 3 and s.pop_due(0.03) == [2.0]
    assert s.segment_end(0, 3, 10) == 10 and s.pop_due(0.04) == []
