"""A sweep killed mid-run (SIGKILL of the driver or of a worker) and resumed gives exactly the
table of an uninterrupted run; a changed spec in the same folder is refused."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

from slewopt.cli.main import main

SRC = Path(__file__).resolve().parents[2] / "src"
SPEC = """[options]
law = "II"
modes = 2
elements = 4
duration = 4.0
[axes]
"uncertainty.hub_inertia" = [0.2, 0.5]
[draws]
count = 4
seed = 1
chunk = 1
"""


def sweep(capsys, *argv):
    code = main(["sweep", *map(str, argv), "--json"])
    out = capsys.readouterr().out
    return code, (json.loads(out) if code == 0 else out)


def finished(parts):
    """Part files (a write cut by the kill leaves a hidden temporary file, never a part)."""
    return {p.name for p in parts.glob("*.parquet") if not p.name.startswith(".")}


def table(path):
    return pd.read_parquet(path).drop(columns=["task_seconds"])


def start(spec, out, *extra):
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return subprocess.Popen([sys.executable, "-m", "slewopt.cli.main", "sweep", str(spec),
                             "--out", str(out), *extra], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def wait_for_parts(proc, parts, n):
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.is_dir() and len(finished(parts)) >= n:
            return
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep finished before it could be killed"


def resume_and_compare(capsys, spec, out, clean):
    before = finished(out / "parts")
    assert 1 <= len(before) < 8
    code, d = sweep(capsys, spec, "--out", out)
    assert code == 0
    assert (d["tasks"], d["skipped"], d["done"], d["failed"]) == (8, len(before),
                                                                  8 - len(before), 0)
    assert before <= finished(out / "parts")  # nothing redone
    assert not any(p.name.startswith(".") for p in (out / "parts").iterdir())  # no temporaries
    a, b = table(d["table"]), table(clean)
    assert len(a) == 8 and not a.duplicated(["uncertainty.hub_inertia", "draw"]).any()
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_killed_and_resumed_equals_uninterrupted(write_spec, tmp_path, capsys):
    spec = write_spec(SPEC, job="validate")
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    code, d2 = sweep(capsys, spec, "--out", clean)
    assert code == 0 and d2["done"] == 8
    # SIGKILL of the driver
    proc = start(spec, killed)
    try:
        wait_for_parts(proc, killed / "parts", 2)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    resume_and_compare(capsys, spec, killed, d2["table"])
    # SIGKILL of a worker of the local pool: the driver stops, saying why; a rerun resumes
    worker = tmp_path / "worker"
    proc = start(spec, worker, "--backend", "processes", "--workers", "2")
    try:
        wait_for_parts(proc, worker / "parts", 1)
        children = psutil.Process(proc.pid).children()
        assert children
        os.kill(children[0].pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1 and "a worker process died" in err
    if len(finished(worker / "parts")) < 8:
        resume_and_compare(capsys, spec, worker, d2["table"])
    # a third run finds everything complete and computes nothing
    code, d3 = sweep(capsys, spec, "--out", clean)
    assert (d3["skipped"], d3["done"]) == (8, 0)
    # the fractions are stated with their intervals
    s = d3["statistics"]
    assert [x["point"]["uncertainty.hub_inertia"] for x in s] == [0.2, 0.5]
    f = s[0]["fractions"]["all"]
    assert f["of"] == 4 and f["wilson"][0] <= f["fraction"] <= f["wilson"][1]


def test_changed_spec_in_the_same_folder_is_refused(write_spec, tmp_path, capsys):
    out = tmp_path / "out"
    a = write_spec('[options]\nmodes = 1\nelements = 2\n[axes]\nhub.inertia = ["4 ozf*in*s^2"]\n',
                   "a.toml")
    code, d = sweep(capsys, a, "--out", out, "--max-tasks", "1")
    assert code == 0 and d["done"] == 1
    b = write_spec('[options]\nmodes = 1\nelements = 2\n[axes]\nhub.inertia = ["5 ozf*in*s^2"]\n',
                   "b.toml")
    code = main(["sweep", str(b), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "results of another spec" in err and "--out" in err
    with pytest.raises(SystemExit):
        main(["sweep", str(a)])  # --out is required
