"""Sweeps beyond one process: grids over problem fields and Monte Carlo draws, run serially,
on a local process pool or on Dask, stored resumably as Parquet (see ``slewopt sweep``).

Every public name of the package's modules, imported on first use."""

from __future__ import annotations

from slewopt._lazy import lazy_exports

_HOME = {
    "Axis": "slewopt.sweep.spec",
    "BACKENDS": "slewopt.sweep.engine",
    "canonical_hash": "slewopt.sweep.spec",
    "check_options": "slewopt.sweep.jobs",
    "clopper_pearson": "slewopt.sweep.stats",
    "DEFAULT_CHUNK": "slewopt.sweep.spec",
    "draw_factors": "slewopt.sweep.jobs",
    "Draws": "slewopt.sweep.spec",
    "ENGINE_ENV": "slewopt.sweep.engine",
    "failed_record": "slewopt.sweep.engine",
    "FORMAT": "slewopt.sweep.spec",
    "grid_metrics": "slewopt.sweep.report",
    "HISTORY_JOBS": "slewopt.sweep.spec",
    "job_compare": "slewopt.sweep.jobs",
    "job_frontier": "slewopt.sweep.jobs",
    "job_mintime": "slewopt.sweep.jobs",
    "job_modes": "slewopt.sweep.jobs",
    "job_simulate": "slewopt.sweep.jobs",
    "job_validate": "slewopt.sweep.jobs",
    "JobResult": "slewopt.sweep.jobs",
    "JOBS": "slewopt.sweep.jobs",
    "load_sweep": "slewopt.sweep.spec",
    "MANIFEST": "slewopt.sweep.store",
    "noise_seed": "slewopt.sweep.jobs",
    "OPTIONS": "slewopt.sweep.jobs",
    "order_statistic_ranks": "slewopt.sweep.stats",
    "PAPER_GAINS": "slewopt.sweep.jobs",
    "parse_sweep": "slewopt.sweep.spec",
    "plot_sweep": "slewopt.sweep.report",
    "quantile_interval": "slewopt.sweep.stats",
    "QuantileEstimate": "slewopt.sweep.stats",
    "QUANTILES": "slewopt.sweep.report",
    "run_task": "slewopt.sweep.engine",
    "run_tasks": "slewopt.sweep.engine",
    "Store": "slewopt.sweep.store",
    "SweepSpec": "slewopt.sweep.spec",
    "SweepSpecError": "slewopt.sweep.errors",
    "Task": "slewopt.sweep.spec",
    "unit_suffix": "slewopt.sweep.jobs",
    "validation_summary": "slewopt.sweep.report",
    "wilson": "slewopt.sweep.stats",
}

__all__ = sorted(_HOME)


__getattr__, __dir__ = lazy_exports(__name__, _HOME, globals())
