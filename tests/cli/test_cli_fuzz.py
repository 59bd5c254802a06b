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



def _run(argv, stage=None):
    """Exit code, stdout and stderr lines of one command line (lines starting with
    ``[stage] `` are progress and left out); warnings are errors (an overflow warning is a
    wrong run, not a result)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
            warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    lines = err.getvalue().strip().splitlines()
    if stage is not None:
        lines = [s for s in lines if not s.startswith(f"[{stage}] ")]
    return code, out.getvalue(), lines


def _outcome(argv, given_flags, bad, code, out, lines):
    """Exit 0 with one JSON object on stdout and nothing on stderr (returned), or exit 2 with
    one stderr line naming a given flag (``None``); never an invalid value accepted."""
    assert code in (0, 2), (argv, code, lines)
    assert not (bad and code == 0), ("an invalid value was accepted", argv)
    if code == 0:
        data = json.loads(out, parse_constant=_reject_constant)  # stdout: JSON only
        assert isinstance(data, dict) and lines == [], (argv, lines)
        return data
    assert out == "" and len(lines) == 1, (argv, lines)
    assert any(flag in lines[0] for flag in given_flags), (argv, lines)
    assert "np.float64" not in lines[0] and "Traceback" not in lines[0]
    return None

@settings(max_examples=300, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(command_lines())
def test_command_lines_end_cleanly(case):
    argv, given_flags, bad = case
    data = _outcome(argv, given_flags, bad, *_run(argv))
    assert data is None or _finite(data), argv


# --- compare and mintime (cheap settings; their stage lines go to stderr) ---------------------

TWO_MASS = PROBLEMS[1]
MINTIME_FLAGS = {
    "--modes": _values(st.integers(0, 2)),
    "--elements": _values(st.integers(1, 4)),
    "--method": st.sampled_from(["auto", "costate", "collocation", "newton", "", None]),
    "--transcription": st.sampled_from(["trapezoidal", "hermite-simpson", "radau", "euler",
                                        None]),
    "--mesh": _values(st.sampled_from([2, 10, 30])),
    "--model": st.sampled_from(["fe", "exact", "ritz", None]),
}
COMPARE_FLAGS = {
    "--modes": _values(st.integers(1, 2)),
    "--alpha": _values(st.sampled_from([0.0, 0.1, 0.25, 0.3])),
    "--level": _values(st.sampled_from([1e-3, 0.1])),
    "--mintime-modes": _values(st.integers(-1, 1)),
    "--robustness-points": _values(st.integers(2, 4)),
}
#: a value some flag accepts although ALWAYS_BAD holds it
ACCEPTED = {("--mintime-modes", "-1")}


@st.composite
def solver_command_lines(draw):
    kind = draw(st.sampled_from(["mintime", "mintime", "mintime", "compare"]))
    if kind == "mintime":
        problem = draw(st.sampled_from(PROBLEMS))
        argv = ["mintime", problem, "--modes", "1", "--elements", "3"]
        flags = dict(MINTIME_FLAGS)
        # a rate limit in the problem's torque (ozf*in) or force (N) unit per s
        rate = ["4000", "20000"] if problem == PROBLEMS[0] else ["2", "10"]
        flags["--rate-limit"] = st.one_of(st.sampled_from(rate), st.sampled_from(BAD))
    else:
        argv = ["compare", TWO_MASS, "--modes", "1", "--mintime-modes", "-1",
                "--robustness-points", "3"]
        flags = COMPARE_FLAGS
    chosen = draw(st.lists(st.sampled_from(sorted(flags)), min_size=1, max_size=3, unique=True))
    if kind == "compare" and len(chosen) == 1:  # a valid compare costs seconds: mostly mutate
        chosen.append(draw(st.sampled_from(sorted(set(flags) - set(chosen)))))
    tail, bad = [], False
    for flag in chosen:
        value = draw(flags[flag])
        bad = bad or (value in ALWAYS_BAD and (flag, value) not in ACCEPTED)
        tail += [flag] if value is None else [flag, value]
    return [*argv, *tail, "--json"], chosen, bad, kind


@settings(max_examples=50, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(solver_command_lines())
def test_compare_and_mintime_command_lines_end_cleanly(case):
    argv, given_flags, bad, kind = case
    data = _outcome(argv, given_flags, bad, *_run(argv, kind))
    if data is not None:
        assert _finite(data), argv
        if kind == "mintime":
            assert data["tf"] >= data["tf_rigid"] * (1 - 1e-9)  # never below the lower bound


# --- tune (a fleet of a few draws, one generation of four candidates) -------------------------

TUNE_FLAGS = {
    "--fleet": _values(st.integers(1, 3)),
    "--quantile": _values(st.sampled_from([0.5, 0.9, 0.95, 1.0])),
    "--chance": _values(st.sampled_from([0.5, 0.9, 1.0])),
    "--max-overshoot": _values(st.sampled_from([0.01, 0.5])),
    "--max-settling": _values(st.sampled_from([1.0, 2.5])),
    "--alpha": _values(st.sampled_from([0.0, 0.1, 0.25])),
    "--ref-umax": _values(st.sampled_from([0.5, 1.0, 2.0])),
    "--umax": _values(st.sampled_from([0.5, 1.0])),  # the old spelling: always refused
    "--seed": _values(st.integers(0, 3)),
    "--draws": _values(st.integers(1, 4)),
    "--popsize": _values(st.integers(1, 2)),
}


@st.composite
def tune_command_lines(draw):
    argv = ["tune", TWO_MASS, "--law", draw(st.sampled_from(["I", "II"])), "--popsize", "2",
            "--generations", "1", "--draws", "3", "--duration", "3", "--modes", "1"]
    chosen = draw(st.lists(st.sampled_from(sorted(TUNE_FLAGS)), min_size=1, max_size=3,
                           unique=True))
    tail, bad = [], False
    for flag in chosen:
        value = draw(TUNE_FLAGS[flag])
        bad = bad or value in ALWAYS_BAD or flag == "--umax"
        tail += [flag] if value is None else [flag, value]
    if "--chance" in chosen and "--fleet" not in chosen:
        tail += ["--fleet", "2"]  # a chance without a fleet is refused: test the value instead
    return [*argv, *tail, "--json"], chosen, bad


@settings(max_examples=30, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(tune_command_lines())
def test_tune_command_lines_end_cleanly(case):
    argv, given_flags, bad = case
    # a --chance drawn alone comes with --fleet 2 (see tune_command_lines): it may be named
    data = _outcome(argv, [*given_flags, "--fleet"], bad, *_run(argv, "tune"))
    if data is not None:
        assert data["law"] in ("I", "II") and len(data["gains"]) == 3, argv
