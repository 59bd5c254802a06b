"""Figures of a gain search and its validation (matplotlib, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from slewopt._io import atomic_write

__all__ = ["plot_closed_loop_comparison", "plot_mu_surface", "plot_search", "plot_validation"]


def _objective_unit(name: str) -> str:
    """The SI unit of an objective (from its description in ``OBJECTIVES``)."""
    from slewopt.design.search import OBJECTIVES

    text = OBJECTIVES.get(name, "")
    return text[text.rfind("[") + 1:text.rfind("]")] if "[" in text else "-"


def plot_search(result, validation=None, path=None, *, gain_scale: float = 1.0,
                gain_unit: str = "N*m", translation: bool = False,
                energy_unit: str = "J") -> Figure:
    """Every evaluated (g1, g2) coloured by the objective (infeasible ones hollow), the stable
    region's edges, the winner; and histograms of the validation metrics.

    ``translation``: the slewed coordinate is a length (gains per m, overshoot in m);
    ``energy_unit``: the unit the residual vibration energies are drawn in (the problem's)."""
    from slewopt.problem.units import to_display

    e_scale = to_display(1.0, energy_unit)
    robust = "robust_settling_time" in result.evaluated_metrics
    fleet = "fleet_settling_time" in result.evaluated_metrics
    n_ax = 4 + int(robust) + int(fleet)
    fig = Figure(figsize=(4.2 * n_ax + 0.2, 5), layout="constrained")
    axes = fig.subplots(1, n_ax)
    ax, ax_p, ax_o, ax_s = axes[:4]
    g = result.evaluated * np.array([gain_scale, gain_scale, 1.0])
    f = np.asarray(result.evaluated_objective, float)
    ok = np.asarray(result.evaluated_violation) <= 0
    pos = f[np.isfinite(f) & (f > 0)]
    norm = LogNorm(vmin=pos.min(), vmax=pos.max()) if pos.size and pos.max() > pos.min() else None
    sc = ax.scatter(g[ok, 0], g[ok, 1], c=f[ok], s=14, cmap="viridis", norm=norm,
                    label="feasible")
    ax.scatter(g[~ok, 0], g[~ok, 1], s=14, facecolors="none", edgecolors="0.6",
               label="violates a constraint")
    w = result.gains * np.array([gain_scale, gain_scale, 1.0])
    ax.plot(w[0], w[1], "r*", ms=16, label="winner")
    ax.axvline(0, color="k", lw=1.5)
    ax.axhline(0, color="k", lw=1.5)
    per = "m" if translation else "rad"
    label = result.objective
    if fleet:
        label = (f"p{100 * result.options.get('quantile', 0.95):g} of {result.objective} over "
                 f"{result.options.get('fleet')} draws")
    ax.set(xlabel=f"g1 [{gain_unit}/{per}]", ylabel=f"g2 [{gain_unit} s/{per}]",
           title=f"Search over the stable region (g1, g2 >= 0)\nobjective: {label}")
    unit = _objective_unit(result.objective)
    if translation:
        unit = unit.replace("rad", "m")
    cb = fig.colorbar(sc, ax=ax, label=f"{label} [{unit}]" + (" (log)" if norm else ""),
                      location="bottom", shrink=0.9)  # below: clear of the next panel
    if norm is not None:  # four readable ticks, no crowded minor labels
        ticks = np.geomspace(norm.vmin, norm.vmax, 4)
        cb.set_ticks(ticks, labels=[f"{v:.3g}" for v in ticks])
        cb.ax.xaxis.set_minor_formatter(NullFormatter())
    ax.legend(fontsize=8)
    if "settling_time" in result.evaluated_metrics:
        _front_panel(ax_p, result, ok, "residual_energy",
                     f"residual vibration energy [{energy_unit}]",
                     "Settling time against residual vibration", log=True, scale=e_scale)
    if robust:
        _front_panel(axes[4], result, ok, "robust_settling_time",
                     "worst-corner settling time [s]", "Settling time against robustness")
        axes[4].grid(True, alpha=0.3)
    if fleet:
        q = result.options.get("quantile", 0.95)
        ql = f"p{100 * q:g}"
        _front_panel(axes[-1], result, ok, "fleet_residual_energy",
                     f"{ql} residual vibration energy [{energy_unit}]",
                     f"Fleet ({result.options.get('fleet')} draws): {ql} settling against {ql} "
                     "vibration", log=True, first="fleet_settling_time", scale=e_scale,
                     xlabel=f"{ql} settling time over the fleet [s]")
        axes[-1].grid(True, alpha=0.3)
    if validation is not None:
        over = validation.metrics["overshoot"]
        ax_o.hist(over if translation else np.degrees(over), bins=20, color="C0")
        ax_o.set(xlabel=f"overshoot [{'m' if translation else 'deg'}]", ylabel="draws",
                 title=f"Validation: overshoot over {validation.draws} plant draws")
        _settling_hist(ax_s, validation)
    for a in (ax, ax_p, ax_o, ax_s):
        a.grid(True, alpha=0.3)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig


def plot_validation(validation, path=None, *, position_unit: str = "deg",
                    energy_unit: str = "J") -> Figure:
    """Histograms of the overshoot, settling time and residual vibration energy over the
    validation's plant draws, in the problem's units: ``position_unit`` is ``"deg"`` for a
    rotation (the metrics hold rad) or a length unit for a translation (they hold m);
    ``energy_unit`` an energy unit (they hold J)."""
    from slewopt.problem.units import to_display

    fig = Figure(figsize=(13, 4), layout="constrained")
    ax_o, ax_s, ax_e = fig.subplots(1, 3)
    over = np.asarray(validation.metrics["overshoot"], float)
    over = np.degrees(over) if position_unit == "deg" else over * to_display(1.0, position_unit)
    ax_o.hist(over, bins=20, color="C0")
    ax_o.set(xlabel=f"overshoot [{position_unit}]", ylabel="draws",
             title=f"Validation: {validation.draws} plant draws; {validation.verdict}")
    _settling_hist(ax_s, validation)
    e = np.asarray(validation.metrics["residual_energy"], float) * to_display(1.0, energy_unit)
    ax_e.hist(e, bins=20, color="C2")
    ax_e.set(xlabel=f"residual vibration energy [{energy_unit}]", ylabel="draws")
    for a in (ax_o, ax_s, ax_e):
        a.grid(True, alpha=0.3)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig


def _settling_hist(ax, validation) -> None:
    """Histogram of the settled draws' settling times; the unsettled count as a note."""
    st = validation.metrics["settling_time"]
    ax.hist(st[np.isfinite(st)], bins=20, color="C1")
    ax.set(xlabel="settling time [s]", ylabel="draws",
           title=f"Validation: settling time over {validation.draws} plant draws")
    ax.text(0.98, 0.97, f"not settled within the run: {int(np.sum(~np.isfinite(st)))} "
            f"of {validation.draws}", transform=ax.transAxes, ha="right", va="top", fontsize=8,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"})


def _front_panel(ax, result, ok: np.ndarray, second: str, ylabel: str, title: str, *,
                 log: bool = False, first: str = "settling_time",
                 xlabel: str = "settling time [s]", scale: float = 1.0) -> None:
    """Feasible points of ``first`` (settling time) against ``second`` (times ``scale``, its
    display unit), and their Pareto front."""
    t_s = result.evaluated_metrics[first]
    b = np.asarray(result.evaluated_metrics[second], float) * scale
    ax.scatter(t_s[ok], b[ok], s=10, color="0.6", label="feasible points")
    front = result.pareto(first, second)
    if front.size:
        ax.plot(t_s[front], b[front], "o-", color="C3", ms=5, label="Pareto front")
    if log:
        ax.set_yscale("log")
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.legend(fontsize=8)


def plot_mu_surface(surface, path=None, *, torque_unit: str = "N*m",
                    torque_scale: float = 1.0, rate_unit: str = "deg/s",
                    rate_scale: float | None = None) -> Figure:
    """Fig 7: ``max_t mu(t)`` of Eq 22 over (alpha, u_max) on a log colour scale, in
    ``rate_unit`` (``rate_scale`` per SI unit; default deg/s; a translation: its length per s)."""
    fig = Figure(figsize=(6.5, 4.8), layout="constrained")
    ax = fig.subplots()
    U, A = np.meshgrid(surface.u_max * torque_scale, surface.alpha)
    scale = float(np.degrees(1.0)) if rate_scale is None else rate_scale
    mu = np.asarray(surface.mu_max, float) * scale
    pos = mu[np.isfinite(mu) & (mu > 0)]
    norm = LogNorm(vmin=pos.min(), vmax=pos.max()) if pos.size and pos.max() > pos.min() else None
    c = ax.pcolormesh(U, A, mu, norm=norm, cmap="cividis", shading="auto")
    fig.colorbar(c, ax=ax, label=f"max mu [{rate_unit}] (log)")
    g = surface.gains
    ax.set(xlabel=f"u_max [{torque_unit}]", ylabel="alpha = dt / t_f",
           title=f"Fig 7: tracking bound of Eq 22, g = {g[0] * torque_scale:.4g}, "
                 f"{g[1] * torque_scale:.4g}, {g[2]:.3g}; rigid + {surface.n_flexible} modes")
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig


def plot_closed_loop_comparison(data: dict, arrays: dict, path=None) -> Figure:
    """The closed-loop comparison (``slewopt compare --closed-loop``): settling time against
    reference time, one marker per reference (nominal hollow, the p95 over the draws filled
    with its 95 % interval; tuned gains as triangles), and the nominal runs overlaid: the hub
    angle error near the target with the settling band, the hub angle and the torque.

    ``data`` and ``arrays`` are :class:`~slewopt.jobs.loop_comparison.ClosedLoopComparison`'s
    (display units in ``data``, SI histories in ``arrays``)."""
    import matplotlib as mpl

    from slewopt.problem.units import to_display

    u = data["units"]
    rotation = data.get("coordinate", "rotation") == "rotation"
    fig = Figure(figsize=(13, 9), layout="constrained")
    (ax_s, ax_e), (ax_a, ax_u) = fig.subplots(2, 2)
    sets = [(data["rows"], "o")]
    if data.get("tuned_rows"):
        sets.append((data["tuned_rows"], "^"))
    colours = mpl.colormaps["tab10"]
    names = [r["name"] for r in data["rows"]]
    colour = {n: colours(i % 10) for i, n in enumerate(names)}
    # references of (nearly) the same reference time side by side, so none hides another
    tfs = [r["tf"] for r in data["rows"]]
    span = max(tfs) - min(tfs) or 1.0
    shift: dict[str, float] = {}
    for i, n in enumerate(names):
        twins = [j for j in range(i) if abs(tfs[j] - tfs[i]) < 0.01 * span]
        shift[n] = 0.018 * span * len(twins)
    for k, (rows, marker) in enumerate(sets):
        for r in rows:
            c = colour[r["name"]]
            x = r["tf"] + shift[r["name"]] + 0.006 * span * k
            e = r["p95"]["settling_time_s"]
            if e["value"] is not None:
                lo = e["low"] if e["low"] is not None else e["value"]
                hi = e["high"] if e["high"] is not None else e["value"]
                ax_s.errorbar(x, e["value"], yerr=[[e["value"] - lo],
                                                   [max(0.0, hi - e["value"])]],
                              fmt=marker, color=c, ms=8, capsize=4,
                              mec="k" if r["constraints_met"] else c)
                if e["high"] is None:  # too few draws to bound the p95 from above
                    ax_s.annotate("", (x, e["value"] + 0.25), (x, e["value"]),
                                  arrowprops={"arrowstyle": "->", "color": c})
            s = r["nominal"]["settling_time_s"]
            if s is not None:
                ax_s.plot(x, s, marker, ms=8, mfc="none", mec=c)
    ax_s.plot([], [], "ko", mfc="none", label="nominal plant")
    ax_s.errorbar([], [], yerr=[], fmt="ko", capsize=4,
                  label=f"p95 of {data['draws']} draws, 95 % interval")
    if len(sets) > 1:
        ax_s.plot([], [], "k^", label="own tuned gains (p95; hollow: nominal)")
    c = data.get("constraints", {})
    if "settling [s]" in c:
        ax_s.axhline(c["settling [s]"], color="0.5", ls="--", lw=1, label="settling bound")
    ax_s.set(xlabel="reference time t_ref [s]", ylabel="settling time (2 % band) [s]",
             title=f"Settling against reference time (law {data['law']}, realistic loop)")
    ax_s.legend(fontsize=7, loc="lower right", title="colours: the references (below)",
                title_fontsize=7)
    t = arrays["t"]
    scale = 1.0 if rotation else to_display(1.0, u["overshoot"])

    def pos(x):
        return np.degrees(x) if rotation else np.asarray(x) * scale

    th = pos(arrays["theta"])
    target = float(np.median(th[:, -1]))
    band = 0.02 * abs(target - float(th[0, 0]))
    for i, n in enumerate(names):
        ax_e.plot(t, th[i] - target, color=colour[n], lw=1)
        ax_a.plot(t, th[i], color=colour[n], lw=1, label=n)
        ax_u.plot(t, arrays["torque"][i] * to_display(1.0, u["torque"]), color=colour[n],
                  lw=0.8)
    for y in (-band, band):
        ax_e.axhline(y, color="0.5", ls="--", lw=1)
    ax_e.set_ylim(-4 * band, 4 * band)
    p = u["overshoot"]
    ax_e.set(xlabel="time [s]", ylabel=f"{'angle' if rotation else 'position'} - target [{p}]",
             title="Near the target, nominal plant, same gains (2 % band dashed)")
    ax_a.set(xlabel="time [s]", ylabel=f"hub {'angle' if rotation else 'position'} [{p}]",
             title="Hub motion, nominal plant, same gains")
    ax_a.legend(fontsize=7, loc="lower right", ncol=2)
    ax_u.set(xlabel="time [s]", ylabel=f"applied {'torque' if rotation else 'force'} "
             f"[{u['torque']}]", title="Applied torque, nominal plant, same gains")
    t_end = min(float(t[-1]), 2.5 * max(r["tf"] for r in data["rows"]))
    for ax in (ax_e, ax_a, ax_u):
        ax.set_xlim(0, t_end)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=150, bbox_inches="tight",
                                                   format=str(path).rsplit(".", 1)[-1]))
    return fig
