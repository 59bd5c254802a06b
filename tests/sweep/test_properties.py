"""Properties of the sweep's two surfaces: a spec mutated from a shipped one is valid or one
SweepSpecError line (never another exception); a results folder whose parts and manifest are
corrupted, copied, deleted or truncated gives, after a rerun, the clean table or a one-line
error naming the file."""

import contextlib
import copy
import io
import json
import random
import shutil
import tempfile
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slewopt.cli.main import main
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.spec import parse_sweep

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "problems" / "sweeps").glob("*.toml"))
TAMU = ROOT / "problems" / "tamu1991.toml"

_scalars = st.one_of(
    st.integers(-3, 3), st.sampled_from([0, 1, 10**12, -(10**12), 10**30]),
    st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
    st.sampled_from(["", "x", "4 ozf*in*s^2", "1 kg*m^2", "-1 ozf*in*s^2", "mintime",
                     "validate", "II", "0.5", "nan m", "1e400 in"]))
_values = st.recursive(_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(
        st.sampled_from(["linspace", "logspace", "num", "count", "chunk", "seed", "x"]),
        inner, max_size=3)), max_leaves=6)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))


def _mutate(data, path, op, value):
    out = copy.deepcopy(data)
    if not path:
        out["x_unknown"] = value
        return out
    parent = out
    for k in path[:-1]:
        parent = parent[k]
    if op == "delete":
        del parent[path[-1]]
    elif op == "repeat" and isinstance(parent[path[-1]], list) and parent[path[-1]]:
        parent[path[-1]] = [*parent[path[-1]], parent[path[-1]][0]]  # a value given twice
    elif op == "repeat" and "." in str(path[-1]) and isinstance(parent, dict):
        # the same axis quoted and dotted: {"a.b": v} beside {"a": {"b": v}}
        head, tail = str(path[-1]).split(".", 1)
        if not isinstance(parent.get(head, {}), dict):
            return out
        parent.setdefault(head, {})[tail] = parent[path[-1]]
    else:
        parent[path[-1]] = value
    return out


@st.composite
def mutated_specs(draw):
    spec = draw(st.sampled_from(SHIPPED))
    data = tomllib.loads(spec.read_text(encoding="utf-8"))
    paths = list(_paths(data))
    mutated = data
    for _ in range(draw(st.integers(1, 2))):
        path = draw(st.sampled_from(paths))
        mutated = _mutate(mutated, path, draw(st.sampled_from(["set", "delete", "repeat"])),
                          draw(_values))
        paths = list(_paths(mutated))
    return spec, mutated


@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
@given(mutated_specs())
def test_a_mutated_shipped_spec_is_valid_or_one_clear_line(case):
    path, data = case
    try:
        spec = parse_sweep(data, path)
    except SweepSpecError as exc:
        msg = str(exc)
        assert str(path) in msg and "\n" not in msg and len(msg) < 2000
        return
    assert spec.n_tasks >= 1 and len(spec.digest) == 64
    first = next(spec.iter_tasks())
    assert first.index == 0 and spec.task(0) == first
    # every task its own key (equal keys would share one part: rows lost)
    keys = [t.key for t in spec.iter_tasks(400)]
    assert len(set(keys)) == len(keys)


# ---------------------------------------------------------------- the store
SPEC = ('[options]\nelements = 2\nmodes = 1\n[axes]\n"hub.inertia" = ["4 ozf*in*s^2", '
        '"8 ozf*in*s^2", "16 ozf*in*s^2"]\n')


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("clean")
    spec = root / "spec.toml"
    spec.write_text(f'problem = "{TAMU}"\njob = "modes"\n{SPEC}', encoding="utf-8")
    other = root / "other.toml"
    other.write_text(f'problem = "{TAMU}"\njob = "modes"\n'
                     f'{SPEC.replace("16 ozf", "32 ozf")}', encoding="utf-8")
    assert main(["sweep", str(spec), "--out", str(root / "out"), "--json"]) == 0
    assert main(["sweep", str(other), "--out", str(root / "other"), "--json"]) == 0
    return spec, root / "out", root / "other", table(root / "out" / "table.parquet")


def table(path):
    return pd.read_parquet(path).drop(columns=["task_seconds"])


_FAULTS = st.tuples(st.sampled_from(["truncate", "empty", "garbage", "delete", "copy_over",
                                     "copy_as_new", "foreign", "manifest", "no_table"]),
                    st.integers(0, 2), st.integers(0, 2), st.floats(0, 1))


def _apply(folder, other, fault):
    what, i, j, frac = fault
    parts = sorted((folder / "parts").glob("*.parquet"))
    if not parts and what not in ("manifest", "no_table"):
        return
    p, q = parts[i % len(parts)], parts[j % len(parts)]
    if what in ("truncate", "empty", "garbage"):
        raw = p.read_bytes()
        p.write_bytes({"truncate": raw[: int(frac * len(raw))], "empty": b"",
                       "garbage": random.Random(i).randbytes(max(1, int(frac * 4096)))}[what])
    elif what == "delete":
        p.unlink()
    elif what == "copy_over" and p != q:
        shutil.copyfile(p, q)
    elif what == "copy_as_new":
        shutil.copyfile(p, folder / "parts" / f"{'ab' * 32}.parquet")
    elif what == "foreign":
        foreign = sorted((other / "parts").glob("*.parquet"))[i % 3]
        shutil.copy(foreign, folder / "parts")
    elif what == "manifest":
        (folder / "manifest.json").write_text(["[]", "null", "1", "{", '{"x": 1}'][i + (j > 1)])
    elif what == "no_table":
        (folder / "table.parquet").unlink(missing_ok=True)


@settings(max_examples=10, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(_FAULTS, min_size=1, max_size=3))
def test_a_damaged_folder_reruns_to_the_clean_table_or_names_the_file(clean_run, faults):
    spec, clean, other, want = clean_run
    work = Path(tempfile.mkdtemp(prefix="sweep-faults-"))
    try:
        folder = work / "out"
        shutil.copytree(clean, folder)
        for fault in faults:
            _apply(folder, other, fault)
        err = io.StringIO()
        out = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["sweep", str(spec), "--out", str(folder), "--json"])
        if code == 0:
            d = json.loads(out.getvalue())
            pd.testing.assert_frame_equal(table(d["table"]), want, check_exact=True)
        else:
            lines = [ln for ln in err.getvalue().splitlines() if ln.startswith("slewopt")]
            assert code == 2 and len(lines) == 1, err.getvalue()
            assert str(folder) in lines[0]
            assert "Traceback" not in err.getvalue()
    finally:
        shutil.rmtree(work, ignore_errors=True)
