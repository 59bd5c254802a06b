"""Figure of a minimum-time result (matplotlib, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from slewopt._io import atomic_write

__all__ = ["plot_min_time", "switch_cluster"]


def switch_cluster(switches, tf: float, rel_gap: float = 0.02) -> tuple[float, float] | None:
    """The time window of the tightest cluster of switches, or ``None``.

    A cluster is a run of consecutive switches each less than ``rel_gap * tf`` after the
    previous one; the run holding the smallest gap is returned, padded by its own span (at
    least the smallest gap) on each side.
    """
    s = np.sort(np.asarray(switches, float))
    if s.size < 2 or not tf > 0:
        return None
    gaps = np.diff(s)
    i = int(np.argmin(gaps))
    if gaps[i] >= rel_gap * tf:
        return None
    lo, hi = i, i + 1
    while lo > 0 and gaps[lo - 1] < rel_gap * tf:
        lo -= 1
    while hi < s.size - 1 and gaps[hi] < rel_gap * tf:
        hi += 1
    span = s[hi] - s[lo]
    pad = max(span, gaps[i])
    return float(s[lo] - pad), float(s[hi] + pad)


def plot_min_time(result, path=None, *, units=None, readout=None) -> Figure:
    """Torque with its switches (and a zoomed inset around the tightest cluster of switches),
    the switching function, the slewed coordinate and the tip deflection.

    ``units`` (a :class:`~slewopt.problem.spec.DisplayUnits`) gives the torque (or force) and
    length units, ``readout`` (a :class:`~slewopt.problem.readout.Readout`) the slewed
    coordinate's (default: N m, mm and a rotation in deg).
    """
    from slewopt.problem.readout import Readout
    from slewopt.problem.units import to_display

    tq = "N m" if units is None else units.torque
    k_t = 1.0 if units is None else to_display(1.0, units.torque)
    ln = "mm" if units is None else units.length
    k_l = 1e3 if units is None else to_display(1.0, units.length)
    if readout is None:
        readout = Readout(True, "deg", tq, tq)
    eff = readout.effort_name
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    (ax_u, ax_s), (ax_th, ax_y) = fig.subplots(2, 2)
    ax_u.plot(result.t, k_t * result.u, lw=1.2, drawstyle="steps-post")
    for s in result.switch_times:
        ax_u.axvline(s, color="k", lw=0.4, alpha=0.5)
    ax_u.set(xlabel="time [s]", ylabel=f"{eff} u [{tq}]",
             title=f"Minimum-time {eff}: tf = {result.tf:.6f} s "
                   f"({'certified' if result.certified else 'NOT certified'})")
    window = switch_cluster(result.switch_times, result.tf)
    if window is not None:
        ax_u.set_ylim(-1.9 * k_t * np.max(np.abs(result.u)), 1.15 * k_t * np.max(np.abs(result.u)))
        ins = ax_u.inset_axes([0.06, 0.05, 0.38, 0.3])  # below the first arc, left of the last
        inside = [s for s in result.switch_times if window[0] <= s <= window[1]]
        ins.step(result.t, k_t * result.u, where="post", lw=1.2)
        for s in inside:
            ins.axvline(s, color="k", lw=0.5, alpha=0.6)
        ins.set_xlim(*window)
        ins.set_title(f"zoom: {len(inside)} switches in {1e3 * (max(inside) - min(inside)):.3g} "
                      "ms", fontsize=8)
        ins.tick_params(labelsize=7)
        ins.xaxis.set_major_locator(MaxNLocator(3))
        ins.yaxis.set_major_locator(MaxNLocator(3))
        ax_u.indicate_inset_zoom(ins, edgecolor="0.4")
    if result.sigma is not None:
        scale = np.max(np.abs(result.sigma)) or 1.0
        ax_s.plot(result.t, result.sigma / scale, lw=1.0)
        ax_s.axhline(0, color="k", lw=0.5)
        ax_s.set(xlabel="time [s]", ylabel="sigma / max|sigma|",
                 title="Switching function lambda^T B (Pontryagin)")
    modal = result.modal
    if modal is not None:
        q = result.x[:, : modal.n_modes] @ modal.Phi.T
        what = "hub angle" if readout.rotation else "position"
        ax_th.plot(result.t, readout.pos(q @ modal.model.slewed), lw=1.2)
        ax_th.set(xlabel="time [s]", ylabel=f"{what} [{readout.position}]",
                  title=what[0].upper() + what[1:])
        if "tip_deflection" in modal.output_names:
            i = modal.output_index("tip_deflection")
            ax_y.plot(result.t, k_l * (result.x @ modal.C[i]), lw=0.9)
            ax_y.set(xlabel="time [s]", ylabel=f"tip deflection [{ln}]", title="Tip deflection")
        else:
            ax_y.set_visible(False)  # a lumped system has no beam tip
    for ax in (ax_u, ax_s, ax_th, ax_y):
        ax.grid(True, alpha=0.3)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig
