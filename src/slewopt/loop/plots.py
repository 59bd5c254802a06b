"""Figure of a closed-loop run: the histories the paper shows (matplotlib, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from slewopt._io import atomic_write

__all__ = ["plot_run", "run_title"]


def run_title(run, *, member: int = 0, units=None, readout=None,
              reference_name: str | None = None, setting: str | None = None) -> str:
    """The figure title of a run: law, reference, gains in display units (``units``' torque
    per rad, or per m for a translation) and the flexible modes' damping ratio; ``setting``
    (e.g. the problem name and loop setting) is a second line."""
    from slewopt.problem.units import to_display

    tq = "N m" if units is None else units.torque
    per = "rad" if readout is None or readout.rotation else "m"
    g = np.atleast_2d(run.gains)[member]
    if not np.any(g):
        gains = "open loop (no feedback)"
    else:
        gains = (f"g1 = {to_display(g[0], tq):.4g} {tq}/{per}, g2 = {to_display(g[1], tq):.4g}"
                 f" {tq}*s/{per}, g3 = {g[2]:.3g}")
    zeta = np.asarray(run.modal.zeta, float)[1:]
    damping = ("rigid" if zeta.size == 0 else f"damping {zeta[0]:.3g}" if np.ptp(zeta) == 0
               else f"damping {zeta.min():.3g}-{zeta.max():.3g}")
    ref = ("fixed-point reference" if run.law == "I" else
           f"reference {reference_name}" if reference_name else "reference flown")
    first = f"Law {run.law}, {ref}; {gains}; {damping}"
    return first if not setting else f"{first}\n{setting}"


def plot_run(run, path=None, *, member: int = 0, units=None, readout=None,
             reference_name: str | None = None, setting: str | None = None) -> Figure:
    """Hub angle (with reference), rate, torque, root moment and tip deflection; torques and
    lengths in ``units`` (a :class:`~slewopt.problem.spec.DisplayUnits`, e.g. the problem's;
    default N m and mm). ``readout`` (a :class:`~slewopt.problem.readout.Readout`) names the
    slewed coordinate and effort: for a translation problem positions are drawn in its length
    unit and the effort is a force (default: a rotation in deg and a torque).

    The title (:func:`run_title`) gives the law, the reference (``reference_name``), the gains
    and the damping, with ``setting`` as a second line. The angle panel shows the settling band
    of the run's metrics (``run.metrics.band`` about the target: lines with gid
    ``"settling_band"``) and the settling time (a vertical line with gid ``"settling_time"``),
    and an inset zooms on the band."""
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
    theta = h.theta[member]
    axes[0].plot(t, deg(theta), label=what)
    axes[0].plot(t, deg(np.broadcast_to(th_r, t.shape)), "--", lw=0.9, label="reference")
    corner = _settling_band(axes[0], run, member, deg, readout, t, theta)
    axes[0].set(ylabel=f"{readout.position_name} [{readout.position}]",
                title=f"Law {run.law}: {what}")
    axes[0].legend(fontsize=8, loc=corner)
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
    fig.suptitle(run_title(run, member=member, units=units, readout=readout,
                           reference_name=reference_name, setting=setting), fontsize=11)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig


def _settling_band(ax, run, member, pos, readout, t, theta) -> str:
    """The metrics' settling band about the target and the settling time, on ``ax`` (position
    drawn through ``pos``), with an inset zoomed on the band where the late data leave room for
    it (a run that settles); returns the legend location (the corner away from the data)."""
    band = float(run.metrics.band)
    start, target = float(theta[0]), float(np.atleast_1d(run.reference.at(t[-1:])[1])[-1])
    slew = abs(target - start)
    frac = f"{100 * band / slew:.3g} % " if slew > 0 else ""
    lo, hi = pos(target - band), pos(target + band)
    lo, hi = min(lo, hi), max(lo, hi)
    ts = float(run.metrics.settling_time[member])
    ax.axhspan(lo, hi, color="0.85", alpha=0.5, lw=0, zorder=0)
    for k, y in enumerate((lo, hi)):
        ax.axhline(y, color="0.4", lw=0.7, ls=":", gid="settling_band",
                   label=f"{frac}settling band (+/- {(hi - lo) / 2:.3g} {readout.position})"
                   if k == 0 else None)
    if np.isfinite(ts):
        ax.axvline(ts, color="C3", lw=0.9, ls="-.", gid="settling_time",
                   label=f"settled at {ts:.2f} s")
    else:
        ax.plot([], [], " ", label="not settled within the run")
    # the inset goes in the right part of the panel, between the legend and the late data
    y = pos(theta)
    up = pos(target) >= pos(start)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    late = t >= x0 + 0.55 * (x1 - x0)
    if not late.any() or y1 <= y0:
        return "lower right" if up else "upper right"
    edge = (min(y[late].min(), lo) - y0) / (y1 - y0) if up else (
        (max(y[late].max(), hi) - y0) / (y1 - y0))
    bottom, top = (0.45, edge - 0.1) if up else (edge + 0.04, 0.52)
    if np.isfinite(ts) and top - bottom >= 0.18:  # nothing to zoom on if never settled
        inset = ax.inset_axes([0.56, bottom, 0.41, min(top - bottom, 0.36)])
        inset.axhspan(lo, hi, color="0.85", alpha=0.5, lw=0, zorder=0)
        for v in (lo, hi):
            inset.axhline(v, color="0.4", lw=0.7, ls=":")
        if np.isfinite(ts):
            inset.axvline(ts, color="C3", lw=0.9, ls="-.")
        inset.plot(t, y, lw=0.9)
        inset.plot(t, pos(np.broadcast_to(run.reference.at(t)[1], t.shape)), "--", lw=0.8)
        near = np.abs(theta - target) <= 4 * band
        first = t[np.argmax(near)] if near.any() else t[0]
        t0 = ts if np.isfinite(ts) else t[-1]
        inset.set_xlim(max(t[0], min(first, t0) - 0.1 * (t[-1] - t[0])), t[-1])
        half = (hi - lo) / 2
        inset.set_ylim((lo + hi) / 2 - 3 * half, (lo + hi) / 2 + 3 * half)
        inset.tick_params(labelsize=7)
        inset.set_title("zoom on the band", fontsize=7)
        inset.grid(True, alpha=0.3)
    return "lower right" if up else "upper right"
