"""``slewopt tune --fleet K``: the report's statistics from the draws, fresh validation draws
with their intervals, determinism for a seed, flag errors naming the flag, ``--law exact`` and
the reference's ``--ref-umax`` (``--umax`` refused with the new spelling)."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from slewopt.cli.main import main
from slewopt.results import load_result
from slewopt.sweep.stats import order_statistic_ranks

ARGS = ["--law", "II", "--fleet", "5", "--quantile", "0.8", "--chance", "0.6", "--draws", "30",
        "--popsize", "2", "--generations", "1", "--modes", "1", "--max-overshoot", "0.25"]


@pytest.fixture(scope="module")
def two_mass(tmp_path_factory):
    text = open("problems/two_mass.toml").read() + (
        "\n[uncertainty]\nstiffness = 0.3\nfriction = 0.5\n\n[experiment]\n"
        "duration = \"12 s\"\ndisturbance_sigma = \"0.02 N\"\n")
    path = tmp_path_factory.mktemp("cli_fleet") / "tm.toml"
    path.write_text(text)
    return path


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_fleet_report_is_computed_from_the_draws_and_is_deterministic(capsys, two_mass,
                                                                      tmp_path):
    stem = tmp_path / "run"
    d = _json(capsys, ["tune", str(two_mass), *ARGS, "--json", "--save", str(stem), "--plot",
                       str(tmp_path / "fleet.png")])
    f = d["fleet"]
    assert (f["draws"], f["quantile"], f["chance"]) == (5, 0.8, 0.6)
    res = load_result(stem)
    a = res.arrays
    assert a["fleet_factors"].shape == (5, 4)
    # the fleet statistics are the sample quantiles of the winner's draws (overshoot in m)
    over = a["fleet_winner_overshoot"]
    assert f["overshoot"] == pytest.approx(np.percentile(over, 80, method="inverted_cdf"))
    assert f["chance_overshoot"] == pytest.approx(np.percentile(over, 60,
                                                                method="inverted_cdf"))
    assert f["fraction_meeting"]["overshoot"] == pytest.approx(np.mean(over <= 0.25))
    # out of sample: the 30 fresh draws' fraction and order-statistic interval
    v = d["validation"]["out_of_sample"]
    vo = a["validation_overshoot"]
    fm = v["fraction_meeting"]["overshoot"]
    assert fm["fraction"] == pytest.approx(np.mean(vo <= 0.25))
    assert fm["low"] <= fm["fraction"] <= fm["high"] + 1e-12  # Wilson: 1 to round-off at k = n
    lo, hi = order_statistic_ranks(30, 0.8)
    s = np.sort(vo)
    assert v["overshoot"]["value"] == pytest.approx(s[23])  # ceil(0.8 * 30) = 24th
    assert v["overshoot"]["low"] == pytest.approx(s[lo - 1])
    assert v["overshoot"]["high"] == pytest.approx(s[hi - 1])
    # validation draws are fresh: none is a search draw
    assert not np.any(np.all(np.isclose(a["fleet_factors"][:, None], a["draw_factors"][None],
                                        rtol=0, atol=1e-12), axis=2))
    # the Pareto front of the fleet quantiles: feasible, sorted and non-dominated
    front = d["pareto_fleet"]
    t = [p["fleet_settling_time_s"] for p in front]
    e = [p["fleet_residual_energy"] for p in front]
    assert t == sorted(t) and all(x > y for x, y in itertools.pairwise(e))
    # the summary sets nominal, fleet and fresh statistics side by side
    text = res.summary()
    assert "p80 of 5 search draws" in text and "p80 of 30 fresh draws" in text
    assert "failing draws" in text
    # determinism for a seed (search, fleet and validation)
    again = _json(capsys, ["tune", str(two_mass), *ARGS, "--json"])
    assert again["gains"] == d["gains"] and again["fleet"] == d["fleet"]
    assert again["validation"] == d["validation"]
    assert (tmp_path / "fleet.png").stat().st_size > 0


@pytest.mark.parametrize(("argv", "message"), [
    (["--fleet", "0"], "--fleet = 0: must be an integer in [1, 1024]"),
    (["--fleet", "4", "--quantile", "1.5"], "--quantile = 1.5: must be in (0, 1)"),
    (["--chance", "0.9"], "--chance: only with --fleet K"),
    (["--umax", "0.5"], "--umax: in tune the reference's u_max is --ref-umax"),
    (["--tune-umax", "--umax-range", "0.4,1"], "the reference's u_max is --ref-umax-range"),
    (["--law", "exact", "--tune-alpha"], "--tune-alpha: only for --law II"),
])
def test_flag_errors_are_one_line_naming_the_flag(capsys, two_mass, argv, message):
    law = [] if "--law" in argv else ["--law", "II"]
    assert main(["tune", str(two_mass), *law, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_exact_law_gains_are_tuned_with_the_given_shape(capsys, two_mass):
    d = _json(capsys, ["tune", str(two_mass), "--law", "exact", "--alpha", "0.1", "--ref-umax",
                       "0.8", "--draws", "4", "--popsize", "2", "--generations", "1",
                       "--modes", "1", "--json"])
    assert d["law"] == "exact" and (d["alpha"], d["u_max"]) == (0.1, 0.8)
    assert d["validation"]["draws"] == 4


def test_an_unsettled_design_reads_inf_in_every_column(capsys):
    """A run that never settles: 'not settled' nominally and inf in the search and fresh
    columns (never the run's length in two of them); stability in its own row."""
    from slewopt.cli.main import main

    two_mass = str(Path(__file__).resolve().parents[2] / "problems" / "two_mass.toml")
    assert main(["tune", two_mass, "--law", "I", "--gains", "0.3,2.1,0", "--fleet", "2",
                 "--max-settling", "15", "--draws", "3"]) == 0
    out = capsys.readouterr().out
    assert "settling not settled in the run" in out
    row = next(line for line in out.splitlines() if "settling [s]" in line)
    assert row.split()[2:5] == ["inf", "inf", "inf"], row
    assert "meets sampled stability [%]" in out and "not checked" in out
    assert "constraints    NOT met: settling" in out
