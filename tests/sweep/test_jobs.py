"""A sweep task gives the numbers of the command of the same name (same library calls, same
defaults), in the problem's units."""

import json
from pathlib import Path

import pytest

from slewopt.cli.main import main
from slewopt.sweep.engine import run_task
from slewopt.sweep.spec import load_sweep

TAMU = str(Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml")
TWO_MASS = Path(__file__).resolve().parents[2] / "problems" / "two_mass.toml"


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


def test_translation_columns_are_in_the_problems_units_and_equal_the_command(tmp_path, capsys):
    """A translation problem's validate and simulate columns: metres, newtons and joules (the
    problem's readout), never degrees; a draw is `simulate --seed NOISE_SEED` of its plant
    (two_mass has no [uncertainty], so every draw's plant is the nominal one)."""
    body = ('[options]\nlaw = "II"\ngains = [3, 4, 0]\nduration = 6.0\n'
            "[draws]\ncount = 2\nseed = 1\nchunk = 2\n")
    spec = tmp_path / "v.toml"
    spec.write_text(f'problem = "{TWO_MASS}"\njob = "validate"\n{body}', encoding="utf-8")
    rec = run_task(load_sweep(spec).tasks()[0])
    assert rec["status"] == "ok", rec["reason"]
    cols = rec["columns"]
    assert not [c for c in cols if "deg" in c or "torque" in c or "root_moment" in c]
    for c in ("overshoot_m", "abs_residual_position_m", "peak_force_N", "residual_energy_J"):
        assert c in cols
    d = command(capsys, "simulate", str(TWO_MASS), "--law", "II", "--gains", "3,4,0",
                "--duration", "6", "--seed", str(int(cols["noise_seed"][1])))
    assert cols["overshoot_m"][1] == pytest.approx(d["overshoot"], rel=1e-9)
    assert cols["abs_residual_position_m"][1] == pytest.approx(abs(d["residual_position"]),
                                                               rel=1e-9)
    assert cols["peak_force_N"][1] == pytest.approx(d["peak_torque"], rel=1e-12)
    assert cols["residual_energy_J"][1] == pytest.approx(d["residual_energy"], rel=1e-6)
    # and the simulate job names the same units
    spec = tmp_path / "s.toml"
    spec.write_text(f'problem = "{TWO_MASS}"\njob = "simulate"\n[options]\nlaw = "II"\n'
                    'gains = [3, 4, 0]\nduration = 6.0\nseed = 5\n', encoding="utf-8")
    rec = run_task(load_sweep(spec).tasks()[0])
    d = command(capsys, "simulate", str(TWO_MASS), "--law", "II", "--gains", "3,4,0",
                "--duration", "6", "--seed", "5")
    assert rec["columns"]["overshoot_m"] == d["overshoot"]
    assert rec["columns"]["residual_position_m"] == d["residual_position"]


def test_front_door_checks_reach_a_task(write_spec):
    """A flag the command refuses is refused in the task, with the command's message: more
    modes than the model has, gains outside the stable region."""
    _, rec = task_failed(write_spec, "mintime", "[options]\nmodes = 9\nelements = 2\n")
    assert "--modes = 9" in rec["reason"] and "--elements 2 has" in rec["reason"]
    _, rec = task_failed(write_spec, "validate", '[options]\nlaw = "II"\ngains = [-1, 800, 0]'
                         "\n[draws]\ncount = 1\nseed = 0\n")
    assert "gains = -1,800,0" in rec["reason"] and "Lyapunov-stable" in rec["reason"]


def task_failed(write_spec, job, body):
    rec = run_task(load_sweep(write_spec(body, f"{job}.toml", job=job)).tasks()[0])
    assert rec["status"] == "failed"
    return rec["columns"], rec


def test_frontier_task_is_the_frontier_command(write_spec, capsys):
    cols, rec = task(write_spec, "frontier", "[options]\nmodes = 1\nelements = 4\n"
                     "rates = [2000, 5000]\n")
    d = command(capsys, "frontier", TAMU, "--modes", "1", "--elements", "4", "--rates",
                "2000,5000")
    assert rec["rows"] == 2 and cols["rate_ozf_in_s"] == [2000.0, 5000.0]
    assert cols["tf_s"] == [p["tf"] for p in d["points"]]
    assert cols["certified"] == [True, True] and rec["status"] == "ok"
    assert cols["n_holds"] == [p["n_holds"] for p in d["points"]]
    # a lower rate limit costs time: the frontier falls with the rate, above bang-bang
    assert cols["tf_s"][0] > cols["tf_s"][1] > d["tf_bang_bang"]
    assert cols["tf_excess_pct"][1] == pytest.approx(
        100 * (d["points"][1]["tf"] / d["tf_bang_bang"] - 1), rel=1e-12)


def test_validate_names_the_references_torque_ref_umax(write_spec):
    """One meaning per name: ``umax`` is the actuator's limit (simulate); validate's law II
    reference torque is ``ref_umax``, as ``tune --ref-umax``; the old spelling is refused with
    the new one, and a reference above the actuator is refused naming ``ref_umax``."""
    from slewopt.sweep.errors import SweepSpecError
    from slewopt.sweep.jobs import check_options

    base = {"law": "II", "gains": [3000, 800, 0]}
    with pytest.raises(SweepSpecError, match=r"options\.umax.*options\.ref_umax"):
        check_options("validate", {**base, "umax": 300.0})
    assert check_options("validate", {**base, "ref_umax": 300.0})["ref_umax"] == 300.0
    assert check_options("simulate", {**base, "umax": 300.0})["umax"] == 300.0
    _, rec = task_failed(write_spec, "validate", '[options]\nlaw = "II"\ngains = [3000, 800, 0]'
                         "\nref_umax = 500\n[draws]\ncount = 1\nseed = 0\n")
    assert "ref_umax = 500" in rec["reason"] and "torque_limit = 400" in rec["reason"]


def test_a_validation_with_nothing_to_check_is_no_pass(tmp_path):
    """No constraints (two_mass has no [tuning]): no ``meets_`` column at all, so the report
    has no fraction to show as a pass."""
    spec = tmp_path / "v.toml"
    spec.write_text(f'problem = "{TWO_MASS}"\njob = "validate"\n[options]\nlaw = "II"\n'
                    'gains = [0.3, 2.1, 0]\nmodes = 1\nduration = 2.0\n[draws]\ncount = 2\n'
                    'seed = 0\n', encoding="utf-8")
    rec = run_task(load_sweep(spec).tasks()[0])
    assert rec["status"] == "ok", rec["reason"]
    assert "overshoot_m" in rec["columns"]
    assert not [c for c in rec["columns"] if c.startswith("meets_")]
