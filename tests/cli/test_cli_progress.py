"""Long commands tell the user where they are on stderr; stdout under --json is exactly one
JSON document."""

import io
import json
from pathlib import Path

import numpy as np

import slewopt
from slewopt.cli.main import main
from slewopt.design.sweeps import mu_surface
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.progress import Reporter
from slewopt.references.catalog import standard_profiles
from slewopt.references.compare import compare_profiles
from slewopt.references.torque_shaped import TorqueShapedProfile

ROOT = Path(__file__).resolve().parents[2]
TWO_MASS = str(ROOT / "problems" / "two_mass.toml")
TAMU = str(ROOT / "problems" / "tamu1991.toml")


def _json_and_stages(capsys, argv, tag):
    assert main(argv) == 0
    out, err = capsys.readouterr()
    doc = json.loads(out)  # raises if stdout holds anything besides one JSON document
    stages = [line for line in err.splitlines() if line.startswith(f"[{tag}] ")]
    return doc, stages


def test_compare_reports_its_stages_on_stderr_only(capsys, tmp_path):
    png = tmp_path / "cmp.png"
    doc, stages = _json_and_stages(capsys, ["compare", TWO_MASS, "--modes", "1",
                                            "--robustness-points", "5", "--json",
                                            "--plot", str(png)], "compare")
    assert doc["problem"] == "two-mass" and png.stat().st_size > 0
    text = "\n".join(stages)
    for stage in ("modal model", "minimum-time", "robustness", "design-inertia sweep",
                  "plotting"):
        assert stage in text
    assert len(stages) >= 6


def test_surfaces_with_fig7_reports_rows(capsys):
    doc, stages = _json_and_stages(capsys, ["surfaces", TAMU, "--grid", "4", "--modes", "1",
                                            "--elements", "4", "--mu-gains", "3000,800,0",
                                            "--json"], "surfaces")
    assert "mu_max_deg_s" in doc
    rows = [s for s in stages if "Fig 7" in s]
    assert len(rows) == 4 and rows[-1].endswith("row 4/4 of alpha")


def test_fig7_row_by_row_equals_the_whole_grid():
    """The progress loop computes Fig 7 a row at a time: the same numbers as one batch."""
    res = slewopt.surfaces(TAMU, grid=3, modes=1, elements=4, mu_gains="3000,800,0")
    prob = load_problem(TAMU)
    modal = truncate(build_model(prob, 4), 1)
    m = prob.maneuver
    d = res.to_dict()
    alpha = np.asarray(d["alpha"])
    u_max = np.linspace(0.25, 2.5, 3) * m.torque_limit
    from slewopt.jobs.inputs import gains_si

    g = np.array(gains_si("3000,800,0", "II", prob.units.torque))
    whole = mu_surface(modal, lambda a, u: TorqueShapedProfile(m.angle, u, prob.design_inertia,
                                                               a, m.start),
                       alpha, u_max, g, prob.beam_inertia)
    np.testing.assert_allclose(d["mu_max_deg_s"], np.degrees(whole.mu_max), rtol=1e-12)


def test_mintime_says_it_is_plotting(capsys, tmp_path):
    png = tmp_path / "mt.png"
    doc, stages = _json_and_stages(capsys, ["mintime", TWO_MASS, "--modes", "1", "--json",
                                            "--plot", str(png)], "mintime")
    assert doc["certified"] is not None and png.stat().st_size > 0
    assert any("plotting" in s for s in stages)


# --- bars: tqdm with rate and ETA on stderr, off where stderr is no terminal unless asked ---

def _bars(err: str, tag: str, desc: str) -> list[str]:
    """The bar updates ``[tag] desc: ...%|...|`` drawn on stderr (tqdm redraws with ``\\r``)."""
    return [s for s in err.replace("\r", "\n").splitlines()
            if s.startswith(f"[{tag}] {desc}:") and "%|" in s]


def test_compare_draws_a_bar_over_the_profiles():
    prob = load_problem(TWO_MASS)
    modal = truncate(build_model(prob, 4), 1)
    profiles = standard_profiles(prob, modal)[:2]
    err = io.StringIO()
    compare_profiles(modal, profiles, reference_tf=profiles[0].tf, factors=np.array([0.9, 1.1]),
                     progress=Reporter("compare", bars=True, stream=err))
    bars = _bars(err.getvalue(), "compare", "profiles")
    assert bars and "2/2" in bars[-1] and "profile/s" in err.getvalue()


def test_no_bars_where_stderr_is_not_a_terminal(capsys, monkeypatch):
    monkeypatch.delenv("SLEWOPT_PROGRESS", raising=False)
    assert main(["mintime", TAMU, "--modes", "2", "--elements", "4", "--json"]) == 0
    out, err = capsys.readouterr()
    json.loads(out)
    assert "%|" not in err and "[mintime] costate continuation: 2 flexible modes" in err


def test_fig7_and_the_modes_continuation_draw_bars(capsys, monkeypatch):
    monkeypatch.setenv("SLEWOPT_PROGRESS", "1")
    assert main(["surfaces", TAMU, "--grid", "3", "--modes", "1", "--elements", "4",
                 "--mu-gains", "3000,800,0", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "mu_max_deg_s" in json.loads(out)
    assert "3/3" in _bars(err, "surfaces", "Fig 7 rows")[-1]
    assert main(["mintime", TAMU, "--modes", "2", "--elements", "4", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["certified"] is True
    assert "2/2" in _bars(err, "mintime", "modes continuation")[-1]
