"""compare --closed-loop: every reference in the realistic loop, rows comparable (#19)."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binom

import slewopt
from slewopt.cli.main import main
from slewopt.design.closed_loop import pick_winner

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"
SMALL = {"modes": 2, "elements": 6, "duration": 9.0}
DRAWS = 100  # enough for a finite upper end of the p95's 95 % interval


@pytest.fixture(scope="module")
def cmp():
    return slewopt.compare(TAMU, closed_loop=True, draws=DRAWS,
                           references=["torque-shaped", "zv", "torque-shaped"], **SMALL)


def test_torque_shaped_row_is_simulate(cmp):
    sim = slewopt.simulate(TAMU, law="II", **SMALL).to_dict()
    nom = cmp.data["rows"][0]["nominal"]
    assert nom["settling_time_s"] == sim["settling_time_s"]
    assert nom["overshoot"] == sim["overshoot_deg"]
    assert nom["saturation_time_s"] == sim["saturation_time_s"]
    assert cmp.data["rows"][0]["gains"] == [3000.0, 800.0, 0.0]


def test_torque_shaped_draws_are_validate(cmp):
    val = slewopt.validate(TAMU, "3000,800,0", draws=DRAWS, **SMALL)
    np.testing.assert_array_equal(cmp.arrays["draw_factors"], val.arrays["draw_factors"])
    for name in ("settling_time", "overshoot", "residual_energy", "peak_root_moment"):
        np.testing.assert_array_equal(cmp.arrays[name][0], val.arrays[f"validation_{name}"])
    oos = val.data["validation"]["out_of_sample"]
    p = cmp.data["rows"][0]["p95"]
    assert p["settling_time_s"] == oos["settling_time_s"]
    assert p["overshoot"] == oos["overshoot_deg"]


def test_p95_and_intervals_from_the_draws(cmp):
    n, q = DRAWS, 0.95
    # ranks of the distribution-free interval, by summing the binomial pmf directly
    pmf = [math.comb(n, k) * q ** k * (1 - q) ** (n - k) for k in range(n + 1)]
    cdf = np.cumsum(pmf)
    lo_rank = int(np.argmax(cdf >= 0.025))          # P(B < l) < 0.025
    hi_rank = int(np.argmax(cdf >= 0.975)) + 1
    assert (lo_rank, hi_rank) == (int(binom.ppf(0.025, n, q)), int(binom.ppf(0.975, n, q)) + 1)
    assert 1 <= lo_rank < hi_rank <= n
    for i, row in enumerate(cmp.data["rows"]):
        for key, name, scale in (("settling_time_s", "settling_time", 1.0),
                                 ("overshoot", "overshoot", math.degrees(1.0))):
            x = np.sort(cmp.arrays[name][i]) * scale
            e = row["p95"][key]
            assert e["value"] == pytest.approx(x[math.ceil(q * n) - 1], rel=1e-12)
            assert e["value"] == pytest.approx(np.quantile(x, q, method="inverted_cdf"),
                                               rel=1e-12)
            assert e["low"] == pytest.approx(x[lo_rank - 1], rel=1e-12)
            assert e["high"] == pytest.approx(x[hi_rank - 1], rel=1e-12)
        met = ((cmp.arrays["overshoot"][i] <= math.radians(3.0))
               & (cmp.arrays["settling_time"][i] <= 8.0 - 1e-12))
        assert row["fraction_meeting"]["fraction"] == pytest.approx(np.mean(met))


def test_rows_are_comparable(cmp):
    a, zv, b = cmp.data["rows"]
    assert a == b  # the same reference twice: the same draws, the same noise
    for name in ("settling_time", "overshoot", "residual_energy"):
        np.testing.assert_array_equal(cmp.arrays[name][0], cmp.arrays[name][2])
        assert not np.array_equal(cmp.arrays[name][0], cmp.arrays[name][1])
    assert zv["tf"] < a["tf"]  # the shaped bang-bang is the shorter reference


def test_workers_do_not_change_the_numbers():
    kw = dict(closed_loop=True, draws=6, references="zv;versine", **SMALL)
    one = slewopt.compare(TAMU, workers=1, **kw)
    two = slewopt.compare(TAMU, workers=2, **kw)
    assert one.data == two.data
    for k, v in one.arrays.items():
        np.testing.assert_array_equal(two.arrays[k], v)


def test_tuned_gains_are_tune_fleets():
    kw = dict(fleet=2, popsize=2, generations=1, draws=4, seed=3, **SMALL)
    res = slewopt.compare(TAMU, closed_loop=True, tuned=True, references="torque-shaped",
                          **kw)
    tun = slewopt.tune(TAMU, law="II", **kw)
    row = res.data["tuned_rows"][0]
    np.testing.assert_allclose(row["gains"], tun.data["gains"], rtol=1e-12)
    assert row["tuned"] and not res.data["rows"][0]["tuned"]
    assert "tuned_settling_time" in res.arrays


def test_winner_logic():
    names = ["a", "b", "c", "d"]
    # b is fastest but infeasible; c beats a by 0.5 s with separated intervals
    w = pick_winner(names, [6.0, 5.0, 5.5, math.inf], [5.9, 4.9, 5.4, 6.0],
                    [6.1, 5.1, 5.6, math.inf], [True, False, True, True])
    assert (w.name, w.runner_up, w.feasible, w.separated) == ("c", "a", True, True)
    assert w.margin == pytest.approx(0.5) and w.relative == pytest.approx(0.5 / 6.0)
    # overlapping intervals are no clear win
    w = pick_winner(names[:2], [5.0, 5.2], [4.8, 5.0], [5.3, 5.4], [True, True])
    assert (w.name, w.separated) == ("a", False) and "overlap" in w.sentence()
    # none feasible: the fastest is named, and said to be infeasible
    w = pick_winner(names[:2], [7.0, 6.0], [6.9, 5.9], [7.1, 6.1], [False, False])
    assert (w.name, w.feasible) == ("b", False) and "none meets" in w.sentence()
    # a runner-up that never settles in 95 % of the draws: an infinite margin
    w = pick_winner(names[:2], [6.0, math.inf], [5.9, 6.5], [6.1, math.inf], [True, True])
    assert w.name == "a" and w.margin == math.inf and w.separated
    assert "never settles" in w.sentence()
    # ties go to the first row; nothing settles: no winner
    assert pick_winner(names[:2], [6.0, 6.0], [6, 6], [6, 6], [True, True]).name == "a"
    assert pick_winner(names[:1], [math.inf], [1.0], [math.inf], [True]).name is None


@pytest.mark.parametrize("kw, match", [
    ({"closed_loop": True, "references": "zv;chebyshev"}, "reference 'chebyshev'"),
    ({"closed_loop": True, "references": "zv;"}, "--reference = 'zv;'"),
    ({"closed_loop": True, "references": ["zv"], "alpha": 0.1}, "--alpha, --mintime-modes"),
    ({"closed_loop": True, "law": "I"}, "--law = 'I'"),
    ({"closed_loop": True, "level": 1.0}, "--level: open-loop options"),
    ({"closed_loop": True, "model": "exact"}, "--model = 'exact'"),
    ({"closed_loop": True, "fleet": 8}, "--fleet: only with --tuned"),
    ({"closed_loop": True, "gains": "3000,-1,0"}, "outside the Lyapunov-stable region"),
    ({"closed_loop": True, "draws": 0}, "--draws"),
    ({"closed_loop": True, "workers": 0}, "--workers"),
    ({"draws": 10}, "--draws: only with --closed-loop"),
    ({"tuned": True}, "--tuned: only with --closed-loop"),
    ({"closed_loop": True, "tuned": True, "duration": 8.0}, "max_settling = 8 s: must be below"),
])
def test_bad_options_are_one_line_errors(kw, match):
    with pytest.raises(ValueError, match=match) as err:
        slewopt.compare(TAMU, **kw)
    assert "\n" not in str(err.value)


def test_command_line(capsys, tmp_path):
    argv = ["compare", str(TAMU), "--closed-loop", "--draws", "3", "--reference", "ei",
            "--modes", "2", "--elements", "6", "--duration", "9", "--workers", "1",
            "--save", str(tmp_path / "c")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("tamu1991: every reference in the realistic loop")
    assert "ei" in out and "winner: ei, the only candidate" in out
    back = slewopt.load_result(tmp_path / "c")
    assert back.data["rows"][0]["name"] == "ei" and back.summary() == out.rstrip("\n")
    assert main(["compare", str(TAMU), "--tuned"]) == 2
    assert "--tuned: only with --closed-loop" in capsys.readouterr().err
