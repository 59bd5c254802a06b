"""What a finished sweep says: Monte Carlo statistics with intervals, grid tables, plots.

For ``validate``: per constraint the fraction of draws meeting it with Wilson and
Clopper-Pearson intervals, the quantiles p50 / p95 / p99 / p99.9 of every metric with their
order-statistic intervals, and the worst draws with what re-runs each one (its plant factors
and its noise seed). For grids: a tidy table and a figure of each main metric over one or two
axes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from slewopt.sweep.spec import SweepSpec
from slewopt.sweep.stats import clopper_pearson, quantile_interval, wilson

__all__ = ["QUANTILES", "grid_metrics", "plot_sweep", "validation_summary"]

QUANTILES = (0.5, 0.95, 0.99, 0.999)
#: Column-name prefixes of the main metrics of each job (tables and plots).
_MAIN = {"modes": ("f1_hz", "f2_hz", "f3_hz"),
         "mintime": ("tf_s", "tf_excess_pct", "n_switches", "f1_hz"),
         "frontier": ("rate", "tf_s", "tf_excess_pct", "n_holds"),
         "compare": ("tf_s", "residual_energy", "peak_root_moment"),
         "simulate": ("overshoot", "settling_time_s", "residual_energy"),
         "validate": ("overshoot", "settling_time_s", "abs_residual_angle",
                      "abs_residual_position", "residual_energy", "peak_root_moment")}
_NOT_METRICS = ("task", "key", "status", "reason", "task_seconds", "draw", "noise_seed",
                "draw_start", "draw_stop", "certified", "profile")


def grid_metrics(spec: SweepSpec, columns) -> list[str]:
    """The main metric columns of the spec's job present in ``columns``, in order."""
    out = []
    for prefix in _MAIN[spec.job]:
        out += [c for c in columns if (c == prefix or c.startswith(prefix + "_"))
                and c not in out and c not in _NOT_METRICS]
    return out


def _q_name(q: float) -> str:
    return f"p{100 * q:g}".replace(".", "_") if q != 0.5 else "p50"


def validation_summary(spec: SweepSpec, table, level: float = 0.95, worst: int = 5
                       ) -> list[dict[str, Any]]:
    """Statistics of a ``validate`` table, one dict per grid point (one without axes)."""
    axes = [a.column for a in spec.axes]
    groups = [((), table)] if not axes else list(table.groupby(axes, sort=False))
    out = []
    for point, frame in groups:
        ok = frame[frame["status"] == "ok"]
        failed = frame[frame["status"] == "failed"]
        n = len(ok)
        lost = int((failed["draw_stop"] - failed["draw_start"]).sum()) if len(failed) and \
            "draw_stop" in failed else 0
        d: dict[str, Any] = {"point": dict(zip(axes, np.atleast_1d(point), strict=False))
                             if axes else {}, "draws": n, "failed_draws": lost,
                             "failed_reasons": sorted(set(failed["reason"]))[:5],
                             "level": level, "fractions": {}, "quantiles": {}, "worst": []}
        if n == 0:
            out.append(d)
            continue
        for col in [c for c in ok.columns if c.startswith("meets_")]:
            k = int(ok[col].astype(bool).sum())
            d["fractions"][col[len("meets_"):]] = {
                "meeting": k, "of": n, "fraction": k / n, "wilson": list(wilson(k, n, level)),
                "clopper_pearson": list(clopper_pearson(k, n, level))}
        metrics = grid_metrics(spec, ok.columns)
        for col in metrics:
            x = ok[col].to_numpy(float)
            d["quantiles"][col] = {_q_name(q): _estimate(x, q, level) for q in QUANTILES}
        key = next((c for c in ("settling_time_s",) if c in ok), metrics[0])
        over = next((c for c in metrics if c.startswith("overshoot")), key)
        order = np.lexsort((-ok[over].to_numpy(float), -ok[key].to_numpy(float)))[:worst]
        cols = ["draw", "noise_seed", *[c for c in ok.columns if c.startswith("factor_")],
                *metrics]
        d["worst"] = [{c: _plain(ok.iloc[i][c]) for c in cols} for i in order]
        d["worst_by"] = [key, over]
        out.append(d)
    return out


def _estimate(x: np.ndarray, q: float, level: float) -> dict[str, float | None]:
    e = quantile_interval(x, q, level)
    return {"value": _plain(e.value), "lo": _plain(e.lo), "hi": _plain(e.hi)}


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def plot_sweep(spec: SweepSpec, table, path: str) -> None:
    """Save a figure: each main metric over the first one or two axes (grids; other axes at
    their first value), or the distribution of each metric over the draws (validate)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = table[table["status"] == "ok"]
    metrics = [c for c in grid_metrics(spec, ok.columns) if ok[c].nunique() > 1]
    if not metrics or ok.empty:
        raise ValueError("--plot: no finished (status ok) rows with a metric to plot")
    n = len(metrics)
    fig, axs = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    axes = list(spec.axes)
    if spec.job == "validate" or not axes:
        for ax, col in zip(axs[0], metrics, strict=True):
            x = np.sort(ok[col].to_numpy(float))
            x = x[np.isfinite(x)]
            ax.plot(x, np.arange(1, x.size + 1) / len(ok), drawstyle="steps-post")
            for q in QUANTILES[1:]:
                e = quantile_interval(ok[col].to_numpy(float), q)
                if math.isfinite(e.value):
                    ax.axvline(e.value, ls=":", lw=0.8, color="k")
            ax.set_xlabel(col)
            ax.set_ylabel("fraction of draws <= x")
            ax.grid(alpha=0.3)
        fig.suptitle(f"{spec.job}: {len(ok)} draws (dotted: p95, p99, p99.9)")
    else:
        fixed = {a.column: a.numbers[0] for a in axes[2:]}
        sel = ok
        for c, v in fixed.items():
            sel = sel[sel[c] == v]
        if spec.job == "compare":
            sel = sel[sel["profile"] == sel["profile"].iloc[0]]
        a0 = axes[0]
        for ax, col in zip(axs[0], metrics, strict=True):
            if len(axes) == 1:
                ax.plot(sel[a0.column], sel[col], "o-")
                ax.set_xlabel(f"{a0.field} [{a0.unit}]" if a0.unit else a0.field)
                ax.set_ylabel(col)
                _log_if_geometric(ax, a0.numbers, "x")
            else:
                a1 = axes[1]
                grid = sel.pivot_table(index=a1.column, columns=a0.column, values=col)
                mesh = ax.pcolormesh(grid.columns.to_numpy(float), grid.index.to_numpy(float),
                                     grid.to_numpy(float), shading="nearest")
                fig.colorbar(mesh, ax=ax, label=col)
                ax.set_xlabel(f"{a0.field} [{a0.unit}]" if a0.unit else a0.field)
                ax.set_ylabel(f"{a1.field} [{a1.unit}]" if a1.unit else a1.field)
                _log_if_geometric(ax, a0.numbers, "x")
                _log_if_geometric(ax, a1.numbers, "y")
            ax.set_title(col)
        extra = ", ".join(f"{c} = {v:g}" for c, v in fixed.items())
        fig.suptitle(f"{spec.job} sweep" + (f" ({extra})" if extra else ""))
    fig.tight_layout()
    from slewopt._io import atomic_write

    suffix = path.rsplit(".", 1)[-1] if "." in path else "png"
    atomic_write(path, lambda tmp: fig.savefig(tmp, format=suffix, dpi=120))
    plt.close(fig)


def _log_if_geometric(ax, numbers: tuple[float, ...], which: str) -> None:
    v = np.asarray(numbers, float)
    if v.size >= 3 and np.all(v > 0):
        r = v[1:] / v[:-1]
        if np.allclose(r, r[0], rtol=1e-6) and not np.isclose(r[0], 1.0):
            (ax.set_xscale if which == "x" else ax.set_yscale)("log")
