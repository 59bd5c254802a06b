"""Closed-loop runs of problems: law II reduces to open loop, the command, the metrics."""

import dataclasses
import json

import numpy as np
import pytest

from slewopt.cli.main import main
from slewopt.loop.experiment import IDEAL_RATE, run_problem
from slewopt.loop.laws import Gains
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.spec import Maneuver
from slewopt.references import BangBangProfile
from slewopt.references.response import open_loop_response


@pytest.fixture(scope="module")
def tamu():
    return load_problem("problems/tamu1991.toml")


def test_law_ii_with_zero_gains_and_alpha_zero_is_open_loop_bang_bang(tamu):
    """Pick u_max so that tf = 4 s: the switch falls on the 2 kHz grid and the held reference
    torque is exactly the bang-bang; with zero gains the loop is then the open-loop response."""
    I, angle, tf = tamu.design_inertia, tamu.maneuver.angle, 4.0
    u_max = 4 * I * angle / tf**2
    p = dataclasses.replace(tamu, maneuver=Maneuver(angle=angle, torque_limit=u_max, alpha=0.0))
    modal = truncate(build_model(p, 10), 4)
    run = run_problem(p, modal, "II", Gains(0.0, 0.0, 0.0), ideal=True, duration=5.0)
    prof = BangBangProfile(angle, u_max, I)
    assert prof.tf == pytest.approx(tf, rel=1e-14)
    t = run.history.t
    ol = open_loop_response(modal, prof, times=t)
    np.testing.assert_allclose(run.history.theta[0], ol.output("theta"), rtol=1e-9, atol=1e-12)
    assert run.config.sample_rate == IDEAL_RATE


def test_metrics_of_an_ideal_law_i_slew(tamu):
    modal = truncate(build_model(tamu, 10), 0)
    g = Gains(8.0, 25.0, 0.0)  # overdamped rigid loop (poles -0.42, -1.21 /s): no overshoot
    run = run_problem(tamu, modal, "I", g, ideal=True, duration=14.0, u_max=100.0)
    m = run.metrics.member()
    assert m["overshoot"] == pytest.approx(0.0, abs=1e-12)
    assert 0 < m["settling_time"] < 14.0
    # rigid closed loop J s^2 + g2 s + g1: slowest pole -g1/g2 approx; error after settling
    theta = run.history.theta[0]
    inside = np.abs(theta - tamu.maneuver.final) <= run.metrics.band
    k = np.searchsorted(run.history.t, m["settling_time"])
    assert np.all(inside[k:]) and not inside[k - 1]
    assert m["saturation_time"] == 0.0 and m["peak_torque"] < 100.0


def test_simulate_command_json(capsys):
    code = main(["simulate", "problems/tamu1991.toml", "--law", "II", "--ideal", "--modes", "2",
                 "--elements", "8", "--duration", "8", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("overshoot_deg", "settling_time_s", "residual_angle_deg", "peak_torque",
                "residual_energy"):
        assert key in d
    assert d["peak_torque"] <= 400.0 + 1e-9
    assert d["continuous_loop"]["stable"] is True and d["continuous_loop"]["max_real_part"] < 0
    assert main(["simulate", "problems/tamu1991.toml", "--law", "I", "--gains", "1,1,-5"]) == 2
    assert "stable region" in capsys.readouterr().err


def test_exact_law_reference_ends_at_the_target(tamu):
    from slewopt.loop.experiment import loop_config, make_reference

    modal = truncate(build_model(tamu, 8), 3)
    cfg = loop_config(tamu, duration=10.0)
    ref = make_reference(tamu, modal, "exact", cfg)
    _, theta, rate, _ = ref.at(np.array([9.0, 10.0]))
    # the flexible response has converged to rest at the target (up to residual vibration)
    np.testing.assert_allclose(theta, tamu.maneuver.final, atol=1e-3 * tamu.maneuver.angle)
    assert np.all(np.abs(rate) < 1e-2 * tamu.maneuver.angle)


def test_simulate_command_on_the_nonlinear_plant(capsys):
    argv = ["simulate", "problems/tamu1991.toml", "--law", "II", "--modes", "3", "--elements",
            "4", "--duration", "6", "--json"]
    assert main(argv) == 0
    lin = json.loads(capsys.readouterr().out)
    assert main([*argv, "--plant", "nonlinear"]) == 0
    non = json.loads(capsys.readouterr().out)
    assert lin["plant"] == "linear" and non["plant"] == "nonlinear" and non["n_flexible"] == 3
    # the higher-order terms of a 40 deg slew are small: same overshoot to a few percent, not
    # identical
    assert non["overshoot_deg"] == pytest.approx(lin["overshoot_deg"], rel=5e-2)
    assert non["overshoot_deg"] != lin["overshoot_deg"]
