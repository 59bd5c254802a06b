"""Unit parsing for problem files: ``"<number> <unit>"`` text to SI magnitudes (angles in rad).

One :class:`pint.UnitRegistry` serves the whole package; it is created on first use (see
:func:`get_registry`) so that importing :mod:`slewopt` stays fast.

Every quantity must carry an explicit unit, also angles: pint treats ``rad`` as dimensionless, so
a bare ``"40"`` would otherwise silently be 40 rad. The physical kind of a field is one of the
names in :data:`DIMENSIONS`; a unit of another kind is an error.

Notes
-----
Pint's ``oz`` is the *mass* ounce. Junkins, Rahman & Bang (1991) write ``oz`` for the
ounce-*force*, so their inertia ``oz-in-s^2`` must be written ``"ozf*in*s^2"`` here; the error for
a wrong dimension says so when the text uses ``oz``. ``^`` is a power, as is ``**``.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING, Any, NamedTuple

from slewopt.problem.errors import ProblemError

if TYPE_CHECKING:
    import pint

__all__ = [
    "DIMENSIONS",
    "SI_MAGNITUDE_RANGE",
    "Dimension",
    "check_magnitude",
    "get_registry",
    "parse_quantity",
    "split_quantity",
    "to_display",
    "unit_factor",
]


class Dimension(NamedTuple):
    """A named physical kind of quantity.

    Attributes
    ----------
    si : str
        The internal (SI, rad) unit magnitudes are returned in.
    description : str
        Human-readable kind, for error messages.
    example : str
        An example quantity text, for error messages.
    radian_powers : tuple of int
        Allowed powers of the angle unit in the user's unit (pint cannot tell ``rad`` from 1, so
        angles are tracked separately): ``(1,)`` for angles, ``(0, -1)`` where "per radian" may be
        written or left implicit, ``(0,)`` otherwise.
    """

    si: str
    description: str
    example: str
    radian_powers: tuple[int, ...] = (0,)


#: The named kinds accepted by :func:`parse_quantity` and :func:`unit_factor`.
DIMENSIONS: dict[str, Dimension] = {
    "length": Dimension("m", "a length", "5.547 in"),
    "mass": Dimension("kg", "a mass", "0.15627 ozf*s^2/in"),
    "inertia": Dimension("kg*m^2", "an inertia (mass*length^2)", "8 ozf*in*s^2"),
    "torque": Dimension("N*m", "a torque (force*length)", "400 ozf*in"),
    "force": Dimension("N", "a force", "0.05 ozf"),
    "stiffness_EI": Dimension(
        "N*m^2", "a bending stiffness EI (force*length^2)", "131380 ozf*in^2"
    ),
    "pressure": Dimension("Pa", "a modulus (force/length^2)", "161.6e6 ozf/in^2"),
    "area_moment": Dimension("m^4", "an area moment (length^4)", "0.000813 in^4"),
    "mass_per_length": Dimension("kg/m", "a mass per length", "0.003007 ozf*s^2/in^2"),
    "frequency": Dimension("Hz", "a frequency", "75 Hz"),
    "time": Dimension("s", "a time", "20 s"),
    "angle": Dimension("rad", "an angle", "40 deg", (1,)),
    "angular_rate": Dimension("rad/s", "an angular rate (angle/time)", "5 deg/s", (1,)),
    "velocity": Dimension("m/s", "a velocity (length/time)", "0.1 m/s"),
    "rotational_damping": Dimension(
        "N*m*s/rad", "a rotational damping (torque*time/angle)", "0.001 ozf*in*s/rad", (0, -1)
    ),
    "torque_rate": Dimension("N*m/s", "a torque rate (torque/time)", "4000 ozf*in/s"),
    "force_rate": Dimension("N/s", "a force rate (force/time)", "10 N/s"),
    "translational_damping": Dimension(
        "N*s/m", "a translational damping (force*time/length)", "0.1 N*s/m"
    ),
    "translational_stiffness": Dimension(
        "N/m", "a translational stiffness (force/length)", "1 N/m"
    ),
    "rotational_stiffness": Dimension(
        "N*m/rad", "a rotational stiffness (torque/angle)", "100 N*m/rad", (0, -1)
    ),
}

_OZ_HINT = "the paper's 'oz' is ounce-force: write 'ozf' (e.g. 'ozf*in*s^2')"
_OZ_TOKEN = re.compile(r"(?<![A-Za-z_])oz(?![A-Za-z_])")
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
_NON_FINITE = re.compile(r"^\s*[+-]?(nan|inf|infinity)\b", re.IGNORECASE)

_registry: pint.UnitRegistry | None = None

#: Magnitudes slewopt computes with, in SI: a nonzero value outside ``[lo, hi]`` is refused,
#: because products of a few such values (frequencies, energies, matrix entries) would
#: overflow or underflow double precision.
SI_MAGNITUDE_RANGE = (1e-30, 1e30)


def check_magnitude(value_si: float, si_unit: str, field: str, written: Any) -> None:
    """Refuse a non-finite SI value, or a nonzero one outside :data:`SI_MAGNITUDE_RANGE`.

    Parameters
    ----------
    value_si : float
        The converted value.
    si_unit : str
        Its SI unit, for the message.
    field : str
        Dotted field name, for errors.
    written : object
        The value as the user wrote it, for errors.

    Raises
    ------
    ProblemError
        If ``value_si`` is not finite (it overflowed on conversion) or is too large or small.
    """
    lo, hi = SI_MAGNITUDE_RANGE
    size = abs(value_si)
    if math.isfinite(value_si) and (size == 0.0 or lo <= size <= hi):
        return
    shown = "overflows to infinity" if not math.isfinite(value_si) else f"is {value_si:.3g}"
    raise ProblemError(field, written, f"in SI it {shown} {si_unit}; allowed: 0 or a magnitude "
                       f"from {lo:g} to {hi:g} {si_unit}")


def get_registry() -> pint.UnitRegistry:
    """Return the package's unit registry, creating it on first use.

    pint's parsed definitions are cached in the user's cache folder (``cache_folder=":auto:"``:
    about 1 s less per process start, which ``slewopt check`` and every sweep worker pay);
    where that folder cannot be used, the registry is built without the cache.

    Returns
    -------
    pint.UnitRegistry
        The one registry shared by all of :mod:`slewopt`.
    """
    global _registry
    if _registry is None:
        import pint

        try:
            _registry = pint.UnitRegistry(cache_folder=":auto:")
        except Exception:  # no usable cache folder (read-only home, a damaged cache file)
            _registry = pint.UnitRegistry()
    return _registry


def _dimension(dimension: str) -> Dimension:
    try:
        return DIMENSIONS[dimension]
    except KeyError:
        raise ValueError(
            f"unknown dimension {dimension!r}; known: {', '.join(DIMENSIONS)}"
        ) from None


def _allowed(dim: Dimension) -> str:
    return f"must be {dim.description} with an explicit unit, e.g. {dim.example!r}"


def _parse_units(unit: str, field: str, written: Any, dim: Dimension | None) -> pint.Unit:
    """Parse a bare unit expression or raise a :class:`ProblemError`."""
    import pint

    ureg = get_registry()
    expected = _allowed(dim) if dim is not None else "must be a unit expression, e.g. 'ozf*in'"
    try:
        return ureg.parse_units(unit)
    except pint.UndefinedUnitError as exc:
        names = exc.unit_names if isinstance(exc.unit_names, tuple | list) else [exc.unit_names]
        shown = ", ".join(repr(str(name)) for name in names)
        raise ProblemError(field, written, f"unknown unit {shown}; {expected}") from None
    except Exception:  # pint raises assorted syntax errors (tokenize, assertion, value...)
        raise ProblemError(field, written, f"cannot parse unit {unit!r}; {expected}") from None


def _radian_power(unit: pint.Unit) -> int | float:
    from pint.util import to_units_container

    _, root = get_registry().get_root_units(unit)
    return to_units_container(root).get("radian", 0)


def _factor(unit: str, dimension: str, field: str, written: Any) -> float:
    """SI magnitude of one ``unit``, after checking it is of kind ``dimension``."""
    dim = _dimension(dimension)
    ureg = get_registry()
    parsed = _parse_units(unit, field, written, dim)
    target = ureg.parse_units(dim.si)
    if parsed.dimensionality != target.dimensionality:
        msg = f"{_allowed(dim)}; {unit!r} is {parsed.dimensionality}"
        if _OZ_TOKEN.search(unit):
            msg += f"; {_OZ_HINT}"
        raise ProblemError(field, written, msg)
    power = _radian_power(parsed)
    if power not in dim.radian_powers:
        if dim.radian_powers == (1,):
            msg = f"{_allowed(dim)}; {unit!r} is not an angle unit"
        elif dimension == "frequency":
            msg = f"{_allowed(dim)}; write cycles per second ('Hz'): angular rates are ambiguous"
        else:
            msg = f"{_allowed(dim)}; {unit!r} has an angle unit where none belongs"
        raise ProblemError(field, written, msg)
    return float(ureg.Quantity(1.0, parsed).to(target).magnitude)


def split_quantity(text: Any, field: str, dimension: str | None = None) -> tuple[float, str]:
    """Split ``"<number> <unit>"`` into the number and the unit text, checking the form only.

    Parameters
    ----------
    text : str
        The quantity as written, e.g. ``"8 ozf*in*s^2"``.
    field : str
        Dotted field name, for errors.
    dimension : str, optional
        Kind of quantity expected, only used to give a helpful example in errors.

    Returns
    -------
    number : float
        The finite number as written (in the user's unit).
    unit : str
        The unit expression, stripped (e.g. ``"ozf*in*s^2"``).

    Raises
    ------
    ProblemError
        If ``text`` is not a string, is a bare number, or the number is missing or not finite.
    """
    dim = _dimension(dimension) if dimension is not None else None
    expected = _allowed(dim) if dim is not None else "must be '<number> <unit>', e.g. '5.547 in'"
    if isinstance(text, bool) or not isinstance(text, str):
        if isinstance(text, int | float):
            raise ProblemError(field, text, f"a bare number has no unit; {expected} (a string)")
        raise ProblemError(field, text, f"expected a string; {expected}")
    if _NON_FINITE.match(text):
        raise ProblemError(field, text, f"not a finite number; {expected}")
    match = _NUMBER.match(text)
    if match is None:
        raise ProblemError(field, text, f"cannot parse as '<number> <unit>'; {expected}")
    number, unit = float(match.group(1)), match.group(2)
    if not math.isfinite(number):
        raise ProblemError(field, text, f"not a finite number; {expected}")
    if not unit:
        raise ProblemError(field, text, f"missing unit; {expected}")
    return number, unit


def parse_quantity(text: str, dimension: str, field: str) -> float:
    """Parse ``"<number> <unit>"`` and return its SI magnitude (angles in rad).

    Parameters
    ----------
    text : str
        The quantity as written, e.g. ``"8 ozf*in*s^2"`` or ``"40 deg"``.
    dimension : str
        Expected kind, a key of :data:`DIMENSIONS` (``"length"``, ``"inertia"``, ...).
    field : str
        Dotted field name, for errors (e.g. ``"hub.inertia"``).

    Returns
    -------
    float
        The magnitude in the SI unit ``DIMENSIONS[dimension].si``.

    Raises
    ------
    ProblemError
        Bare number, unparseable text, unknown unit, wrong dimension, non-finite number, or an
        SI magnitude outside :data:`SI_MAGNITUDE_RANGE` (e.g. ``"1e308 kN*m"``).
    ValueError
        If ``dimension`` is not a known kind (a programming error, not a user error).

    Examples
    --------
    >>> round(parse_quantity("1 ozf*in*s^2", "inertia", "hub.inertia"), 12)
    0.007061551814
    """
    number, unit = split_quantity(text, field, dimension)
    value = number * _factor(unit, dimension, field, text)
    check_magnitude(value, _dimension(dimension).si, field, text)
    return value


def unit_factor(unit: str, dimension: str, field: str) -> float:
    """SI magnitude of one ``unit`` of kind ``dimension`` (for numbers given with a unit string).

    Parameters
    ----------
    unit : str
        A unit expression without a number, e.g. ``"ozf*s^2/in"``.
    dimension : str
        Expected kind, a key of :data:`DIMENSIONS`.
    field : str
        Dotted field name, for errors (e.g. ``"lumped.mass_unit"``).

    Returns
    -------
    float
        SI magnitude of one ``unit``.

    Raises
    ------
    ProblemError
        If ``unit`` is not a string, is empty, unknown, unparseable or of the wrong dimension.
    """
    expected = _allowed(_dimension(dimension))
    if not isinstance(unit, str):
        raise ProblemError(field, unit, f"expected a unit string; {expected}")
    if not unit.strip():
        raise ProblemError(field, unit, f"empty unit; {expected}")
    return _factor(unit.strip(), dimension, field, unit)


def to_display(value_si: float, unit: str) -> float:
    """Convert an SI magnitude (angles in rad) into ``unit``.

    Parameters
    ----------
    value_si : float
        Magnitude in the SI unit of ``unit``'s dimension (e.g. kg m^2 for ``"ozf*in*s^2"``).
    unit : str
        The target unit expression, e.g. one of :class:`~slewopt.problem.spec.DisplayUnits`.

    Returns
    -------
    float
        ``value_si`` expressed in ``unit``.

    Examples
    --------
    >>> round(to_display(0.6981317007977318, "deg"), 9)
    40.0
    """
    parsed = _parse_units(unit, "unit", unit, None)
    one = get_registry().Quantity(1.0, parsed).to_base_units().magnitude
    return float(value_si) / float(one)
