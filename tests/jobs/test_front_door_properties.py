"""Property: every argument of every front-door job replaced by a value of the wrong kind (a
text, a bool, a list, None where none is allowed, a table) or, for the numbers with a range,
by NaN, inf, a negative or a huge number, is refused with a ValueError (of the project's
ArgumentError or the job's own check) naming the argument and showing the value as given;
never an internal error, never a run."""

import inspect
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import slewopt
from slewopt.jobs.checks import ArgumentError

ROOT = Path(__file__).resolve().parents[2]
TWO_MASS = ROOT / "problems" / "two_mass.toml"
JOBS = {"min_time": slewopt.min_time, "compare": slewopt.compare, "simulate": slewopt.simulate,
        "tune": slewopt.tune, "validate": slewopt.validate, "frontier": slewopt.frontier,
        "surfaces": slewopt.surfaces}
FIRST = {"validate": ((TWO_MASS, "600,800,0"), {"law": "I"})}


def _typed_arguments():
    """(job, argument, kind, optional) of every argument checked by type."""
    out = []
    for name, fn in JOBS.items():
        for arg, p in inspect.signature(fn).parameters.items():
            parts = [x.strip() for x in str(p.annotation).split("|")]
            rest = [x for x in parts if x != "None"]
            if len(rest) == 1 and rest[0] in ("int", "float", "bool", "str"):
                out.append((name, arg, rest[0], "None" in parts))
    return out


TYPED = _typed_arguments()


def _wrong(kind, optional):
    """Values that are not of ``kind``."""
    texts = st.sampled_from(["1", "0.1", "1e9", "", "x", "nan"])
    values = [st.lists(st.integers(0, 3), max_size=2), st.dictionaries(st.just("a"),
                                                                       st.integers())]
    if kind != "bool":
        values.append(st.booleans())
    if kind != "str":
        values.append(texts)
    if kind in ("bool", "str"):
        values.append(st.floats(allow_nan=True))
    if kind == "int":
        values.append(st.sampled_from([1.5, 2.0, math.nan, math.inf]))
    if not optional:
        values.append(st.none())
    return st.one_of(values)


def call(job, arg, value):
    args, kwargs = FIRST.get(job, ((TWO_MASS,), {}))
    return JOBS[job](*args, **{**kwargs, arg: value})


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(TYPED).flatmap(
    lambda t: st.tuples(st.just(t), _wrong(t[2], t[3]))))
def test_a_value_of_the_wrong_kind_is_refused_naming_the_argument(case):
    (job, arg, _, _), value = case
    with pytest.raises(ArgumentError) as exc:
        call(job, arg, value)
    msg = str(exc.value)
    assert f"{job}({arg}=" in msg and "\n" not in msg
    shown = repr(value)
    assert shown[:60] in msg
    assert isinstance(exc.value, ValueError) and isinstance(exc.value, TypeError)


#: Numbers each job must refuse (NaN, inf, negative, huge), by its own checks, before any
#: computation: (job, argument) -> values.
BAD_NUMBERS = {
    ("min_time", "modes"): [-1, 10**30], ("min_time", "elements"): [-1, 0, 10**30],
    ("min_time", "mesh"): [-1, 10**30], ("min_time", "rate_limit"): [math.nan, -1.0, math.inf],
    ("compare", "alpha"): [math.nan, math.inf, -1.0, 1e30],
    ("compare", "mintime_modes"): [-2], ("compare", "level"): [math.nan, -1.0],
    ("compare", "robustness_points"): [-1, 10**30],
    ("simulate", "alpha"): [math.nan, -1.0, 1e30], ("simulate", "umax"): [math.nan, -1.0, 1e30],
    ("simulate", "seed"): [-1], ("simulate", "duration"): [math.nan, math.inf, -1.0, 1e30],
    ("simulate", "band"): [math.nan, -1.0, 1e30], ("simulate", "damping"): [math.nan, -1.0, 1e30],
    ("simulate", "elements"): [-1, 10**30], ("simulate", "modes"): [-1, 10**30],
    ("tune", "draws"): [-1, 0, 10**30], ("tune", "seed"): [-1],
    ("tune", "elements"): [-1, 10**30], ("tune", "popsize"): [-1, 10**30],
    ("tune", "generations"): [-1, 10**30], ("tune", "fleet"): [-1, 0, 10**30],
    ("validate", "draws"): [-1, 0, 10**30], ("validate", "seed"): [-1],
    ("validate", "duration"): [math.nan, -1.0, 1e30],
    ("frontier", "modes"): [-1, 10**30],
    ("surfaces", "grid"): [-1, 10**30], ("surfaces", "alpha_max"): [math.nan, -1.0, 1e30],
    ("surfaces", "mu_rate"): [math.nan, -1.0, math.inf],
}


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(sorted(BAD_NUMBERS, key=str)).flatmap(
    lambda k: st.tuples(st.just(k), st.sampled_from(BAD_NUMBERS[k]))))
def test_a_number_out_of_range_is_refused_naming_the_argument(case):
    (job, arg), value = case
    with pytest.raises(ValueError) as exc:
        call(job, arg, value)
    msg = str(exc.value)
    flag = "--" + arg.replace("_", "-")
    assert (flag in msg or f"{arg} =" in msg or f"{arg}=" in msg) and "\n" not in msg, msg
    shown = {math.nan: "nan", math.inf: "inf"}.get(value, None)
    if shown is None:
        shown = f"{value:g}" if isinstance(value, float) else str(value)
    assert shown in msg, msg
