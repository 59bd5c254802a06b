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
                 "--ref-umax-range", "0.4,1", "--max-mu", "500", "--robust", "--max-overshoot",
                 "60",
                 "--draws", "6", "--popsize", "3", "--generations", "2", "--modes", "1",
                 "--json", "--save", str(stem)])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert 0 <= d["alpha"] <= 0.24 and 0.4 <= d["u_max"] <= 1.0
    assert d["metrics"]["maneuver_time_s"] > 0 and "mu_max" in d["metrics"]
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
    (["--law", "II", "--tune-umax", "--ref-umax-range", "0.5,2"], "HI <= torque_limit = 1"),
    (["--law", "II", "--worst-case"], "--worst-case: only with --robust"),
    (["--law", "II", "--ref-umax-range", "0.5,1"], "--ref-umax-range: only with --tune-umax"),
    (["--law", "II", "--alpha", "0.3"], "--alpha = 0.3: must be in [0, 0.25)"),
])
def test_shape_options_are_refused_where_they_mean_nothing(capsys, two_mass, argv, message):
    assert main(["tune", str(two_mass), *argv]) == 2
    assert message in capsys.readouterr().err


def _run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_problem_file_constraints_apply_unless_overridden(capsys, tmp_path):
    text = open("problems/two_mass.toml").read() + (
        "\n[uncertainty]\nstiffness = 0.2\n\n[experiment]\nduration = \"25 s\"\n"
        "damping_ratio = 0.02\n\n[tuning]\nobjective = \"itae\"\nmax_overshoot = \"1 mm\"\n")
    path = tmp_path / "tm.toml"
    path.write_text(text)
    base = ["tune", str(path), "--law", "I", "--gains", "0.4,1.2,0", "--draws", "4", "--modes",
            "1", "--json"]
    d = _run_json(capsys, base)
    assert d["objective"]["name"] == "itae"
    over = d["metrics"]["overshoot"]  # in the problem's length unit (m) for translation
    assert over > 1e-3 and "overshoot" in d["binding"]  # the file's 1 mm binds
    assert _run_json(capsys, [*base, "--no-constraints"])["binding"] == []
    # the flag is in the problem's unit (m here): a bound above the overshoot is met
    assert _run_json(capsys, [*base, "--max-overshoot", str(2 * over)])["binding"] == []
    # the realistic plant takes experiment.damping_ratio; --damping overrides search and
    # validation alike
    assert d["plant_damping_ratio"] == 0.02 and d["validation_damping_ratio"] == 0.02
    e = _run_json(capsys, [*base, "--damping", "0.1"])
    assert e["plant_damping_ratio"] == 0.1 and e["validation_damping_ratio"] == 0.1
    assert e["metrics"]["overshoot"] != over


def test_a_binding_mu_bound_is_met_by_the_search(capsys, two_mass):
    free = _run_json(capsys, ["tune", str(two_mass), "--law", "II", "--objective",
                              "maneuver_time", "--tune-umax", "--ref-umax-range", "0.3,1",
                              "--draws", "2", "--popsize", "4", "--generations", "4",
                              "--modes", "1", "--json"])
    bound = 0.5 * free["metrics"]["mu_max"]
    tight = _run_json(capsys, ["tune", str(two_mass), "--law", "II", "--objective",
                               "maneuver_time", "--tune-umax", "--ref-umax-range", "0.3,1",
                               "--max-mu", str(bound), "--draws", "2", "--popsize", "4",
                               "--generations", "4", "--modes", "1", "--json"])
    assert tight["constraints_met"] and tight["metrics"]["mu_max"] <= bound
    assert tight["metrics"]["maneuver_time_s"] > free["metrics"]["maneuver_time_s"]
    assert tight["u_max"] < free["u_max"]


@pytest.mark.parametrize(("argv", "message"), [
    (["--gains", "1,1,0", "--tune-alpha"], "--tune-alpha: search options, not for --gains"),
    (["--g1-max", "0"], "--g1-max = 0: must be a finite number > 0"),
    (["--min-margin", "1.5"], "--min-margin = 1.5: must be in [0, 1)"),
])
def test_search_flags_are_checked(capsys, two_mass, argv, message):
    assert main(["tune", str(two_mass), "--law", "II", *argv]) == 2
    assert message in capsys.readouterr().err
