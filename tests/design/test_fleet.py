"""The fleet search (issue 14): sample quantiles and chance constraints with known answers,
common random numbers, validation draws disjoint from the search's, determinism, and the
failing draws described by factor."""

import dataclasses

import numpy as np
import pytest

from slewopt.design import fleet as fleet_mod
from slewopt.design.failures import failure_drivers
from slewopt.design.fleet import chance_met, make_fleet, sample_quantile
from slewopt.design.sampled import (
    sampled_loop_matrices,
    sampled_loop_stability,
    spectral_margins,
)
from slewopt.design.search import evaluate, evaluate_draws, meeting_all
from slewopt.design.space import Constraints
from slewopt.design.validate import draw_problems
from slewopt.jobs.inputs import as_problem, with_damping
from slewopt.jobs.tuning_parts import tuning_case
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.simulate import simulate_loop


@pytest.fixture(scope="module")
def two_mass(tmp_path_factory):
    text = open("problems/two_mass.toml").read() + (
        "\n[uncertainty]\nstiffness = 0.3\nfriction = 0.5\n\n[experiment]\n"
        "duration = \"12 s\"\ndisturbance_sigma = \"0.02 N\"\n")
    path = tmp_path_factory.mktemp("fleet") / "tm.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def case(two_mass):
    prob = with_damping(as_problem(two_mass), None)
    c = tuning_case(prob, "II", 1, 12, 3, None, 0.2, prob.maneuver.torque_limit, ideal=False,
                    robust=False, model_problem=prob, fleet=6, quantile=0.8, chance=0.5)
    return prob, c


GAINS = np.array([[0.4, 1.2, 0.0], [1.0, 1.5, 0.0], [0.7, 0.9, 0.0], [2.0, 2.5, 0.0]])


def test_sample_quantile_is_the_inverted_cdf_order_statistic():
    rng = np.random.default_rng(1)
    x = rng.permutation(np.arange(1.0, 21.0))  # 1..20 shuffled
    # the smallest value with ECDF >= q: the ceil(20 q)-th order statistic
    assert sample_quantile(x, 0.95) == 19.0
    assert sample_quantile(x, 0.951) == 20.0
    assert sample_quantile(x, 0.05) == 1.0
    assert sample_quantile(x, 0.5) == 10.0
    # the convention of Validation.percentile
    for q in (0.1, 0.37, 0.9, 0.95, 0.99):
        assert sample_quantile(x, q) == np.percentile(x, 100 * q, method="inverted_cdf")
    # per row, and a run that never settles counts as larger than any
    rows = np.vstack([x, np.r_[x[:-1], np.inf]])
    np.testing.assert_array_equal(sample_quantile(rows, 1.0, axis=1), [20.0, np.inf])
    with pytest.raises(ValueError, match=r"q = 1\.5"):
        sample_quantile(x, 1.5)


def test_chance_constraint_holds_exactly_when_the_quantile_is_within_the_bound():
    x = np.arange(1.0, 21.0)
    # "x <= 19 in at least 95 % of the draws": 19 of 20 = 95 %, met; 18.9: 18 of 20, not
    assert chance_met(x, 19.0, 0.95) and not chance_met(x, 18.9, 0.95)
    c = Constraints(max_overshoot=19.0, fleet=True)
    m = {"chance_overshoot": np.array([sample_quantile(x, 0.95)]),
         "chance_settling_time": np.zeros(1)}
    assert c.violations(m)["overshoot"][0] <= 0
    m["chance_overshoot"] = np.array([sample_quantile(x + 0.05, 0.95)])
    assert c.violations(m)["overshoot"][0] > 0
    # against counting, on random samples of every size
    rng = np.random.default_rng(0)
    for _ in range(300):
        k = int(rng.integers(1, 40))
        s = rng.normal(size=k)
        b, p = float(rng.normal()), float(rng.uniform(0.05, 1.0))
        counted = np.sum(s <= b) / k >= p - 1e-12
        assert chance_met(s, b, p) == counted == (sample_quantile(s, p) <= b)


def test_a_violated_chance_constraint_counts_the_draws_beyond_its_bound():
    c = Constraints(max_settling=8.0, fleet=True)
    # two designs whose p95 sits at the run's length: the one with more draws settled within
    # 8 s is less violating; a met constraint is left as the quantile's (negative) margin
    settle = np.array([[20.0] * 10 + [5.0] * 10, [20.0] * 18 + [5.0] * 2, [5.0] * 20])
    m = {"chance_overshoot": np.zeros(3),
         "chance_settling_time": sample_quantile(settle, 0.95, axis=1)}
    v = c.violations(m, {"settling_time": settle})["settling"]
    np.testing.assert_allclose(v, [1.5 + 0.5, 1.5 + 0.9, (5.0 - 8.0) / 8.0])
    np.testing.assert_array_equal(c.violations(m)["settling"], [1.5, 1.5, -0.375])
    # all at once, per draw: settled within 8 s and overshoot within 1 on the same draw
    over = np.tile(np.r_[np.zeros(5), np.full(15, 2.0)], (3, 1))
    both = Constraints(max_settling=8.0, max_overshoot=1.0, fleet=True)
    np.testing.assert_allclose(meeting_all(both, {"settling_time": settle,
                                                  "overshoot": over}), [0.0, 0.0, 0.25])
    np.testing.assert_allclose(meeting_all(c, {"settling_time": settle,
                                               "overshoot": over}), [0.5, 0.1, 1.0])


def test_fleet_statistics_are_those_of_each_draw_flown_alone(case):
    _, c = case
    fl = c.fleet
    out, per = evaluate_draws(c, GAINS[:2])
    # member (1, k) flown alone on plant k with the draw's own seed: the same run
    for k in (0, 4):
        cfg = dataclasses.replace(c.config, seed=fl.noise_seeds[k])
        h = simulate_loop(fl.plants[k], c.reference, GAINS[1], fl.x0[k], cfg,
                          store_outputs=False)
        m = slew_metrics(h, fl.plants[k].modal, c.start, c.target, u_max=c.config.u_max)
        assert per["overshoot"][1, k] == pytest.approx(m.overshoot[0], rel=1e-12)
    np.testing.assert_array_equal(
        out["fleet_overshoot"],
        [np.percentile(r, 80, method="inverted_cdf") for r in per["overshoot"]])
    np.testing.assert_array_equal(
        out["chance_settling_time"],
        [np.percentile(r, 50, method="inverted_cdf") for r in per["settling_time"]])
    # the sampled-loop margin is checked on every draw and the nominal plant
    worst = [min(sampled_loop_stability(p.modal, GAINS[0], c.config.sample_rate,
                                        c.config.sensors.rate).margin for p in fl.plants)]
    nominal = sampled_loop_stability(c.plant.modal, GAINS[0], c.config.sample_rate,
                                     c.config.sensors.rate).margin
    assert out["fleet_stability_margin"][0] == pytest.approx(min(worst[0], nominal), abs=1e-12)


def test_a_candidates_score_does_not_depend_on_its_row_or_the_chunking(case, monkeypatch):
    _, c = case
    a = evaluate(c, GAINS)
    perm = np.array([2, 0, 3, 1])
    b = evaluate(c, GAINS[perm])
    monkeypatch.setattr(fleet_mod, "CHUNK", 5)  # members split across batches differently
    single = evaluate(c, GAINS[3:4])
    for key in a:
        if key.startswith(("fleet_", "chance_")):
            np.testing.assert_array_equal(b[key], a[key][perm], err_msg=key)
            np.testing.assert_array_equal(single[key], a[key][3:4], err_msg=key)
    # the candidates differ, so equal scores are not a constant
    assert len(set(a["fleet_overshoot"])) == 4


def test_validation_draws_are_disjoint_from_the_search_fleet(two_mass):
    prob = with_damping(as_problem(two_mass), None)
    cfg = tuning_case(prob, "I", 1, 12, 5, None, None, None, ideal=False, robust=False,
                      model_problem=prob).config
    fl = make_fleet(prob, 40, 5, cfg, n_flexible=1)
    _, val = draw_problems(prob, 40, 5)
    # no search draw is a validation draw (stiffness and friction factors both vary)
    same = np.all(np.isclose(fl.factors[:, None, :], val[None, :, :], rtol=0, atol=1e-12),
                  axis=2)
    assert not same.any()
    assert 5 not in fl.noise_seeds  # the validation's noise seed
    # and the fleet is the one of its seed: the same draws and seeds again
    again = make_fleet(prob, 40, 5, cfg, n_flexible=1)
    np.testing.assert_array_equal(again.factors, fl.factors)
    assert again.noise_seeds == fl.noise_seeds
    other = make_fleet(prob, 40, 6, cfg, n_flexible=1)
    assert not np.allclose(other.factors, fl.factors)
    # uniform in the box: stiffness within 1 +- 0.3, friction within 1 +- 0.5
    assert np.all(np.abs(fl.factors[:, 0] - 1) <= 0.3)
    assert np.all(np.abs(fl.factors[:, 3] - 1) <= 0.5)
    np.testing.assert_array_equal(fl.factors[:, 1:3], 1.0)


def test_batched_sampled_margins_equal_the_one_at_a_time_eigenvalues(case):
    _, c = case
    modal = c.plant.modal
    g = np.array([[0.4, 1.2, 0.0], [3.0, 0.1, 1.5], [50.0, 20.0, -2.0]])
    mats = sampled_loop_matrices(modal, c.config.sample_rate, c.config.sensors.rate)
    want = [sampled_loop_stability(modal, row, c.config.sample_rate,
                                   c.config.sensors.rate).margin for row in g]
    np.testing.assert_allclose(spectral_margins(mats, g), want, rtol=0, atol=1e-12)


def test_failing_draws_are_described_by_the_factors_behind_them():
    rng = np.random.default_rng(3)
    f = 1 + rng.uniform(-0.2, 0.2, size=(2000, 4))
    failed = (f[:, 0] < 0.93) & (f[:, 3] > 1.1)
    rep = failure_drivers(f, failed)
    names = [d.factor for d in rep.drivers]
    assert set(names) == {"stiffness", "friction"}
    drv = {d.factor: d for d in rep.drivers}
    assert drv["stiffness"].end == "low" and drv["friction"].end == "high"
    assert 0.9 < drv["stiffness"].threshold <= 0.93
    assert 1.1 <= drv["friction"].threshold < 1.13
    assert "stiffness low" in rep.sentence and "friction high" in rep.sentence
    assert rep.rate_inside > 0.8 and rep.rate_outside < 0.05
    assert failure_drivers(f, np.zeros(2000, bool)).sentence == "no draw fails"
    # failures unrelated to the factors have no driver
    noise = failure_drivers(f, rng.uniform(size=2000) < 0.2)
    assert noise.drivers == () and "no factor" in noise.sentence


def test_in_sample_all_on_the_validations_footing():
    """The in-sample "all" beside the fresh draws' leaves out the sampled-stability check,
    which the validation does not make; the search's own "all" keeps it."""
    from slewopt.design.search import ALL_AS_VALIDATED, in_sample_fractions
    from slewopt.design.space import Constraints

    cons = Constraints(max_overshoot=1.0, min_stability_margin=1e-3)
    draws = {"overshoot": np.array([0.5, 0.5, 2.0, 0.5]),
             "settling_time": np.ones(4), "saturation_time": np.zeros(4),
             "stability_margin": np.array([0.01, -0.1, 0.01, 0.01])}
    f = in_sample_fractions(cons, draws)
    assert f["overshoot"] == 0.75 and f["sampled stability"] == 0.75
    assert f["all"] == 0.5 and f[ALL_AS_VALIDATED] == 0.75
