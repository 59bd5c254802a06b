"""Property-based fuzz of command lines (issue 15): cheap commands on the shipped problems with
flag values mutated to negative, zero, huge, infinite, NaN, garbage or missing. Every case
ends in exit 0 with valid JSON of finite numbers, or exit 2 with exactly one stderr line naming
a flag it was given; never a traceback or a warning, and a value no flag accepts is never
run."""

import contextlib
import io
import json
import math
import warnings
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slewopt.cli.main import main

REPO = Path(__file__).resolve().parents[2]
PROBLEMS = [str(REPO / "problems" / "tamu1991.toml"), str(REPO / "problems" / "two_mass.toml")]

BAD = ["-1", "0", "-0", "1e308", "1e400", "99999999999999999999", "inf", "-inf", "nan", "abc",
       "", "1,2", "0x10", "1.5", None]  # None: the value is missing


#: values no flag here accepts: a case with one of them must be refused, never run
ALWAYS_BAD = {"-1", "inf", "-inf", "nan", "abc", "", None}


def _values(good):
    return st.one_of(good.map(str), st.sampled_from(BAD))


MODES_FLAGS = {"--modes": _values(st.integers(1, 3)), "--elements": _values(st.integers(1, 6))}
SIM_FLAGS = {
    "--duration": _values(st.floats(0.2, 1.0).map(lambda v: round(v, 2))),
    "--modes": _values(st.integers(0, 2)),
    "--elements": _values(st.integers(1, 4)),
    "--band": _values(st.sampled_from([0.01, 0.02, 0.1, 0.5])),
    "--alpha": _values(st.sampled_from([0.0, 0.1, 0.2, 0.25])),
    "--umax": _values(st.sampled_from([0.5, 1.0, 200.0])),
    "--seed": _values(st.integers(0, 5)),
    "--damping": _values(st.sampled_from([0.0, 0.01, 0.5])),
    "--gains": _values(st.sampled_from(["3000,800,0", "1,1,0", "5,5,0", "600,800,1"])),
}


@st.composite
def command_lines(draw):
    kind = draw(st.sampled_from(["check", "modes", "simulate", "simulate"]))
    argv = [kind, draw(st.sampled_from(PROBLEMS))]
    given_flags = []
    if kind == "check":
        return [*argv, "--json"], given_flags, False
    flags = MODES_FLAGS if kind == "modes" else SIM_FLAGS
    if kind == "simulate":
        argv += ["--law", draw(st.sampled_from(["I", "II", "exact"])), "--duration", "0.3",
                 "--modes", "1", "--elements", "3"]  # cheap defaults the mutations override
    chosen = draw(st.lists(st.sampled_from(sorted(flags)), min_size=1, max_size=3,
                           unique=True))
    tail = []
    bad = False
    for flag in chosen:
        value = draw(flags[flag])
        bad = bad or value in ALWAYS_BAD
        given_flags.append(flag)
        tail += [flag] if value is None else [flag, value]
    # a missing value at the end, or followed by --json, is what a user gets wrong
    return [*argv, *tail, "--json"], given_flags, bad


def _finite(obj) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    return True


def _reject_constant(name):
    raise ValueError(f"non-finite JSON constant {name}")


@settings(max_examples=300, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(command_lines())
def test_command_lines_end_cleanly(case):
    argv, given_flags, bad = case
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
            warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning is a wrong run, not a result
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    out, err = out.getvalue(), err.getvalue()
    assert code in (0, 2), (argv, code, err)
    assert not (bad and code == 0), ("an invalid value was accepted", argv)
    if code == 0:
        data = json.loads(out, parse_constant=_reject_constant)
        assert isinstance(data, dict) and _finite(data), argv
        assert err == "", (argv, err)
    else:
        lines = err.strip().splitlines()
        assert len(lines) == 1, (argv, err)
        assert any(flag in lines[0] for flag in given_flags), (argv, err)
        assert "np.float64" not in lines[0] and "Traceback" not in err
