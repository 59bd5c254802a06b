"""Command-line hardening: outputs checked before computing, negative values, broken pipes.

Each case failed before its fix (a traceback after the computation, an argparse error, a
private file, or a BrokenPipeError).
"""

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from slewopt._io import atomic_write, check_output_path
from slewopt.cli import simulate
from slewopt.cli.main import _negative_values, main

REPO = Path(__file__).resolve().parents[2]
TAMU = str(REPO / "problems" / "tamu1991.toml")
TWO_MASS = str(REPO / "problems" / "two_mass.toml")


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a command starts computing."""
    def boom(args):
        raise AssertionError("the command ran before its outputs were checked")
    monkeypatch.setattr(simulate, "run", boom)


@pytest.mark.parametrize(("flag", "value", "words"), [
    ("--plot", "/proc/self/x.png", "cannot write in /proc"),
    ("--plot", "fig-without-extension", "no extension"),  # not "out": make demo writes out/
    ("--plot", "out.xyz", "extension '.xyz'"),
    ("--plot", "", "must be a file name"),
])
def test_bad_output_paths_are_refused_before_computing(no_run, capsys, flag, value, words):
    rc = main(["simulate", TAMU, "--law", "II", flag, value])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0] and words in lines[0], err


def test_output_in_a_missing_folder_is_fine(tmp_path):
    target = tmp_path / "new" / "deeper" / "fig.png"
    assert check_output_path(str(target), "--plot", ("png",)) == target


def test_a_folder_is_not_an_output_file(tmp_path):
    with pytest.raises(ValueError, match="is a folder"):
        check_output_path(str(tmp_path), "--save")


def test_negative_values_reach_their_flag():
    assert _negative_values(["simulate", "p", "--gains", "-600,800,0", "--law", "I"]) == [
        "simulate", "p", "--gains=-600,800,0", "--law", "I"]
    assert _negative_values(["--umax", "-.5"]) == ["--umax=-.5"]
    assert _negative_values(["--json", "--plot", "x.png"]) == ["--json", "--plot", "x.png"]


def test_negative_gains_are_read_as_gains(capsys):
    rc = main(["simulate", TAMU, "--law", "I", "--gains", "-600,800,0", "--duration", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "Lyapunov-stable region" in err, err  # not argparse's "expected one"


def test_written_files_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        path = atomic_write(tmp_path / "a.txt", lambda p: p.write_text("x"))
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_a_closed_pipe_is_not_a_traceback():
    proc = subprocess.Popen([sys.executable, "-m", "slewopt.cli.main", "modes", TWO_MASS,
                             "--modes", "1", "--json"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=REPO)
    proc.stdout.close()  # the reader leaves before anything is written
    err = proc.stderr.read().decode()
    assert proc.wait() == 0 and "Traceback" not in err, err
