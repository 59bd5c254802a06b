"""Perturbed plants and the corners a robust search flies on."""

import dataclasses

import numpy as np
import pytest

from slewopt.design.robust import corner_factors, perturbed_problem
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.spec import Uncertainty


@pytest.fixture(scope="module")
def tamu():
    return load_problem("problems/tamu1991.toml")


def test_perturbation_scales_each_quantity_and_the_frequencies_follow(tamu):
    p = perturbed_problem(tamu, [1.21, 1.0, 1.0, 2.0])
    assert p.structure.beams.EI == pytest.approx(1.21 * tamu.structure.beams.EI)
    assert p.experiment.friction_coulomb == pytest.approx(2 * tamu.experiment.friction_coulomb)
    assert p.structure.hub_inertia == tamu.structure.hub_inertia
    assert p.design_inertia == tamu.design_inertia  # the design model is left as designed
    # EI x 1.21 with the masses unchanged: every frequency x 1.1 exactly
    w0 = truncate(build_model(tamu, 8), 3).omega[1:]
    w1 = truncate(build_model(p, 8), 3).omega[1:]
    np.testing.assert_allclose(w1 / w0, 1.1, rtol=1e-10)
    heavy = perturbed_problem(tamu, [1.0, 1.0, 1.5, 1.0])
    assert heavy.structure.total_inertia - tamu.structure.total_inertia == pytest.approx(
        0.5 * tamu.structure.hub_inertia)
    with pytest.raises(ValueError, match="four finite numbers > 0"):
        perturbed_problem(tamu, [1.0, 0.0, 1.0, 1.0])


def test_corners_bracket_the_box_and_twins_are_dropped(tamu):
    c = corner_factors(tamu)
    u = tamu.uncertainty
    assert c.shape == (4, 4)
    np.testing.assert_allclose(c[:, 0], 1 + np.array([-1, -1, 1, 1]) * u.stiffness)
    np.testing.assert_allclose(c[:, 3], 1 + u.friction)
    no_hub = dataclasses.replace(tamu, uncertainty=dataclasses.replace(u, hub_inertia=0.0))
    assert corner_factors(no_hub).shape == (2, 4)
    with pytest.raises(ValueError, match="every half-range is 0"):
        corner_factors(dataclasses.replace(tamu, uncertainty=Uncertainty()))
