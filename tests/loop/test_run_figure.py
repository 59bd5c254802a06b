"""The simulate figure: a title with the law, reference, gains (problem units) and damping,
and the metrics' settling band and settling time on the angle panel."""

from pathlib import Path

import numpy as np
import pytest

import slewopt

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
TAMU = PROBLEMS / "tamu1991.toml"


def _lines(ax, gid):
    return [ln for ln in ax.get_lines() if ln.get_gid() == gid]


@pytest.fixture(scope="module")
def law2():
    return slewopt.simulate(TAMU, law="II", modes=1, elements=4, ideal=True, duration=8.0)


def test_title_names_law_reference_gains_in_problem_units_and_damping(law2):
    d = law2.to_dict()
    title = law2.plot()._suptitle.get_text()
    g = d["gains"]
    assert "Law II" in title and f"reference {d['reference_name']}" in title
    assert f"g1 = {g[0]:.4g} ozf*in/rad" in title and f"g2 = {g[1]:.4g} ozf*in*s/rad" in title
    assert f"g3 = {g[2]:.3g}" in title
    assert f"damping {d['damping_ratio']:.3g}" in title and d["problem"] in title
    assert g[0] > 100  # ozf*in/rad, not N m/rad: the paper's 2408-ish, not 17


def test_band_lines_at_target_plus_minus_band_and_settling_time(law2):
    d = law2.to_dict()
    ax = law2.plot().axes[0]
    band_deg = d["band"] * 40.0  # the problem's 40 deg slew, from 0
    ys = sorted(ln.get_ydata()[0] for ln in _lines(ax, "settling_band"))
    np.testing.assert_allclose(ys, [40.0 - band_deg, 40.0 + band_deg], rtol=1e-9)
    (ts,) = _lines(ax, "settling_time")
    assert d["settling_time_s"] is not None
    np.testing.assert_allclose(ts.get_xdata()[0], d["settling_time_s"], rtol=1e-12)
    labels = ax.get_legend_handles_labels()[1]
    assert f"2 % settling band (+/- {band_deg:.3g} deg)" in labels
    assert f"settled at {d['settling_time_s']:.2f} s" in labels


def test_open_loop_and_law_one_titles():
    ol = slewopt.simulate(TAMU, law="II", modes=1, elements=4, ideal=True, duration=6.0,
                          open_loop=True)
    assert "open loop (no feedback)" in ol.plot()._suptitle.get_text()
    one = slewopt.simulate(TAMU, law="I", modes=1, elements=4, ideal=True, duration=6.0,
                           band=0.05)
    fig = one.plot()
    assert "Law I, fixed-point reference" in fig._suptitle.get_text()
    ys = sorted(ln.get_ydata()[0] for ln in _lines(fig.axes[0], "settling_band"))
    np.testing.assert_allclose(ys, [38.0, 42.0], rtol=1e-9)  # 5 % of 40 deg


def test_lumped_band_in_its_length_unit():
    res = slewopt.simulate(PROBLEMS / "two_mass.toml", law="II", modes=1, ideal=True,
                           duration=15.0)
    fig = res.plot()
    ys = sorted(ln.get_ydata()[0] for ln in _lines(fig.axes[0], "settling_band"))
    np.testing.assert_allclose(ys, [0.98, 1.02], rtol=1e-9)  # 2 % of 1 m, in m
    assert "N/m" in fig._suptitle.get_text() and "damping 0" in fig._suptitle.get_text()
