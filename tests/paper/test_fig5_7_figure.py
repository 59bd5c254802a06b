"""The paper's Fig 5-7 figure: Fig 7's gains with their units, the operating point marked."""

from types import SimpleNamespace

import numpy as np

from slewopt.paper.figures import fig5_7_figure
from slewopt.problem.spec import DisplayUnits
from slewopt.problem.units import to_display


def test_fig7_panel_gives_gains_with_units_and_marks_the_operating_point():
    alpha, u_max = np.linspace(0.0, 0.24, 4), np.linspace(1.0, 5.0, 5)  # SI [N m]
    a, u = np.meshgrid(alpha, u_max, indexing="ij")
    surfaces = SimpleNamespace(alpha=alpha, u_max=u_max, tf=3.0 + a + 1.0 / u,
                               residual_energy=1e-3 * (1.0 + u) * (0.3 - a), n_flexible=2)
    gains = np.array([17.0, 106.0, 0.5])  # SI: N m/rad, N m s/rad, -
    mu = SimpleNamespace(mu_max=0.01 * (1.0 + a + u), gains=gains)
    units = DisplayUnits(torque="ozf*in")
    k = to_display(1.0, "ozf*in")
    design = (0.2, 2.8247)  # alpha, u_max [N m] (400 ozf*in)
    fig = fig5_7_figure(SimpleNamespace(surfaces=surfaces, mu=mu), units, design)
    ax7 = next(x for x in fig.axes if x.get_title().startswith("Fig 7"))
    title = ax7.get_title()
    assert f"g1 = {17.0 * k:.4g} ozf·in/rad" in title
    assert f"g2 = {106.0 * k:.4g} ozf·in·s/rad" in title and "g3 = 0.5" in title
    (pt,) = [ln for ln in ax7.get_lines() if ln.get_gid() == "operating_point"]
    np.testing.assert_allclose([pt.get_xdata()[0], pt.get_ydata()[0]], [2.8247 * k, 0.2])
    text = ax7.get_legend().get_texts()[0].get_text()
    assert f"u_max {2.8247 * k:.4g} ozf·in" in text and "alpha 0.2" in text
