"""``load_result`` on damaged, forged or foreign files: one line naming the file, never a
numpy, zipfile or recursion traceback; and every result type loads in a fresh process."""

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import slewopt

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture(scope="module")
def saved(results, tmp_path_factory):
    """Every result saved: kind -> stem."""
    root = tmp_path_factory.mktemp("saved")
    out = {}
    for kind, (res, _) in results.items():
        res.save(root / kind)
        out[kind] = root / kind
    return out


def copy(saved, tmp_path, kind="min_time"):
    stem = tmp_path / "r"
    for ext in (".json", ".npz"):
        (tmp_path / f"r{ext}").write_bytes(saved[kind].with_suffix(ext).read_bytes())
    return stem


def refused(stem, file):
    with pytest.raises(ValueError) as exc:
        slewopt.load_result(stem)
    msg = str(exc.value)
    assert str(file) in msg and "\n" not in msg
    return msg


def test_every_result_loads_in_a_fresh_process(saved):
    code = ("import sys, slewopt\n"
            "for stem in sys.argv[1:]:\n"
            "    r = slewopt.load_result(stem)\n"
            "    print(r.kind, len(r.summary()) > 0)\n")
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = subprocess.run([sys.executable, "-c", code, *map(str, saved.values())], env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [w for k in saved for w in (k, "True")]


def test_damaged_json_is_named(saved, tmp_path):
    stem = copy(saved, tmp_path)
    j = tmp_path / "r.json"
    good = j.read_text()
    j.write_bytes(b'{"a": "\xff"}')
    assert "not UTF-8" in refused(stem, j)
    j.write_text("[" * 100_000 + "]" * 100_000)
    assert "nested too deeply" in refused(stem, j)
    j.write_text(good[: len(good) // 2])
    refused(stem, j)
    doc = json.loads(good)
    for kind in ([], {"a": 1}, None, "no-such-kind"):
        doc["slewopt_result"]["kind"] = kind
        j.write_text(json.dumps(doc))
        refused(stem, j)
    j.unlink()
    j.mkdir()
    refused(stem, j)


@pytest.mark.parametrize("kind", ["min_time", "simulation", "tuning", "frontier"])
def test_a_forged_result_does_not_load(saved, tmp_path, kind):
    stem = copy(saved, tmp_path, kind)
    j = tmp_path / "r.json"
    doc = json.loads(j.read_text())
    keep = {"slewopt_result", "problem"}
    j.write_text(json.dumps({k: v for k, v in doc.items() if k in keep}))
    assert f"not a valid {kind!r} result" in refused(stem, j)


def test_damaged_npz_is_named(saved, tmp_path):
    stem = copy(saved, tmp_path, "simulation")
    n = tmp_path / "r.npz"
    good = n.read_bytes()
    for bad in (good[: len(good) // 2], b"", random.Random(0).randbytes(4096)):
        n.write_bytes(bad)
        assert "not a readable slewopt result NPZ" in refused(stem, n)
    with open(n, "wb") as fh:  # an object array: pickled, never unpickled on load
        np.savez(fh, t=np.array([{"a": 1}], dtype=object))
    refused(stem, n)
    n.unlink()
    n.mkdir()
    refused(stem, n)
