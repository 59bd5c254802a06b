"""Monte Carlo validation and the tune command."""

import dataclasses
import json

import numpy as np
import pytest

from slewopt.cli.main import main
from slewopt.design.search import Constraints
from slewopt.design.validate import draw_problems, validate_design
from slewopt.problem import load_problem
from slewopt.problem.spec import Uncertainty


@pytest.fixture(scope="module")
def two_mass():
    p = load_problem("problems/two_mass.toml")
    return dataclasses.replace(p, uncertainty=Uncertainty(stiffness=0.3))


def test_draws_respect_their_ranges_and_seed(two_mass):
    probs, f = draw_problems(two_mass, 50, seed=4)
    assert np.all(np.abs(f[:, 0] - 1) <= 0.3) and np.all(f[:, 1:] == 1.0)
    k = np.array([q.structure.stiffness[0, 0] for q in probs])
    np.testing.assert_allclose(k, f[:, 0] * two_mass.structure.stiffness[0, 0])
    _, f2 = draw_problems(two_mass, 50, seed=4)
    np.testing.assert_array_equal(f, f2)


def test_validation_statistics_and_verdict(two_mass):
    gains = np.array([0.4, 1.2, 0.0])
    cons = Constraints(max_overshoot=0.05)
    v = validate_design(two_mass, "I", gains, draws=20, seed=1, n_flexible=1,
                        constraints=cons, duration=12.0)
    met = v.metrics["overshoot"] <= 0.05
    assert v.fraction_meeting["overshoot"] == pytest.approx(met.mean())
    assert (v.verdict == "pass") == bool(met.all())
    s = v.summary()
    assert s["overshoot"]["median"] <= s["overshoot"]["p95"] <= s["overshoot"]["worst"]
    again = validate_design(two_mass, "I", gains, draws=20, seed=1, n_flexible=1,
                            constraints=cons, duration=12.0)
    np.testing.assert_array_equal(v.metrics["overshoot"], again.metrics["overshoot"])


def test_tune_command_json(capsys, tmp_path):
    text = open("problems/two_mass.toml").read() + "\n[uncertainty]\nstiffness = 0.2\n"
    path = tmp_path / "tm.toml"
    path.write_text(text)
    code = main(["tune", str(path), "--law", "I", "--max-overshoot", "5", "--draws", "8",
                 "--popsize", "4", "--generations", "3", "--modes", "1", "--json",
                 "--save", str(tmp_path / "run"), "--plot", str(tmp_path / "run.png")])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    with np.load(tmp_path / "run.npz") as z:
        assert z["evaluated_gains"].shape[0] == d["evaluations"] - 1
        np.testing.assert_allclose(z["winner"][:2], d["gains"][:2])
        assert z["validation_overshoot"].shape == (8,)
    assert (tmp_path / "run.png").stat().st_size > 10_000
    for key in ("gains", "objective", "constraints_met", "validation", "evaluations", "seconds",
                "pareto"):
        assert key in d
    for key in ("draws", "p95_overshoot", "p95_settling_time_s", "fraction_meeting"):  # metres
        assert key in d["validation"]
    g1, g2, g3 = d["gains"]
    assert g1 >= 0 and g2 >= 0 and g3 > -4


def test_tune_command_validates_given_gains(capsys, tmp_path):
    text = open("problems/two_mass.toml").read() + "\n[uncertainty]\nstiffness = 0.2\n"
    path = tmp_path / "tm.toml"
    path.write_text(text)
    code = main(["tune", str(path), "--law", "I", "--gains", "0.4,1.2,0", "--draws", "6",
                 "--modes", "1", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["gains"] == pytest.approx([0.4, 1.2, 0.0]) and d["evaluations"] == 1


def test_a_tuned_design_meets_its_constraints_in_validation(two_mass):
    """Search with a constraint, then fly the winner over the plant draws: with a margin
    against the draws' spread, every draw meets the bound (and the report says so)."""
    from slewopt.design.search import GainBox, TuningCase, tune_gains
    from slewopt.loop.experiment import loop_config, make_reference
    from slewopt.loop.plant import FrictionPlant
    from slewopt.model import build_model, truncate

    p = dataclasses.replace(two_mass, uncertainty=Uncertainty(stiffness=0.05))
    modal = truncate(build_model(p), 1)
    cfg = loop_config(p, duration=15.0)
    case = TuningCase(FrictionPlant(modal), cfg, make_reference(p, modal, "I", cfg),
                      modal.rest_state(0.0), 0.0, p.maneuver.final)
    bound = 0.05
    res = tune_gains(case, GainBox(g1=(0.05, 2.0), g2=(0.05, 4.0)), objective="settling_time",
                     constraints=Constraints(max_overshoot=0.5 * bound), seed=0, popsize=4,
                     maxiter=4)
    assert res.constraints_met and res.metrics["overshoot"] <= 0.5 * bound
    v = validate_design(p, "I", res.gains, draws=30, seed=2, n_flexible=1, duration=15.0,
                        constraints=Constraints(max_overshoot=bound))
    assert v.fraction_meeting["overshoot"] == 1.0 and v.verdict == "pass"
    assert np.max(v.metrics["overshoot"]) <= bound
