"""Open loop, impulsive disturbances and the friction switch of the realistic loop (Fig 8)."""

import dataclasses
import json

import numpy as np
import pytest

from slewopt.cli.main import main
from slewopt.loop.experiment import check_impulses, run_problem
from slewopt.loop.laws import Gains
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.units import to_display

TAMU = "problems/tamu1991.toml"


@pytest.fixture(scope="module")
def quiet():
    """The default problem without noise (exact sensors, no white disturbance)."""
    p = load_problem(TAMU)
    e = dataclasses.replace(p.experiment, disturbance_sigma=0.0, encoder_resolution=0.0,
                            gauge_noise_shear=0.0, gauge_noise_moment=0.0)
    return dataclasses.replace(p, experiment=e)


def test_an_impulse_on_the_rigid_open_loop_plant_adds_j_over_i(quiet):
    """Rigid plant, open loop, no friction: the impulse J at t_i (a substep boundary) changes
    the rate by J / I and the final angle by J (T - t_i) / I, the held reference torque being
    the same in both runs."""
    modal = truncate(build_model(quiet, 8), 0)
    I = modal.model.rigid_inertia
    J, t_i, T = 0.05, 1.0, 6.0
    args = dict(duration=T, friction=False, open_loop=True)
    base = run_problem(quiet, modal, "II", Gains(3.0, 1.0, 0.0), **args).history
    kick = run_problem(quiet, modal, "II", Gains(3.0, 1.0, 0.0), impulses=[(t_i, J)],
                       **args).history
    np.testing.assert_allclose(kick.rate[0, -1] - base.rate[0, -1], J / I, rtol=1e-10)
    np.testing.assert_allclose(kick.theta[0, -1] - base.theta[0, -1], J * (T - t_i) / I,
                               rtol=1e-9)
    before = base.t < t_i - 1e-9
    np.testing.assert_array_equal(kick.theta[0, before], base.theta[0, before])
    # open loop: the torque is the reference's, whatever the gains passed
    np.testing.assert_array_equal(kick.torque, base.torque)
    held = np.asarray(base.torque[0, 1::10])
    assert np.max(np.abs(held)) == pytest.approx(quiet.maneuver.torque_limit, rel=1e-3)


def test_friction_switch_and_bad_impulses(quiet):
    modal = truncate(build_model(quiet, 8), 2)
    on = run_problem(quiet, modal, "I", Gains(*(np.array([600.0, 800.0]) /
                                                  to_display(1.0, "ozf*in")), 0.0),
                     duration=16.0)
    off = run_problem(quiet, modal, "I", on.gains[0], duration=16.0, friction=False)
    assert on.history.events > 0 and on.history.stuck.any()
    assert off.history.events == 0 and not off.history.stuck.any()
    with pytest.raises(ValueError, match="impulse"):
        check_impulses([(-1.0, 1.0)])
    with pytest.raises(ValueError, match="impulse"):
        check_impulses([(1.0,)])
    with pytest.raises(ValueError, match="law I has no reference"):
        run_problem(quiet, modal, "I", on.gains[0], open_loop=True)
    with pytest.raises(ValueError, match="realistic loop"):
        run_problem(quiet, modal, "II", on.gains[0], ideal=True, impulses=[(1.0, 1.0)])


def test_simulate_open_loop_cli(capsys):
    """The open-loop run reports no sampled-loop stability (there is no loop); impulses are in
    the problem's units (ozf*in*s)."""
    code = main(["simulate", TAMU, "--law", "II", "--open-loop", "--no-friction", "--modes", "2",
                 "--elements", "8", "--duration", "6", "--impulse", "1,10"])
    out = capsys.readouterr().out
    assert code == 0 and "open (no feedback)" in out and "UNSTABLE" not in out
    assert "no friction" in out and "1 impulses" in out
    code = main(["simulate", TAMU, "--law", "II", "--open-loop", "--modes", "2", "--elements", "8",
                 "--duration", "6", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["open_loop"] == {"open_loop": True} and d["gains"] == [0, 0, 0]
    assert main(["simulate", TAMU, "--law", "II", "--impulse", "1"]) == 2


def test_run_figure_in_the_problems_units(quiet):
    """Closed-loop figures read in the problem's units (ozf*in, in), SI by default."""
    modal = truncate(build_model(quiet, 8), 2)
    run = run_problem(quiet, modal, "II", Gains(21.0, 5.6, 0.0), duration=2.0)
    k = to_display(1.0, "ozf*in")
    fig = run.plot(units=quiet.units)
    ax_t, ax_m = fig.axes[2], fig.axes[3]
    assert "ozf*in" in ax_t.get_ylabel() and "ozf*in" in ax_m.get_ylabel()
    assert "[in]" in fig.axes[4].get_ylabel()
    np.testing.assert_allclose(ax_t.lines[0].get_ydata(), k * run.history.torque[0])
    assert "N m" in run.plot().axes[2].get_ylabel()
