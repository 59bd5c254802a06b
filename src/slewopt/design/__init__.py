"""Design in the closed loop: sampled-loop stability, gain and torque-shape search inside the stable
region, robustness corners, Fig 7 (max mu) and Monte Carlo validation.

Every public name of the package's modules, imported on first use (so importing one module stays
light): ``from slewopt.design import simulate_loop``.
"""

from __future__ import annotations

from slewopt._lazy import lazy_exports

_HOME = {
    "Constraints": "slewopt.design.search",
    "corner_factors": "slewopt.design.robust",
    "critical_damping": "slewopt.design.sampled",
    "draw_problems": "slewopt.design.validate",
    "evaluate": "slewopt.design.search",
    "evaluate_fixed": "slewopt.design.search",
    "FACTOR_NAMES": "slewopt.design.robust",
    "GainBox": "slewopt.design.search",
    "mu_max": "slewopt.design.sweeps",
    "MU_RATE": "slewopt.design.sweeps",
    "mu_surface": "slewopt.design.sweeps",
    "mu_times": "slewopt.design.sweeps",
    "MuSurface": "slewopt.design.sweeps",
    "NO_CONSTRAINTS": "slewopt.design.validate",
    "OBJECTIVES": "slewopt.design.search",
    "perturbed_problem": "slewopt.design.robust",
    "plot_mu_surface": "slewopt.design.plots",
    "plot_search": "slewopt.design.plots",
    "plot_validation": "slewopt.design.plots",
    "sampled_loop_stability": "slewopt.design.sampled",
    "SampledStability": "slewopt.design.sampled",
    "SearchResult": "slewopt.design.search",
    "ShapeFamily": "slewopt.design.search",
    "tracking_deltas": "slewopt.design.sweeps",
    "tune_gains": "slewopt.design.search",
    "TuningCase": "slewopt.design.search",
    "validate_design": "slewopt.design.validate",
    "Validation": "slewopt.design.validate",
}

__all__ = sorted(_HOME)


__getattr__, __dir__ = lazy_exports(__name__, _HOME, globals())
