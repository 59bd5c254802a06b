"""Figures of the reference-profile studies (matplotlib, no pyplot state)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from slewopt._io import atomic_write
from slewopt.references.response import open_loop_response

__all__ = ["default_highlight", "plot_comparison", "plot_surfaces"]


def default_highlight(comparison) -> list[str]:
    """The profiles the compare figure draws in colour in its time histories: the first (the
    baseline, bang-bang), every torque-shaped and minimum-time one, and the input-shaped one
    (a name with ``+``) with the widest robustness band (in that order, each once; without an
    input-shaped one, the widest band of the others)."""
    ms = list(comparison.metrics)
    if not ms:
        return []
    picks = [ms[0].name, *(m.name for m in ms if "torque-shaped" in m.name
                           or "minimum-time" in m.name)]
    rest = [m for m in ms if m.name not in picks]
    shaped = [m for m in rest if "+" in m.name] or rest
    if shaped:
        picks.append(max(shaped, key=lambda m: m.robustness.width
                         if np.isfinite(m.robustness.width) else -1.0).name)
    return list(dict.fromkeys(picks))


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig


def plot_comparison(comparison, path=None, sweep=None, angle_unit: str = "rad",
                    angle_scale: float = 1.0, *, torque_unit: str = "N m",
                    torque_scale: float = 1.0, length_unit: str = "mm",
                    length_scale: float = 1e3, energy_unit: str = "J",
                    energy_scale: float = 1.0, effort: str = "torque",
                    highlight: Sequence[str] | None = None) -> Figure:
    """Torque and tip deflection histories, each profile's peak root moment (one bar per
    profile), residual energy against frequency error and, given a
    :class:`~slewopt.references.catalog.InertiaSweep`, the angle error against the design
    inertia; one legend outside the data. Values in the given units (``*_scale`` converts SI
    to them). A model without beam outputs (a lumped system) gets no tip-deflection or
    root-moment panel.

    Each profile keeps one colour in every panel. The time histories overlap, so only the
    ``highlight`` profiles (names; default :func:`default_highlight`: the first, the fastest,
    the torque-shaped and the widest robustness band) are drawn in colour there, the others
    thin and grey. The robustness panel's dotted line is the band level: the residual energy
    below which a frequency factor counts in a profile's robustness band (its value and unit
    are in its legend entry and written on the line)."""
    modal = comparison.modal
    names = [m.name for m in comparison.metrics]
    colour = {n: f"C{i % 10}" for i, n in enumerate(names)}
    chosen = default_highlight(comparison) if highlight is None else list(highlight)
    unknown = [n for n in chosen if n not in colour]
    if unknown:
        raise ValueError(f"highlight = {unknown!r}: no such profile; have: {', '.join(names)}")
    beams = "tip_deflection" in modal.output_names or "root_moment" in modal.output_names
    ncols = 1 + beams + (sweep is not None)
    fig = Figure(figsize=(1.5 + 5.2 * ncols, 8.5), layout="constrained")
    axes = fig.subplots(2, ncols, squeeze=False)
    ax_u, ax_r = axes[0, 0], axes[1, 0]
    ax_y, ax_m = (axes[0, 1], axes[1, 1]) if beams else (None, None)
    if sweep is not None:
        ax_i, ax_ie = axes[0, -1], axes[1, -1]
        for name, err in sweep.angle_error.items():
            ax_i.plot(sweep.ratios, err * angle_scale, label=name, color=colour.get(name))
            ax_ie.semilogy(sweep.ratios, energy_scale * np.asarray(sweep.residual_energy[name]),
                           label=name, color=colour.get(name))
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
        on = prof.name in chosen
        style = (dict(color=colour.get(prof.name), zorder=3) if on
                 else dict(color="0.72", lw=0.7, zorder=2))
        ax_u.plot(r.t, torque_scale * r.u, label=prof.name, **{"lw": 1.4, **style})
        if "tip_deflection" in modal.output_names:
            ax_y.plot(r.t, length_scale * r.output("tip_deflection"), label=prof.name,
                      **{"lw": 1.1, **style})
    rest = len(comparison.profiles) - sum(p.name in chosen for p in comparison.profiles)
    if "root_moment" in modal.output_names:
        peaks = [torque_scale * m.peak_root_moment for m in comparison.metrics]
        ypos = np.arange(len(names))
        ax_m.barh(ypos, peaks, color=[colour[n] for n in names])
        ax_m.set_yticks(ypos, labels=names, fontsize=8)
        ax_m.invert_yaxis()
        ax_m.set(xlabel=f"peak |M0| over [0, tf + {comparison.after:.2f} s] [{torque_unit}]",
                 title="Root bending moment: peak per profile")
    elif ax_m is not None:
        ax_m.set_visible(False)
    if ax_y is not None and "tip_deflection" not in modal.output_names:
        ax_y.set_visible(False)
    for m in comparison.metrics:
        on = m.name in chosen
        ax_r.semilogy(m.robustness.factors, energy_scale * np.asarray(
            m.robustness.residual_energy), label=m.name, color=colour[m.name],
            lw=1.5 if on else 0.9, alpha=1.0 if on else 0.7, zorder=3 if on else 2)
    level = energy_scale * comparison.level
    ax_r.axhline(level, color="k", ls=":", lw=1.2, gid="band_level",
                 label=f"band level {level:.3g} {energy_unit}: the E(tf) threshold of each "
                       f"profile's robustness band")
    ax_r.annotate(f"band level {level:.3g} {energy_unit}", (0.99, level),
                  xycoords=("axes fraction", "data"), xytext=(0, 3),
                  textcoords="offset points", fontsize=7, va="bottom", ha="right", zorder=5,
                  bbox=dict(boxstyle="square,pad=0.15", fc="white", ec="none", alpha=0.85))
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
    labels = [f"{n} (highlighted)" if n in chosen else n for n in labels]
    if rest:  # the grey of the time histories
        handles.append(Line2D([], [], color="0.72", lw=0.7))
        labels.append(f"time histories: the other {rest} profile{'s' * (rest > 1)} in grey")
    fig.legend(handles, labels, loc="outside lower center", ncols=min(4, len(labels)),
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
