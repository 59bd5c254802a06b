"""A sweep task gives the numbers of the command of the same name (same library calls, same
defaults), in the problem's units."""

import json
from pathlib import Path

import pytest

from slewopt.cli.main import main
from slewopt.sweep.engine import run_task
from slewopt.sweep.spec import load_sweep

TAMU = str(Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml")


def command(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def task(write_spec, job, body):
    rec = run_task(load_sweep(write_spec(body, f"{job}.toml", job=job)).tasks()[0])
    assert rec["status"] == "ok", rec["reason"]
    return rec["columns"], rec


def test_mintime_task_is_the_mintime_command(write_spec, capsys):
    cols, _ = task(write_spec, "mintime", "[options]\nmodes = 1\nelements = 4\n")
    d = command(capsys, "mintime", TAMU, "--modes", "1", "--elements", "4")
    assert d["certified"] and cols["certified"]
    assert cols["tf_s"] == d["tf"] and cols["tf_rigid_s"] == d["tf_rigid"]
    assert cols["n_switches"] == len(d["switch_times"]) == 3
    assert cols["tf_torque_shaped_s"] == d["tf_torque_shaped"]


def test_simulate_task_is_the_simulate_command(write_spec, capsys):
    cols, _ = task(write_spec, "simulate", '[options]\nlaw = "II"\nmodes = 2\nelements = 4\n'
                   "duration = 6.0\nseed = 3\n")
    d = command(capsys, "simulate", TAMU, "--law", "II", "--modes", "2", "--elements", "4",
                "--duration", "6", "--seed", "3")
    assert cols["overshoot_deg"] == d["overshoot_deg"]
    assert cols["settling_time_s"] == d["settling_time_s"]
    assert cols["residual_energy_ozf_in"] == d["residual_energy"]
    assert cols["spectral_radius"] == d["sampled_loop"]["spectral_radius"]


def test_modes_task_is_the_modes_command(write_spec, capsys):
    cols, _ = task(write_spec, "modes", "[options]\nmodes = 3\nelements = 6\n")
    d = command(capsys, "modes", TAMU, "--modes", "3", "--elements", "6")
    assert [cols[f"f{k}_hz"] for k in (1, 2, 3)] == d["frequencies_hz"]
    assert [cols[f"f{k}_exact_hz"] for k in (1, 2, 3)] == pytest.approx(
        d["exact_frequencies_hz"], rel=1e-15)
    assert cols["total_inertia_ozf_in_s_2"] == pytest.approx(d["inertia"]["total"], rel=1e-12)
