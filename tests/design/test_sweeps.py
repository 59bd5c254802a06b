"""Fig 7: max mu of Eq 22 over (alpha, u_max), against closed forms and refinement."""

import numpy as np
import pytest

from slewopt.design.sweeps import mu_surface
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.spec import LumpedStructure
from slewopt.references.torque_shaped import TorqueShapedProfile

J, SLEW = 2.0, 0.7


def _rigid():
    s = LumpedStructure(np.eye(2) * J / 2, np.array([[1.0, -1.0], [-1.0, 1.0]]), [1.0, 0.0],
                        [1.0, 0.0])
    return truncate(build_model(s), 0)


def test_rigid_mismatch_closed_form():
    """Rigid plant J, references made with I: D = (I/J - 1) (theta_ref - theta_o, rate_ref), so
    mu = |I/J - 1| |g1 (theta_ref - theta_o) + g2 rate_ref| / g2 (and 0 when I = J)."""
    g = np.array([1.2, 0.8, 0.0])
    alpha, u = np.array([0.0, 0.1, 0.2]), np.array([0.5, 1.5])
    for inertia in (1.5, 2.6):
        s = mu_surface(_rigid(), lambda a, uu, i=inertia: TorqueShapedProfile(SLEW, uu, i, a),
                       alpha, u, g, 0.0, rate=4000.0)
        for ia, a in enumerate(alpha):
            for iu, uu in enumerate(u):
                p = TorqueShapedProfile(SLEW, uu, inertia, a)
                t = np.linspace(0, p.tf, 200001)
                th, w, _ = p.states(t)
                want = abs(inertia / J - 1) * np.max(np.abs(g[0] * th + g[1] * w)) / g[1]
                assert s.mu_max[ia, iu] == pytest.approx(want, rel=1e-6)
    same = mu_surface(_rigid(), lambda a, uu: TorqueShapedProfile(SLEW, uu, J, a), alpha, u, g,
                      0.0)
    assert np.max(same.mu_max) < 1e-10
    with pytest.raises(ValueError, match="g2 > 0"):
        mu_surface(_rigid(), lambda a, uu: TorqueShapedProfile(SLEW, uu, J, a), alpha, u,
                   np.array([1.0, 0.0, 0.0]), 0.0)


def test_flexible_mu_converges_with_the_sampling_and_falls_with_alpha():
    p = load_problem("problems/tamu1991.toml")
    modal = truncate(build_model(p, 10), 4)
    m = p.maneuver
    g = np.array([3000.0, 800.0, 0.0]) * 0.00706155181640625  # ozf*in -> N m
    alpha = np.array([0.0, 0.2])
    u = np.array([m.torque_limit])

    def make(a, uu):
        return TorqueShapedProfile(m.angle, uu, p.design_inertia, a, m.start)

    coarse = mu_surface(modal, make, alpha, u, g, p.structure.beams.inertia_about_hub,
                        rate=1000.0).mu_max
    fine = mu_surface(modal, make, alpha, u, g, p.structure.beams.inertia_about_hub,
                      rate=8000.0).mu_max
    np.testing.assert_allclose(coarse, fine, rtol=2e-2)
    assert fine[0, 0] > 3 * fine[1, 0]  # the near-bang reference is tracked far less closely


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_closed_form_grid_matches_the_per_point_responses(zeta):
    """The whole-grid closed form against one exact open-loop response (matrix exponentials)
    per grid point: both families (polynomial and sinusoidal torque pieces), a damped model,
    g3 != 0 (the root quantity and its torque feedthrough), alpha = 0 and the new alpha = 1/4."""
    from slewopt.model.modal import with_damping
    from slewopt.references.versine import VersineProfile

    p = load_problem("problems/tamu1991.toml")
    modal = with_damping(truncate(build_model(p, 10), 4), zeta)
    m = p.maneuver
    g = np.array([21.0, 5.6, 0.9])
    alpha = np.array([0.0, 0.07, 0.25])
    u = np.array([0.4, 1.0, 2.2]) * m.torque_limit
    for family in (TorqueShapedProfile, VersineProfile):
        def make(a, uu, family=family):
            return family(m.angle, uu, p.design_inertia, a, m.start)

        fast = mu_surface(modal, make, alpha, u, g, p.beam_inertia, rate=600.0).mu_max
        slow = mu_surface(modal, make, alpha, u, g, p.beam_inertia, rate=600.0,
                          method="per-point").mu_max
        np.testing.assert_allclose(fast, slow, rtol=1e-10)
        assert np.ptp(fast) > 0.5 * np.max(fast)  # the grid spans very different references


def test_closed_form_falls_back_where_it_does_not_apply():
    """Heavy damping (exp(sigma t0) would overflow) goes through the per-point path, with the
    same numbers; a bad method name is refused."""
    from slewopt.model.modal import with_damping

    p = load_problem("problems/tamu1991.toml")
    modal = with_damping(truncate(build_model(p, 10), 4), 0.4)
    m = p.maneuver

    def make(a, uu):
        return TorqueShapedProfile(m.angle, uu, p.design_inertia, a, m.start)

    args = (modal, make, np.array([0.1]), np.array([m.torque_limit]), np.array([21.0, 5.6, 0.0]),
            p.beam_inertia)
    a = mu_surface(*args, rate=300.0).mu_max
    b = mu_surface(*args, rate=300.0, method="per-point").mu_max
    np.testing.assert_allclose(a, b, rtol=1e-12)
    with pytest.raises(ValueError, match="method"):
        mu_surface(*args, method="fast")
