"""``slewopt tune`` with law II's torque shape searched, the mu bound, robustness, CSV export."""

import csv
import json

import numpy as np
import pytest

from slewopt.cli.main import main


@pytest.fixture()
def two_mass(tmp_path):
    text = open("problems/two_mass.toml").read() + (
        "\n[uncertainty]\nstiffness = 0.2\n\n[experiment]\nduration = \"25 s\"\n")
    path = tmp_path / "tm.toml"
    path.write_text(text)
    return path


def test_shape_search_with_mu_bound_and_robust_corners(capsys, tmp_path, two_mass):
    stem = tmp_path / "run"
    code = main(["tune", str(two_mass), "--law", "II", "--tune-alpha", "--tune-umax",
                 "--umax-range", "0.4,1", "--max-mu", "500", "--robust", "--max-overshoot", "60",
                 "--draws", "6", "--popsize", "3", "--generations", "2", "--modes", "1",
                 "--json", "--save", str(stem)])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert 0 <= d["alpha"] <= 0.24 and 0.4 <= d["u_max"] <= 1.0
    assert d["metrics"]["maneuver_time_s"] > 0 and "mu_max_deg_s" in d["metrics"]
    assert d["metrics"]["robust_settling_time_s"] >= d["metrics"]["settling_time_s"]
    assert len(d["pareto_robust"]) >= 1
    with open(f"{stem}.csv", encoding="utf-8") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    header, body = rows[0], np.array(rows[1:], float)
    assert body.shape[0] == d["evaluations"] - 1
    for name in ("g1", "g2", "g3", "alpha", "u_ref", "mu_max", "robust_settling_time"):
        assert name in header
    col = {n: body[:, i] for i, n in enumerate(header)}
    assert np.all((col["alpha"] >= 0) & (col["alpha"] <= 0.24))
    assert np.all((col["u_ref"] >= 0.4) & (col["u_ref"] <= 1.0))
    with np.load(f"{stem}.npz") as z:
        np.testing.assert_allclose(z["winner_shape"], [d["alpha"], d["u_max"]])


@pytest.mark.parametrize(("argv", "message"), [
    (["--law", "I", "--tune-alpha"], "--tune-alpha: only for --law II"),
    (["--law", "II", "--tune-umax", "--umax-range", "0.5,2"], "HI <= torque_limit = 1"),
    (["--law", "II", "--worst-case"], "--worst-case: only with --robust"),
    (["--law", "II", "--umax-range", "0.5,1"], "--umax-range: only with --tune-umax"),
    (["--law", "II", "--alpha", "0.3"], "--alpha = 0.3: must be in [0, 0.25)"),
])
def test_shape_options_are_refused_where_they_mean_nothing(capsys, two_mass, argv, message):
    assert main(["tune", str(two_mass), *argv]) == 2
    assert message in capsys.readouterr().err
