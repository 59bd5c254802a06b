"""Checks of the numbers a job is given, with messages naming the command-line flag (the
Python keyword is the flag without ``--``, dashes as underscores) and the value as typed."""

from __future__ import annotations

import contextlib
import functools
import inspect
import math
import numbers
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from slewopt.model import build_model
from slewopt.problem.spec import LumpedStructure, Problem

__all__ = ["MAX_DRAWS", "MAX_ELEMENTS", "MAX_FLEET", "MAX_GENERATIONS", "MAX_POPSIZE",
           "ArgumentError", "check_arguments", "check_draws", "check_elements", "check_fraction",
           "check_int", "check_positive",
           "fit_modes", "flag_names", "parse_pair", "stable_gains"]


def _shown(value) -> str:
    """``value`` as a person typed it (no numpy repr; a text or a bool as its repr, so
    ``'1'``, ``True`` and ``1`` read differently)."""
    if isinstance(value, bool | str) or not isinstance(value, numbers.Real):
        return repr(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    return f"{float(value):g}"


class ArgumentError(ValueError, TypeError):
    """An argument of a front-door job has the wrong type (a text where a number belongs, a
    bool, a list, None where none is allowed, a non-finite number): the message names the
    argument and the value as given. Both a ValueError and a TypeError."""


_F = TypeVar("_F", bound=Callable[..., Any])
_KINDS = {"int": "an integer", "float": "a number", "bool": "True or False",
          "str": "a text (str)"}


def _kind(annotation: Any) -> tuple[str | None, bool]:
    """The checked kind of a (string) annotation and whether None is allowed."""
    parts = [p.strip() for p in str(annotation).split("|")]
    optional = "None" in parts
    rest = [p for p in parts if p != "None"]
    kind = rest[0] if len(rest) == 1 and rest[0] in _KINDS else None
    return kind, optional


def _ok(kind: str, value: Any) -> bool:
    if kind == "bool":
        return isinstance(value, bool) or type(value).__name__ == "bool_"
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return False
    if kind == "int":
        return isinstance(value, numbers.Integral)
    if kind == "float":
        return isinstance(value, numbers.Real)
    return isinstance(value, str)


def check_arguments(fn: _F) -> _F:
    """Check the types of a front-door job's arguments from its annotations before it runs.

    An argument annotated ``int``, ``float``, ``bool`` or ``str`` (optionally ``| None``) must
    be one (an integer is a ``float``; a bool is not a number here); anything else raises
    :class:`ArgumentError` naming the function, the argument and the value as given (its
    repr). Ranges and choices stay the job's own checks, with the command-line flag's name.
    """
    sig = inspect.signature(fn)
    checks = {name: _kind(p.annotation) for name, p in sig.parameters.items()}
    checks = {k: v for k, v in checks.items() if v[0] is not None}

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            bound = sig.bind(*args, **kwargs)
        except TypeError as exc:
            raise ArgumentError(f"{fn.__name__}(): {exc}") from None
        for name, value in bound.arguments.items():
            if name not in checks:
                continue
            kind, optional = checks[name]
            if (value is None and optional) or _ok(kind, value):
                continue
            shown = repr(value)
            if len(shown) > 80:
                shown = shown[:77] + "..."
            raise ArgumentError(f"{fn.__name__}({name}={shown}): must be {_KINDS[kind]}"
                                f"{' or None' if optional else ''}, not "
                                f"{type(value).__name__}")
        return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def check_int(value, flag: str, lo: int, hi: int | None = None) -> int:
    """``value`` as an integer in ``[lo, hi]`` (``hi=None``: no upper bound), else ValueError."""
    ok = hasattr(value, "__index__") and not isinstance(value, bool)
    if ok:
        value = int(value)
        ok = value >= lo and (hi is None or value <= hi)
    if not ok:
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{flag} = {_shown(value)}: must be an integer {allowed}")
    return value


def check_positive(value, flag: str, unit: str = "", *, zero: bool = False) -> float:
    """``value`` as a finite number > 0 (``>= 0`` when ``zero``), else ValueError."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and (v >= 0 if zero else v > 0)):
        unit = f" [{unit}]" if unit else ""
        raise ValueError(f"{flag} = {_shown(value)}: must be a finite number "
                         f"{'>= 0' if zero else '> 0'}{unit}")
    return v


def check_fraction(value, flag: str) -> float:
    """``value`` as a fraction in (0, 1), else ValueError."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not 0 < v < 1:
        raise ValueError(f"{flag} = {_shown(value)}: must be a fraction in (0, 1) "
                         "(0.02 is a 2 % band)")
    return v


MAX_ELEMENTS = 400
"""Most finite elements per beam a job builds (the model's size grows with it)."""


def check_elements(elements) -> int:
    """``--elements`` as an integer in ``[1, MAX_ELEMENTS]``, else ValueError."""
    return check_int(elements, "--elements", 1, MAX_ELEMENTS)


MAX_DRAWS = 10_000
"""Most Monte Carlo draws one ``tune`` / ``validate`` flies (one batch in memory: the loop
keeps every draw's sampled history); more go through ``slewopt sweep``, in tasks."""

MAX_FLEET = 1024
"""Most plant draws of a fleet search (every candidate of a generation is flown on each)."""

MAX_POPSIZE = 200
"""Largest differential-evolution population per free parameter."""

MAX_GENERATIONS = 1000
"""Most differential-evolution generations."""


def check_draws(draws, flag: str = "--draws") -> int:
    """``--draws`` as an integer in ``[1, MAX_DRAWS]``, else a ValueError that says where more
    draws go."""
    try:
        return check_int(draws, flag, 1, MAX_DRAWS)
    except ValueError as exc:
        raise ValueError(f"{exc} (more draws: slewopt sweep with a [draws] table, run in "
                         "tasks)") from None


def fit_modes(problem: Problem, modes: int | None, default: int, elements: int,
              *, lowest: int = 0, flag: str = "--modes") -> int:
    """The flexible modes to keep: ``modes``, or ``min(default, what the model has)`` when not
    given; a given ``modes`` the model does not have is refused, naming the maximum."""
    lumped = isinstance(problem.structure, LumpedStructure)
    if not lumped:
        check_elements(elements)
    top = build_model(problem, elements).n_dof - 1
    if modes is None:
        return max(min(default, top), lowest)
    modes = check_int(modes, flag, lowest)
    if modes > top:
        why = (f"the lumped model of {problem.name} has {top} flexible mode"
               f"{'' if top == 1 else 's'}" if lumped else
               f"the model with --elements {elements} has {top}; more elements allow more")
        raise ValueError(f"{flag} = {modes}: must be an integer in [{lowest}, {top}] ({why})")
    return modes


@contextlib.contextmanager
def flag_names(**names: str) -> Iterator[None]:
    """Re-raise a library ValueError that starts with an internal name (a keyword of
    ``names``) with the command-line flag (its value) instead."""
    try:
        yield
    except ValueError as exc:
        text = str(exc)
        for internal, flag in names.items():
            if text.startswith(f"{internal} ="):
                raise ValueError(flag + text[len(internal):]) from None
        raise


def stable_gains(gains, flag: str, torque_unit: str, *, can_allow: bool = False) -> None:
    """Refuse gains (the problem's units) outside Eq 11's Lyapunov-stable region
    (``can_allow``: the job has ``allow_unstable``, ``--allow-unstable``; say so)."""
    g1, g2, g3 = gains
    bad = [f"g{i} = {_shown(v)} must be {need}" for i, (v, ok, need) in enumerate(
        ((g1, g1 >= 0, ">= 0"), (g2, g2 >= 0, ">= 0"), (g3, g3 > -4, "> -4")), 1) if not ok]
    if bad:
        raise ValueError(f"{flag} = {_shown(g1)},{_shown(g2)},{_shown(g3)} ({torque_unit}/rad, "
                         f"{torque_unit}*s/rad, -): outside the Lyapunov-stable region of Eq 11 "
                         f"({'; '.join(bad)})" + ("; --allow-unstable (allow_unstable=True in "
                                                  "Python) flies it anyway" if can_allow else ""))


def parse_pair(value, flag: str) -> tuple[float, float]:
    """Two numbers ``LO,HI`` (a text ``"LO,HI"`` or ``"LO HI"``, or a pair), finite."""
    parts = value.replace(",", " ").split() if isinstance(value, str) else value
    try:
        lo, hi = (float(v) for v in parts)
    except (TypeError, ValueError):
        raise ValueError(f"{flag} = {value!r}: must be two numbers LO,HI") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"{flag} = {value!r}: must be two finite numbers LO,HI")
    return lo, hi
