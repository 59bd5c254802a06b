"""A translation (lumped) problem reports lengths, forces and energies in its own units.

The two-mass benchmark is flown twice: as shipped (m, N) and rewritten in cm and mN. The
overshoot in the file's length unit must equal the independently computed peak of the output
history minus the target, and the cm / mN file must report the same physics scaled by the unit
ratios (100 for lengths, 1000 for forces, 1e5 for energies in mN*cm), never angles x 57.3.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import slewopt
from slewopt.cli.main import main

TWO_MASS = Path(__file__).resolve().parents[2] / "problems" / "two_mass.toml"


@pytest.fixture(scope="module")
def two_mass_cm(tmp_path_factory):
    """The two-mass benchmark written in cm and mN (same SI problem)."""
    text = TWO_MASS.read_text().replace('displacement = "1 m"', 'displacement = "100 cm"')
    text = text.replace('force_limit = "1 N"', 'force_limit = "1000 mN"')
    path = tmp_path_factory.mktemp("units") / "two_mass_cm.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def sims(two_mass_cm):
    si = slewopt.simulate(TWO_MASS, law="II", modes=1, gains="5,5,0")
    cm = slewopt.simulate(two_mass_cm, law="II", modes=1, gains="5000,5000,0")
    return si, cm


def test_simulate_overshoot_is_metres_not_degrees(sims):
    si, _ = sims
    d = si.to_dict()
    assert "overshoot_deg" not in d and "residual_angle_deg" not in d
    y = si.arrays["theta"]
    assert d["overshoot"] == pytest.approx(np.max(y) - 1.0, rel=1e-9)
    assert d["residual_position"] == pytest.approx(y[-1] - 1.0, abs=1e-9)
    assert d["units"]["overshoot"] == "m" and d["units"]["residual_position"] == "m"
    assert d["units"]["peak_torque"] == "N" and d["units"]["residual_energy"] == "J"
    assert d["peak_torque"] == pytest.approx(np.max(np.abs(si.arrays["torque"])), rel=1e-9)


def test_simulate_scales_with_the_files_units(sims):
    si, cm = sims
    a, b = si.to_dict(), cm.to_dict()
    assert b["units"]["overshoot"] == "cm" and b["units"]["residual_energy"] == "mN*cm"
    assert b["overshoot"] == pytest.approx(100 * a["overshoot"], rel=1e-9)
    assert b["peak_torque"] == pytest.approx(1000 * a["peak_torque"], rel=1e-9)
    assert b["residual_energy"] == pytest.approx(1e5 * a["residual_energy"], rel=1e-9)


def test_simulate_text_names_lengths_and_forces(sims):
    text = sims[0].summary()
    assert "overshoot [m]" in text and "peak force [N]" in text
    assert "[J]" in text and "deg" not in text


def test_rotation_problem_keeps_its_deg_keys():
    d = slewopt.simulate(TWO_MASS.parent / "tamu1991.toml", law="II", modes=1,
                         elements=4, ideal=True, duration=6.0).to_dict()
    assert "overshoot_deg" in d and "residual_angle_deg" in d and "overshoot" not in d


def test_simulation_plot_axes_are_position_and_force(sims):
    fig = sims[1].plot()
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_visible()]
    assert "position [cm]" in labels and "force [mN]" in labels
    assert not any("deg" in s or "torque" in s for s in labels)


def test_compare_energy_in_joules(two_mass_cm):
    a = slewopt.compare(TWO_MASS, modes=1, mintime_modes=-1, robustness_points=5).to_dict()
    b = slewopt.compare(two_mass_cm, modes=1, mintime_modes=-1,
                        robustness_points=5).to_dict()
    assert a["units"]["residual_energy"] == "J" and b["units"]["residual_energy"] == "mN*cm"
    for pa, pb in zip(a["profiles"], b["profiles"], strict=True):
        assert pb["residual_energy"] == pytest.approx(1e5 * pa["residual_energy"], rel=1e-6,
                                                      abs=1e-12)
        assert pb["peak_torque"] == pytest.approx(1e3 * pa["peak_torque"], rel=1e-9)


def test_tune_json_uses_neutral_keys_in_metres(capsys, tmp_path):
    text = TWO_MASS.read_text() + '\n[tuning]\nmax_overshoot = "0.5 m"\n'
    path = tmp_path / "tm.toml"
    path.write_text(text)
    code = main(["tune", str(path), "--law", "I", "--draws", "3", "--popsize", "3",
                 "--generations", "1", "--modes", "1", "--elements", "4", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert not [k for k in (*d["metrics"], *d["validation"]) if k.endswith("_deg")]
    assert d["units"]["overshoot"] == "m" and d["units"]["p95_overshoot"] == "m"
    assert d["units"]["residual_energy"] == "J"
    assert d["units"]["gains"] == "N/m, N*s/m, -"
    assert 0 <= d["metrics"]["overshoot"] < 0.5 + 1e-9  # the bound held, in metres


def test_surfaces_energy_in_joules(two_mass_cm):
    a = slewopt.surfaces(TWO_MASS, grid=3, modes=1).to_dict()
    b = slewopt.surfaces(two_mass_cm, grid=3, modes=1).to_dict()
    assert a["units"]["residual_energy"] == "J" and b["units"]["residual_energy"] == "mN*cm"
    np.testing.assert_allclose(b["residual_energy"], 1e5 * np.asarray(a["residual_energy"]),
                               rtol=1e-9, atol=1e-15)
    assert b["energy_alpha0"] == pytest.approx(1e5 * a["energy_alpha0"], rel=1e-9)
    np.testing.assert_allclose(b["u_max"], 1e3 * np.asarray(a["u_max"]), rtol=1e-12)


def test_rate_limited_and_robust_slews_of_a_translation_problem_are_forces():
    """The input of a translation problem is a force: units and figure say N, not N m."""
    for res in (slewopt.min_time(TWO_MASS, modes=1, rate_limit=2.0),
                slewopt.min_time(TWO_MASS, modes=1, robust=True)):
        assert res.units["u_max"] == "N", res.units
        fig = res.plot()
        assert fig.axes[0].get_ylabel() == "force u [N]"


def test_validation_histograms_are_in_the_problems_units(two_mass_cm):
    """The validation figure of a translation problem bins its length unit (cm for the cm
    file), not metres x 57.3 under "deg"."""
    r = slewopt.validate(two_mass_cm, [3, 21, 0], law="II", draws=3, duration=4.0)
    fig = r.figure()
    over_cm = 100 * float(r.live.metrics["overshoot"][0])  # SI: m
    lo, hi = fig.axes[0].get_xlim()
    assert fig.axes[0].get_xlabel() == "overshoot [cm]"
    assert over_cm > 1 and lo <= over_cm <= hi < 2 * over_cm
    assert fig.axes[2].get_xlabel() == "residual vibration energy [mN*cm]"  # the file's


def test_tune_figure_energies_in_the_files_unit(two_mass_cm):
    """The search figure's vibration axes (nominal and fleet Pareto panels) are in the file's
    energy unit, as the printed report is, not in J."""
    t = slewopt.tune(two_mass_cm, "II", gains=[3, 21, 0], fleet=2, draws=2, duration=4.0)
    labels = [a.get_ylabel() for a in t.figure().axes]
    assert "residual vibration energy [mN*cm]" in labels
    assert "p95 residual vibration energy [mN*cm]" in labels
    assert not any("[J]" in s for s in labels)
