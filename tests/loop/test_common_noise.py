"""Common random numbers: with ``common_noise`` a member's run is the same in any batch."""

import dataclasses

import numpy as np
import pytest

from slewopt.loop.experiment import loop_config, make_reference, plant_problem
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import simulate_loop
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem


@pytest.fixture(scope="module")
def setup():
    p = plant_problem(load_problem("problems/tamu1991.toml"))
    modal = truncate(build_model(p, 6), 3)
    cfg = loop_config(p, duration=3.0, seed=7)
    e = p.experiment
    plant = FrictionPlant(modal, e.friction_coulomb, e.friction_viscous)
    ref = make_reference(p, modal, "II", cfg)
    return plant, ref, modal.rest_state(p.maneuver.start), cfg


def test_a_member_flies_the_same_run_in_any_batch(setup):
    plant, ref, x0, cfg = setup
    g = np.array([[21.0, 5.6, 0.0], [18.0, 6.0, 0.5], [25.0, 4.0, 0.0]])
    crn = dataclasses.replace(cfg, common_noise=True)
    batch = simulate_loop(plant, ref, g, x0, crn)
    alone = simulate_loop(plant, ref, g[1:2], x0, crn)
    # (same to round-off: the batched matrix products sum in a batch-size dependent order)
    np.testing.assert_allclose(batch.theta[1], alone.theta[0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(batch.torque[1], alone.torque[0], rtol=0, atol=1e-9)
    # two members with the same gains see the same noise, hence the same run
    twin = simulate_loop(plant, ref, g[[0, 0]], x0, crn)
    np.testing.assert_allclose(twin.theta[0], twin.theta[1], rtol=0, atol=1e-13)
    # without it (Monte Carlo), each member draws its own: twins differ
    mc = simulate_loop(plant, ref, g[[0, 0]], x0, cfg)
    assert np.max(np.abs(mc.theta[0] - mc.theta[1])) > 1e-9
