"""The front door: one function per job, each taking a problem (or its file) and the options of
the command line with the same names and meanings, giving the numbers the command prints.

Every job returns a :class:`~slewopt.results.JobResult` (``summary()``, ``to_dict()``,
``save(stem)``, ``load(stem)``, ``plot(file=None)``, ``to_pandas()``, ``units``).

The package imports its jobs eagerly: two of them (``frontier``, ``reference``) share their
module's name, and a lazy export would hand out the module once that module is imported. The
commands that must start fast (``slewopt --help``, ``slewopt check``) do not import this package.
"""

from slewopt.jobs.comparison import ProfileComparison, compare
from slewopt.jobs.frontier import Frontier, frontier
from slewopt.jobs.inputs import PAPER_GAINS, as_problem
from slewopt.jobs.loop_comparison import ClosedLoopComparison
from slewopt.jobs.mintime import MinTime, min_time
from slewopt.jobs.mintime_variants import RateLimitedMinTime, RobustMinTime
from slewopt.jobs.reference import SlewReference, reference
from slewopt.jobs.simulation import Simulation, simulate
from slewopt.jobs.surface_maps import SurfaceGrid, surfaces
from slewopt.jobs.tuning import Tuning, ValidationReport, tune, validate

__all__ = ["PAPER_GAINS", "ClosedLoopComparison", "Frontier", "MinTime", "ProfileComparison",
           "RateLimitedMinTime", "RobustMinTime", "Simulation", "SlewReference", "SurfaceGrid",
           "Tuning", "ValidationReport", "as_problem", "compare", "frontier", "min_time",
           "reference", "simulate", "surfaces", "tune", "validate"]
