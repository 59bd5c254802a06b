"""Load and validate TOML problem files into :class:`~slewopt.problem.spec.Problem`.

Every dimensional value is a string ``"<number> <unit>"`` with an explicit unit (also angles);
it is converted to SI (angles in rad) on load. Anything not understood is a
:class:`~slewopt.problem.errors.ProblemError` naming the field, the value and what is allowed:
unknown keys or tables, missing keys, wrong types, non-finite numbers, wrong units, values out of
range, or a value whose SI magnitude is outside ``units.SI_MAGNITUDE_RANGE`` (it would overflow
the computations). Nothing is clipped or defaulted silently.

Notes
-----
A hub-beams problem (Junkins, Rahman & Bang 1991)::

    name = "tamu1991"                 # required, non-empty string
    kind = "hub-beams"                # required: "hub-beams" or "lumped"
    description = "..."               # optional
    damping_ratio = 0.0               # optional, modal damping of flexible modes, 0 <= z < 1

    [hub]
    inertia = "8 ozf*in*s^2"          # required, >= 0

    [beams]
    count = 4                         # integer >= 1
    root_radius = "5.547 in"          # lo >= 0
    tip_radius = "51.07 in"           # l > root_radius
    EI = "131380 ozf*in^2"            # > 0; EITHER EI OR both of:
    # modulus = "161.6e6 ozf/in^2"    # > 0
    # area_moment = "0.000813 in^4"   # > 0
    mass_per_length = "0.003007 ozf*s^2/in^2"  # > 0
    tip_mass = "0.15627 ozf*s^2/in"   # >= 0, at most MAX_TIP_MASS_RATIO x the beam's mass
    tip_rotary_inertia = "0 ozf*in*s^2"        # optional, >= 0

    [check]                           # optional check of the file's own numbers
    total_inertia = "2172 ozf*in*s^2" # optional: hub + appendages must match within rel_tol
    rel_tol = 1e-3                    # optional, 0 < rel_tol < 1

    [maneuver]
    angle = "40 deg"                  # nonzero
    start = "0 deg"                   # optional
    torque_limit = "400 ozf*in"       # > 0
    alpha = 0.2                       # optional, 0 <= alpha <= 0.25
    torque_rate_limit = "4000 ozf*in/s"  # optional, > 0

    [design]                          # optional
    inertia = "2128 ozf*in*s^2"       # > 0

    [uncertainty]                     # optional: Monte Carlo plant errors (relative half-ranges,
    stiffness = 0.1                   # uniform factors 1 + U(-r, r), each in [0, 1); default 0)
    tip_mass = 0.05
    hub_inertia = 0.2
    friction = 0.3

    [tuning]                          # optional: defaults of `slewopt tune` (flags override)
    objective = "settling_time"       # one of spec.TUNING_OBJECTIVES
    max_overshoot = "3 deg"           # >= 0 (a length for translation problems)
    max_settling = "8 s"              # > 0
    max_saturation = "1 s"            # >= 0
    max_mu = "10 deg/s"               # >= 0, law II's bound of Eq 22 (a velocity for translation)
    min_stability_margin = 1e-3       # in [0, 1), 1 - spectral radius of the sampled loop

    [experiment]                      # optional; every key optional (defaults: spec.Experiment)
    sample_rate = "75 Hz"             # > 0
    encoder_resolution = "0.01 deg"   # >= 0
    rate_filter_cutoff = "10 Hz"      # > 0 and < sample_rate / 2
    gauge_sample_rate = "750 Hz"      # an integer multiple (>= 1) of sample_rate
    gauge_filter_cutoff = "20 Hz"     # > 0 and < gauge_sample_rate / 2
    gauge_noise_shear = "0.05 ozf"    # >= 0
    gauge_noise_moment = "0.3 ozf*in" # >= 0
    friction_coulomb = "20 ozf*in"    # >= 0
    friction_viscous = "0.001 ozf*in*s/rad"  # >= 0
    disturbance_sigma = "5 ozf*in"    # >= 0
    duration = "20 s"                 # > 0; at most spec.MAX_RUN_POINTS points on the run's
                                      # grid (control samples, ideal outputs every 1 ms):
                                      # 1000 s
    damping_ratio = 0.05              # modal damping of the hardware in realistic runs,
                                      # 0 <= z < 1 (default: the structure's damping_ratio)

A lumped problem replaces ``[hub]``, ``[beams]`` and ``[check]`` by ``[lumped]`` (and takes its
``damping_ratio`` there)::

    [lumped]
    coordinate = "translation"        # required: "translation" or "rotation"
    mass = [[1.0, 0.0], [0.0, 1.0]]   # square, symmetric, positive definite
    mass_unit = "kg"                  # a mass (translation) or an inertia (rotation)
    stiffness = [[1.0, -1.0], [-1.0, 1.0]]  # same size, symmetric, PSD, exactly one rigid mode
    stiffness_unit = "N/m"            # force/length (translation) or torque/angle (rotation)
    input = [1.0, 0.0]                # b, length n; the rigid mode must be controllable
    output = [1.0, 0.0]               # c, length n; the slewed output, c . r != 0
    damping_ratio = 0.0               # optional, 0 <= z < 1

A rigid-body problem (three-axis reorientation, rest to rest; ``slewopt mintime`` and
``slewopt simulate`` take it) has only ``name``, ``kind``, ``description``, ``[body]`` and
``[maneuver]``::

    name = "betts-reorientation"
    kind = "rigid-body"

    [body]
    inertia = [5621.0, 4547.0, 2364.0]  # principal moments (body axes principal), or a 3x3
                                        # symmetric positive definite matrix; a real body's
                                        # principal moments obey the triangle inequalities
    inertia_unit = "kg*m^2"             # an inertia
    torque_limit = "50 N*m"             # |u_i| <= limit on every axis, > 0; or three of them:
                                        # ["50 N*m", "40 N*m", "30 N*m"]

    [maneuver.start]                    # optional (default: the identity attitude)
    axis = [0.0, 0.0, 1.0]              # Euler axis (any nonzero length; its direction counts)
    angle = "0 deg"                     # |angle| <= 360 deg

    [maneuver.target]                   # required; the same form, or instead
    axis = [1.0, 0.0, 0.0]              # quaternion = [q0, q1, q2, q3] (scalar first, unit
    angle = "150 deg"                   # norm within 1e-6)

The attitude is the rotation carrying the inertial frame onto the body frame (the convention
of :mod:`slewopt.attitude.kinematics`); the target must differ from the start.

A translational lumped problem writes ``displacement``, ``force_limit`` and ``force_rate_limit``
in ``[maneuver]`` (``start`` is then a length), ``mass`` in ``[design]``, and forces / lengths
for the friction, disturbance and encoder settings of ``[experiment]``.

The ``oz`` of the paper is the ounce-force: write ``ozf`` (pint's ``oz`` is a mass).

Examples
--------
>>> problem = load_problem("problems/two_mass.toml")  # doctest: +SKIP
>>> problem.structure.rigid_inertia  # doctest: +SKIP
2.0
"""

from __future__ import annotations

import difflib
import math
import numbers
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slewopt.problem.errors import ProblemError
from slewopt.problem.spec import (
    IDEAL_OUTPUT_STEP,
    MAX_RUN_POINTS,
    TUNING_OBJECTIVES,
    BeamSpec,
    DesignModel,
    DisplayUnits,
    Experiment,
    HubBeamStructure,
    LumpedStructure,
    Maneuver,
    Problem,
    RigidBodyProblem,
    Tuning,
    Uncertainty,
)
from slewopt.problem.units import (
    DIMENSIONS,
    check_magnitude,
    parse_quantity,
    split_quantity,
    to_display,
)
from slewopt.problem.units import unit_factor as _unit_factor

__all__ = ["check_problem", "load_problem", "parse_problem", "problem_data", "read_text_file"]

KINDS = ("hub-beams", "lumped", "rigid-body")
COORDINATES = ("translation", "rotation")
_TOP = tuple(
    "name kind description damping_ratio hub beams check maneuver design experiment lumped "
    "uncertainty tuning body".split()
)
_NOT_FOR = {"hub-beams": ("lumped", "body"),
            "lumped": ("hub", "beams", "check", "damping_ratio", "body")}
_BEAMS = tuple(
    "count root_radius tip_radius EI modulus area_moment mass_per_length tip_mass "
    "tip_rotary_inertia".split()
)
_LUMPED = tuple(
    "coordinate mass mass_unit stiffness stiffness_unit input output damping_ratio".split()
)
#: maneuver: Maneuver attributes, and per coordinate the file's keys and their dimensions
_MANEUVER_ATTRS = ("angle", "start", "torque_limit", "torque_rate_limit")
_MANEUVER_RULES = ("!=0", "", ">0", ">0")
_MANEUVER = {
    "rotation": (("angle", "start", "torque_limit", "torque_rate_limit"),
                 ("angle", "angle", "torque", "torque_rate")),
    "translation": (("displacement", "start", "force_limit", "force_rate_limit"),
                    ("length", "length", "force", "force_rate")),
}  # fmt: skip
_DESIGN = {"rotation": ("inertia", "inertia"), "translation": ("mass", "mass")}
_UNCERTAINTY = ("stiffness", "tip_mass", "hub_inertia", "friction")
#: experiment key -> (dimension for rotation, dimension for translation, sign rule)
_EXPERIMENT = {
    "sample_rate": ("frequency", "frequency", ">0"),
    "encoder_resolution": ("angle", "length", ">=0"),
    "rate_filter_cutoff": ("frequency", "frequency", ">0"),
    "gauge_sample_rate": ("frequency", "frequency", ">0"),
    "gauge_filter_cutoff": ("frequency", "frequency", ">0"),
    "gauge_noise_shear": ("force", "force", ">=0"),
    "gauge_noise_moment": ("torque", "torque", ">=0"),
    "friction_coulomb": ("torque", "force", ">=0"),
    "friction_viscous": ("rotational_damping", "translational_damping", ">=0"),
    "disturbance_sigma": ("torque", "force", ">=0"),
    "duration": ("time", "time", ">0"),
}
_RULES = {">0": "must be positive", ">=0": "must be >= 0 (never clipped)", "!=0": "must be nonzero"}
_NYQUIST = (("rate_filter_cutoff", "sample_rate"), ("gauge_filter_cutoff", "gauge_sample_rate"))
MAX_TIP_MASS_RATIO = 1e9  # tip mass / beam mass that the finite elements still resolve
MAX_FILE_BYTES = 1 << 20  # a problem file is a short text; /dev/zero is not one
_ZERO_TOL = 1e-9  # relative tolerance for rigid modes, symmetry and controllability
_Hints = Mapping[str, str] | None


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class _Table:
    """One TOML table: rejects unknown keys, reads typed values, records the units written."""

    def __init__(
        self,
        data: Any,
        path: str,
        allowed: Sequence[str],
        units: dict[str, str],
        hints: _Hints = None,
    ) -> None:
        if not isinstance(data, Mapping):
            raise ProblemError(path, data, f"must be a table [{path}]")
        self.data, self.path, self.units = data, path, units
        for key in data:
            if key not in allowed:
                close = difflib.get_close_matches(str(key), allowed, n=1)
                msg = f"unknown field {self.name(key)!r}; allowed: {', '.join(allowed)}"
                msg += f"; did you mean {close[0]!r}?" if close else ""
                hint = (hints or {}).get(key)
                raise ProblemError(self.name(key), data[key], msg + (f"; {hint}" if hint else ""))

    def name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def missing(self, key: str, what: str) -> ProblemError:
        return ProblemError(self.name(key), None, f"missing required field; {what}")

    def table(
        self, key: str, allowed: Sequence[str], required: bool, hints: _Hints = None
    ) -> _Table:
        if key not in self.data:
            if required:
                raise self.missing(key, f"a table [{self.name(key)}] is required")
            return _Table({}, self.name(key), allowed, self.units)
        return _Table(self.data[key], self.name(key), allowed, self.units, hints)

    def quantity(self, key: str, dimension: str, rule: str = "", required: bool = True) -> Any:
        if key not in self.data:
            if required:
                dim = DIMENSIONS[dimension]
                raise self.missing(key, f"{dim.description}, e.g. {dim.example!r}")
            return None
        text, field = self.data[key], self.name(key)
        value = parse_quantity(text, dimension, field)
        self.units[field] = split_quantity(text, field)[1]
        _check_rule(value, rule, field, text)
        return value

    def number(self, key: str, default: float, lo: float, hi: float, lo_open: bool,
               hi_open: bool = True) -> float:
        span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        value = self.data.get(key, default)
        ok = _is_number(value) and math.isfinite(value) and (value < hi if hi_open
                                                             else value <= hi)
        if not (ok and (value > lo if lo_open else value >= lo)):
            raise ProblemError(self.name(key), value, f"must be a finite number in {span}")
        return float(value)

    def string(self, key: str, choices: Sequence[str] = (), required: bool = True) -> str:
        if key not in self.data:
            if required:
                raise self.missing(key, _one_of(choices))
            return ""
        value = self.data[key]
        if not isinstance(value, str) or not value.strip() or (choices and value not in choices):
            raise ProblemError(self.name(key), value, f"must be {_one_of(choices)}")
        return value


def _one_of(choices: Sequence[str]) -> str:
    return f"one of {', '.join(map(repr, choices))}" if choices else "a non-empty string"


def _check_rule(value: float, rule: str, field: str, written: Any) -> None:
    bad = {">0": value <= 0, ">=0": value < 0, "!=0": value == 0, "": False}[rule]
    if bad:
        raise ProblemError(field, written, _RULES[rule])


def _hub_beams(top: _Table) -> HubBeamStructure:
    damping = top.number("damping_ratio", 0.0, 0.0, 1.0, lo_open=False)
    hub = top.table("hub", ("inertia",), required=True)
    hub_inertia = hub.quantity("inertia", "inertia", ">=0")
    t = top.table("beams", _BEAMS, required=True)
    if "count" not in t.data:
        raise t.missing("count", "an integer >= 1")
    count = t.data["count"]
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise ProblemError("beams.count", count, "must be an integer >= 1")
    root = t.quantity("root_radius", "length", ">=0")
    tip = t.quantity("tip_radius", "length", ">0")
    if tip <= root:
        raise ProblemError(
            "beams.tip_radius",
            t.data["tip_radius"],
            f"must be greater than beams.root_radius = {t.data['root_radius']!r} "
            "(the beam root must lie inside its tip)",
        )
    beams = BeamSpec(
        count=count,
        root_radius=root,
        tip_radius=tip,
        EI=_bending_stiffness(t),
        mass_per_length=t.quantity("mass_per_length", "mass_per_length", ">0"),
        tip_mass=t.quantity("tip_mass", "mass", ">=0"),
        tip_rotary_inertia=t.quantity("tip_rotary_inertia", "inertia", ">=0", False) or 0.0,
    )
    ratio = beams.tip_mass / beams.mass
    if ratio > MAX_TIP_MASS_RATIO:
        raise ProblemError(
            "beams.tip_mass", t.data["tip_mass"],
            f"is {ratio:.3g} times the beam's own mass; at most {MAX_TIP_MASS_RATIO:g} (beyond, "
            "the beam's modes are lost in rounding next to the tip mass in double precision)")
    return HubBeamStructure(hub_inertia=hub_inertia, beams=beams, damping_ratio=damping)


def _bending_stiffness(t: _Table) -> float:
    """``EI`` given directly, or as ``modulus * area_moment`` (exactly one of the two forms)."""
    has = {key: key in t.data for key in ("EI", "modulus", "area_moment")}
    either = "give either EI, or both modulus and area_moment"
    if has["EI"]:
        if has["modulus"] or has["area_moment"]:
            other = "modulus" if has["modulus"] else "area_moment"
            raise ProblemError("beams.EI", t.data["EI"], f"{either}, not both (beams.{other})")
        return t.quantity("EI", "stiffness_EI", ">0")
    if not has["modulus"] and not has["area_moment"]:
        raise t.missing("EI", either)
    if not has["area_moment"]:
        raise t.missing("area_moment", f"{either}: modulus needs area_moment (length^4)")
    if not has["modulus"]:
        raise t.missing("modulus", f"{either}: area_moment needs modulus (force/length^2)")
    return t.quantity("modulus", "pressure", ">0") * t.quantity("area_moment", "area_moment", ">0")


def _numbers(values: Any) -> bool:
    return isinstance(values, list) and all(_is_number(x) and math.isfinite(x) for x in values)


def _array(t: _Table, key: str, n: int | None = None) -> np.ndarray:
    """A square matrix (``n is None``) or a vector of length ``n``, of finite numbers."""
    what = "a square matrix of finite numbers" if n is None else f"a list of {n} finite numbers"
    if key not in t.data:
        raise t.missing(key, what)
    value = t.data[key]
    rows = value if n is None and isinstance(value, list) and value else [value]
    if not all(_numbers(r) and len(r) == len(rows if n is None else r) for r in rows):
        raise ProblemError(t.name(key), value, f"must be {what}")
    if n is not None and len(value) != n:
        raise ProblemError(t.name(key), value, f"must have length n = {n}, the size of lumped.mass")
    return np.array(value, dtype=float)


def _scaled(t: _Table, key: str, factor: float, dimension: str) -> np.ndarray:
    """The matrix ``t[key]`` times its unit's SI ``factor``, every entry's magnitude checked."""
    a = _array(t, key)
    with np.errstate(over="ignore", under="ignore"):
        scaled = a * factor
    for written, value in zip(a.ravel(), scaled.ravel(), strict=True):
        if written != 0.0:
            check_magnitude(float(value), DIMENSIONS[dimension].si, t.name(key), t.data[key])
    return scaled


def _positive_definite(mass: np.ndarray, written: Any) -> None:
    """Positive definiteness judged scale-free: on ``D^-1/2 M D^-1/2`` with ``D = diag(M)``.

    ``[[1e6, 0], [0, 1e-6]]`` is positive definite (its scaled form is the identity), which an
    eigenvalue test relative to the largest entry would deny.
    """
    d = np.diag(mass)
    if np.any(d <= 0):
        i = int(np.argmin(d))
        raise ProblemError("lumped.mass", written, f"must be positive definite; its diagonal "
                           f"entry ({i + 1}, {i + 1}) is {d[i]:.6g} <= 0")
    s = 1.0 / np.sqrt(d)
    w = np.linalg.eigvalsh(mass * s[:, None] * s[None, :])
    if w.min() <= _ZERO_TOL * w.max():
        raise ProblemError("lumped.mass", written, "must be positive definite (after scaling "
                           f"by its diagonal, its smallest eigenvalue is {w.min():.3g})")


def _symmetric(a: np.ndarray, field: str, written: Any) -> None:
    if not np.allclose(a, a.T, rtol=0.0, atol=_ZERO_TOL * float(np.max(np.abs(a)))):
        raise ProblemError(field, written, "must be symmetric")


def _rigid_mode(mass: np.ndarray, stiffness: np.ndarray, written: Any) -> np.ndarray:
    """The one rigid mode ``r`` (``K r = 0``, unit norm); errors if not PSD or not one mode."""
    chol = np.linalg.cholesky(mass)
    a = np.linalg.solve(chol, np.linalg.solve(chol, stiffness).T)
    w, v = np.linalg.eigh(0.5 * (a + a.T))
    tol = _ZERO_TOL * float(np.max(np.abs(w)))
    if np.any(w < -tol):
        raise ProblemError("lumped.stiffness", written, "must be positive semidefinite")
    zero = np.flatnonzero(np.abs(w) <= tol)
    if zero.size != 1:
        raise ProblemError(
            "lumped.stiffness",
            written,
            f"must have exactly one rigid mode (one zero eigenvalue); it has {zero.size}",
        )
    r = np.linalg.solve(chol.T, v[:, zero[0]])
    return r / (np.linalg.norm(r) * np.sign(r[np.argmax(np.abs(r))]))


def _lumped(top: _Table) -> LumpedStructure:
    t = top.table("lumped", _LUMPED, required=True)
    coordinate = t.string("coordinate", COORDINATES)
    rotation = coordinate == "rotation"
    mass_unit = t.string("mass_unit")
    stiffness_unit = t.string("stiffness_unit")
    mass_dim = "inertia" if rotation else "mass"
    mass = _scaled(t, "mass", _unit_factor(mass_unit, mass_dim, "lumped.mass_unit"), mass_dim)
    t.units["lumped.mass_unit"] = mass_unit.strip()
    n = mass.shape[0]
    _symmetric(mass, "lumped.mass", t.data["mass"])
    _positive_definite(mass, t.data["mass"])
    stiffness = _array(t, "stiffness")  # the size first, then the units
    if stiffness.shape != mass.shape:
        raise ProblemError(
            "lumped.stiffness",
            t.data["stiffness"],
            f"must be {n}x{n}, the size of lumped.mass; it is {len(stiffness)}x{len(stiffness)}",
        )
    kind = "rotational_stiffness" if rotation else "translational_stiffness"
    stiffness = _scaled(t, "stiffness", _unit_factor(stiffness_unit, kind,
                                                     "lumped.stiffness_unit"), kind)
    _symmetric(stiffness, "lumped.stiffness", t.data["stiffness"])
    r = _rigid_mode(mass, stiffness, t.data["stiffness"])
    b, c = _array(t, "input", n), _array(t, "output", n)
    for key, vec in (("input", b), ("output", c)):
        if abs(float(vec @ r)) <= _ZERO_TOL * float(np.linalg.norm(vec)) or not vec.any():
            what = "controllable" if key == "input" else "observed"
            raise ProblemError(
                t.name(key),
                t.data[key],
                f"the rigid mode r = {np.round(r, 6).tolist()} must be {what} ({key} . r != 0)",
            )
    return LumpedStructure(
        mass=mass,
        stiffness=stiffness,
        input=b,
        output=c,
        coordinate=coordinate,
        damping_ratio=t.number("damping_ratio", 0.0, 0.0, 1.0, lo_open=False),
    )


def _maneuver(top: _Table, coordinate: str) -> Maneuver:
    keys, dims = _MANEUVER[coordinate]
    other = "translation" if coordinate == "rotation" else "rotation"
    hints = {key: f"{key!r} is for {other} problems" for key in _MANEUVER[other][0]}
    t = top.table("maneuver", (*keys, "alpha"), required=True, hints=hints)
    values: dict[str, Any] = {}
    for attr, key, dim, rule in zip(_MANEUVER_ATTRS, keys, dims, _MANEUVER_RULES, strict=True):
        value = t.quantity(key, dim, rule, required=attr in ("angle", "torque_limit"))
        if value is not None:
            values[attr] = value
    values["alpha"] = t.number("alpha", 0.2, 0.0, 0.25, lo_open=False, hi_open=False)
    return Maneuver(**values)


def _experiment(top: _Table, coordinate: str) -> Experiment:
    t = top.table("experiment", (*_EXPERIMENT, "damping_ratio"), required=False)
    defaults = Experiment()
    values: dict[str, Any] = {}
    for key, (rot, trans, rule) in _EXPERIMENT.items():
        value = t.quantity(key, rot if coordinate == "rotation" else trans, rule, False)
        values[key] = getattr(defaults, key) if value is None else value
    values["damping_ratio"] = (t.number("damping_ratio", 0.0, 0.0, 1.0, lo_open=False)
                               if "damping_ratio" in t.data else None)
    for cutoff, rate in _NYQUIST:
        if values[cutoff] >= values[rate] / 2.0:
            unit = t.units.get(f"experiment.{cutoff}", "Hz")
            nyquist = to_display(values[rate] / 2.0, unit)
            raise ProblemError(
                f"experiment.{cutoff}",
                t.data.get(cutoff, f"{values[cutoff]:g} Hz (default)"),
                f"must be below the Nyquist frequency {rate}/2 = {nyquist:g} {unit} "
                f"({rate} = {t.data.get(rate, f'{values[rate]:g} Hz (default)')!r})",
            )
    ratio = values["gauge_sample_rate"] / values["sample_rate"]
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        unit = t.units.get("experiment.sample_rate", "Hz")
        raise ProblemError(
            "experiment.gauge_sample_rate",
            t.data.get("gauge_sample_rate", f"{values['gauge_sample_rate']:g} Hz (default)"),
            "must be an integer multiple (>= 1) of experiment.sample_rate = "
            f"{to_display(values['sample_rate'], unit):g} {unit} (the gauges are read a whole "
            "number of times per control period)",
        )
    duration = values["duration"]
    points = duration * max(values["sample_rate"], 1.0 / IDEAL_OUTPUT_STEP)
    if points > MAX_RUN_POINTS:
        longest = MAX_RUN_POINTS / max(values["sample_rate"], 1.0 / IDEAL_OUTPUT_STEP)
        raise ProblemError(
            "experiment.duration",
            t.data.get("duration"),
            f"a run this long has {points:.3g} points on its time grid (control samples, or "
            f"the ideal run's outputs every {IDEAL_OUTPUT_STEP:g} s); at most "
            f"{MAX_RUN_POINTS:g} are allowed: duration <= {longest:g} s",
        )
    return Experiment(**values)


_TUNING = {  # key -> (dimension for rotation, for translation, rule)
    "max_overshoot": ("angle", "length", ">=0"),
    "max_settling": ("time", "time", ">0"),
    "max_saturation": ("time", "time", ">=0"),
    "max_mu": ("angular_rate", "velocity", ">=0"),
}


def _tuning(top: _Table, coordinate: str) -> Tuning:
    t = top.table("tuning", ("objective", "min_stability_margin", *_TUNING), required=False)
    values: dict[str, Any] = {}
    if "objective" in t.data:
        values["objective"] = t.string("objective", TUNING_OBJECTIVES)
    for key, (rot, trans, rule) in _TUNING.items():
        values[key] = t.quantity(key, rot if coordinate == "rotation" else trans, rule, False)
    values["min_stability_margin"] = t.number("min_stability_margin", 1e-3, 0.0, 1.0,
                                              lo_open=False)
    return Tuning(**values)


def _check(top: _Table, structure: HubBeamStructure) -> None:
    t = top.table("check", ("total_inertia", "rel_tol"), required=False)
    total = t.quantity("total_inertia", "inertia", ">0", required=False)
    rel_tol = t.number("rel_tol", 1e-3, 0.0, 1.0, lo_open=True)
    if total is None:
        return
    diff = abs(structure.total_inertia - total) / total
    if diff > rel_tol:
        unit = t.units["check.total_inertia"]

        def show(value: float) -> str:
            return f"{to_display(value, unit):.6g} {unit}"

        raise ProblemError(
            "check.total_inertia",
            t.data["total_inertia"],
            f"must equal hub + appendages within rel_tol = {rel_tol:g}; computed: hub "
            f"{show(structure.hub_inertia)} + appendages {show(structure.appendage_inertia)} = "
            f"total {show(structure.total_inertia)} (relative difference {diff:.3g})",
        )


def _display_units(units: dict[str, str], coordinate: str) -> DisplayUnits:
    def first(*fields: str, default: str) -> str:
        return next((units[f] for f in fields if f in units), default)

    d = DisplayUnits()
    mass_unit = ("lumped.mass_unit",) if coordinate == "translation" else ()
    return DisplayUnits(
        length=first("beams.root_radius", default=d.length),
        inertia=first(
            "hub.inertia", "design.inertia", "design.mass", "lumped.mass_unit", default=d.inertia
        ),
        torque=first("maneuver.torque_limit", "maneuver.force_limit", default=d.torque),
        angle=first("maneuver.angle", "maneuver.displacement", default=d.angle),
        mass=first("beams.tip_mass", *mass_unit, default=d.mass),
    )


def _parse(data: Any, source: str | Path | None) -> Problem | RigidBodyProblem:
    units: dict[str, str] = {}
    top = _Table(data, "", _TOP, units)
    name = top.string("name")
    kind = top.string("kind", KINDS)
    if kind == "rigid-body":
        return _rigid_body_problem(top, name, units, source)
    if "body" in data:
        raise ProblemError("body", data["body"], f"not allowed for kind = {kind!r} (it "
                           "belongs to kind = 'rigid-body')")
    for key in _NOT_FOR[kind]:
        if key in data:
            where = "; put it in [lumped]" if key == "damping_ratio" else ""
            other = "lumped" if kind == "hub-beams" else "hub-beams"
            msg = f"not allowed for kind = {kind!r} (it belongs to kind = {other!r}){where}"
            raise ProblemError(key, data[key], msg)
    if kind == "hub-beams":
        structure: HubBeamStructure | LumpedStructure = _hub_beams(top)
        coordinate = "rotation"
    else:
        structure = _lumped(top)
        coordinate = structure.coordinate
    maneuver = _maneuver(top, coordinate)
    design_key, design_dim = _DESIGN[coordinate]
    design = top.table("design", (design_key,), required=False)
    design_model = DesignModel(design.quantity(design_key, design_dim, ">0", required=False))
    experiment = _experiment(top, coordinate)
    unc = top.table("uncertainty", _UNCERTAINTY, required=False)
    uncertainty = Uncertainty(**{k: unc.number(k, 0.0, 0.0, 1.0, False) for k in _UNCERTAINTY})
    tuning = _tuning(top, coordinate)
    if isinstance(structure, HubBeamStructure):
        _check(top, structure)
    return Problem(
        name=name,
        structure=structure,
        maneuver=maneuver,
        design=design_model,
        experiment=experiment,
        description=top.string("description", required=False),
        units=_display_units(units, coordinate),
        source=None if source is None else Path(source),
        uncertainty=uncertainty,
        tuning=tuning,
    )


# --------------------------------------------------------------------------------------------
# kind = "rigid-body"

_RIGID_TOP = ("name", "kind", "description", "body", "maneuver")
_MAX_ATTITUDE_ANGLE = 2.0 * math.pi  # 360 deg: larger angles repeat the same attitudes
_UNIT_NORM_TOL = 1e-6


def _vector(t: _Table, key: str, n: int, what: str) -> np.ndarray:
    if key not in t.data:
        raise t.missing(key, what)
    value = t.data[key]
    if not (_numbers(value) and len(value) == n):
        raise ProblemError(t.name(key), value, f"must be {what}")
    return np.array(value, dtype=float)


def _attitude(t: _Table, key: str, required: bool) -> np.ndarray | None:
    """A unit quaternion (scalar first) from ``{axis, angle}`` or ``{quaternion}``."""
    if key not in t.data and not required:
        return None
    a = t.table(key, ("axis", "angle", "quaternion"), required=True)
    if "quaternion" in a.data:
        for other in ("axis", "angle"):
            if other in a.data:
                raise ProblemError(a.name(other), a.data[other], "give either quaternion or "
                                   "axis and angle, not both")
        q = _vector(a, "quaternion", 4, "a list of 4 finite numbers [q0, q1, q2, q3] (scalar "
                    "first)")
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > _UNIT_NORM_TOL:
            raise ProblemError(a.name("quaternion"), a.data["quaternion"], f"must have unit "
                               f"norm within {_UNIT_NORM_TOL:g}; its norm is {norm:.9g}")
        return q / norm
    either = "give axis and angle, or quaternion"
    if "angle" not in a.data and "axis" not in a.data:
        raise a.missing("axis", either)
    axis = _vector(a, "axis", 3, "a list of 3 finite numbers, not all zero (the Euler axis)")
    n = float(np.linalg.norm(axis))
    if not n > 0 or not math.isfinite(n):
        raise ProblemError(a.name("axis"), a.data["axis"], "must be a nonzero vector of 3 "
                           "finite numbers (the Euler axis)")
    angle = a.quantity("angle", "angle")
    if abs(angle) > _MAX_ATTITUDE_ANGLE * (1 + 1e-12):
        raise ProblemError(a.name("angle"), a.data["angle"], "must be within +-360 deg (larger "
                           "angles repeat the same attitudes)")
    return np.array([math.cos(angle / 2), *(axis / n * math.sin(angle / 2))])


def _rigid_inertia(t: _Table) -> np.ndarray:
    unit = t.string("inertia_unit")
    factor = _unit_factor(unit, "inertia", "body.inertia_unit")
    t.units["body.inertia_unit"] = unit.strip()
    if "inertia" not in t.data:
        raise t.missing("inertia", "3 principal moments or a 3x3 matrix of finite numbers")
    value = t.data["inertia"]
    what = "3 principal moments [I1, I2, I3] or a 3x3 matrix of finite numbers"
    if _numbers(value) and len(value) == 3:
        J = np.diag(np.array(value, dtype=float))
    elif isinstance(value, list) and len(value) == 3 and all(
            _numbers(r) and len(r) == 3 for r in value):
        J = np.array(value, dtype=float)
    else:
        raise ProblemError("body.inertia", value, f"must be {what}")
    with np.errstate(over="ignore", under="ignore"):
        J = J * factor
    for x in J.ravel():
        if x != 0.0:
            check_magnitude(float(x), DIMENSIONS["inertia"].si, "body.inertia", value)
    scale = float(np.max(np.abs(J)))
    if not np.allclose(J, J.T, rtol=0.0, atol=_ZERO_TOL * scale):
        raise ProblemError("body.inertia", value, "must be symmetric")
    J = 0.5 * (J + J.T)
    w = np.linalg.eigvalsh(J / scale)
    if w.min() <= _ZERO_TOL:
        raise ProblemError("body.inertia", value, "must be positive definite (its smallest "
                           f"principal moment is {w.min() * scale:.6g} kg m^2)")
    if w[2] > (w[0] + w[1]) * (1 + 1e-9):
        raise ProblemError("body.inertia", value, "is not a rigid body's: its principal "
                           f"moments {np.round(w * scale, 6).tolist()} kg m^2 break the triangle "
                           "inequality (the largest exceeds the sum of the other two)")
    return J


def _rigid_torques(t: _Table) -> np.ndarray:
    what = "a torque > 0, e.g. '50 N*m', or a list of three of them"
    if "torque_limit" not in t.data:
        raise t.missing("torque_limit", what)
    value = t.data["torque_limit"]
    if isinstance(value, list):
        if len(value) != 3:
            raise ProblemError("body.torque_limit", value, f"must be {what}")
        texts, names = value, [f"body.torque_limit[{i}]" for i in range(3)]
    else:
        texts, names = [value] * 3, ["body.torque_limit"] * 3
    out = []
    for text, name in zip(texts, names, strict=True):
        u = parse_quantity(text, "torque", name)
        _check_rule(u, ">0", name, text)
        out.append(u)
    t.units["body.torque_limit"] = split_quantity(texts[0], names[0])[1]
    return np.array(out)


def _rigid_body_problem(top: _Table, name: str, units: dict[str, str],
                        source: str | Path | None) -> RigidBodyProblem:
    for key in top.data:
        if key not in _RIGID_TOP:
            raise ProblemError(key, top.data[key], "not allowed for kind = 'rigid-body' "
                               f"(allowed: {', '.join(_RIGID_TOP)})")
    body = top.table("body", ("inertia", "inertia_unit", "torque_limit"), required=True)
    inertia = _rigid_inertia(body)
    torques = _rigid_torques(body)
    m = top.table("maneuver", ("start", "target"), required=True)
    start = _attitude(m, "start", required=False)
    start = np.array([1.0, 0.0, 0.0, 0.0]) if start is None else start
    target = _attitude(m, "target", required=True)
    if abs(float(start @ target)) >= 1.0 - 1e-15:
        raise ProblemError("maneuver.target", m.data["target"], "is the start attitude: "
                           "nothing to slew")
    angle_unit = units.get("maneuver.target.angle", units.get("maneuver.start.angle", "deg"))
    return RigidBodyProblem(
        name=name, inertia=inertia, torque_limit=torques, start=start, target=target,
        description=top.string("description", required=False),
        units=DisplayUnits(inertia=units["body.inertia_unit"],
                           torque=units["body.torque_limit"], angle=angle_unit),
        source=None if source is None else Path(source))


def parse_problem(
    data: Mapping[str, Any], source: str | Path | None = None
) -> Problem | RigidBodyProblem:
    """Validate a problem dictionary (as read from TOML) and convert it to SI.

    Parameters
    ----------
    data : mapping
        The parsed TOML document (see the module docstring for the format).
    source : str or Path, optional
        The file the data came from; named in errors and kept in :attr:`Problem.source`.

    Returns
    -------
    Problem or RigidBodyProblem
        The validated problem, SI units, angles in rad (a :class:`RigidBodyProblem` for
        ``kind = "rigid-body"``).

    Raises
    ------
    ProblemError
        On the first invalid, missing or unknown field.
    """
    try:
        return _parse(data, source)
    except ProblemError as exc:
        if exc.source is None and source is not None:
            raise exc.with_source(source) from None
        raise


def load_problem(path: str | Path) -> Problem | RigidBodyProblem:
    """Read and validate a TOML problem file.

    Parameters
    ----------
    path : str or Path
        The problem file.

    Returns
    -------
    Problem or RigidBodyProblem
        The validated problem, SI units, angles in rad; ``source`` is ``path`` (a
        :class:`RigidBodyProblem` for ``kind = "rigid-body"``).

    Raises
    ------
    ProblemError
        If the file is missing, not a regular file, larger than ``MAX_FILE_BYTES``, not UTF-8
        (a leading byte-order mark is accepted), not valid TOML, or any field is invalid.
    """
    path = Path(path)
    text = read_text_file(path, "problem file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError("", None, f"TOML syntax error: {exc}", path) from None
    except RecursionError:
        raise ProblemError("", None, "TOML nested too deeply (arrays or tables inside each "
                           "other); a problem file nests at most a matrix", path) from None
    return parse_problem(data, path)


def read_text_file(path: str | Path, what: str = "problem file",
                   max_bytes: int = MAX_FILE_BYTES) -> str:
    """The text of a short UTF-8 file (a problem file, a sweep spec), checked before it is read.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the messages (``"problem file"``, ``"sweep spec"``).
    max_bytes : int
        Largest size accepted.

    Returns
    -------
    str
        The text (a leading UTF-8 byte-order mark dropped).

    Raises
    ------
    ProblemError
        If the file is missing, not a regular file (a FIFO or a device such as /dev/zero would
        block or never end), larger than ``max_bytes`` or not UTF-8; the message names it.
    """
    path = Path(path)
    try:
        if not path.is_file():
            why = f"no such {what}" if not path.exists() else (
                f"not a regular file (a {what} is a short text file)")
            raise ProblemError("", None, why, path)
        with path.open("rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ProblemError("", None, f"cannot read {what}: {exc.strerror}", path) from None
    if len(raw) > max_bytes:
        raise ProblemError("", None, f"larger than {max_bytes // 1024} KiB; a {what} "
                           "is a short text file", path)
    try:
        return raw.decode("utf-8-sig")  # a byte-order mark, as some editors write, is dropped
    except UnicodeDecodeError as exc:
        raise ProblemError("", None, f"not a UTF-8 text file (byte {exc.start})", path) from None


def _si(value: Any, dimension: str) -> Any:
    """A number as the loader's text ``"<repr> <SI unit>"``; anything else as it is (the
    loader then refuses it with its own message)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return value
    return f"{float(value)!r} {DIMENSIONS[dimension].si}"


def _matrix(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def problem_data(problem: Problem) -> dict[str, Any]:
    """A :class:`~slewopt.problem.spec.Problem` as the data of a problem file, in SI units:
    :func:`parse_problem` of it gives the same problem (or the loader's error).

    Parameters
    ----------
    problem : Problem
        Any problem, e.g. one built with :func:`dataclasses.replace`.

    Returns
    -------
    dict
        Raw TOML-like data (numbers as ``"<value> <SI unit>"`` texts).
    """
    s, m = problem.structure, problem.maneuver
    data: dict[str, Any] = {"name": problem.name}
    if problem.description:
        data["description"] = problem.description
    if isinstance(s, HubBeamStructure):
        coordinate = "rotation"
        b = s.beams
        data.update(kind="hub-beams", damping_ratio=s.damping_ratio,
                    hub={"inertia": _si(s.hub_inertia, "inertia")})
        if not isinstance(b, BeamSpec):
            raise ProblemError("beams", b, "must be a BeamSpec")
        data["beams"] = {"count": b.count, "root_radius": _si(b.root_radius, "length"),
                         "tip_radius": _si(b.tip_radius, "length"),
                         "EI": _si(b.EI, "stiffness_EI"),
                         "mass_per_length": _si(b.mass_per_length, "mass_per_length"),
                         "tip_mass": _si(b.tip_mass, "mass"),
                         "tip_rotary_inertia": _si(b.tip_rotary_inertia, "inertia")}
    elif isinstance(s, LumpedStructure):
        coordinate = s.coordinate
        rotation = coordinate == "rotation"
        data.update(kind="lumped", lumped={
            "coordinate": coordinate, "mass": _matrix(s.mass),
            "mass_unit": DIMENSIONS["inertia" if rotation else "mass"].si,
            "stiffness": _matrix(s.stiffness),
            "stiffness_unit": DIMENSIONS["rotational_stiffness" if rotation
                                         else "translational_stiffness"].si,
            "input": _matrix(s.input), "output": _matrix(s.output),
            "damping_ratio": s.damping_ratio})
    else:
        raise ProblemError("structure", type(s).__name__,
                           "must be a HubBeamStructure or a LumpedStructure")
    if coordinate not in _MANEUVER:
        raise ProblemError("lumped.coordinate", coordinate, f"must be {_one_of(COORDINATES)}")
    keys, dims = _MANEUVER[coordinate]
    man: dict[str, Any] = {}
    for attr, key, dim in zip(_MANEUVER_ATTRS, keys, dims, strict=True):
        value = getattr(m, attr)
        if value is not None:
            man[key] = _si(value, dim)
    man["alpha"] = m.alpha
    data["maneuver"] = man
    if problem.design.inertia is not None:
        key, dim = _DESIGN[coordinate]
        data["design"] = {key: _si(problem.design.inertia, dim)}
    e = problem.experiment
    exp = {key: _si(getattr(e, key), dim[0] if coordinate == "rotation" else dim[1])
           for key, dim in _EXPERIMENT.items()}
    if e.damping_ratio is not None:
        exp["damping_ratio"] = e.damping_ratio
    data["experiment"] = exp
    data["uncertainty"] = {k: getattr(problem.uncertainty, k) for k in _UNCERTAINTY}
    t = problem.tuning
    tun: dict[str, Any] = {"objective": t.objective,
                           "min_stability_margin": t.min_stability_margin}
    for key, (rot, trans, _) in _TUNING.items():
        value = getattr(t, key)
        if value is not None:
            tun[key] = _si(value, rot if coordinate == "rotation" else trans)
    data["tuning"] = tun
    return data


def check_problem(problem: Any, name: str = "problem") -> Problem:
    """Validate a :class:`~slewopt.problem.spec.Problem` object (one built or changed in
    Python, e.g. by :func:`dataclasses.replace`) with the loader's own checks, in SI.

    Parameters
    ----------
    problem : Problem
        The problem.
    name : str
        The argument that gave it, for the message.

    Returns
    -------
    Problem
        ``problem`` itself.

    Raises
    ------
    ProblemError
        Naming the argument, the field, its value (in SI) and what the loader allows.
    """
    if not isinstance(problem, Problem):
        raise ProblemError("", None, f"must be a Problem, not {type(problem).__name__}", name)
    try:
        parse_problem(problem_data(problem))
    except ProblemError as exc:
        raise ProblemError(exc.field, exc.value, f"{exc.allowed} (a Problem given in Python, "
                           "checked as the loader checks a file; values in SI)", name) from None
    return problem
