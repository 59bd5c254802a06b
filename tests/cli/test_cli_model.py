"""The check and modes commands, run as a user would (through main())."""

import json
from pathlib import Path

import pytest

from slewopt.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
TAMU = str(ROOT / "problems" / "tamu1991.toml")
TWO_MASS = str(ROOT / "problems" / "two_mass.toml")


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_modes_json_for_the_default_problem(capsys):
    code, out, _ = run(capsys, "modes", TAMU, "--modes", "5", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("frequencies_hz", "exact_frequencies_hz", "clamped_frequencies_hz", "inertia"):
        assert key in d
    assert len(d["frequencies_hz"]) == 5
    for f, fe in zip(d["frequencies_hz"], d["exact_frequencies_hz"], strict=True):
        assert f == pytest.approx(fe, rel=1e-3)
        assert f >= fe * (1 - 1e-9)  # finite elements are stiff: upper bounds
    # Table 1 in its own units: 4 [rho (l^3 - lo^3)/3 + m l^2], hub 8 ozf*in*s^2
    appendages = 4 * (0.003007 * (51.07**3 - 5.547**3) / 3 + 0.15627 * 51.07**2)
    inertia = d["inertia"]
    assert inertia["unit"] == "ozf*in*s^2"
    assert inertia["hub"] == pytest.approx(8.0, rel=1e-12)
    assert inertia["appendages"] == pytest.approx(appendages, rel=1e-10)
    assert inertia["total"] == pytest.approx(8.0 + appendages, rel=1e-10)
    assert inertia["design"] == pytest.approx(2128.0, rel=1e-12)


def test_modes_table_and_lumped(capsys):
    code, out, _ = run(capsys, "modes", TWO_MASS, "--modes", "1", "--json")
    assert code == 0
    d = json.loads(out)
    # two unit masses, unit spring: omega = sqrt(2) rad/s; first mass held: omega = 1 rad/s
    assert d["frequencies_hz"][0] == pytest.approx(2**0.5 / (2 * 3.141592653589793), rel=1e-12)
    assert d["clamped_frequencies_hz"][0] == pytest.approx(1 / (2 * 3.141592653589793), rel=1e-12)
    code, out, _ = run(capsys, "modes", TAMU, "--modes", "3")
    assert code == 0 and "coupled" in out and "inertia" in out


def test_check_prints_derived_quantities(capsys):
    code, out, _ = run(capsys, "check", TAMU, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["beams"]["mass_each"] == pytest.approx(0.003007 * (51.07 - 5.547), rel=1e-12)
    code, out, _ = run(capsys, "check", TAMU)
    assert code == 0 and "appendages" in out


def test_bad_problem_is_a_clear_error(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    text = Path(TAMU).read_text().replace('inertia = "8 ozf*in*s^2"', 'inertia = "-8 ozf*in*s^2"')
    bad.write_text(text)
    code, _, err = run(capsys, "modes", str(bad))
    assert code == 2
    assert "hub.inertia" in err and "-8 ozf*in*s^2" in err
    code, _, err = run(capsys, "modes", TAMU, "--modes", "500", "--elements", "4")
    assert code == 2 and "--modes = 500: must be an integer in [1, 8]" in err  # not n_modes
