"""Law II's torque shape (alpha, u_max) searched with the gains; mu of Eq 22; robustness plants."""

import numpy as np
import pytest
import scipy.optimize

from slewopt.design.search import (
    Constraints,
    GainBox,
    ShapeFamily,
    TuningCase,
    evaluate,
    evaluate_fixed,
    mu_max,
    tune_gains,
)
from slewopt.loop.laws import ReferenceBatch, rigid_reference
from slewopt.loop.lyapunov import mu_history
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, simulate_loop
from slewopt.model import build_model, truncate
from slewopt.problem.spec import LumpedStructure
from slewopt.references.torque_shaped import TorqueShapedProfile

J, SLEW, I_DESIGN = 2.0, 0.5, 3.0  # plant inertia, slew, the (wrong) design inertia


def _rigid(j: float = J):
    s = LumpedStructure(np.eye(2) * j / 2, np.array([[1.0, -1.0], [-1.0, 1.0]]), [1.0, 0.0],
                        [1.0, 0.0])
    return truncate(build_model(s), 0)


@pytest.fixture(scope="module")
def case():
    modal = _rigid()
    fam = ShapeFamily(SLEW, I_DESIGN, 0.0, 0.0, alpha=0.2, u_ref=0.3, mu_rate=200.0)
    cfg = LoopConfig(sample_rate=100.0, substeps=1, duration=12.0)
    ref = rigid_reference(fam.profile(0.2, 0.3), 0.0)
    return TuningCase(FrictionPlant(modal), cfg, ref, modal.rest_state(0.0), 0.0, SLEW,
                      shape=fam)


def _mu_closed_form(g1: float, g2: float, alpha: float, u: float) -> float:
    """Rigid plant J, reference made with I: theta_r'' = u_ref / J, theta_ref'' = u_ref / I, so
    Delta = (I/J - 1) (theta_ref - theta_o, theta_ref') and
    mu = |I/J - 1| |g1 (theta_ref - theta_o) + g2 theta_ref'| / g2."""
    prof = TorqueShapedProfile(SLEW, u, I_DESIGN, alpha, 0.0)
    t = np.linspace(0.0, prof.tf, 20001)
    th, w, _ = prof.states(t)
    return float(abs(I_DESIGN / J - 1) * np.max(np.abs(g1 * th + g2 * w)) / g2)


def test_mu_matches_the_rigid_mismatch_closed_form_and_eq22(case):
    d = case.shape.deltas(case.plant.modal, 0.1, 0.4)
    g = np.array([[1.5, 2.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    mu = mu_max(d, g)
    assert mu[0] == pytest.approx(_mu_closed_form(1.5, 2.0, 0.1, 0.4), rel=1e-6)
    assert mu[1] == pytest.approx(_mu_closed_form(0.0, 1.0, 0.1, 0.4), rel=1e-6)
    assert mu[2] == np.inf  # g2 = 0: Eq 22 says nothing
    # the same number from loop.lyapunov.mu_history on the same grid
    from slewopt.loop.laws import Gains

    prof = case.shape.profile(0.1, 0.4)
    t = np.linspace(0.0, prof.tf, d.shape[1])
    _, m = mu_history(case.plant.modal, prof, Gains(1.5, 2.0), 0.0, t)
    assert m == pytest.approx(mu[0], rel=1e-9)
    # design model = plant: the reference is flown exactly, mu = 0
    exact = ShapeFamily(SLEW, J).deltas(case.plant.modal, 0.1, 0.4)
    assert np.max(np.abs(exact)) < 1e-12


def test_reference_batch_flies_each_member_as_its_own_reference(case):
    profs = (case.shape.profile(0.0, 0.3), case.shape.profile(0.2, 0.5))
    g = np.array([[1.0, 2.0, 0.0], [3.0, 1.0, 0.0]])
    cfg = LoopConfig(sample_rate=100.0, substeps=2, duration=6.0, u_max=0.45)
    both = simulate_loop(case.plant, ReferenceBatch(profs, 0.0), g, case.x0, cfg)
    for i, p in enumerate(profs):
        one = simulate_loop(case.plant, rigid_reference(p, 0.0), g[i:i + 1], case.x0, cfg)
        np.testing.assert_allclose(both.theta[i], one.theta[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(both.torque[i], one.torque[0], rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="at least one"):
        ReferenceBatch((), 0.0)


def test_shape_search_finds_the_fastest_reference_the_mu_bound_allows(case):
    """Gains pinned (g1 = 0: mu is |I/J - 1| times the peak reference rate), alpha fixed: t_f
    falls as u_ref rises while mu_max rises, so the optimum is the u_ref where mu_max equals
    the bound (root of the closed form)."""
    g1, g2, bound = 0.0, 2.0, 0.05
    u_star = scipy.optimize.brentq(lambda u: _mu_closed_form(g1, g2, 0.2, u) - bound, 0.01, 5)
    box = GainBox(g1=(g1, 1e-9), g2=(g2, g2 * (1 + 1e-9)), u_ref=(0.05, 1.0))
    res = tune_gains(case, box, objective="maneuver_time", constraints=Constraints(max_mu=bound),
                     seed=0, popsize=6, maxiter=20)
    assert res.constraints_met
    assert res.shape[0] == 0.2 and res.shape[1] == pytest.approx(u_star, rel=1e-2)
    tf_star = TorqueShapedProfile(SLEW, u_star, I_DESIGN, 0.2).tf
    assert res.value == pytest.approx(tf_star, rel=1e-2)
    assert res.metrics["mu_max"] <= bound
    # every evaluated point is inside the box, shape included
    em = res.evaluated_metrics
    assert np.all((em["u_ref"] >= 0.05) & (em["u_ref"] <= 1.0)) and np.all(em["alpha"] == 0.2)
    names, table = res.table()
    assert table.shape == (res.evaluations - 1, len(names)) and "u_ref" in names


def test_alpha_search_prefers_no_blend_for_maneuver_time(case):
    box = GainBox(g1=(0.5, 2.0), g2=(0.5, 3.0), alpha=(0.0, 0.24), u_ref=(0.1, 0.4))
    res = tune_gains(case, box, objective="maneuver_time", seed=1, popsize=5, maxiter=15)
    tf_min = TorqueShapedProfile(SLEW, 0.4, I_DESIGN, 0.0).tf
    assert res.value == pytest.approx(tf_min, rel=2e-2)
    assert res.shape[0] < 0.03 and res.shape[1] > 0.38
    with pytest.raises(ValueError, match="alpha bounds"):
        GainBox(g1=(0, 1), g2=(0, 1), alpha=(0.1, 0.25))
    with pytest.raises(ValueError, match="u_ref bounds"):
        GainBox(g1=(0, 1), g2=(0, 1), u_ref=(0.0, 1.0))


def test_objectives_needing_what_the_case_lacks_are_refused(case):
    law_i = TuningCase(case.plant, case.config, case.reference, case.x0, 0.0, SLEW)
    with pytest.raises(ValueError, match=r"maneuver_time.*ShapeFamily"):
        evaluate_fixed(law_i, [1.0, 1.0, 0.0], "maneuver_time")
    with pytest.raises(ValueError, match=r"robust_settling_time.*robustness plants"):
        evaluate_fixed(case, [1.0, 1.0, 0.0], "robust_settling_time")
    with pytest.raises(ValueError, match="max_mu"):
        Constraints(max_mu=-1.0)
    with pytest.raises(ValueError, match="ShapeFamily"):
        tune_gains(law_i, GainBox(g1=(0, 1), g2=(0, 1), u_ref=(0.1, 1)), seed=0)


def test_robustness_plants_give_the_worst_case(case):
    heavy, light = _rigid(1.5 * J), _rigid(0.7 * J)
    robust = TuningCase(case.plant, case.config, case.reference, case.x0, 0.0, SLEW,
                        shape=case.shape,
                        robust_plants=(FrictionPlant(heavy), FrictionPlant(light)))
    g = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0]])
    met = evaluate(robust, g)
    one = {j: evaluate(TuningCase(FrictionPlant(p), case.config, case.reference,
                                  p.rest_state(0.0), 0.0, SLEW), g)
           for j, p in (("heavy", heavy), ("light", light))}
    worst = np.max([met["overshoot"], one["heavy"]["overshoot"], one["light"]["overshoot"]],
                   axis=0)
    np.testing.assert_allclose(met["robust_overshoot"], worst, rtol=1e-12)
    worst_s = np.max([met["settling_time"], one["heavy"]["settling_time"],
                      one["light"]["settling_time"]], axis=0)
    np.testing.assert_allclose(met["robust_settling_time"], worst_s, rtol=1e-12)
    assert np.any(met["robust_overshoot"] > met["overshoot"])  # a perturbed plant is worse
    # worst-case constraints are checked on the robust metrics
    c = Constraints(max_overshoot=float(np.max(met["overshoot"])) * 1.001, worst_case=True)
    worse = met["robust_overshoot"] > c.max_overshoot
    assert np.any(worse)
    np.testing.assert_array_equal(c.violations(met)["overshoot"] > 0, worse)
    assert np.all(Constraints(max_overshoot=c.max_overshoot).violations(met)["overshoot"] <= 0)


def test_inconsistent_inputs_are_refused(case):
    with pytest.raises(ValueError, match="worst_case: needs robust"):
        Constraints(max_overshoot=0.1, worst_case=True).violations(
            evaluate(case, np.array([[1.0, 2.0, 0.0]])))
    other = rigid_reference(case.shape.profile(0.1, 0.3), 0.0)
    with pytest.raises(ValueError, match="never flown"):
        TuningCase(case.plant, case.config, other, case.x0, 0.0, SLEW, shape=case.shape)
    with pytest.raises(ValueError, match="rate"):
        ShapeFamily(SLEW, I_DESIGN, mu_rate=0.0)
    with pytest.raises(ValueError, match="one per member"):
        simulate_loop(case.plant, ReferenceBatch((case.shape.profile(0.2, 0.3),), 0.0),
                      np.array([[1.0, 2.0, 0.0], [1.0, 1.0, 0.0]]), case.x0, case.config)
    from slewopt.design.sampled import critical_damping

    with pytest.raises(ValueError, match="tol"):
        critical_damping(case.plant.modal, np.array([1.0, 1.0, 0.0]), 100.0, tol=0.0)
