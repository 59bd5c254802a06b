"""The minimum-time figure: the problem's units, and a zoomed inset on a cluster of switches."""

from pathlib import Path

import pytest

import slewopt
from slewopt.ocp.plots import switch_cluster

ROOT = Path(__file__).resolve().parents[2]


def test_switch_cluster_finds_the_tight_run():
    # three switches 10 ms apart in a 4 s slew, two isolated ones
    lo, hi = switch_cluster([1.0, 1.95, 1.96, 1.97, 3.0], 4.0)
    assert lo == pytest.approx(1.95 - 0.02) and hi == pytest.approx(1.97 + 0.02)
    assert switch_cluster([1.0, 2.0, 3.0], 4.0) is None  # nothing closer than 2 % of tf
    assert switch_cluster([2.0], 4.0) is None


def test_tamu_plot_in_oz_in_and_inches_with_a_zoom():
    res = slewopt.min_time(ROOT / "problems" / "tamu1991.toml", modes=2, elements=8)
    fig = res.plot()
    ax_u = fig.axes[0]
    assert ax_u.get_ylabel() == "torque u [ozf*in]"
    assert max(abs(v) for v in ax_u.get_lines()[0].get_ydata()) == pytest.approx(400, rel=1e-6)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "hub angle [deg]" in labels and "tip deflection [in]" in labels
    (inset,) = ax_u.child_axes
    lo, hi = inset.get_xlim()
    inside = [s for s in res.to_dict()["switch_times"] if lo <= s <= hi]
    assert len(inside) >= 2 and hi - lo < 0.1 * res.to_dict()["tf"]


def test_two_mass_plot_in_metres_and_newtons():
    fig = slewopt.min_time(ROOT / "problems" / "two_mass.toml", modes=1).plot()
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_visible()]
    assert "force u [N]" in labels and "position [m]" in labels
    assert not any("57.3" in s or "deg" in s for s in labels)
