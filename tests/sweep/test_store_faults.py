"""Hardening of sweep specs and the results store (issue 24): no row lost or duplicated, no
hang, every fault of the folder either recomputed or a one-line error naming the file."""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

from slewopt.cli.main import main
from slewopt.sweep import spec as sweep_spec
from slewopt.sweep.errors import SweepSpecError
from slewopt.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
TWO_MASS = ROOT / "problems" / "two_mass.toml"
GRID = '[options]\nelements = 2\nmodes = 1\n[axes]\n"hub.inertia" = ["4 ozf*in*s^2", ' \
       '"8 ozf*in*s^2", "16 ozf*in*s^2"]\n'


def error(write_spec, body, job="modes"):
    with pytest.raises(SweepSpecError) as exc:
        load_sweep(write_spec(body, job=job))
    return str(exc.value)


def sweep(capsys, *argv):
    code = main(["sweep", *map(str, argv), "--json"])
    cap = capsys.readouterr()
    return code, (json.loads(cap.out) if code == 0 else cap.err)


def table(path):
    return pd.read_parquet(path).drop(columns=["task_seconds"])


# ---------------------------------------------------------------- lost or duplicated rows
@pytest.mark.parametrize("axis", [
    '"damping_ratio" = [0.01, 0.01]',
    '"hub.inertia" = ["4 ozf*in*s^2", "4.0 ozf*in*s^2"]',
    '"hub.inertia" = { linspace = ["4 ozf*in*s^2", "4 ozf*in*s^2"], num = 2 }',
    '"hub.inertia" = { linspace = [4.0, 4.0000000000001], num = 3 }'])
def test_repeated_axis_values_are_refused(write_spec, axis):
    msg = error(write_spec, f"[axes]\n{axis}\n")
    assert "equal" in msg and "axes." in msg and "\n" not in msg


def test_an_axis_given_quoted_and_dotted_is_refused(write_spec):
    msg = error(write_spec, '[axes]\n"hub.inertia" = ["4 ozf*in*s^2"]\n'
                'hub.inertia = ["8 ozf*in*s^2"]\n')
    assert "axes.'hub.inertia'" in msg and "given twice" in msg


def test_every_task_is_one_row(write_spec, tmp_path, capsys):
    code, d = sweep(capsys, write_spec(GRID), "--out", tmp_path / "out")
    assert code == 0 and d["done"] == 3 and d["rows"] == 3
    t = table(d["table"])
    assert t["hub.inertia"].tolist() == [4.0, 8.0, 16.0] and t["key"].is_unique


@pytest.fixture
def clean(write_spec, tmp_path, capsys):
    """The spec, a clean run's folder and its table."""
    spec = write_spec(GRID)
    code, d = sweep(capsys, spec, "--out", tmp_path / "clean")
    assert code == 0
    return spec, tmp_path / "clean", table(d["table"])


def parts_of(folder):
    return sorted((folder / "parts").glob("*.parquet"))


def test_a_part_copied_over_another_is_recomputed(clean, tmp_path, capsys):
    spec, folder, want = clean
    a, b = parts_of(folder)[:2]
    shutil.copyfile(a, b)  # b's task vanishes, a's would appear twice
    code, d = sweep(capsys, spec, "--out", folder)
    assert code == 0 and d["done"] == 1 and d["rejected"] == [str(b)]
    pd.testing.assert_frame_equal(table(d["table"]), want, check_exact=True)
    # a renamed copy (no task of this spec has its name) is set aside too
    shutil.copyfile(a, folder / "parts" / ("0" * 64 + ".parquet"))
    code, d = sweep(capsys, spec, "--out", folder)
    assert code == 0 and d["done"] == 0 and len(d["rejected"]) == 1
    pd.testing.assert_frame_equal(table(d["table"]), want, check_exact=True)


def test_a_part_of_another_spec_is_refused_naming_it(clean, write_spec, tmp_path, capsys):
    spec, folder, _ = clean
    other = write_spec(GRID.replace('"16 ozf*in*s^2"', '"32 ozf*in*s^2"'), "other.toml")
    assert sweep(capsys, other, "--out", tmp_path / "other")[0] == 0
    foreign = parts_of(tmp_path / "other")[0]
    shutil.copy(foreign, folder / "parts")
    code, err = sweep(capsys, spec, "--out", folder)
    assert code == 2
    assert f"parts/{foreign.name}" in err and "another sweep" in err and "Move it out" in err


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_a_damaged_part_is_recomputed(clean, capsys, damage):
    spec, folder, want = clean
    part = parts_of(folder)[1]
    raw = part.read_bytes()
    part.write_bytes({"truncate": raw[: len(raw) // 2], "empty": b"",
                      "garbage": random.Random(0).randbytes(len(raw))}[damage])
    code, d = sweep(capsys, spec, "--out", folder)
    assert code == 0 and d["done"] == 1 and d["rejected"] == [str(part)]
    pd.testing.assert_frame_equal(table(d["table"]), want, check_exact=True)
    assert (folder / "rejected" / part.name).exists()


@pytest.mark.parametrize("text", ["[]", "null", "1", '{"spec_digest": 3}', "\x00\xff"])
def test_a_manifest_that_is_not_an_object_is_named(clean, capsys, text):
    spec, folder, _ = clean
    (folder / "manifest.json").write_bytes(text.encode("latin-1"))
    code, err = sweep(capsys, spec, "--out", folder)
    assert code == 2
    assert "manifest.json" in err and "new --out folder" in err and "Traceback" not in err


def test_out_empty_or_a_file_is_refused(write_spec, tmp_path, capsys):
    spec = write_spec(GRID)
    code, err = sweep(capsys, spec, "--out", "")
    assert code == 2 and "--out = ''" in err
    f = tmp_path / "file"
    f.write_text("x")
    code, err = sweep(capsys, spec, "--out", f)
    assert code == 2 and "not a folder" in err


def test_truncated_histories_are_recomputed(write_spec, tmp_path, capsys):
    body = ('histories = true\n[options]\nlaw = "I"\nmodes = 1\nelements = 2\n'
            'duration = 1.0\n[axes]\n"hub.inertia" = ["4 ozf*in*s^2", "8 ozf*in*s^2"]\n')
    spec = write_spec(body, job="simulate")
    code, d = sweep(capsys, spec, "--out", tmp_path / "h")
    npz = sorted((tmp_path / "h" / "histories").glob("*.npz"))[0]
    good = npz.read_bytes()
    npz.write_bytes(good[: len(good) // 2])
    code, d = sweep(capsys, spec, "--out", tmp_path / "h")
    assert code == 0 and d["done"] == 1 and d["rejected"] == [str(npz)]
    assert npz.read_bytes() == good  # recomputed, the same arrays


# ---------------------------------------------------------------- hangs and memory
def _with_timeout(fn, seconds=60):
    """Run ``fn`` in a thread; fail (not hang) if it blocks."""
    box = {}

    def run():
        try:
            box["value"] = fn()
        except BaseException as exc:  # handed back to the test
            box["error"] = exc

    th = threading.Thread(target=run, daemon=True)
    th.start()
    th.join(seconds)
    assert not th.is_alive(), "blocked"
    if "error" in box:
        raise box["error"]
    return box.get("value")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_spec_or_problem_is_refused(tmp_path, write_spec):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    with pytest.raises(SweepSpecError, match="not a regular file") as exc:
        _with_timeout(lambda: load_sweep(fifo))
    assert str(fifo) in str(exc.value)
    spec = tmp_path / "s.toml"
    spec.write_text(f'problem = "{fifo}"\njob = "modes"\n', encoding="utf-8")
    with pytest.raises(SweepSpecError, match="not a regular file"):
        _with_timeout(lambda: load_sweep(spec))
    if Path("/dev/zero").exists():
        with pytest.raises(SweepSpecError, match="not a regular file"):
            _with_timeout(lambda: load_sweep("/dev/zero"))


def test_huge_axes_and_draws_are_refused_with_the_count(write_spec):
    msg = error(write_spec, '[axes]\n"hub.inertia" = { linspace = ["4 ozf*in*s^2", '
                '"8 ozf*in*s^2"], num = 1000000000 }\n')
    assert "num = 1000000000" in msg and "at most" in msg
    big = ('[options]\nlaw = "II"\n[draws]\ncount = 1000000000000\nchunk = 250\n')
    msg = error(write_spec, big, job="validate")
    assert "4000000000 tasks" in msg and f"at most {sweep_spec.MAX_TASKS}" in msg
    assert "draws.chunk" in msg
    msg = error(write_spec, '[options]\nlaw = "II"\n[draws]\ncount = 100000\nchunk = 100000\n',
                job="validate")
    assert "draws.chunk = 100000" in msg


def test_tasks_are_made_lazily_and_by_index(write_spec):
    spec = load_sweep(write_spec(GRID.replace('["4', '["2 ozf*in*s^2", "4'), "g.toml"))
    tasks = spec.tasks()
    assert [spec.task(i) for i in range(len(tasks))] == tasks
    big = load_sweep(write_spec('[options]\nlaw = "II"\n[draws]\ncount = 1000000\nchunk = 1\n',
                                "mc.toml", job="validate"))
    assert big.n_tasks == 1_000_000
    it = big.iter_tasks()
    first = next(it)  # no list of a million tasks first
    assert first.draws == (0, 1, 0) and next(it).draws == (1, 2, 0)
    assert big.task(999_999).draws == (999_999, 1_000_000, 0)


# ---------------------------------------------------------------- text
def test_a_spec_with_a_byte_order_mark_is_read(write_spec):
    path = write_spec(GRID)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert load_sweep(path).n_tasks == 3


def test_non_utf8_spec_and_problem_are_named(write_spec, tmp_path):
    path = write_spec(GRID)
    path.write_bytes(path.read_bytes() + b'description = "\xff"\n')
    with pytest.raises(SweepSpecError, match="not a UTF-8") as exc:
        load_sweep(path)
    assert str(path) in str(exc.value)
    prob = tmp_path / "p.toml"
    prob.write_bytes(TWO_MASS.read_bytes().replace(b"two", b"tw\xff", 1))
    spec = tmp_path / "s.toml"
    spec.write_text(f'problem = "{prob}"\njob = "modes"\n', encoding="utf-8")
    with pytest.raises(SweepSpecError, match="not a UTF-8") as exc:
        load_sweep(spec)
    assert str(prob) in str(exc.value)


def test_translation_rate_limit_failure_names_the_force_field(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(f'problem = "{TWO_MASS}"\njob = "simulate"\n[options]\nlaw = "I"\n'
                    '[axes]\n"maneuver.force_rate_limit" = ["10 N/s"]\n', encoding="utf-8")
    code, d = sweep(capsys, spec, "--out", tmp_path / "o")
    assert code == 0 and d["failed"] == 1
    reason = pd.read_parquet(d["table"])["reason"][0]
    assert "maneuver.force_rate_limit = 10 N/s" in reason and "torque" not in reason


# ---------------------------------------------------------------- the driver dies
@pytest.mark.parametrize("backend", ["processes", "dask"])
def test_workers_end_when_the_driver_is_killed(write_spec, tmp_path, backend):
    body = ('[options]\nelements = 2\nmodes = 1\n[axes]\n"hub.inertia" = { linspace = '
            '["4 ozf*in*s^2", "8 ozf*in*s^2"], num = 50 }\n"beams.tip_mass" = { linspace = '
            '["0.1 ozf*s^2/in", "0.2 ozf*s^2/in"], num = 40 }\n')
    spec = write_spec(body)  # 2000 short tasks: still running when the driver is killed
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "slewopt.cli.main", "sweep", str(spec),
                             "--out", str(out), "--backend", backend, "--workers",
                             "2" if backend == "processes" else "1"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None and not (
                (out / "parts").is_dir() and any((out / "parts").glob("[!.]*.parquet"))):
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep finished before it could be killed"
        workers = psutil.Process(proc.pid).children()
        assert len(workers) >= 1
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        _, alive = psutil.wait_procs(workers, timeout=60)  # a bound, not a timing
        assert not alive, f"orphaned workers: {[p.pid for p in alive]}"
    finally:
        for p in psutil.Process().children(recursive=True):
            p.kill()
