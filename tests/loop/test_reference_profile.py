"""run_problem flies any rigid Profile as law II / Eq 20's reference (the seam of issue #19)."""

import numpy as np
import pytest

from slewopt.loop.experiment import plant_problem, run_problem
from slewopt.loop.laws import Gains
from slewopt.model import modal_model
from slewopt.problem import load_problem
from slewopt.references.torque_shaped import BangBangProfile, TorqueShapedProfile


@pytest.fixture(scope="module")
def setup():
    p = load_problem("problems/tamu1991.toml")
    pp = plant_problem(p)
    return p, pp, modal_model(pp, 2, "fe", 8)


def test_given_torque_shaped_profile_is_the_default(setup):
    p, pp, modal = setup
    m = p.maneuver
    g = Gains(13.4, 3.6, 0.0)
    prof = TorqueShapedProfile(m.angle, m.torque_limit, p.design_inertia, m.alpha, m.start)
    flex = TorqueShapedProfile(m.angle, m.torque_limit, modal.model.rigid_inertia, m.alpha,
                               m.start)
    for law, kw in (("II", {"profile": prof}), ("exact", {"profile": prof, "flexible": flex})):
        a = run_problem(pp, modal, law, g, duration=6.0)
        b = run_problem(pp, modal, law, g, duration=6.0, **kw)
        np.testing.assert_array_equal(a.history.theta, b.history.theta)


def test_bang_bang_reference_is_flown(setup):
    p, pp, modal = setup
    m = p.maneuver
    bang = BangBangProfile(m.angle, m.torque_limit, p.design_inertia, m.start)
    run = run_problem(pp, modal, "II", Gains(0.0, 0.0, 0.0), open_loop=True, duration=6.0,
                      profile=bang, friction=False)
    t = run.history.t
    # open loop: the applied torque is the held bang-bang, +u_max before tf / 2, -u_max after
    u = np.atleast_2d(run.history.torque)[0]
    first = (t > 0.05) & (t < bang.tf / 2 - 0.05)
    second = (t > bang.tf / 2 + 0.05) & (t < bang.tf - 0.05)
    np.testing.assert_allclose(u[first], m.torque_limit, rtol=1e-12)
    np.testing.assert_allclose(u[second], -m.torque_limit, rtol=1e-12)


def test_exact_law_refuses_a_profile_for_another_inertia(setup):
    p, pp, modal = setup
    m = p.maneuver
    bang = BangBangProfile(m.angle, m.torque_limit, p.design_inertia, m.start)
    with pytest.raises(ValueError, match="would not end at the target"):
        run_problem(pp, modal, "exact", Gains(13.4, 3.6, 0.0), profile=bang)
    with pytest.raises(ValueError, match="must be None"):
        run_problem(pp, modal, "II", Gains(13.4, 3.6, 0.0), profile=bang, alpha=0.1)
