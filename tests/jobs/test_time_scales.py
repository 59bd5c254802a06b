"""Time scales far apart (near-zero or huge stiffness): the minimum-time jobs say so at once, with
the cause and what to try; a failed collocation is never called infeasibility; an uncertified
minimum time is printed with the digits its error estimate supports."""

import json
import math
from pathlib import Path

import pytest

import slewopt
from slewopt.cli.main import main
from slewopt.ocp.problem import OCPSolveError

ROOT = Path(__file__).resolve().parents[2]
TWO_MASS = ROOT / "problems" / "two_mass.toml"
TF_RIGID = 2 * math.sqrt(2.0)  # two unit masses, 1 m under 1 N: 2 sqrt(m d / F)


def _spring(tmp_path, k: str) -> Path:
    """The two-mass benchmark with spring stiffness ``k`` N/m."""
    text = TWO_MASS.read_text().replace("[[1.0, -1.0], [-1.0, 1.0]]",
                                        f"[[{k}, -{k}], [-{k}, {k}]]")
    assert f"[[{k}," in text
    path = tmp_path / f"k{k}.toml"
    path.write_text(text)
    return path


def test_near_zero_stiffness_is_controllable_not_infeasible(tmp_path):
    with pytest.raises(ValueError) as err:  # before any solve (the solvers took 29 s)
        slewopt.min_time(_spring(tmp_path, "1e-12"))
    msg = str(err.value)
    assert "infeasible" not in msg and "controllable" in msg and msg.startswith("--modes 1:")
    # the slow mode: omega = sqrt(2 k / m); omega t_rigid = 4e-6, i.e. 2.5e5 apart
    assert "2.5e+05 apart" in msg and "--modes 0" in msg
    est = 6 ** 0.25 * math.sqrt(TF_RIGID / math.sqrt(2e-12))
    assert f"{est:.3g} s" in msg


def test_small_frequency_estimate_is_below_a_certified_minimum_time(tmp_path):
    """The message's 6^(1/4) sqrt(t_rigid / omega) against the solver where it still works."""
    res = slewopt.min_time(_spring(tmp_path, "1e-2"))
    assert res.certified
    assert 6 ** 0.25 * math.sqrt(TF_RIGID / math.sqrt(2e-2)) < res.tf


def test_huge_stiffness_is_refused_promptly_naming_what_to_try(tmp_path, capsys):
    # refused before any solve (it ground 76 s, then NOT certified); no timing asserted here
    assert main(["mintime", str(_spring(tmp_path, "1e12")), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    # omega = sqrt(2e12) rad/s, 225 kHz; omega t_rigid = 4e6
    assert "--modes 1: the time scales are 4e+06 apart" in err
    assert "2.251e+05 Hz" in err and "--modes 0" in err
    assert "--model" not in err  # a lumped model has no other model to offer
    assert main(["frontier", str(_spring(tmp_path, "1e12")), "--json"]) == 2
    err = capsys.readouterr().err
    assert "time scales are 4e+06 apart" in err and "--model" not in err  # frontier has none


def test_failed_collocation_is_a_solver_failure_not_infeasibility(tmp_path):
    with pytest.raises(OCPSolveError) as err:
        slewopt.min_time(_spring(tmp_path, "1e-6"), method="collocation", mesh=4)
    msg = str(err.value)
    assert "appears infeasible" not in msg and "solver failure" in msg


def test_uncertified_tf_shows_only_the_digits_its_bracket_supports(tmp_path, monkeypatch):
    """The 1e8 N/m spring certifies since the controllability test is scale-free (it used to be
    refused as uncontrollable); a certificate that demands an exact terminal state makes the
    same extremal uncertified, and its tf must then be printed with the digits its bracket
    [rigid time, tf] supports."""
    import slewopt.ocp.solve as solve_mod
    from slewopt.ocp.certificate import certify

    assert slewopt.min_time(_spring(tmp_path, "1e8")).certified
    monkeypatch.setattr(solve_mod, "certify",
                        lambda *a, **k: certify(*a, **{**k, "terminal_tol": 0.0}))
    res = slewopt.min_time(_spring(tmp_path, "1e8"), method="costate")
    assert not res.certified
    d = json.loads(json.dumps(res.to_dict(), default=float))
    err = d["tf_error_estimate"]
    # a slew reaching the target bounds the minimum from above, the rigid time from below
    assert err == pytest.approx(d["tf"] - TF_RIGID, rel=1e-6) and 0 < err < 1e-8
    line = next(s for s in res.summary().splitlines() if s.lstrip().startswith("tf "))
    shown = line.split()[1]
    assert "NOT certified" in line and shown == f"{d['tf']:.10f}"  # error 1.3e-9: 10 decimals
    assert f"{TF_RIGID:.9f}" in line


def test_tf_digits():
    from slewopt.jobs.mintime import tf_digits

    assert tf_digits(2.833654611, 5.2e-3) == "2.8337"
    assert tf_digits(3.894022, 1.1e-2) == "3.894"
    assert tf_digits(3.894022, None) == "3.89402"
    assert tf_digits(3.894022249916, 0.0) == "3.894022249916"


@pytest.mark.parametrize("rate", [1e20, 1e-300])
def test_rate_limit_far_from_the_torque_scale_is_refused(rate):
    """u_max / t_rigid = 1 N / 2 sqrt(2) s = 0.354 N/s: allowed 1e-3 to 1e3 times that (1e20
    overflowed the arc propagation, 1e-300 reached linprog as inf)."""
    with pytest.raises(ValueError) as err:
        slewopt.min_time(TWO_MASS, rate_limit=rate)
    msg = str(err.value)
    assert msg.startswith(f"--rate-limit = {rate:g} N/s: must be in [0.000354, 354] N/s")


def test_check_refuses_the_files_rate_limit_that_mintime_refuses(tmp_path, capsys):
    text = TWO_MASS.read_text().replace('alpha = 0.2', 'alpha = 0.2\nforce_rate_limit = "1e9 N/s"')
    path = tmp_path / "rl.toml"
    path.write_text(text)
    for cmd in ("check", "mintime"):
        assert main([cmd, str(path)]) == 2
        err = capsys.readouterr().err
        assert "maneuver.force_rate_limit = 1e+09 N/s: must be in [0.000354, 354] N/s" in err
