"""The paper's figures in the problem's units (matplotlib, no pyplot state).

Every function draws one figure from the data of :mod:`slewopt.paper.compute` and returns it;
:func:`save` writes it atomically in each requested format.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from slewopt._io import atomic_write
from slewopt.problem.spec import DisplayUnits
from slewopt.problem.units import to_display

__all__ = [
    "experiment_figure",
    "fig4_figure",
    "fig5_7_3d_figure",
    "fig5_7_figure",
    "fig8_figure",
    "pretty",
    "save",
]

PAPER_MARK = dict(color="C3", lw=1.0, ls="--")


def pretty(unit: str) -> str:
    """A unit string as a person reads it: ``ozf*in*s^2`` -> ``ozf·in·s²``."""
    return unit.replace("**", "^").replace("*", "·").replace("^2", "²").replace("^3", "³")


def save(fig: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
    """Write ``stem.<format>`` for every format (each atomically); return the paths."""
    out = []
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        atomic_write(path, lambda tmp, fmt=fmt: fig.savefig(tmp, dpi=150, bbox_inches="tight",
                                                            format=fmt))
        out.append(path)
    return out


def fig4_figure(data, units: DisplayUnits) -> Figure:
    """Fig 4: torque, rate and angle of the rigid torque-shaped maneuver."""
    p = data.profile
    tq = pretty(units.torque)
    fig = Figure(figsize=(7, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    k = to_display(1.0, units.torque)
    axes[0].plot(data.t, data.torque * k, color="C0")
    axes[0].set(ylabel=f"torque u [{tq}]")
    axes[1].plot(data.t, np.degrees(data.rate), color="C1")
    axes[1].set(ylabel="rate [deg/s]")
    axes[2].plot(data.t, np.degrees(data.angle), color="C2")
    axes[2].axhline(np.degrees(p.final), color="0.4", lw=0.8, ls=":")
    axes[2].set(ylabel="angle [deg]", xlabel="time [s]")
    for ax in axes:
        for b in p.breakpoints[1:]:
            ax.axvline(b, color="0.6", lw=0.7, ls=":")
        ax.grid(True, alpha=0.3)
    axes[0].text(p.tf, axes[0].get_ylim()[1] * 0.9, f"t_f = {p.tf:.3f} s (Eq 16) ",
                 fontsize=8, ha="right", va="top")
    fig.suptitle(f"Fig 4: torque-shaped rigid maneuver, alpha = {p.alpha:g}, u_max = "
                 f"{p.u_max * k:.4g} {tq}, I = {to_display(p.inertia, units.inertia):.5g} "
                 f"{pretty(units.inertia)}, {np.degrees(p.angle):.4g} deg", fontsize=10)
    return fig


def _grid(study, units):
    k = to_display(1.0, units.torque)
    s = study.surfaces
    U, A = np.meshgrid(s.u_max * k, s.alpha)
    return U, A, k


def fig5_7_figure(study, units: DisplayUnits, design: tuple[float, float]) -> Figure:
    """Figs 5, 6 and 7 as maps over (u_max, alpha), the experiment's design marked."""
    U, A, k = _grid(study, units)
    tq = pretty(units.torque)
    s, mu = study.surfaces, study.mu
    fig = Figure(figsize=(17, 4.9), layout="constrained")
    ax5, ax6, ax7 = fig.subplots(1, 3)
    c5 = ax5.contourf(U, A, s.tf, levels=20, cmap="viridis")
    cl = ax5.contour(U, A, s.tf, levels=[3, 4, 5, 6, 8], colors="w", linewidths=0.6)
    ax5.clabel(cl, fmt="%g s", fontsize=7)
    fig.colorbar(c5, ax=ax5, label="maneuver time t_f [s]")
    e = s.residual_energy * to_display(1.0, units.torque)
    pos = e[e > 0]
    c6 = ax6.pcolormesh(U, A, np.maximum(e, pos.min()), cmap="magma", shading="auto",
                        norm=LogNorm(vmin=max(pos.min(), pos.max() * 1e-12), vmax=pos.max()))
    fig.colorbar(c6, ax=ax6, label=f"residual energy at t_f [{tq}] (log)")
    ax6.axhline(0.1, color="w", lw=0.8, ls="--")
    ax6.text(U.max(), 0.1, "alpha = 0.1 ", color="w", fontsize=8, ha="right", va="bottom")
    md = np.degrees(mu.mu_max)
    c7 = ax7.pcolormesh(U, A, md, cmap="cividis", shading="auto",
                        norm=LogNorm(vmin=md.min(), vmax=md.max()))
    fig.colorbar(c7, ax=ax7, label="max mu of Eq 22 [deg/s] (log)")
    g = mu.gains
    titles = ("Fig 5: rigid maneuver time (Eq 16)",
              f"Fig 6: open-loop residual energy, rigid + {s.n_flexible} modes",
              f"Fig 7: Eq 22 bound, g1 = {g[0] * k:.4g} {tq}/rad, "
              f"g2 = {g[1] * k:.4g} {tq}·s/rad, g3 = {g[2]:.3g}")
    for ax, title in zip((ax5, ax6, ax7), titles, strict=True):
        ax.plot(design[1] * k, design[0], "o", mfc="none", mec="r", ms=9, mew=1.5,
                gid="operating_point",
                label=f"experiment: alpha {design[0]:g}, u_max {design[1] * k:.4g} {tq}")
        ax.set(xlabel=f"u_max [{tq}]", ylabel="alpha = dt / t_f")
        ax.set_title(title, fontsize=9 if ax is ax7 else None)
    for ax in (ax5, ax7):
        ax.legend(fontsize=8, loc="upper right")
    return fig


def fig5_7_3d_figure(study, units: DisplayUnits) -> Figure:
    """Figs 5, 6 and 7 as 3-D surfaces, the way the paper draws them (log10 for 6 and 7)."""
    U, A, _ = _grid(study, units)
    tq = pretty(units.torque)
    s, mu = study.surfaces, study.mu
    fig = Figure(figsize=(17, 5.4), layout="constrained")
    e = s.residual_energy * to_display(1.0, units.torque)
    zs = (s.tf, np.log10(np.maximum(e, e[e > 0].min())), np.log10(np.degrees(mu.mu_max)))
    labels = ("t_f [s]", f"log10 E(t_f) [{tq}]", "log10 max mu [deg/s]")
    titles = ("Fig 5: maneuver time", "Fig 6: residual energy", "Fig 7: tracking bound")
    for i, (z, lab, title) in enumerate(zip(zs, labels, titles, strict=True)):
        ax = fig.add_subplot(1, 3, i + 1, projection="3d")
        ax.plot_surface(U, A, z, cmap="viridis", linewidth=0, antialiased=True)
        ax.set_xlabel(f"u_max [{tq}]", fontsize=8)
        ax.set_ylabel("alpha", fontsize=8)
        ax.set_zlabel(lab, fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.view_init(elev=28, azim=-130)
        ax.tick_params(labelsize=7)
    return fig


def fig8_figure(ex, units: DisplayUnits) -> Figure:
    """Fig 8: hub angle and rate, open loop (a, b) and closed loop (c, d), under the white
    disturbance and the impulses."""
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    ti = to_display(1.0, units.torque)
    for row, (run, name) in enumerate(((ex.open_loop, "open loop (all g_i = 0)"),
                                       (ex.closed_loop, "closed loop (law II)"))):
        h = run.history
        _, th_r, w_r, _ = run.reference.at(h.t)
        a, b = axes[row]
        a.plot(h.t, np.degrees(h.theta[0]), label="hub angle", color="C0")
        a.plot(h.t, np.degrees(th_r), "--", color="k", lw=0.9, label="rigid reference")
        b.plot(h.t, np.degrees(h.rate[0]), label="hub rate", color="C1", lw=0.9)
        b.plot(h.t, np.degrees(w_r), "--", color="k", lw=0.9, label="rigid reference")
        a.set(ylabel="hub angle [deg]", title=f"({'ac'[row]}) {name}: angle")
        b.set(ylabel="hub rate [deg/s]", title=f"({'bd'[row]}) {name}: rate")
        # the impulses kick the light hub far above the slew's rate: keep the slew in view
        top = 1.6 * np.degrees(np.max(np.abs(w_r)))
        peak = np.degrees(np.max(np.abs(h.rate[0])))
        if peak > top:
            b.set_ylim(-0.6 * top, top)
            b.text(0.99, 0.02, f"spikes at the impulses reach {peak:.0f} deg/s (clipped)",
                   transform=b.transAxes, fontsize=7, ha="right", va="bottom")
        ins = a.inset_axes([0.55, 0.12, 0.42, 0.36])
        ins.plot(h.t, np.degrees(h.theta[0] - th_r), color="C0", lw=0.8)
        ins.axhline(0, color="k", lw=0.6, ls="--")
        ins.set_title("angle - reference [deg]", fontsize=7)
        ins.tick_params(labelsize=6)
        ins.grid(True, alpha=0.3)
        for ax in (a, b):
            for j, (t, _) in enumerate(ex.impulses):
                ax.axvline(t, color="C3", lw=0.8, ls=":",
                           label="impulses" if j == 0 else None)
            ax.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper left")
        b.legend(fontsize=8, loc="upper right")
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    imp = ", ".join(f"{j * ti:+.3g} {pretty(units.torque)}·s at {t:g} s" for t, j in ex.impulses)
    fig.suptitle(f"Fig 8: simulated 40 deg maneuver, white disturbance "
                 f"{to_display(ex.law2.config.disturbance_sigma, units.torque):.3g} "
                 f"{pretty(units.torque)} (1 sigma) plus impulses ({imp}); no bearing friction",
                 fontsize=10)
    return fig


def experiment_figure(run, units: DisplayUnits, *, title: str, marks: dict) -> Figure:
    """Figs 9 and 10: hub angle (with the paper's overshoot, settling time and residual
    marked), hub rate, applied torque and root bending moment over the run."""
    h = run.history
    t = h.t
    _, th_r, w_r, _ = run.reference.at(t)
    tq = pretty(units.torque)
    k = to_display(1.0, units.torque)
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    (a, b), (c, d) = fig.subplots(2, 2, sharex=True)
    target = np.degrees(run.reference.theta[-1]) if run.law != "I" else np.degrees(
        run.reference.theta[0])
    a.plot(t, np.degrees(h.theta[0]), color="C0", label="hub angle (slewopt)")
    if run.law != "I":
        a.plot(t, np.degrees(th_r), "--", color="k", lw=0.9, label="rigid reference")
    a.axhline(target, color="0.4", lw=0.8, ls=":")
    if "overshoot_deg" in marks:
        a.axhline(target + marks["overshoot_deg"], **PAPER_MARK,
                  label=f"paper: overshoot ~{marks['overshoot_deg']:g} deg")
    if "settling_s" in marks:
        for ax in (a, b, c, d):
            ax.axvline(marks["settling_s"], **PAPER_MARK,
                       label=f"paper: settled ~{marks['settling_s']:g} s" if ax is a else None)
    a.set(ylabel="hub angle [deg]", title="hub angle")
    a.legend(fontsize=8, loc="lower right")
    b.plot(t, np.degrees(h.rate[0]), color="C1", lw=0.9, label="hub rate")
    if run.law != "I":
        b.plot(t, np.degrees(w_r), "--", color="k", lw=0.9, label="rigid reference")
    b.set(ylabel="hub rate [deg/s]", title="hub rate")
    b.legend(fontsize=8, loc="upper right")
    c.plot(t, h.torque[0] * k, color="C2", lw=0.9, label="applied torque")
    u = run.config.u_max * k
    c.axhline(u, color="0.4", lw=0.8, ls=":", label=f"|u| = {u:.4g} {tq}")
    c.axhline(-u, color="0.4", lw=0.8, ls=":")
    c.set(ylabel=f"torque [{tq}]", title="applied (saturated) torque", xlabel="time [s]")
    c.legend(fontsize=8, loc="upper right")
    if "root_moment" in h.outputs:
        d.plot(t, h.outputs["root_moment"][0] * k, color="C4", lw=0.7)
    d.set(ylabel=f"root moment M0 [{tq}]", title="root bending moment", xlabel="time [s]")
    # inset: the end of the slew, where the residual is read
    ins = a.inset_axes([0.5, 0.36, 0.46, 0.3])
    late = t >= 0.72 * t[-1]
    err = np.degrees(h.theta[0, late]) - target
    ins.plot(t[late], err, color="C0", lw=0.9, label="slewopt")
    lim = 1.5 * max(np.max(np.abs(err)), marks.get("residual_deg", 0.0), 0.1)
    if "residual_deg" in marks:
        r = marks["residual_deg"]
        ins.axhline(-r, **PAPER_MARK, label=f"paper: residual ~{r:g} deg")
        ins.axhline(r, **PAPER_MARK)
        ins.legend(fontsize=6, loc="upper right")
    ins.set_ylim(-lim, lim)
    ins.axhline(0, color="0.4", lw=0.6, ls=":")
    ins.set_title("angle - target [deg], end of the run", fontsize=7)
    ins.tick_params(labelsize=6)
    for ax in (a, b, c, d):
        ax.grid(True, alpha=0.3)
    m = run.metrics.member(0)
    fig.suptitle(f"{title}; slewopt: overshoot {np.degrees(m['overshoot']):.2f} deg, settled "
                 f"{m['settling_time']:.2f} s, residual {np.degrees(m['residual_angle']):+.2f} "
                 "deg", fontsize=10)
    return fig
