"""Sampled-loop eigenvalues: against the closed-form rigid case and a time simulation."""

import numpy as np
import pytest

from slewopt.design.sampled import sampled_loop_stability
from slewopt.loop.laws import fixed_point_reference
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.sensors import Sensors, rate_filter
from slewopt.loop.simulate import LoopConfig, simulate_loop
from slewopt.model import build_model, truncate
from slewopt.problem.spec import BeamSpec, HubBeamStructure, LumpedStructure


def test_rigid_pd_loop_matches_closed_form():
    J, g1, g2, T = 2.0, 3.0, 1.5, 0.1
    s = LumpedStructure(np.eye(2) * J / 2, np.array([[1.0, -1.0], [-1.0, 1.0]]), [1.0, 0.0],
                        [1.0, 0.0])
    st = sampled_loop_stability(truncate(build_model(s), 0), [g1, g2, 0.0], 1 / T)
    # double integrator with ZOH and u = -g1 theta - g2 theta'
    b, c = 2 - T**2 * g1 / (2 * J) - T * g2 / J, 1 - T * g2 / J + T**2 * g1 / (2 * J)
    expected = np.roots([1.0, -b, c])
    got = st.eigenvalues[np.argsort(-np.abs(st.eigenvalues))][:2]
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expected), atol=1e-12)


@pytest.mark.parametrize("hub", [0.05, 2.0])
def test_spectral_radius_predicts_growth_in_simulation(hub):
    beams = BeamSpec(4, 0.1409, 1.2972, 23.56, 1.2958, 1.7104)
    modal = truncate(build_model(HubBeamStructure(hub, beams), 12), 4)
    gains = np.array([21.2, 5.65, 0.0])
    f = rate_filter(75.0, 10.0)
    st = sampled_loop_stability(modal, gains, 75.0, f)
    cfg = LoopConfig(sample_rate=75.0, substeps=1, duration=6.0,
                     sensors=Sensors(rate=f))
    x0 = modal.rest_state(0.0)
    x0[modal.n_modes + 2] = 1e-3  # kick the second flexible mode
    h = simulate_loop(FrictionPlant(modal), fixed_point_reference(0.0), gains, x0, cfg)
    amp = np.abs(h.rate[0])
    # envelope over one-second blocks, two blocks apart once the fastest transients are gone
    early, late = amp[225:300].max(), amp[375:450].max()
    growth_per_sample = (late / early) ** (1 / 150)
    if st.stable:
        assert late < early
    else:
        assert late > early
        assert growth_per_sample == pytest.approx(st.spectral_radius, rel=2e-3)


def test_critical_damping_separates_growth_from_decay_in_simulation():
    """The damping the loop needs, checked by flying the loop just below and just above it."""
    from slewopt.design.sampled import critical_damping
    from slewopt.model.modal import with_damping

    beams = BeamSpec(4, 0.1409, 1.2972, 23.56, 1.2958, 1.7104)
    modal = truncate(build_model(HubBeamStructure(0.05, beams), 12), 3)
    gains = np.array([21.2, 5.65, 0.0])
    f = rate_filter(75.0, 10.0)
    z = critical_damping(modal, gains, 75.0, f, tol=1e-5)
    assert z is not None and 0.005 < z < 0.3
    assert not sampled_loop_stability(with_damping(modal, z - 1e-5), gains, 75.0, f).stable
    cfg = LoopConfig(sample_rate=75.0, substeps=1, duration=30.0, sensors=Sensors(rate=f))
    growth = []
    for zeta in (0.8 * z, 1.25 * z):
        m = with_damping(modal, zeta)
        x0 = m.rest_state(0.0)
        x0[m.n_modes + 2] = 1e-3
        h = simulate_loop(FrictionPlant(m), fixed_point_reference(0.0), gains, x0, cfg)
        n = h.t.size // 3
        growth.append(np.max(np.abs(h.rate[0, -n:])) / np.max(np.abs(h.rate[0, n:2 * n])))
    assert growth[0] > 1.0 > growth[1]
    # a heavy hub with gentle gains and the true rate: stable undamped, nothing needed
    heavy = truncate(build_model(HubBeamStructure(5.0, beams), 12), 3)
    assert critical_damping(heavy, np.array([1.0, 0.5, 0.0]), 75.0, None) == 0.0
    with pytest.raises(ValueError, match="damping_ratio"):
        with_damping(modal, 1.0)
