"""The command line imports only what a command needs (no timing: which modules load)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from slewopt.cli.commands import COMMANDS, HELP
from slewopt.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]
# (not dask: pint's compat module imports dask.array where dask is installed)
HEAVY = ("casadi", "matplotlib", "scipy.optimize", "scipy.integrate", "pandas", "control",
         "slewopt.ocp", "slewopt.loop", "slewopt.jobs.simulation")

PROBE = """
import contextlib, io, json, sys
from slewopt.cli.main import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        code = main(sys.argv[1:])
    except SystemExit as exc:
        code = exc.code
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def _loaded(*argv: str) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    got["heavy"] = [m for m in HEAVY if m in got["modules"]]
    return got


@pytest.mark.parametrize("argv", [("--help",), ("check", "problems/tamu1991.toml"),
                                  ("check", "--help"), ("--version",)])
def test_light_commands_import_no_solver_stack(argv):
    got = _loaded(*argv)
    assert got["code"] == 0
    assert got["heavy"] == [], f"slewopt {' '.join(argv)} imported {got['heavy']}"


def test_a_heavy_command_still_imports_its_stack():
    got = _loaded("simulate", "--help")  # the probe must be able to see an import
    assert got["code"] == 0 and "slewopt.jobs.simulation" in got["heavy"]


def test_every_command_listed_and_registered():
    parser = build_parser()  # all registered
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)
    helps = {a.dest: a.help for a in sub._choices_actions}
    assert helps == HELP
    light = build_parser(["--help"])
    sub = next(a for a in light._actions if a.dest == "command")
    assert {a.dest: a.help for a in sub._choices_actions} == HELP


@pytest.mark.parametrize("argv", [("--help",), ("--version",)])
def test_help_imports_not_even_numpy(argv):
    got = _loaded(*argv)
    assert got["code"] == 0
    assert "numpy" not in got["modules"] and "pint" not in got["modules"]
