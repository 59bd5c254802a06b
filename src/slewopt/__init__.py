"""slewopt: near-minimum-time slews of flexible structures.

The front door, one function per job (each takes a problem or its file and the options of the
command line, and returns a result with ``summary()``, ``to_dict()``, ``save()``, ``plot()``)::

    import slewopt

    problem = slewopt.load_problem("problems/tamu1991.toml")
    print(slewopt.simulate(problem, law="II").summary())

:func:`load_problem`, :func:`min_time`, :func:`compare`, :func:`surfaces`, :func:`simulate`,
:func:`reference`, :func:`tune`, :func:`validate` and :func:`load_result` are imported on first
use (so ``import slewopt.problem`` stays light).
"""

from __future__ import annotations

from slewopt._lazy import lazy_exports

__version__ = "0.1.0"

_FRONT_DOOR = {
    "load_problem": "slewopt.problem.load",
    "min_time": "slewopt.jobs.mintime",
    "compare": "slewopt.jobs.comparison",
    "frontier": "slewopt.jobs.frontier",
    "surfaces": "slewopt.jobs.surface_maps",
    "simulate": "slewopt.jobs.simulation",
    "reference": "slewopt.jobs.reference",
    "tune": "slewopt.jobs.tuning",
    "validate": "slewopt.jobs.tuning",
    "load_result": "slewopt.results",
}

__all__ = ["__version__", *_FRONT_DOOR]


__getattr__, __dir__ = lazy_exports(__name__, _FRONT_DOOR, globals())
