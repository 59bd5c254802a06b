"""``slewopt paper --quick``: the files, the claims rows, verdicts that follow from the numbers."""

import contextlib
import dataclasses
import io
import json
import math
from pathlib import Path

import pytest

from slewopt.cli.main import main
from slewopt.paper.claims import Claim, claims_table

TAMU = "problems/tamu1991.toml"
FIGURES = ("fig4", "fig5_7", "fig5_7_3d", "fig8", "fig9", "fig10")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One quick reproduction (the command, as a user runs it, with --json), shared by the
    tests here."""
    out = tmp_path_factory.mktemp("paper")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["paper", "--out", str(out), "--quick", "--json"])
    return code, out, json.loads(buf.getvalue())


def _verdict(row: dict, factor: float) -> str:
    """The verdict rule written again from the documented definition."""
    s, p, tol, kind = row["slewopt"], row["paper"], row["tolerance"], row["comparison"]
    if s is None or (kind == "log10" and s <= 0):
        dev = math.inf
    else:
        dev = {"rel": abs(s - p) / abs(p), "abs": abs(s - p),
               "log10": abs(math.log10(max(s, 1e-300)) - math.log10(p)),
               "at_least": max(0.0, p - s), "at_most": max(0.0, s - p)}[kind]
    return "reproduced" if dev <= tol else "partly" if dev <= factor * tol else "not reproduced"


def test_quick_run_writes_every_figure_and_both_claims_files(quick_run):
    code, out, printed = quick_run
    assert code == 0 and printed["mode"] == "quick"
    assert sorted(printed["files"]) == sorted(str(p) for p in out.iterdir())
    for stem in FIGURES:
        for ext in ("png", "pdf"):
            f = out / f"{stem}.{ext}"
            assert f.is_file() and f.stat().st_size > 10_000, f
    assert (out / "fig4.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "claims.md").read_text()
    assert "| claim | source | quantity | paper | slewopt | tolerance | verdict |" in md
    assert "what slewopt assumed" in md and "hub inertia" in md and "Fig 8 impulses" in md
    assert not list(Path(out).glob(".*"))  # no temporary files left behind


def test_every_claims_row_is_complete_and_its_verdict_follows(quick_run):
    _, out, printed = quick_run
    data = json.loads((out / "claims.json").read_text())
    rows = data["claims"]
    assert [r["key"] for r in printed["claims"]] == [r["key"] for r in rows]
    assert [r["verdict"] for r in printed["claims"]] == [r["verdict"] for r in rows]
    keys = {r["key"] for r in rows}
    assert {"eq16_tf", "eq16_tf_fig4", "fig6_ratio_at_umax", "fig7_falls_with_alpha",
            "law1_overshoot", "law1_settling", "law1_residual", "law2_overshoot",
            "law2_settling", "g3_marginal", "law1_no_saturation", "fig8_tracking"} <= keys
    for r in rows:
        for field in ("paper", "paper_text", "slewopt", "tolerance", "verdict", "reason",
                      "comparison", "claim", "source"):
            assert r[field] is not None and r[field] != "", (r["key"], field)
        assert r["verdict"] == _verdict(r, data["partly_factor"]), r["key"]
        assert r["key"] in (out / "claims.md").read_text()
    # the paper's Eq 16 against slewopt's independent quadrature of Eq 12: to round-off
    by_key = {r["key"]: r for r in rows}
    assert by_key["eq16_tf"]["slewopt"] == pytest.approx(4.9109344, rel=1e-7)
    assert by_key["eq16_tf"]["verdict"] == "reproduced"
    # the realistic law II experiment as the README states it (1.03 deg, 5.7 s)
    assert by_key["law2_overshoot"]["slewopt"] == pytest.approx(1.03, abs=0.05)
    assert by_key["law2_settling"]["slewopt"] == pytest.approx(5.74, abs=0.1)
    for a in data["assumptions"]:
        assert a["what"] and a["value"] and a["where"]


def test_changing_a_tolerance_flips_the_verdict(quick_run):
    _, out, _ = quick_run
    row = next(r for r in json.loads((out / "claims.json").read_text())["claims"]
               if r["key"] == "law2_overshoot")
    fields = {k: row[k] for k in Claim.__dataclass_fields__}
    c = Claim(**fields)
    assert c.verdict == row["verdict"]
    dev = c.deviation  # |1.03 - 1.5| / 1.5, about 0.31
    assert 0.2 < dev < 0.4
    assert dataclasses.replace(c, tolerance=1.01 * dev).verdict == "reproduced"
    assert dataclasses.replace(c, tolerance=0.51 * dev).verdict == "partly"
    assert dataclasses.replace(c, tolerance=0.49 * dev).verdict == "not reproduced"
    assert "<=" in dataclasses.replace(c, tolerance=1.01 * dev).reason
    flipped = dataclasses.replace(c, tolerance=0.1 * dev)
    assert flipped.note in flipped.reason
    assert "law2_overshoot" in claims_table([c, flipped])


def test_claim_rules():
    base = dict(key="k", claim="c", source="s", quantity="q", unit="deg", paper_text="~1")
    assert Claim(**base, paper=1e3, slewopt=93.0, comparison="log10",
                 tolerance=0.5).verdict == "not reproduced"  # 1.03 orders
    assert Claim(**base, paper=1e3, slewopt=93.0, comparison="log10",
                 tolerance=0.6).verdict == "partly"
    assert Claim(**base, paper=0.1, slewopt=-0.04, comparison="at_most",
                 tolerance=0.0).verdict == "reproduced"
    assert Claim(**base, paper=2.0, slewopt=1.0, comparison="at_least",
                 tolerance=0.5).verdict == "partly"
    assert Claim(**base, paper=2.0, slewopt=math.inf, comparison="abs",
                 tolerance=1.0).verdict == "not reproduced"
    with pytest.raises(ValueError, match="comparison"):
        Claim(**base, paper=1.0, slewopt=1.0, comparison="close", tolerance=0.1)
    with pytest.raises(ValueError, match="tolerance"):
        Claim(**base, paper=1.0, slewopt=1.0, comparison="rel", tolerance=-1.0)


def test_paper_refuses_a_lumped_problem_and_a_file_as_folder(tmp_path, capsys):
    assert main(["paper", "problems/two_mass.toml", "--out", str(tmp_path), "--quick"]) == 2
    assert "hub-beams" in capsys.readouterr().err
    f = tmp_path / "taken"
    f.write_text("x")
    assert main(["paper", "--out", str(f), "--quick"]) == 2
    assert "--out" in capsys.readouterr().err


def test_beyond_the_paper_is_compare_closed_loop_tuned(quick_run):
    """The report's closed-loop table is what `slewopt compare --closed-loop --tuned` prints
    with the same draws and search (the paper builds its references below the front door)."""
    import slewopt
    from slewopt.paper import PaperConfig

    _, out, printed = quick_run
    assert str(out / "beyond.json") in printed["files"] and (out / "beyond.png").exists()
    got = json.loads((out / "beyond.json").read_text())
    cfg = PaperConfig.quick_run()
    want = slewopt.compare(TAMU, closed_loop=True, tuned=True, draws=cfg.beyond_draws,
                           fleet=cfg.beyond_fleet, popsize=cfg.beyond_popsize,
                           generations=cfg.beyond_generations).to_dict()
    assert [r["name"] for r in got["rows"]] == list(slewopt.jobs.loop_comparison.CATALOGUE)
    for key in ("rows", "tuned_rows", "winner", "tuned_winner", "constraints", "gains"):
        assert got[key] == want[key], key
    md = (out / "claims.md").read_text()
    assert "## Beyond the paper: every reference in the closed loop" in md
    assert got["winner"]["sentence"] in md and got["tuned_winner"]["sentence"] in md
