"""The tune figure: units on the colour bar and the gains, honest titles, notes not titles."""

from pathlib import Path

import slewopt

TWO_MASS = Path(__file__).resolve().parents[2] / "problems" / "two_mass.toml"


def test_tune_figure_titles_units_and_colour_bar(tmp_path):
    path = tmp_path / "tm.toml"
    path.write_text(TWO_MASS.read_text() + '\n[uncertainty]\nstiffness = 0.2\n'
                    '[tuning]\nmax_overshoot = "0.5 m"\n')
    res = slewopt.tune(path, law="I", draws=4, popsize=3, generations=2, modes=1, elements=4)
    fig = res.plot()
    titles = [ax.get_title() for ax in fig.axes]
    labels = [ax.get_xlabel() for ax in fig.axes] + [ax.get_ylabel() for ax in fig.axes]
    assert not any(t.startswith("not settled") for t in titles)
    for ax in fig.axes:  # a settling-time axis is never titled "Maneuver time"
        if ax.get_xlabel() == "settling time [s]":
            assert "Maneuver time" not in ax.get_title()
    assert "g1 [N/m]" in labels and "g2 [N s/m]" in labels and "overshoot [m]" in labels
    bars = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert len(bars) == 1 and bars[0].get_xlabel().startswith("settling_time [s]")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any(t.startswith("not settled within the run:") for t in texts)
