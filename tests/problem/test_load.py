"""Loading and validation of TOML problem files (slewopt.problem.load / units / errors)."""

import copy
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from slewopt.problem import (
    HubBeamStructure,
    LumpedStructure,
    Problem,
    ProblemError,
    load_problem,
    parse_problem,
    parse_quantity,
)
from slewopt.problem.units import to_display, unit_factor

REPO = Path(__file__).resolve().parents[2]
OZF = 0.27801385095378125  # N per ounce-force (0.028349523125 kg * 9.80665 m/s^2)
IN = 0.0254  # m per inch
DEG = math.pi / 180.0

# Table-1-like hub-beams problem in the paper's ounce-force / inch / second units.
HUB_BEAMS_OZ = """
name = "tamu-like"
kind = "hub-beams"
description = "inline test problem"
damping_ratio = 0.01

[hub]
inertia = "8 ozf*in*s^2"

[beams]
count = 4
root_radius = "5.547 in"
tip_radius = "51.07 in"
EI = "131380.8 ozf*in^2"
mass_per_length = "0.003007 ozf*s^2/in^2"
tip_mass = "0.15627 ozf*s^2/in"
tip_rotary_inertia = "0.5 ozf*in*s^2"

[check]
total_inertia = "2173.65 ozf*in*s^2"
rel_tol = 1e-3

[maneuver]
angle = "40 deg"
start = "-10 deg"
torque_limit = "400 ozf*in"
alpha = 0.2
torque_rate_limit = "4000 ozf*in/s"

[design]
inertia = "2128 ozf*in*s^2"

[experiment]
sample_rate = "75 Hz"
encoder_resolution = "0.01 deg"
rate_filter_cutoff = "10 Hz"
gauge_sample_rate = "750 Hz"
gauge_filter_cutoff = "20 Hz"
gauge_noise_shear = "0.05 ozf"
gauge_noise_moment = "0.3 ozf*in"
friction_coulomb = "20 ozf*in"
friction_viscous = "0.001 ozf*in*s/rad"
disturbance_sigma = "5 ozf*in"
duration = "20 s"
"""

# The same problem written in SI (numbers converted here, independently of pint).
HUB_BEAMS_SI = f"""
name = "tamu-like"
kind = "hub-beams"
description = "inline test problem"
damping_ratio = 0.01
[hub]
inertia = "{8 * OZF * IN!r} kg*m^2"
[beams]
count = 4
root_radius = "{5.547 * IN!r} m"
tip_radius = "{51.07 * IN!r} m"
EI = "{131380.8 * OZF * IN**2!r} N*m^2"
mass_per_length = "{0.003007 * OZF / IN**2!r} kg/m"
tip_mass = "{0.15627 * OZF / IN!r} kg"
tip_rotary_inertia = "{0.5 * OZF * IN!r} kg*m^2"
[maneuver]
angle = "{40 * DEG!r} rad"
start = "{-10 * DEG!r} rad"
torque_limit = "{400 * OZF * IN!r} N*m"
torque_rate_limit = "{4000 * OZF * IN!r} N*m/s"
[design]
inertia = "{2128 * OZF * IN!r} kg*m^2"
[experiment]
encoder_resolution = "{0.01 * DEG!r} rad"
gauge_noise_shear = "{0.05 * OZF!r} N"
gauge_noise_moment = "{0.3 * OZF * IN!r} N*m"
friction_coulomb = "{20 * OZF * IN!r} N*m"
friction_viscous = "{0.001 * OZF * IN!r} N*m*s/rad"
disturbance_sigma = "{5 * OZF * IN!r} N*m"
"""

LUMPED = REPO / "problems" / "two_mass.toml"


def hub_beams() -> dict:
    """A fresh, valid hub-beams problem dictionary (oz-in-s units)."""
    return tomllib.loads(HUB_BEAMS_OZ)


def lumped() -> dict:
    """A fresh, valid lumped problem dictionary (the shipped two-mass benchmark)."""
    return tomllib.loads(LUMPED.read_text())


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)


# --------------------------------------------------------------------------- valid problems


def test_two_mass_loads():
    problem = load_problem(LUMPED)
    s = problem.structure
    assert isinstance(s, LumpedStructure)
    np.testing.assert_array_equal(s.mass, np.eye(2))
    np.testing.assert_array_equal(s.stiffness, [[1.0, -1.0], [-1.0, 1.0]])
    np.testing.assert_array_equal(s.input, [1.0, 0.0])
    np.testing.assert_array_equal(s.output, [1.0, 0.0])
    assert s.coordinate == "translation"
    assert s.rigid_inertia == pytest.approx(2.0, rel=1e-12)
    assert problem.maneuver.angle == 1.0
    assert problem.maneuver.torque_limit == 1.0
    assert problem.maneuver.alpha == 0.2
    assert problem.name == "two-mass"
    assert problem.source == LUMPED
    assert problem.units.angle == "m"
    assert problem.units.torque == "N"
    assert problem.units.mass == "kg"


def test_hub_beams_oz_in_converts_to_si():
    problem = parse_problem(hub_beams())
    s = problem.structure
    assert isinstance(s, HubBeamStructure)
    b = s.beams
    assert b.count == 4
    assert close(s.hub_inertia, 8 * OZF * IN)
    assert close(b.root_radius, 5.547 * IN)
    assert close(b.tip_radius, 51.07 * IN)
    assert close(b.EI, 131380.8 * OZF * IN**2)
    assert close(b.mass_per_length, 0.003007 * OZF / IN**2)
    assert close(b.tip_mass, 0.15627 * OZF / IN)
    assert close(b.tip_rotary_inertia, 0.5 * OZF * IN)
    assert s.damping_ratio == 0.01
    m = problem.maneuver
    assert close(m.angle, 40 * DEG)
    assert close(m.start, -10 * DEG)
    assert close(m.torque_limit, 400 * OZF * IN)
    assert close(m.torque_rate_limit, 4000 * OZF * IN)
    assert close(problem.design.inertia, 2128 * OZF * IN)
    e = problem.experiment
    assert (e.sample_rate, e.rate_filter_cutoff, e.gauge_sample_rate) == (75.0, 10.0, 750.0)
    assert (e.gauge_filter_cutoff, e.duration) == (20.0, 20.0)
    assert close(e.encoder_resolution, 0.01 * DEG)
    assert close(e.gauge_noise_shear, 0.05 * OZF)
    assert close(e.gauge_noise_moment, 0.3 * OZF * IN)
    assert close(e.friction_coulomb, 20 * OZF * IN)
    assert close(e.friction_viscous, 0.001 * OZF * IN)
    assert close(e.disturbance_sigma, 5 * OZF * IN)
    assert problem.units.length == "in"
    assert problem.units.inertia == "ozf*in*s^2"
    assert problem.units.torque == "ozf*in"
    assert problem.units.angle == "deg"
    assert problem.units.mass == "ozf*s^2/in"
    assert problem.description == "inline test problem"
    assert problem.source is None


def test_same_problem_in_si_and_oz_in_units():
    oz = parse_problem(hub_beams())
    si = parse_problem(tomllib.loads(HUB_BEAMS_SI))
    assert oz.units != si.units
    for a, b in ((oz.structure.beams, si.structure.beams), (oz.maneuver, si.maneuver),
                 (oz.experiment, si.experiment), (oz.design, si.design)):  # fmt: skip
        for name, value in vars(a).items():
            other = getattr(b, name)
            if value is None:  # optional settings left out of both files
                assert other is None, name
                continue
            assert value == pytest.approx(other, rel=1e-12), name
    assert oz.structure.hub_inertia == pytest.approx(si.structure.hub_inertia, rel=1e-12)
    assert oz.structure.damping_ratio == si.structure.damping_ratio


def test_ei_from_modulus_and_area_moment():
    direct = parse_problem(hub_beams()).structure.beams.EI
    data = hub_beams()
    del data["beams"]["EI"]
    data["beams"]["modulus"] = "161.6e6 ozf/in^2"
    data["beams"]["area_moment"] = "0.000813 in^4"
    assert parse_problem(data).structure.beams.EI == pytest.approx(direct, rel=1e-12)
    assert direct == pytest.approx(161.6e6 * 0.000813 * OZF * IN**2, rel=1e-12)


def test_optional_tables_default():
    data = hub_beams()
    for key in ("check", "design", "experiment", "description", "damping_ratio"):
        del data[key]
    del data["beams"]["tip_rotary_inertia"]
    for key in ("start", "alpha", "torque_rate_limit"):
        del data["maneuver"][key]
    problem = parse_problem(data)
    assert problem.design.inertia is None
    assert problem.experiment == type(problem.experiment)()
    assert problem.structure.beams.tip_rotary_inertia == 0.0
    assert problem.structure.damping_ratio == 0.0
    assert (problem.maneuver.start, problem.maneuver.alpha) == (0.0, 0.2)
    assert problem.maneuver.torque_rate_limit is None
    assert problem.description == ""


def test_alpha_quarter_accepted():
    """Fig 4's alpha = 1/4 (the coasts vanish, the profile stays well defined) loads."""
    data = hub_beams()
    data["maneuver"]["alpha"] = 0.25
    assert parse_problem(data).maneuver.alpha == 0.25


def test_zero_root_radius_and_hub_inertia_allowed():
    data = hub_beams()
    del data["check"]
    data["beams"]["root_radius"] = "0 in"
    data["hub"]["inertia"] = "0 kg*m^2"
    problem = parse_problem(data)
    assert problem.structure.beams.root_radius == 0.0
    assert problem.structure.hub_inertia == 0.0


def test_lumped_rotation_with_units():
    data = lumped()
    data["lumped"].update(coordinate="rotation", mass_unit="ozf*in*s^2", stiffness_unit="N*m/deg")
    data["maneuver"] = {"angle": "90 deg", "torque_limit": "2 N*m", "torque_rate_limit": "5 N*m/s"}
    data["design"] = {"inertia": "3 kg*m^2"}
    data["experiment"] = {"encoder_resolution": "1 arcminute", "friction_coulomb": "0.1 N*m"}
    problem = parse_problem(data)
    s = problem.structure
    np.testing.assert_allclose(s.mass, np.eye(2) * OZF * IN, rtol=1e-12)
    np.testing.assert_allclose(s.stiffness, np.array([[1, -1], [-1, 1]]) / DEG, rtol=1e-12)
    assert problem.maneuver.angle == pytest.approx(math.pi / 2, rel=1e-12)
    assert problem.design.inertia == 3.0
    assert problem.experiment.encoder_resolution == pytest.approx(DEG / 60, rel=1e-12)
    assert problem.units.inertia == "kg*m^2"  # design.inertia comes before lumped.mass_unit
    assert problem.units.mass == "kg"  # a rotational mass_unit is an inertia, not a mass


def test_lumped_translation_design_mass_and_force_rate():
    data = lumped()
    data["maneuver"]["force_rate_limit"] = "3 N/s"
    data["maneuver"]["start"] = "10 cm"
    data["design"] = {"mass": "2.5 kg"}
    data["experiment"] = {"friction_viscous": "0.2 N*s/m", "encoder_resolution": "1 mm"}
    problem = parse_problem(data)
    assert problem.maneuver.torque_rate_limit == 3.0
    assert problem.maneuver.start == pytest.approx(0.1)
    assert problem.design_inertia == 2.5
    assert problem.experiment.friction_viscous == pytest.approx(0.2)
    assert problem.experiment.encoder_resolution == pytest.approx(1e-3)


def test_load_problem_from_file(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(HUB_BEAMS_OZ)
    problem = load_problem(str(path))
    assert isinstance(problem, Problem)
    assert problem.source == path


# --------------------------------------------------------------------------- units


@pytest.mark.parametrize(
    ("text", "dimension", "expected"),
    [
        ("1 ozf*in*s^2", "inertia", OZF * IN),
        ("1 ozf*s^2/in^2", "mass_per_length", OZF / IN**2),
        ("2 ozf*in**2", "stiffness_EI", 2 * OZF * IN**2),
        ("40 deg", "angle", 40 * DEG),
        ("1 rad", "angle", 1.0),
        ("1 revolution", "angle", 2 * math.pi),
        ("1 N*m*s", "rotational_damping", 1.0),
        ("1 N*m*s/deg", "rotational_damping", 1 / DEG),
        ("1e3 ozf/in^2", "pressure", 1e3 * OZF / IN**2),
        ("75 Hz", "frequency", 75.0),
        ("1 ms", "time", 1e-3),
        ("5in", "length", 5 * IN),
        ("-3 in", "length", -3 * IN),
    ],
)
def test_parse_quantity(text, dimension, expected):
    assert parse_quantity(text, dimension, "f") == pytest.approx(expected, rel=1e-12)


def test_unit_factor_and_to_display():
    assert unit_factor("ozf*s^2/in", "mass", "lumped.mass_unit") == pytest.approx(OZF / IN)
    assert to_display(OZF * IN, "ozf*in*s^2") == pytest.approx(1.0, rel=1e-12)
    assert to_display(math.pi, "deg") == pytest.approx(180.0, rel=1e-12)
    with pytest.raises(ProblemError, match="ozf"):
        unit_factor("oz*in*s^2", "inertia", "lumped.mass_unit")
    with pytest.raises(ProblemError, match="empty unit"):
        unit_factor(" ", "mass", "lumped.mass_unit")
    with pytest.raises(ValueError, match="unknown dimension"):
        parse_quantity("1 m", "lenght", "f")


@pytest.mark.parametrize(
    ("text", "dimension", "allowed"),
    [
        ("40", "angle", "missing unit"),
        ("40 percent", "angle", "not an angle unit"),
        ("40 deg/s", "angle", "an angle"),
        ("3 rad/s", "frequency", "Hz"),
        ("1 N*m/rad", "torque", "angle unit"),
        ("8 oz*in*s^2", "inertia", "the paper's 'oz' is ounce-force: write 'ozf'"),
        ("1 m", "mass", "a mass"),
        ("nan m", "length", "not a finite number"),
        ("1e999 m", "length", "not a finite number"),
        ("m", "length", "cannot parse"),
        ("5 in*(", "length", "cannot parse unit"),
        ("5 blorbs", "length", "unknown unit 'blorbs'"),
        (5, "length", "bare number"),
        (None, "length", "expected a string"),
    ],
)
def test_parse_quantity_errors(text, dimension, allowed):
    with pytest.raises(ProblemError) as info:
        parse_quantity(text, dimension, "beams.x")
    err = info.value
    assert err.field == "beams.x"
    assert err.value == text
    assert allowed in str(err)
    head = "beams.x: " if text is None else f"beams.x = {text!r}: "
    assert str(err).startswith(head)


def test_no_oz_hint_for_ozf_or_right_dimension():
    with pytest.raises(ProblemError) as info:
        parse_quantity("8 ozf*in", "inertia", "hub.inertia")
    assert "ounce-force" not in str(info.value)
    assert parse_quantity("1 oz", "mass", "beams.tip_mass") == pytest.approx(0.028349523125)


# --------------------------------------------------------------------------- errors


def test_error_format_and_attributes():
    err = ProblemError("beams.EI", "-3 ozf*in^2", "must be positive", "problems/x.toml")
    assert str(err) == "problems/x.toml: beams.EI = '-3 ozf*in^2': must be positive"
    assert isinstance(err, ValueError)
    assert (err.field, err.value, err.allowed) == ("beams.EI", "-3 ozf*in^2", "must be positive")
    assert str(ProblemError("name", None, "missing required field")) == (
        "name: missing required field"
    )


def test_load_errors_name_the_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(ProblemError, match="no such problem file") as info:
        load_problem(missing)
    assert info.value.source == missing
    assert str(info.value).startswith(str(missing))

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nkind = \n')
    with pytest.raises(ProblemError, match="TOML syntax error") as info:
        load_problem(bad)
    assert str(info.value).startswith(f"{bad}: ")

    negative = tmp_path / "neg.toml"
    negative.write_text(HUB_BEAMS_OZ.replace('"131380.8 ozf*in^2"', '"-3 ozf*in^2"'))
    with pytest.raises(ProblemError) as info:
        load_problem(negative)
    assert str(info.value) == f"{negative}: beams.EI = '-3 ozf*in^2': must be positive"
    assert info.value.source == negative


def test_parse_problem_rejects_non_mapping():
    with pytest.raises(ProblemError, match="must be a table"):
        parse_problem(["name", "x"])


def _set(path: str, value):
    """Edit: set a dotted key (creating tables)."""

    def edit(d: dict) -> None:
        *tables, key = path.split(".")
        for t in tables:
            d = d.setdefault(t, {})
        d[key] = value

    return edit


def _del(path: str):
    """Edit: delete a dotted key."""

    def edit(d: dict) -> None:
        *tables, key = path.split(".")
        for t in tables:
            d = d[t]
        del d[key]

    return edit


def _both(*edits):
    def edit(d: dict) -> None:
        for e in edits:
            e(d)

    return edit


NO_EI = _del("beams.EI")
# (id, base, edit, expected field, expected value as written or None, fragments of the message)
HUB_CASES = [
    ("missing-name", _del("name"), "name", None, ["missing required field"]),
    ("missing-kind", _del("kind"), "kind", None, ["missing", "'hub-beams', 'lumped'"]),
    ("wrong-kind", _set("kind", "hub_beams"), "kind", "hub_beams", ["one of 'hub-beams'"]),
    ("name-not-string", _set("name", 3), "name", 3, ["must be a non-empty string"]),
    ("name-empty", _set("name", " "), "name", " ", ["non-empty string"]),
    ("description-not-string", _set("description", 5), "description", 5, ["string"]),
    ("missing-hub-table", _del("hub"), "hub", None, ["table [hub] is required"]),
    ("missing-beams-table", _del("beams"), "beams", None, ["table [beams] is required"]),
    ("missing-maneuver", _del("maneuver"), "maneuver", None, ["[maneuver]"]),
    ("hub-not-table", _set("hub", "8 ozf*in*s^2"), "hub", "8 ozf*in*s^2", ["must be a table"]),
    ("missing-hub-inertia", _del("hub.inertia"), "hub.inertia", None, ["missing", "inertia"]),
    ("missing-tip-radius", _del("beams.tip_radius"), "beams.tip_radius", None, ["a length"]),
    ("missing-count", _del("beams.count"), "beams.count", None, ["integer >= 1"]),
    ("missing-angle", _del("maneuver.angle"), "maneuver.angle", None, ["an angle"]),
    ("missing-torque", _del("maneuver.torque_limit"), "maneuver.torque_limit", None,
     ["missing", "a torque"]),
    ("unknown-beams-key", _set("beams.tipmass", "1 kg"), "beams.tipmass", "1 kg",
     ["unknown field 'beams.tipmass'", "allowed: count, root_radius, tip_radius, EI",
      "did you mean 'tip_mass'"]),
    ("unknown-top-table", _set("foo.bar", 1), "foo", {"bar": 1},
     ["unknown field 'foo'", "allowed: name, kind"]),
    ("unknown-top-key", _set("dampingratio", 0.0), "dampingratio", 0.0,
     ["unknown field", "did you mean 'damping_ratio'"]),
    ("unknown-experiment-key", _set("experiment.samplerate", "75 Hz"),
     "experiment.samplerate", "75 Hz", ["allowed: sample_rate,"]),
    ("unknown-check-key", _set("check.tol", 0.1), "check.tol", 0.1, ["total_inertia, rel_tol"]),
    ("translational-key", _set("maneuver.displacement", "1 m"), "maneuver.displacement", "1 m",
     ["unknown field", "is for translation problems"]),
    ("design-mass-for-rotation", _set("design.mass", "1 kg"), "design.mass", "1 kg",
     ["allowed: inertia"]),
    ("hub-beams-with-lumped", _set("lumped.mass", [[1.0]]), "lumped", {"mass": [[1.0]]},
     ["not allowed for kind = 'hub-beams'"]),
    ("unparseable-unit", _set("hub.inertia", "8 ozf*in*("), "hub.inertia", "8 ozf*in*(",
     ["cannot parse unit", "an inertia"]),
    ("unparseable-text", _set("beams.root_radius", "five in"), "beams.root_radius", "five in",
     ["cannot parse", "a length"]),
    ("unknown-unit", _set("beams.tip_radius", "51 inchez"), "beams.tip_radius", "51 inchez",
     ["unknown unit 'inchez'"]),
    ("wrong-dimension", _set("beams.root_radius", "5.547 s"), "beams.root_radius", "5.547 s",
     ["must be a length", "[time]"]),
    ("oz-hint-inertia", _set("hub.inertia", "8 oz*in*s^2"), "hub.inertia", "8 oz*in*s^2",
     ["an inertia", "the paper's 'oz' is ounce-force: write 'ozf' (e.g. 'ozf*in*s^2')"]),
    ("oz-hint-density", _set("beams.mass_per_length", "0.003 oz*s^2/in^2"),
     "beams.mass_per_length", "0.003 oz*s^2/in^2", ["a mass per length", "write 'ozf'"]),
    ("bare-number-angle", _set("maneuver.angle", "40"), "maneuver.angle", "40",
     ["missing unit", "an angle", "'40 deg'"]),
    ("toml-number-angle", _set("maneuver.angle", 40), "maneuver.angle", 40,
     ["bare number has no unit"]),
    ("bare-number-length", _set("beams.tip_radius", "51.07"), "beams.tip_radius", "51.07",
     ["missing unit"]),
    ("angle-not-angle-unit", _set("maneuver.angle", "40 percent"), "maneuver.angle",
     "40 percent", ["not an angle unit"]),
    ("angle-zero", _set("maneuver.angle", "0 deg"), "maneuver.angle", "0 deg", ["nonzero"]),
    ("non-finite-quantity", _set("beams.tip_radius", "inf in"), "beams.tip_radius", "inf in",
     ["not a finite number"]),
    ("non-finite-number", _set("damping_ratio", math.nan), "damping_ratio", math.nan,
     ["finite number in [0, 1)"]),
    ("negative-root-radius", _set("beams.root_radius", "-1 in"), "beams.root_radius", "-1 in",
     [">= 0"]),
    ("zero-tip-radius", _set("beams.tip_radius", "0 in"), "beams.tip_radius", "0 in",
     ["must be positive"]),
    ("negative-EI", _set("beams.EI", "-3 ozf*in^2"), "beams.EI", "-3 ozf*in^2",
     ["must be positive"]),
    ("zero-EI", _set("beams.EI", "0 N*m^2"), "beams.EI", "0 N*m^2", ["must be positive"]),
    ("EI-wrong-dimension", _set("beams.EI", "3 ozf*in"), "beams.EI", "3 ozf*in",
     ["a bending stiffness EI"]),
    ("zero-density", _set("beams.mass_per_length", "0 kg/m"), "beams.mass_per_length",
     "0 kg/m", ["must be positive"]),
    ("negative-tip-mass", _set("beams.tip_mass", "-1 kg"), "beams.tip_mass", "-1 kg", [">= 0"]),
    ("negative-tip-rotary", _set("beams.tip_rotary_inertia", "-1 kg*m^2"),
     "beams.tip_rotary_inertia", "-1 kg*m^2", [">= 0"]),
    ("negative-modulus", _both(NO_EI, _set("beams.modulus", "-1 Pa"),
                               _set("beams.area_moment", "1 in^4")),
     "beams.modulus", "-1 Pa", ["must be positive"]),
    ("zero-area-moment", _both(NO_EI, _set("beams.modulus", "1 Pa"),
                               _set("beams.area_moment", "0 in^4")),
     "beams.area_moment", "0 in^4", ["must be positive"]),
    ("EI-and-modulus", _both(_set("beams.modulus", "1 Pa"), _set("beams.area_moment", "1 m^4")),
     "beams.EI", "131380.8 ozf*in^2", ["either EI, or both modulus and area_moment, not both"]),
    ("no-EI-at-all", NO_EI, "beams.EI", None, ["missing", "either EI, or both modulus"]),
    ("modulus-alone", _both(NO_EI, _set("beams.modulus", "1 Pa")), "beams.area_moment", None,
     ["modulus needs area_moment"]),
    ("area-moment-alone", _both(NO_EI, _set("beams.area_moment", "1 in^4")), "beams.modulus",
     None, ["area_moment needs modulus"]),
    ("count-zero", _set("beams.count", 0), "beams.count", 0, ["integer >= 1"]),
    ("count-float", _set("beams.count", 4.0), "beams.count", 4.0, ["integer >= 1"]),
    ("count-bool", _set("beams.count", True), "beams.count", True, ["integer >= 1"]),
    ("count-string", _set("beams.count", "4"), "beams.count", "4", ["integer >= 1"]),
    ("root-outside-tip", _set("beams.root_radius", "60 in"), "beams.tip_radius", "51.07 in",
     ["greater than beams.root_radius = '60 in'"]),
    ("root-equals-tip", _set("beams.root_radius", "51.07 in"), "beams.tip_radius", "51.07 in",
     ["greater than beams.root_radius"]),
    ("negative-hub-inertia", _set("hub.inertia", "-8 ozf*in*s^2"), "hub.inertia",
     "-8 ozf*in*s^2", [">= 0", "never clipped"]),
    ("total-inertia-contradicts", _set("check.total_inertia", "2128 ozf*in*s^2"),
     "check.total_inertia", "2128 ozf*in*s^2",
     ["hub + appendages within rel_tol = 0.001", "hub 8 ozf*in*s^2",
      "appendages 2165.65 ozf*in*s^2", "total 2173.65 ozf*in*s^2"]),
    ("total-inertia-tight-tol", _set("check.rel_tol", 1e-9), "check.total_inertia",
     "2173.65 ozf*in*s^2", ["rel_tol = 1e-09"]),
    ("rel-tol-zero", _set("check.rel_tol", 0.0), "check.rel_tol", 0.0, ["in (0, 1)"]),
    ("rel-tol-one", _set("check.rel_tol", 1.0), "check.rel_tol", 1.0, ["in (0, 1)"]),
    ("alpha-negative", _set("maneuver.alpha", -0.1), "maneuver.alpha", -0.1, ["in [0, 0.25]"]),
    ("alpha-above-quarter", _set("maneuver.alpha", 0.2501), "maneuver.alpha", 0.2501,
     ["in [0, 0.25]"]),
    ("alpha-string", _set("maneuver.alpha", "0.2"), "maneuver.alpha", "0.2", ["finite number"]),
    ("alpha-inf", _set("maneuver.alpha", math.inf), "maneuver.alpha", math.inf,
     ["finite number"]),
    ("alpha-bool", _set("maneuver.alpha", False), "maneuver.alpha", False, ["finite number"]),
    ("damping-one", _set("damping_ratio", 1.0), "damping_ratio", 1.0, ["in [0, 1)"]),
    ("damping-negative", _set("damping_ratio", -0.1), "damping_ratio", -0.1, ["in [0, 1)"]),
    ("torque-zero", _set("maneuver.torque_limit", "0 N*m"), "maneuver.torque_limit", "0 N*m",
     ["must be positive"]),
    ("torque-negative", _set("maneuver.torque_limit", "-400 ozf*in"), "maneuver.torque_limit",
     "-400 ozf*in", ["must be positive"]),
    ("torque-as-force", _set("maneuver.torque_limit", "400 ozf"), "maneuver.torque_limit",
     "400 ozf", ["a torque"]),
    ("rate-limit-zero", _set("maneuver.torque_rate_limit", "0 N*m/s"),
     "maneuver.torque_rate_limit", "0 N*m/s", ["must be positive"]),
    ("start-not-angle", _set("maneuver.start", "0 m"), "maneuver.start", "0 m", ["an angle"]),
    ("design-inertia-zero", _set("design.inertia", "0 kg*m^2"), "design.inertia", "0 kg*m^2",
     ["must be positive"]),
    ("sample-rate-zero", _set("experiment.sample_rate", "0 Hz"), "experiment.sample_rate",
     "0 Hz", ["must be positive"]),
    ("sample-rate-rad-per-s", _set("experiment.sample_rate", "75 rad/s"),
     "experiment.sample_rate", "75 rad/s", ["'Hz'"]),
    ("rate-filter-above-nyquist", _set("experiment.rate_filter_cutoff", "40 Hz"),
     "experiment.rate_filter_cutoff", "40 Hz",
     ["below the Nyquist frequency sample_rate/2 = 37.5 Hz", "sample_rate = '75 Hz'"]),
    ("rate-filter-in-khz", _set("experiment.rate_filter_cutoff", "2.25 kHz"),
     "experiment.rate_filter_cutoff", "2.25 kHz", ["Nyquist frequency sample_rate/2 = 0.0375 kHz"]),
    ("default-filter-above-nyquist", _both(_del("experiment.rate_filter_cutoff"),
                                           _set("experiment.sample_rate", "15 Hz")),
     "experiment.rate_filter_cutoff", "10 Hz (default)", ["sample_rate/2 = 7.5 Hz"]),
    ("gauge-filter-above-nyquist", _set("experiment.gauge_filter_cutoff", "400 Hz"),
     "experiment.gauge_filter_cutoff", "400 Hz", ["gauge_sample_rate/2 = 375 Hz"]),
    ("negative-encoder", _set("experiment.encoder_resolution", "-0.01 deg"),
     "experiment.encoder_resolution", "-0.01 deg", [">= 0"]),
    ("negative-friction", _set("experiment.friction_coulomb", "-20 ozf*in"),
     "experiment.friction_coulomb", "-20 ozf*in", [">= 0"]),
    ("viscous-wrong-dimension", _set("experiment.friction_viscous", "0.001 ozf*in/rad"),
     "experiment.friction_viscous", "0.001 ozf*in/rad", ["a rotational damping"]),
    ("shear-noise-as-torque", _set("experiment.gauge_noise_shear", "0.05 ozf*in"),
     "experiment.gauge_noise_shear", "0.05 ozf*in", ["a force"]),
    ("duration-zero", _set("experiment.duration", "0 s"), "experiment.duration", "0 s",
     ["must be positive"]),
]  # fmt: skip

# Edits of the two-mass lumped problem.
LUMPED_CASES = [
    ("lumped-with-hub", _set("hub.inertia", "1 kg*m^2"), "hub", {"inertia": "1 kg*m^2"},
     ["not allowed for kind = 'lumped'"]),
    ("lumped-with-beams", _set("beams.count", 4), "beams", {"count": 4}, ["not allowed"]),
    ("lumped-top-damping", _set("damping_ratio", 0.0), "damping_ratio", 0.0,
     ["put it in [lumped]"]),
    ("missing-lumped", _del("lumped"), "lumped", None, ["table [lumped] is required"]),
    ("unknown-lumped-key", _set("lumped.masses", [[1.0]]), "lumped.masses", [[1.0]],
     ["allowed: coordinate, mass, mass_unit"]),
    ("missing-mass", _del("lumped.mass"), "lumped.mass", None, ["square matrix"]),
    ("missing-mass-unit", _del("lumped.mass_unit"), "lumped.mass_unit", None, ["missing"]),
    ("missing-coordinate", _del("lumped.coordinate"), "lumped.coordinate", None,
     ["'translation', 'rotation'"]),
    ("bad-coordinate", _set("lumped.coordinate", "linear"), "lumped.coordinate", "linear",
     ["one of 'translation', 'rotation'"]),
    ("mass-unit-wrong", _set("lumped.mass_unit", "N"), "lumped.mass_unit", "N", ["a mass"]),
    ("mass-unit-oz", _set("lumped.mass_unit", "oz*s^2/in"), "lumped.mass_unit", "oz*s^2/in",
     ["write 'ozf'"]),
    ("mass-unit-rotation", _set("lumped.coordinate", "rotation"), "lumped.mass_unit", "kg",
     ["an inertia"]),
    ("stiffness-unit-wrong", _set("lumped.stiffness_unit", "N*m/rad"), "lumped.stiffness_unit",
     "N*m/rad", ["a translational stiffness"]),
    ("stiffness-unit-unknown", _set("lumped.stiffness_unit", "N/mm2x"),
     "lumped.stiffness_unit", "N/mm2x", ["unknown unit"]),
    ("mass-not-symmetric", _set("lumped.mass", [[1.0, 0.5], [0.0, 1.0]]), "lumped.mass",
     [[1.0, 0.5], [0.0, 1.0]], ["must be symmetric"]),
    ("mass-not-positive-definite", _set("lumped.mass", [[1.0, 0.0], [0.0, -1.0]]),
     "lumped.mass", [[1.0, 0.0], [0.0, -1.0]], ["positive definite"]),
    ("mass-singular", _set("lumped.mass", [[1.0, 1.0], [1.0, 1.0]]), "lumped.mass",
     [[1.0, 1.0], [1.0, 1.0]], ["positive definite"]),
    ("mass-ragged", _set("lumped.mass", [[1.0, 0.0], [0.0]]), "lumped.mass",
     [[1.0, 0.0], [0.0]], ["square matrix"]),
    ("mass-not-square", _set("lumped.mass", [[1.0, 0.0]]), "lumped.mass", [[1.0, 0.0]],
     ["square matrix"]),
    ("mass-strings", _set("lumped.mass", [["1 kg", 0.0], [0.0, 1.0]]), "lumped.mass",
     [["1 kg", 0.0], [0.0, 1.0]], ["finite numbers"]),
    ("mass-nan", _set("lumped.mass", [[1.0, 0.0], [0.0, math.nan]]), "lumped.mass",
     [[1.0, 0.0], [0.0, math.nan]], ["finite numbers"]),
    ("mass-as-string", _set("lumped.mass", "1 kg"), "lumped.mass", "1 kg", ["square matrix"]),
    ("stiffness-not-symmetric", _set("lumped.stiffness", [[1.0, -1.0], [-0.5, 1.0]]),
     "lumped.stiffness", [[1.0, -1.0], [-0.5, 1.0]], ["must be symmetric"]),
    ("stiffness-no-rigid-mode", _set("lumped.stiffness", [[2.0, -1.0], [-1.0, 2.0]]),
     "lumped.stiffness", [[2.0, -1.0], [-1.0, 2.0]],
     ["exactly one rigid mode (one zero eigenvalue); it has 0"]),
    ("stiffness-two-rigid-modes", _set("lumped.stiffness", [[0.0, 0.0], [0.0, 0.0]]),
     "lumped.stiffness", [[0.0, 0.0], [0.0, 0.0]], ["exactly one rigid mode", "it has 2"]),
    ("stiffness-indefinite", _set("lumped.stiffness", [[-1.0, 1.0], [1.0, -1.0]]),
     "lumped.stiffness", [[-1.0, 1.0], [1.0, -1.0]], ["positive semidefinite"]),
    ("stiffness-size-mismatch", _set("lumped.stiffness", [[1, -1, 0], [-1, 2, -1], [0, -1, 1]]),
     "lumped.stiffness", [[1, -1, 0], [-1, 2, -1], [0, -1, 1]],
     ["must be 2x2, the size of lumped.mass; it is 3x3"]),
    ("input-size-mismatch", _set("lumped.input", [1.0, 0.0, 0.0]), "lumped.input",
     [1.0, 0.0, 0.0], ["length n = 2"]),
    ("output-size-mismatch", _set("lumped.output", [1.0]), "lumped.output", [1.0],
     ["length n = 2"]),
    ("input-not-list", _set("lumped.input", 1.0), "lumped.input", 1.0, ["list of 2"]),
    ("missing-output", _del("lumped.output"), "lumped.output", None, ["missing"]),
    ("uncontrollable", _set("lumped.input", [1.0, -1.0]), "lumped.input", [1.0, -1.0],
     ["rigid mode", "must be controllable (input . r != 0)"]),
    ("zero-input", _set("lumped.input", [0.0, 0.0]), "lumped.input", [0.0, 0.0],
     ["controllable"]),
    ("unobserved", _set("lumped.output", [1.0, -1.0]), "lumped.output", [1.0, -1.0],
     ["must be observed (output . r != 0)"]),
    ("lumped-damping", _set("lumped.damping_ratio", 1.5), "lumped.damping_ratio", 1.5,
     ["in [0, 1)"]),
    ("rotational-key-in-translation", _set("maneuver.angle", "40 deg"), "maneuver.angle",
     "40 deg", ["allowed: displacement, start, force_limit", "is for rotation problems"]),
    ("missing-displacement", _del("maneuver.displacement"), "maneuver.displacement", None,
     ["a length"]),
    ("displacement-as-angle", _set("maneuver.displacement", "1 deg"), "maneuver.displacement",
     "1 deg", ["a length"]),
    ("force-limit-zero", _set("maneuver.force_limit", "0 N"), "maneuver.force_limit", "0 N",
     ["must be positive"]),
    ("force-limit-torque", _set("maneuver.force_limit", "1 N*m"), "maneuver.force_limit",
     "1 N*m", ["a force"]),
    ("check-for-lumped", _set("check.rel_tol", 0.1), "check", {"rel_tol": 0.1},
     ["not allowed for kind = 'lumped'"]),
    ("design-inertia-for-translation", _set("design.inertia", "1 kg*m^2"), "design.inertia",
     "1 kg*m^2", ["allowed: mass"]),
    ("translation-friction-as-torque", _set("experiment.friction_coulomb", "1 N*m"),
     "experiment.friction_coulomb", "1 N*m", ["a force"]),
]  # fmt: skip


def _params(cases: list) -> list:
    return [pytest.param(*case[1:], id=case[0]) for case in cases]


def _run_case(data, edit, field, value, fragments):
    edit(data)
    with pytest.raises(ProblemError) as info:
        parse_problem(data, source="problems/case.toml")
    err = info.value
    text = str(err)
    assert err.field == field, text
    assert text.startswith(f"problems/case.toml: {field}"), text
    if value is None:
        assert err.value is None, text
    else:
        if not (isinstance(value, float) and math.isnan(value)):
            assert err.value == value, text
        shown = "{...}" if isinstance(value, dict) else repr(value)
        assert f"{field} = {shown}: " in text, text
    for fragment in fragments:
        assert fragment in text, text
    assert err.allowed and err.allowed in text


@pytest.mark.parametrize(("edit", "field", "value", "fragments"), _params(HUB_CASES))
def test_hub_beams_validation(edit, field, value, fragments):
    _run_case(hub_beams(), edit, field, value, fragments)


@pytest.mark.parametrize(("edit", "field", "value", "fragments"), _params(LUMPED_CASES))
def test_lumped_validation(edit, field, value, fragments):
    _run_case(lumped(), edit, field, value, fragments)


def test_base_problems_are_valid():
    """The unedited bases of the validation cases load (so each case fails for its own edit)."""
    assert parse_problem(copy.deepcopy(hub_beams())).name == "tamu-like"
    assert parse_problem(lumped()).name == "two-mass"


def test_uncertainty_table():
    from slewopt.problem import load_problem

    p = load_problem("problems/tamu1991.toml")
    assert p.uncertainty.hub_inertia == 0.5 and p.uncertainty.stiffness == 0.05
    import tomllib

    data = tomllib.loads(open("problems/tamu1991.toml").read())
    data["uncertainty"]["friction"] = 1.5
    with pytest.raises(ProblemError) as err:
        parse_problem(data)
    assert err.value.field == "uncertainty.friction" and "[0, 1)" in str(err.value)
    data["uncertainty"] = {"stifness": 0.1}
    with pytest.raises(ProblemError, match=r"unknown field 'uncertainty\.stifness'"):
        parse_problem(data)


def test_tuning_table_converts_and_validates():
    from slewopt.design.search import OBJECTIVES
    from slewopt.problem.spec import TUNING_OBJECTIVES, Tuning

    assert tuple(OBJECTIVES) == TUNING_OBJECTIVES  # one list, two layers
    assert parse_problem(hub_beams()).tuning == Tuning()
    d = hub_beams()
    d["tuning"] = {"objective": "itae", "max_overshoot": "3 deg", "max_settling": "8 s",
                   "max_mu": "10 deg/s", "min_stability_margin": 0.01}
    t = parse_problem(d).tuning
    assert t.objective == "itae" and t.max_settling == 8.0 and t.max_saturation is None
    assert t.max_overshoot == pytest.approx(math.radians(3))
    assert t.max_mu == pytest.approx(math.radians(10)) and t.min_stability_margin == 0.01
    for key, value, allowed in (("objective", "fastest", "one of 'settling_time'"),
                                ("max_settling", "-1 s", "must be positive"),
                                ("max_mu", "3 deg", "an angular rate"),
                                ("min_stability_margin", 1.5, "[0, 1)")):
        bad = hub_beams()
        bad["tuning"] = {key: value}
        with pytest.raises(ProblemError, match=re.escape(allowed)) as err:
            parse_problem(bad)
        assert err.value.field == f"tuning.{key}"
    tl = lumped()
    tl["tuning"] = {"max_overshoot": "2 cm", "max_mu": "0.1 m/s"}
    t = parse_problem(tl).tuning
    assert t.max_overshoot == pytest.approx(0.02) and t.max_mu == pytest.approx(0.1)
