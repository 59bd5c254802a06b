"""The front door: one function per job, each taking a problem (or its file) and the options of
the command line with the same names and meanings, giving the numbers the command prints."""

from slewopt.jobs.inputs import PAPER_GAINS, as_problem
from slewopt.jobs.simulate import Simulation, simulate
from slewopt.jobs.tuning import Tuning, ValidationReport, tune, validate

__all__ = ["PAPER_GAINS", "Simulation", "Tuning", "ValidationReport", "as_problem", "simulate",
           "tune", "validate"]
