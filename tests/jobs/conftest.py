"""Small problems and one result of every job, shared by the front-door tests."""

from pathlib import Path

import pytest

import slewopt

ROOT = Path(__file__).resolve().parents[2]
TAMU = ROOT / "problems" / "tamu1991.toml"
TWO_MASS = ROOT / "problems" / "two_mass.toml"


@pytest.fixture(scope="session")
def tm(tmp_path_factory):
    """The two-mass benchmark with plant errors, a short run and [tuning] bounds."""
    text = TWO_MASS.read_text() + (
        "\n[uncertainty]\nstiffness = 0.2\n\n[experiment]\nduration = \"25 s\"\n"
        "damping_ratio = 0.02\n\n[tuning]\nmax_overshoot = \"0.5 m\"\n")
    path = tmp_path_factory.mktemp("fd") / "tm.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def results(tm):
    """One result of every job, with the command line that prints the same numbers."""
    tune = slewopt.tune(tm, law="I", draws=4, popsize=3, generations=2, modes=1, elements=4)
    return {
        "simulation": (slewopt.simulate(TAMU, law="II", modes=3, elements=8),
                       ["simulate", TAMU, "--law", "II", "--modes", "3", "--elements", "8"]),
        "tuning": (tune, ["tune", tm, "--law", "I", "--draws", "4", "--popsize", "3",
                          "--generations", "2", "--modes", "1", "--elements", "4"]),
        "validation": (slewopt.validate(tm, tune, draws=4, modes=1, elements=4), None),
        "min_time": (slewopt.min_time(TWO_MASS, modes=1),
                     ["mintime", TWO_MASS, "--modes", "1"]),
        "min_time_rate_limited": (slewopt.min_time(TWO_MASS, modes=1, rate_limit=2.0),
                                  ["mintime", TWO_MASS, "--modes", "1", "--rate-limit", "2"]),
        "min_time_robust": (slewopt.min_time(TWO_MASS, modes=1, robust=True),
                            ["mintime", TWO_MASS, "--modes", "1", "--robust"]),
        "comparison": (slewopt.compare(TWO_MASS, modes=1, mintime_modes=-1),
                       ["compare", TWO_MASS, "--modes", "1", "--mintime-modes", "-1"]),
        "surfaces": (slewopt.surfaces(TWO_MASS, grid=4, modes=1),
                     ["surfaces", TWO_MASS, "--grid", "4", "--modes", "1"]),
        "frontier": (slewopt.frontier(TWO_MASS, modes=1, rates=[2.0, 5.0]),
                     ["frontier", TWO_MASS, "--modes", "1", "--rates", "2,5"]),
    }
