"""Every result type follows one protocol: summary (the command's text), to_dict (its --json),
units, save + load round trip, plot returns a figure, to_pandas where the result is a table."""

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

import slewopt
from slewopt.cli.main import main
from slewopt.results import JobResult

KINDS = ["simulation", "tuning", "validation", "min_time", "min_time_rate_limited",
         "min_time_robust", "comparison", "surfaces", "frontier"]


@pytest.mark.parametrize("kind", KINDS)
def test_every_result_follows_the_protocol(kind, results, tmp_path, capsys):
    res, argv = results[kind]
    assert isinstance(res, JobResult) and res.kind == kind
    d = res.to_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d  # plain JSON values
    assert d["problem"] and isinstance(res.units, dict) and res.units
    assert res.units == d["units"]
    text = res.summary()
    assert text.startswith(d["problem"])
    # the command prints the same text (the others: test_front_door, without wall times)
    if kind in ("simulation", "surfaces", "frontier"):
        assert main([str(a) for a in argv]) == 0
        assert capsys.readouterr().out.rstrip("\n") == text
    # save + load: same numbers, same text, same arrays; files written whole
    paths = res.save(tmp_path / "run")
    assert all(p.exists() for p in paths)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left
    back = slewopt.load_result(tmp_path / "run")
    assert type(back) is type(res)
    assert back.to_dict() == d and back.summary() == res.summary()
    assert set(back.arrays) == set(res.arrays)
    for k, v in res.arrays.items():
        np.testing.assert_array_equal(back.arrays[k], v)
    with pytest.raises(ValueError, match="loaded from a file"):
        back.plot()
    # a figure, and the file when asked
    fig = res.plot(tmp_path / "fig.png")
    assert isinstance(fig, Figure) and (tmp_path / "fig.png").stat().st_size > 5_000
    # tables
    cols = res.table()
    if cols is not None:
        df = res.to_pandas()
        assert list(df.columns) == list(cols) and len(df) == len(next(iter(cols.values())))


def test_table_contents_are_the_results_numbers(results):
    sim = results["simulation"][0]
    df = sim.to_pandas()
    assert df["theta"].iloc[0] == 0.0 and df["t"].iloc[-1] == pytest.approx(20.0, abs=0.02)
    cmp = results["comparison"][0].to_pandas()
    assert cmp["name"].iloc[0] == "bang-bang"
    assert cmp["tf"].iloc[0] == pytest.approx(2 * np.sqrt(2.0))
    tun = results["tuning"][0]
    t = tun.to_pandas()
    assert len(t) == tun.data["evaluations"] - 1 and {"g1", "g2", "objective"} <= set(t)
    val = results["validation"][0].to_pandas()
    assert len(val) == 4 and np.all(np.abs(val["stiffness_factor"] - 1) <= 0.2)
    surf = results["surfaces"][0].to_pandas()
    assert len(surf) == 16 and surf["alpha"].max() == pytest.approx(0.24)


def test_loading_something_else_is_a_clear_error(tmp_path):
    (tmp_path / "x.json").write_text('{"tf": 1}')
    with pytest.raises(ValueError, match="not a slewopt result file"):
        slewopt.load_result(tmp_path / "x")
    with pytest.raises(ValueError, match="not a readable slewopt result"):
        slewopt.load_result(tmp_path / "missing")
