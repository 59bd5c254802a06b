"""Figure of a closed-loop run: the histories the paper shows (matplotlib, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from slewopt._io import atomic_write

__all__ = ["plot_run"]


def plot_run(run, path=None, *, member: int = 0, units=None, readout=None) -> Figure:
    """Hub angle (with reference), rate, torque, root moment and tip deflection; torques and
    lengths in ``units`` (a :class:`~slewopt.problem.spec.DisplayUnits`, e.g. the problem's;
    default N m and mm). ``readout`` (a :class:`~slewopt.problem.readout.Readout`) names the
    slewed coordinate and effort: for a translation problem positions are drawn in its length
    unit and the effort is a force (default: a rotation in deg and a torque)."""
    from slewopt.problem.readout import Readout
    from slewopt.problem.units import to_display

    if readout is None:
        readout = Readout(True, "deg", "N m" if units is None else units.torque,
                          "N m" if units is None else units.torque)

    tq = "N m" if units is None else units.torque
    ln = "mm" if units is None else units.length
    k_t = 1.0 if units is None else to_display(1.0, units.torque)
    k_l = 1e3 if units is None else to_display(1.0, units.length)
    h = run.history
    fig = Figure(figsize=(12, 9), layout="constrained")
    axes = fig.subplots(3, 2).ravel()
    t = h.t
    _, th_r, w_r, _ = run.reference.at(t)
    deg = readout.pos
    what = "hub angle" if readout.rotation else "position"
    axes[0].plot(t, deg(h.theta[member]), label=what)
    axes[0].plot(t, deg(np.broadcast_to(th_r, t.shape)), "--", lw=0.9, label="reference")
    axes[0].set(ylabel=f"{readout.position_name} [{readout.position}]",
                title=f"Law {run.law}: {what}")
    axes[0].legend(fontsize=8)
    rate = "hub rate" if readout.rotation else "velocity"
    axes[1].plot(t, deg(h.rate[member]), label=rate)
    axes[1].plot(t, deg(np.broadcast_to(w_r, t.shape)), "--", lw=0.9, label="reference")
    axes[1].set(ylabel=f"{'rate' if readout.rotation else 'velocity'} [{readout.rate}]",
                title=rate[0].upper() + rate[1:])
    eff = readout.effort_name
    axes[2].plot(t, k_t * h.torque[member], lw=0.9)
    axes[2].set(ylabel=f"{eff} [{tq}]", title=f"Applied (saturated) {eff}")
    for ax, name, scale, label in ((axes[3], "root_moment", k_t, f"root moment M0 [{tq}]"),
                                   (axes[4], "tip_deflection", k_l, f"tip deflection [{ln}]")):
        if name in h.outputs:
            ax.plot(t, scale * h.outputs[name][member], lw=0.8)
        elif not readout.rotation:
            ax.set_visible(False)  # a lumped system has no beam root or tip
        ax.set(ylabel=label, title=label.split(" [")[0][0].upper() + label.split(" [")[0][1:])
    axes[5].plot(t, h.stuck[member].astype(float), lw=0.9)
    axes[5].set(ylabel="stuck (1) / sliding (0)", title="Bearing")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig
