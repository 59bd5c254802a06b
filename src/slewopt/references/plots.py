"""Figures of the reference-profile studies (matplotlib, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from slewopt._io import atomic_write
from slewopt.references.response import open_loop_response

__all__ = ["plot_comparison", "plot_surfaces"]


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig


def plot_comparison(comparison, path=None, sweep=None, angle_unit: str = "rad",
                    angle_scale: float = 1.0, *, torque_unit: str = "N m",
                    torque_scale: float = 1.0, length_unit: str = "mm",
                    length_scale: float = 1e3, energy_unit: str = "J",
                    energy_scale: float = 1.0, effort: str = "torque") -> Figure:
    """Torque and tip deflection histories, each profile's peak root moment (one bar per
    profile: nine overlapping histories are unreadable), residual energy against frequency
    error and, given a :class:`~slewopt.references.catalog.InertiaSweep`, the angle error
    against the design inertia; one legend outside the data. Values in the given units
    (``*_scale`` converts SI to them). A model without beam outputs (a lumped system) gets no
    tip-deflection or root-moment panel."""
    modal = comparison.modal
    beams = "tip_deflection" in modal.output_names or "root_moment" in modal.output_names
    ncols = 1 + beams + (sweep is not None)
    fig = Figure(figsize=(1.5 + 5.2 * ncols, 8.5), layout="constrained")
    axes = fig.subplots(2, ncols, squeeze=False)
    ax_u, ax_r = axes[0, 0], axes[1, 0]
    ax_y, ax_m = (axes[0, 1], axes[1, 1]) if beams else (None, None)
    if sweep is not None:
        ax_i, ax_ie = axes[0, -1], axes[1, -1]
        for name, err in sweep.angle_error.items():
            ax_i.plot(sweep.ratios, err * angle_scale, label=name)
            ax_ie.semilogy(sweep.ratios, energy_scale * np.asarray(sweep.residual_energy[name]),
                           label=name)
        what = "angle" if effort == "torque" else "position"
        ax_i.set(xlabel="design inertia / plant inertia", ylabel=f"{what} error at tf "
                 f"[{angle_unit}]", title="Robustness to design inertia")
        ax_ie.set(xlabel="design inertia / plant inertia",
                  ylabel=f"residual energy at tf [{energy_unit}]",
                  title="Residual energy vs design inertia")
        for ax in (ax_i, ax_ie):
            ax.axvline(1.0, color="k", lw=0.6, ls=":")
            ax.grid(True, alpha=0.3)
    for prof in comparison.profiles:
        r = open_loop_response(modal, prof, after=comparison.after, max_samples=20_000)
        ax_u.plot(r.t, torque_scale * r.u, lw=1.2, label=prof.name)
        if "tip_deflection" in modal.output_names:
            ax_y.plot(r.t, length_scale * r.output("tip_deflection"), lw=0.9, label=prof.name)
    names = [m.name for m in comparison.metrics]
    if "root_moment" in modal.output_names:
        peaks = [torque_scale * m.peak_root_moment for m in comparison.metrics]
        ypos = np.arange(len(names))
        ax_m.barh(ypos, peaks, color=[f"C{i % 10}" for i in ypos])
        ax_m.set_yticks(ypos, labels=names, fontsize=8)
        ax_m.invert_yaxis()
        ax_m.set(xlabel=f"peak |M0| over [0, tf + {comparison.after:.2f} s] [{torque_unit}]",
                 title="Root bending moment: peak per profile")
    elif ax_m is not None:
        ax_m.set_visible(False)
    if ax_y is not None and "tip_deflection" not in modal.output_names:
        ax_y.set_visible(False)
    for m in comparison.metrics:
        ax_r.semilogy(m.robustness.factors, energy_scale * np.asarray(
            m.robustness.residual_energy), label=m.name)
    ax_r.axhline(energy_scale * comparison.level, color="k", ls=":", lw=1, label="band level")
    ax_u.set(xlabel="time [s]", ylabel=f"{effort} u [{torque_unit}]",
             title=f"Open-loop {effort}")
    if ax_y is not None:
        ax_y.set(xlabel="time [s]", ylabel=f"tip deflection [{length_unit}]",
                 title="Tip deflection (one beam)")
    ax_r.set(xlabel="plant frequencies / nominal",
             ylabel=f"residual energy at tf [{energy_unit}]",
             title="Robustness to frequency error")
    for ax in (ax_u, ax_y, ax_r, ax_m):
        if ax is not None:
            ax.grid(True, alpha=0.3)
    handles, labels = ax_r.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(5, len(labels)),
               fontsize=8)
    fig.suptitle(f"Open-loop profiles on rigid + {modal.n_modes - 1} flexible modes")
    return _save(fig, path)


def plot_surfaces(surfaces, path=None, *, torque_unit: str = "N*m", torque_scale: float = 1.0,
                  energy_unit: str = "J", energy_scale: float = 1.0) -> Figure:
    """Fig 5 (maneuver time) and Fig 6 (residual energy, log scale) over (alpha, u_max)."""
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax5, ax6 = fig.subplots(1, 2)
    U, A = np.meshgrid(surfaces.u_max * torque_scale, surfaces.alpha)
    c5 = ax5.contourf(U, A, surfaces.tf, levels=20, cmap="viridis")
    ax5.contour(U, A, surfaces.tf, levels=10, colors="k", linewidths=0.4)
    fig.colorbar(c5, ax=ax5, label="maneuver time t_f [s]")
    energy = np.maximum(surfaces.residual_energy * energy_scale, 1e-300)
    positive = energy[energy > 1e-300]
    lo = max(positive.min(), positive.max() * 1e-12) if positive.size else 1e-12
    c6 = ax6.pcolormesh(U, A, energy, norm=LogNorm(vmin=lo, vmax=energy.max()), cmap="magma",
                        shading="auto")
    fig.colorbar(c6, ax=ax6, label=f"residual energy at t_f [{energy_unit}] (log)")
    ax5.set(xlabel=f"u_max [{torque_unit}]", ylabel="alpha = dt / t_f",
            title="Fig 5: rigid maneuver time (Eq 16)")
    ax6.set(xlabel=f"u_max [{torque_unit}]", ylabel="alpha = dt / t_f",
            title=f"Fig 6: open-loop residual energy, rigid + {surfaces.n_flexible} modes")
    return _save(fig, path)
