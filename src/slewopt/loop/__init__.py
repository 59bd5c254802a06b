"""Closed loop: the paper's laws I, II and Eq 20, the Lyapunov-stable gain region, the plant with
bearing stick-slip, sensors, the batched sampled-data loop, the exact continuous loop, the
nonlinear (HOT) plant in the loop and the Lyapunov tools.

Every public name of the package's modules, imported on first use (so importing one module stays
light): ``from slewopt.loop import simulate_loop``.
"""

from __future__ import annotations

from slewopt._lazy import lazy_exports

_HOME = {
    "BatchSteps": "slewopt.loop.plant",
    "BearingEvent": "slewopt.loop.nonlinear",
    "check_stable_region": "slewopt.loop.laws",
    "closed_loop_matrix": "slewopt.loop.continuous",
    "ClosedLoopRun": "slewopt.loop.experiment",
    "ContinuousHistory": "slewopt.loop.continuous",
    "control_law": "slewopt.loop.controller",
    "ContinuousRun": "slewopt.loop.lyapunov",
    "DEFAULT_OUTPUT_STEP": "slewopt.loop.continuous",
    "DigitalFilter": "slewopt.loop.sensors",
    "exact_reference": "slewopt.loop.laws",
    "fixed_point_reference": "slewopt.loop.laws",
    "FrictionPlant": "slewopt.loop.plant",
    "G3_LIMIT": "slewopt.loop.laws",
    "Gains": "slewopt.loop.laws",
    "IDEAL_OUTPUT_STEP": "slewopt.loop.experiment",
    "ImpulseSchedule": "slewopt.loop.controller",
    "IDEAL_RATE": "slewopt.loop.experiment",
    "IdealLoopConfig": "slewopt.loop.experiment",
    "LAWS": "slewopt.loop.experiment",
    "loop_config": "slewopt.loop.experiment",
    "LoopConfig": "slewopt.loop.simulate",
    "lowpass": "slewopt.loop.sensors",
    "lyapunov_rate_eq19": "slewopt.loop.lyapunov",
    "lyapunov_rate_eq21": "slewopt.loop.lyapunov",
    "lyapunov_rate_eq9": "slewopt.loop.lyapunov",
    "lyapunov_u": "slewopt.loop.lyapunov",
    "lyapunov_u_tracking": "slewopt.loop.lyapunov",
    "make_reference": "slewopt.loop.experiment",
    "ModeMatrices": "slewopt.loop.plant",
    "mu_history": "slewopt.loop.lyapunov",
    "nonlinear_plant": "slewopt.loop.nonlinear_plant",
    "NonlinearHistory": "slewopt.loop.nonlinear",
    "NonlinearPlant": "slewopt.loop.nonlinear_plant",
    "plant_problem": "slewopt.loop.experiment",
    "PlantBatch": "slewopt.loop.plant",
    "plot_run": "slewopt.loop.plots",
    "quantize": "slewopt.loop.sensors",
    "rate_filter": "slewopt.loop.sensors",
    "Reference": "slewopt.loop.laws",
    "ReferenceBatch": "slewopt.loop.laws",
    "resolve_phase_changes": "slewopt.loop.events",
    "rigid_reference": "slewopt.loop.laws",
    "SampledController": "slewopt.loop.controller",
    "run_problem": "slewopt.loop.experiment",
    "run_problem_nonlinear": "slewopt.loop.nonlinear",
    "Sensors": "slewopt.loop.sensors",
    "simulate_continuous": "slewopt.loop.continuous",
    "simulate_law_i_continuous": "slewopt.loop.lyapunov",
    "simulate_loop": "slewopt.loop.simulate",
    "simulate_loop_nonlinear": "slewopt.loop.nonlinear",
    "SimulationError": "slewopt.loop.events",
    "SimulationHistory": "slewopt.loop.simulate",
    "slew_metrics": "slewopt.loop.metrics",
    "SlewMetrics": "slewopt.loop.metrics",
}

__all__ = sorted(_HOME)


__getattr__, __dir__ = lazy_exports(__name__, _HOME, globals())
