"""Property-based fuzzing of the shipped problem files through ``slewopt check`` and ``modes``.

Each case mutates one to three fields of a shipped problem file (a value replaced by a number, a
string with or without a unit, a table, a list, a boolean; a quantity scaled by a power of ten
in its own unit; a key deleted; an unknown key added)
and runs ``slewopt check --json`` on it, and ``slewopt modes`` on what ``check`` accepts. Every
case must end in exit 0 with finite numbers, or exit 2 with exactly one line on stderr that names
the offending field: never a traceback, a non-finite number or a silently accepted bad value.
"""

import copy
import json
import math
import re
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slewopt.cli.main import main

REPO = Path(__file__).resolve().parents[2]
FILES = {name: tomllib.loads((REPO / "problems" / f"{name}.toml").read_text())
         for name in ("tamu1991", "two_mass")}

_UNITS = ["in", "m", "deg", "rad", "s", "Hz", "ozf*in", "N*m", "kg", "ozf*in*s^2", "kg*m^2",
          "ozf*s^2/in", "ozf*in^2", "N/m", "ozf", "oz*in", "kN*m", "mile", "ms", "1/s", "", "?"]
_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-320, 1e-40, 1e-12, 1e12, 1e40, 1e308, 0.25, 0.2499999]),
    st.integers(min_value=-10**6, max_value=10**6),
)
_TEXT = st.builds(lambda x, u: f"{x!r} {u}".strip(), _NUMBERS, st.sampled_from(_UNITS))
_VALUES = st.one_of(
    _NUMBERS, _TEXT, st.booleans(), st.text(max_size=12),
    st.lists(_NUMBERS, max_size=3),
    st.lists(st.lists(_NUMBERS, min_size=2, max_size=2), min_size=1, max_size=3),
    st.builds(dict), st.builds(lambda: {"x": 1}),  # fresh objects: never shared
)


def _leaves(data, prefix=()):
    for key, value in data.items():
        if isinstance(value, dict):
            yield (*prefix, key), None
            yield from _leaves(value, (*prefix, key))
        else:
            yield (*prefix, key), value


@st.composite
def mutated(draw):
    name = draw(st.sampled_from(sorted(FILES)))
    data = copy.deepcopy(FILES[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _leaves(data)]
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "replace", "scale", "scale", "delete", "add"]))
        value = parent[path[-1]]
        number, _, unit = value.strip().partition(" ") if isinstance(value, str) else ("", "", "")
        if action == "scale" and re.fullmatch(r"[-+.\de]+", number) and unit:
            # a plausible value: same unit, another size
            factor = 10.0 ** draw(st.integers(-40, 40)) * draw(st.sampled_from([1, -1, 0.5]))
            parent[path[-1]] = f"{float(number) * factor!r} {unit}"
        elif action == "scale" and isinstance(value, int | float) and not isinstance(value, bool):
            parent[path[-1]] = value * draw(st.sampled_from([0, -1, 0.5, 2, 10, 1e6]))
        elif action == "delete":
            del parent[path[-1]]
        elif action == "add":
            parent[draw(st.sampled_from(["extra", "Inertia", "angle", "mass"]))] = draw(_VALUES)
        else:
            parent[path[-1]] = draw(_VALUES)
    return name, data


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan" if value != value
                                                         else repr(value))
    if isinstance(value, int | str):
        return json.dumps(value) if isinstance(value, str) else str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _dump(data: dict) -> str:
    """TOML text of ``data``: scalars and inline values first, then one [table] per table."""
    tables = {k: v for k, v in data.items() if isinstance(v, dict) and v}
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in data.items() if k not in tables]
    for k, table in tables.items():
        lines.append(f"[{json.dumps(k)}]")
        lines += [f"{json.dumps(kk)} = {_toml_value(vv)}" for kk, vv in table.items()]
    return "\n".join(lines) + "\n"


def test_the_writer_round_trips_the_shipped_files():
    for data in FILES.values():
        assert tomllib.loads(_dump(data)) == data


def _finite(obj) -> bool:
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    return not isinstance(obj, float) or math.isfinite(obj)


def _one_line_error(err: str, rc: int) -> str:
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("slewopt"), err
    assert "Traceback" not in err and "np.float64" not in err, err
    return lines[0]


STATS = {"accepted": 0, "refused": 0}


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=mutated())
def test_mutated_problem_files_end_cleanly(case, tmp_path_factory, capsys):
    name, data = case
    path = tmp_path_factory.mktemp("fuzz") / f"{name}.toml"
    path.write_text(_dump(data))
    rc = main(["check", str(path), "--json"])
    out, err = capsys.readouterr()
    if rc != 0:
        _one_line_error(err, rc)
        STATS["refused"] += 1
        return
    STATS["accepted"] += 1
    result = json.loads(out)
    assert _finite(result), result
    rc = main(["modes", str(path), "--modes", "1", "--elements", "3", "--json"])
    out, err = capsys.readouterr()
    if rc == 0:
        assert _finite(json.loads(out)), out
    else:
        line = _one_line_error(err, rc)
        pytest.fail(f"check accepted a file that modes refuses: {line}")


def test_the_fuzzer_reaches_both_outcomes():
    """Run after the fuzz test (file order): both accepted and refused cases occurred."""
    if STATS["accepted"] + STATS["refused"] == 0:
        pytest.skip("the fuzz test did not run in this session")
    print(STATS)
    assert STATS["accepted"] >= 10 and STATS["refused"] >= 100, STATS
