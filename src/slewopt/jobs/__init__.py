"""The front door: one function per job, each taking a problem (or its file) and the options of
the command line with the same names and meanings, giving the numbers the command prints.

Every job returns a :class:`~slewopt.results.JobResult` (``summary()``, ``to_dict()``,
``save(stem)``, ``load(stem)``, ``plot(file=None)``, ``to_pandas()``, ``units``).
"""

from slewopt._lazy import lazy_exports

#: public name -> the module that defines it (imported on first use, so that a command, or
#: ``slewopt.jobs.checks``, pays only for the jobs it runs)
_HOME = {
    "PAPER_GAINS": "slewopt.jobs.inputs",
    "as_problem": "slewopt.jobs.inputs",
    "Frontier": "slewopt.jobs.frontier",
    "frontier": "slewopt.jobs.frontier",
    "MinTime": "slewopt.jobs.mintime",
    "min_time": "slewopt.jobs.mintime",
    "ProfileComparison": "slewopt.jobs.comparison",
    "compare": "slewopt.jobs.comparison",
    "RateLimitedMinTime": "slewopt.jobs.mintime_variants",
    "RobustMinTime": "slewopt.jobs.mintime_variants",
    "SlewReference": "slewopt.jobs.reference",
    "reference": "slewopt.jobs.reference",
    "Simulation": "slewopt.jobs.simulation",
    "simulate": "slewopt.jobs.simulation",
    "SurfaceGrid": "slewopt.jobs.surface_maps",
    "surfaces": "slewopt.jobs.surface_maps",
    "Tuning": "slewopt.jobs.tuning",
    "ValidationReport": "slewopt.jobs.tuning",
    "tune": "slewopt.jobs.tuning",
    "validate": "slewopt.jobs.tuning",
}

__all__ = sorted(_HOME)

__getattr__, __dir__ = lazy_exports(__name__, _HOME, globals())
