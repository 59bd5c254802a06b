"""Design in the closed loop: sampled-loop stability, gain and torque-shape search inside the stable
region, robustness corners, Fig 7 (max mu) and Monte Carlo validation.

Every public name of the package's modules, imported on first use (so importing one module stays
light): ``from slewopt.design import simulate_loop``.
"""

from __future__ import annotations

from slewopt._lazy import lazy_exports

_HOME = {
    "chance_met": "slewopt.design.fleet",
    "Constraints": "slewopt.design.space",
    "corner_factors": "slewopt.design.robust",
    "critical_damping": "slewopt.design.sampled",
    "draw_problems": "slewopt.design.validate",
    "evaluate": "slewopt.design.search",
    "evaluate_fixed": "slewopt.design.search",
    "FACTOR_NAMES": "slewopt.design.robust",
    "evaluate_draws": "slewopt.design.search",
    "failure_drivers": "slewopt.design.failures",
    "FailureDriver": "slewopt.design.failures",
    "FailureReport": "slewopt.design.failures",
    "Fleet": "slewopt.design.fleet",
    "fly_fleet": "slewopt.design.fleet",
    "GainBox": "slewopt.design.space",
    "in_sample_fractions": "slewopt.design.search",
    "make_fleet": "slewopt.design.fleet",
    "mu_max": "slewopt.design.sweeps",
    "MU_RATE": "slewopt.design.sweeps",
    "mu_surface": "slewopt.design.sweeps",
    "mu_times": "slewopt.design.sweeps",
    "MuSurface": "slewopt.design.sweeps",
    "NO_CONSTRAINTS": "slewopt.design.validate",
    "objective_key": "slewopt.design.search",
    "OBJECTIVES": "slewopt.design.search",
    "perturbed_problem": "slewopt.design.robust",
    "plot_mu_surface": "slewopt.design.plots",
    "plot_search": "slewopt.design.plots",
    "plot_validation": "slewopt.design.plots",
    "sampled_loop_stability": "slewopt.design.sampled",
    "sample_quantile": "slewopt.design.fleet",
    "sampled_loop_matrices": "slewopt.design.sampled",
    "SampledStability": "slewopt.design.sampled",
    "SearchResult": "slewopt.design.search",
    "ShapeFamily": "slewopt.design.search",
    "spectral_margins": "slewopt.design.sampled",
    "tracking_deltas": "slewopt.design.sweeps",
    "tune_gains": "slewopt.design.search",
    "TuningCase": "slewopt.design.search",
    "validate_design": "slewopt.design.validate",
    "Validation": "slewopt.design.validate",
}

__all__ = sorted(_HOME)


__getattr__, __dir__ = lazy_exports(__name__, _HOME, globals())
