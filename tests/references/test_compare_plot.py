"""The compare figure: the problem's units, one bar per profile for the root moment, and one
legend outside the data."""

from pathlib import Path

import numpy as np
import pytest

import slewopt

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"


def test_compare_figure_is_readable_and_in_the_problems_units():
    res = slewopt.compare(TAMU, modes=1, elements=4, mintime_modes=-1, robustness_points=5)
    d = res.to_dict()
    fig = res.plot()
    ax_m = next(a for a in fig.axes if a.get_title().startswith("Root bending moment"))
    widths = [p.get_width() for p in ax_m.patches]
    np.testing.assert_allclose(widths, [r["peak_root_moment"] for r in d["profiles"]],
                               rtol=1e-9)  # the bars are the table's ozf*in values
    assert [t.get_text() for t in ax_m.get_yticklabels()] == [r["name"] for r in d["profiles"]]
    assert "[ozf*in]" in ax_m.get_xlabel()
    labels = [a.get_ylabel() for a in fig.axes]
    assert "torque u [ozf*in]" in labels and "tip deflection [in]" in labels
    assert all(a.get_legend() is None for a in fig.axes) and len(fig.legends) == 1


def test_translation_compare_figure_reads_force_and_position():
    two_mass = TAMU.parent / "two_mass.toml"
    fig = slewopt.compare(two_mass, modes=1, mintime_modes=-1, robustness_points=5).plot()
    labels = [a.get_ylabel() for a in fig.axes if a.get_visible()]
    assert "force u [N]" in labels and "position error at tf [m]" in labels
    assert "residual energy at tf [J]" in labels
    assert not any("torque" in s or "angle" in s for s in labels)


def test_lumped_compare_figure_has_no_blank_beam_panels():
    """A lumped model has no root moment or tip deflection: no (hidden, blank) panel for them,
    four drawn panels in a 2 x 2 grid."""
    two_mass = TAMU.parent / "two_mass.toml"
    fig = slewopt.compare(two_mass, modes=1, mintime_modes=-1, robustness_points=5).plot()
    assert all(a.get_visible() for a in fig.axes)
    assert sorted(a.get_title() for a in fig.axes) == [
        "Open-loop force", "Residual energy vs design inertia", "Robustness to design inertia",
        "Robustness to frequency error"]
    assert {a.get_subplotspec().get_gridspec().ncols for a in fig.axes} == {2}


def test_translation_fig7_is_in_length_per_second():
    """Fig 7's mu of a translation problem is a velocity (m/s), not the metres x 57.3 that
    'deg/s' gave: the same numbers as the rotation formula, without the degree factor."""
    two_mass = TAMU.parent / "two_mass.toml"
    res = slewopt.surfaces(two_mass, grid=3, modes=1, mu_gains="5,5,0")
    d = res.to_dict()
    assert "mu_max_deg_s" not in d and d["units"]["mu_max"] == "m/s"
    live = res.live[1].mu_max  # SI (m/s)
    np.testing.assert_allclose(d["mu_max"], live, rtol=1e-12)
    fig = res.plot_mu()
    assert any("max mu [m/s]" in a.get_ylabel() for a in fig.axes)
    assert "m/s" in res.summary().splitlines()[-1] and "deg" not in res.summary()


def test_compare_colours_highlight_and_band_level():
    """One colour per profile in every panel; the time histories draw only the highlighted
    profiles in colour (the rest grey); the band level line sits at the job's level and its
    legend entry gives the value and unit."""
    from matplotlib.colors import to_rgba

    from slewopt.references.plots import default_highlight

    res = slewopt.compare(TAMU, modes=1, elements=4, mintime_modes=-1, robustness_points=5)
    d = res.to_dict()
    fig = res.plot()
    names = [r["name"] for r in d["profiles"]]
    ax_m = next(a for a in fig.axes if a.get_title().startswith("Root bending moment"))
    ax_r = next(a for a in fig.axes if a.get_title() == "Robustness to frequency error")
    ax_u = next(a for a in fig.axes if a.get_title() == "Open-loop torque")
    bar = {n: p.get_facecolor() for n, p in zip(names, ax_m.patches, strict=True)}
    rob = {ln.get_label(): to_rgba(ln.get_color()) for ln in ax_r.get_lines()
           if ln.get_label() in bar}
    assert rob == bar  # the same colour for a profile in the bars and the curves
    chosen = default_highlight(res.live[0])
    assert names[0] in chosen and any("torque-shaped" in n for n in chosen)
    assert len(chosen) < len(names)
    for ln in ax_u.get_lines():
        grey = to_rgba(ln.get_color()) == to_rgba("0.72")
        assert grey == (ln.get_label() not in chosen)
        if not grey:
            assert to_rgba(ln.get_color()) == bar[ln.get_label()]
    (level,) = [ln for ln in ax_r.get_lines() if ln.get_gid() == "band_level"]
    np.testing.assert_allclose(level.get_ydata()[0], d["level"], rtol=1e-12)
    unit = d["units"]["residual_energy"]
    assert level.get_label().startswith(f"band level {d['level']:.3g} {unit}")
    assert "robustness band" in level.get_label()
    leg = [t.get_text() for t in fig.legends[0].get_texts()]
    assert level.get_label() in leg
    with pytest.raises(ValueError, match="highlight"):
        res.live[0].plot(highlight=["no such profile"])


def test_fig7_title_gains_with_units_and_operating_point():
    res = slewopt.surfaces(TAMU, grid=3, modes=1, elements=4, mu_gains="2408,15000,0.5")
    d = res.to_dict()
    ax = res.plot_mu().axes[0]
    title = ax.get_title()
    assert "g1 = 2408 ozf*in/rad" in title and "g2 = 1.5e+04 ozf*in*s/rad" in title
    assert "g3 = 0.5" in title
    (pt,) = [ln for ln in ax.get_lines() if ln.get_gid() == "operating_point"]
    np.testing.assert_allclose([pt.get_xdata()[0], pt.get_ydata()[0]], [400.0, 0.2],
                               rtol=1e-9)  # the problem's u_max [ozf*in] and alpha
    assert d["problem_alpha"] == 0.2
    assert "u_max 400 ozf*in" in ax.get_legend().get_texts()[0].get_text()
