"""Problem files that used to pass ``check`` or crash: each is refused with a clear error.

Every case here failed before the fix (it was accepted, or raised a traceback other than a
:class:`ProblemError`); the error must name the field and say what is allowed.
"""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from slewopt.cli.main import main
from slewopt.loop.experiment import IdealLoopConfig
from slewopt.loop.simulate import LoopConfig
from slewopt.model import build_model, truncate
from slewopt.problem import ProblemError, load_problem, parse_problem
from slewopt.problem.spec import MAX_RUN_POINTS

REPO = Path(__file__).resolve().parents[2]
TAMU = REPO / "problems" / "tamu1991.toml"
TWO_MASS = REPO / "problems" / "two_mass.toml"


def _data(path: Path) -> dict:
    return tomllib.loads(path.read_text())


def _refused(data: dict, field: str, *words: str) -> ProblemError:
    with pytest.raises(ProblemError) as info:
        parse_problem(data)
    err = info.value
    assert err.field == field, str(err)
    for w in words:
        assert w in str(err), str(err)
    return err


@pytest.mark.parametrize(("table", "key", "text"), [
    ("maneuver", "torque_limit", "1e308 kN*m"),
    ("hub", "inertia", "1e308 ozf*in*s^2"),
    ("beams", "tip_radius", "1e300 mile"),
    ("experiment", "disturbance_sigma", "1e-300 ozf*in"),
])
def test_values_outside_the_computable_range_are_refused(table, key, text):
    data = _data(TAMU)
    data[table][key] = text
    _refused(data, f"{table}.{key}", "in SI it", "allowed: 0 or a magnitude")


def test_a_huge_value_that_overflows_says_so():
    data = _data(TAMU)
    data["maneuver"]["torque_limit"] = "1e308 kN*m"  # 1e311 N m: inf in double precision
    _refused(data, "maneuver.torque_limit", "overflows to infinity")


def test_gauge_rate_must_be_a_multiple_of_the_control_rate():
    data = _data(TAMU)
    data["experiment"]["gauge_sample_rate"] = "700 Hz"
    _refused(data, "experiment.gauge_sample_rate", "integer multiple", "75 Hz")
    data["experiment"]["gauge_sample_rate"] = "1500 Hz"  # 20 per period: fine
    assert parse_problem(data).experiment.gauge_sample_rate == pytest.approx(1500.0)


def test_durations_that_would_not_fit_are_refused_in_the_file():
    data = _data(TAMU)
    data["experiment"]["duration"] = "1e7 s"
    _refused(data, "experiment.duration", f"{MAX_RUN_POINTS:g}", "duration <=")
    data["experiment"]["duration"] = "1000 s"  # the longest: 1e6 ideal output points
    assert parse_problem(data).experiment.duration == pytest.approx(1000.0)


@pytest.mark.parametrize("duration", [math.inf, math.nan, 1e6])
def test_loop_configs_refuse_durations_that_would_not_fit(duration):
    with pytest.raises(ValueError, match="duration"):
        LoopConfig(duration=duration)


def test_ideal_loop_refuses_too_many_output_points():
    IdealLoopConfig(duration=1000.0, output_step=1e-3)
    with pytest.raises(ValueError, match="output points"):
        IdealLoopConfig(duration=1001.0, output_step=1e-3)


def test_byte_order_mark_is_accepted(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + TWO_MASS.read_bytes())
    assert load_problem(f).structure.rigid_inertia == load_problem(TWO_MASS).structure.rigid_inertia


def test_deeply_nested_toml_is_a_clear_error(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text("x = " + "[" * 2000 + "]" * 2000 + "\n")
    with pytest.raises(ProblemError, match="nested too deeply") as info:
        load_problem(f)
    assert str(f) in str(info.value)


def test_special_and_huge_files_are_refused(tmp_path):
    with pytest.raises(ProblemError, match="not a regular file"):
        load_problem("/dev/zero")
    with pytest.raises(ProblemError, match="not a regular file"):
        load_problem(tmp_path)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (2 << 20) + "\n")
    with pytest.raises(ProblemError, match="larger than"):
        load_problem(big)


def test_positive_definiteness_is_scale_free():
    data = _data(TWO_MASS)
    data["lumped"]["mass"] = [[1e6, 0.0], [0.0, 1e-6]]
    problem = parse_problem(data)
    assert problem.structure.rigid_inertia == pytest.approx(1e6 + 1e-6, rel=1e-12)
    data["lumped"]["mass"] = [[1.0, 1.0], [1.0, 1.0]]  # singular: refused
    _refused(data, "lumped.mass", "positive definite")
    data["lumped"]["mass"] = [[1.0, 0.0], [0.0, -1.0]]
    _refused(data, "lumped.mass", "diagonal entry (2, 2)")


def test_lumped_entries_that_overflow_are_refused_without_warnings():
    data = _data(TWO_MASS)
    data["lumped"]["mass"] = [[1e308, 0.0], [0.0, 1.0]]
    data["lumped"]["mass_unit"] = "t"  # 1e311 kg
    with np.errstate(all="raise"):
        _refused(data, "lumped.mass", "overflows to infinity")


def test_check_command_refuses_what_simulate_refuses(tmp_path, capsys):
    data = TAMU.read_text().replace('gauge_sample_rate = "750 Hz"', 'gauge_sample_rate = "700 Hz"')
    assert "700 Hz" in data
    f = tmp_path / "g.toml"
    f.write_text(data)
    assert main(["check", str(f)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "experiment.gauge_sample_rate" in err[0], err


def test_messages_show_plain_numbers_not_numpy_reprs():
    err = ProblemError("experiment.duration", np.float64(np.inf), "must be finite")
    assert str(err) == "experiment.duration = inf: must be finite"


def test_a_tip_mass_the_model_cannot_resolve_is_refused():
    data = _data(TAMU)
    data["beams"]["tip_mass"] = "1.5627e11 ozf*s^2/in"  # 1.1e12 x the beam: modes lost
    _refused(data, "beams.tip_mass", "times the beam's own mass")
    data["beams"]["tip_mass"] = "1.5627e7 ozf*s^2/in"  # 1e8 x: still resolved
    assert truncate(build_model(parse_problem(data), 3), 1).omega[1] > 0
