"""The simulate job: fly the problem's slew in closed loop with law I, II or Eq 20.

``slewopt.simulate(problem, law="II")`` is ``slewopt simulate PROBLEM --law II``: the realistic
loop of ``[experiment]`` (its sample rate, sensors, friction, disturbances and the hardware's
``damping_ratio``), or with ``ideal=True`` the exact continuous law on the undamped model.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence

import numpy as np

from slewopt._io import check_output_path
from slewopt.design.sampled import critical_damping, sampled_loop_stability
from slewopt.design.sweeps import mu_times
from slewopt.jobs.checks import (
    check_arguments,
    check_elements,
    check_fraction,
    check_int,
    check_positive,
    fit_modes,
    flag_names,
    stable_gains,
)
from slewopt.jobs.inputs import as_problem, gains_display, refuse_rate_limit, with_damping
from slewopt.jobs.reference import SlewReference, build_reference
from slewopt.loop.continuous import closed_loop_matrix
from slewopt.loop.experiment import LAWS, ClosedLoopRun, run_problem
from slewopt.loop.laws import Gains
from slewopt.loop.lyapunov import mu_history
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, modal_model
from slewopt.problem.readout import readout
from slewopt.problem.spec import LumpedStructure, Problem
from slewopt.problem.units import to_display
from slewopt.references.spec import DEFAULT_REFERENCE, ReferenceSpec, parse_reference_spec
from slewopt.results import JobResult, text_table

__all__ = ["PLANTS", "Simulation", "parse_impulses", "simulate"]

PLANTS = ("linear", "nonlinear")

MAX_IMPULSE = 1e12
"""Largest ``--impulse`` J, in the problem's torque unit times s."""

MAX_UMAX_FACTOR = 1000.0
"""Largest ``umax`` as a multiple of the problem's torque limit (beyond it the slew is an
impulse the loop cannot resolve)."""


class Simulation(JobResult):
    """A closed-loop slew: its metrics (``to_dict()``, display units) and histories (SI).

    ``live`` is the :class:`~slewopt.loop.experiment.ClosedLoopRun`; ``arrays`` hold ``t`` [s],
    ``theta`` [rad], ``rate`` [rad/s] and ``torque`` [N m] of the run.
    """

    kind = "simulation"

    @property
    def run(self) -> ClosedLoopRun | None:
        """The library's run (``None`` for a loaded result)."""
        return None if self.live is None else self.live[0]

    def figure(self, file=None):
        """Angle, rate, torque, root moment, tip deflection and the bearing phase, in the
        problem's units."""
        run, units, r = self.live
        d = self.data
        setting = ("ideal continuous loop" if d["ideal"] and d["plant"] == "linear" else
                   "ideal (2 kHz sampled stand-in)" if d["ideal"] else
                   f"realistic {d['sample_rate_hz']:g} Hz loop, seed {d['seed']}")
        n = d["n_flexible"]
        setting = (f"{d['problem']}: {setting}, {d['plant']} plant, rigid + {n} "
                   f"mode{'s' * (n != 1)}")
        return run.plot(file, units=units, readout=r, reference_name=d.get("reference_name"),
                        setting=setting)

    def table(self) -> dict[str, np.ndarray]:
        """The histories: time [s], hub angle [rad], rate [rad/s], torque [N m]."""
        return {k: self.arrays[k] for k in ("t", "theta", "rate", "torque")}

    def summary(self) -> str:
        """The text ``slewopt simulate`` prints."""
        d = self.data
        u = d["units"]
        ideal, plant = d["ideal"], d["plant"]
        continuous = "continuous_loop" in d
        open_loop = "open_loop" in d
        loop = d["open_loop" if open_loop else "continuous_loop" if continuous
                 else "sampled_loop"]
        n_imp = d["impulses"]
        setting = ("ideal (2 kHz sampled stand-in, no friction or noise)" if plant == "nonlinear"
                   else "ideal (exact continuous loop, no friction or noise)") if ideal else (
            f"realistic ({d['sample_rate_hz']:g} Hz loop, encoder, rate filter, gauges, "
            f"{'friction' if d['friction'] else 'no friction'}, disturbances"
            f"{f' + {n_imp} impulses' if n_imp else ''}, seed {d['seed']})")
        g = d["gains"]
        lines = [f"{d['problem']}: law {d['law']}, gains {g[0]:g}, {g[1]:g}, {g[2]:g}; "
                 f"{setting}; {plant} plant, rigid + {d['n_flexible']} modes, damping "
                 f"{d['damping_ratio']:g}"]
        st = ("never within the run" if d["settling_time_s"] is None
              else f"{d['settling_time_s']:.2f}")
        if "overshoot_deg" in d:  # a rotation
            over, over_u, res, res_u, eff = ("overshoot_deg", "deg", "residual_angle_deg",
                                             "deg", "torque")
        else:
            over, res, eff = "overshoot", "residual_position", "force"
            over_u, res_u = u[over], u[res]
        rot = eff == "torque"
        rows = [[f"overshoot [{over_u}]", f"{d[over]:.3f}" if rot else f"{d[over]:.4g}"],
                [f"settling time ({100 * d['band']:g} %) [s]", st],
                [f"residual {'angle' if rot else 'position'} [{res_u}]",
                 f"{d[res]:+.4f}" if rot else f"{d[res]:+.4g}"],
                [f"peak {eff} [{u['peak_torque']}]",
                 f"{d['peak_torque']:.1f}" if rot else f"{d['peak_torque']:.4g}"],
                ["time in saturation [s]", f"{d['saturation_time_s']:.3f}"],
                [f"residual vibration energy [{u['residual_energy']}]",
                 f"{d['residual_energy']:.3e}"]]
        if d["peak_root_moment"] is not None:
            rows.append([f"peak root moment [{u['peak_root_moment']}]",
                         f"{d['peak_root_moment']:.1f}"])
            rows.append([f"peak tip deflection [{u['peak_tip_deflection']}]",
                         f"{d['peak_tip_deflection']:.3f}"])
        if "reference" in d:
            rows.append([f"reference time [s] ({d['reference_name']})",
                         f"{d['reference_tf_s']:.4f}"])
        mu_key = "mu_max_deg_s" if "mu_max_deg_s" in d else "mu_max" if "mu_max" in d else None
        if mu_key is not None:
            rows.append([f"max mu of Eq 22 [{u[mu_key]}]", f"{d[mu_key]:.4g}"])
        if open_loop:
            rows.append(["loop", "open (no feedback)"])
        elif continuous:
            rows.append(["continuous loop: largest pole real part [1/s]",
                         f"{loop['max_real_part']:.4g}" + ("" if loop["stable"]
                                                           else " UNSTABLE")])
        else:
            rows.append(["sampled-loop spectral radius", f"{loop['spectral_radius']:.5f}" + (
                "" if loop["stable"] else f" UNSTABLE near {loop['worst_frequency_hz']:.1f} Hz")])
            if not loop["stable"]:
                needed = loop["damping_needed"]
                rows.append(["modal damping the loop needs",
                             "none suffices (<= 0.5)" if needed is None else f">= {needed:.4f}"])
        return "\n".join([*lines, text_table(["metric", "value"], rows)])


def parse_impulses(texts: Sequence[str | Sequence[float]], torque_unit: str
                   ) -> list[tuple[float, float]]:
    """``--impulse T,J`` values (s, torque unit * s; texts or pairs) -> SI pairs."""
    out = []
    k = 1.0 / to_display(1.0, torque_unit)
    for text in texts:
        try:
            t, j = (float(v) for v in (text.split(",") if isinstance(text, str) else text))
        except (TypeError, ValueError):
            raise ValueError(f"--impulse = {text!r}: must be two numbers T,J") from None
        if not (math.isfinite(t) and t >= 0 and math.isfinite(j * k)
                and abs(j) <= MAX_IMPULSE):
            raise ValueError(f"--impulse = {t:g},{j:g}: T must be a finite time >= 0 [s], J a "
                             f"finite impulse of magnitude at most {MAX_IMPULSE:g} "
                             f"[{torque_unit}*s]")
        out.append((t, j * k))
    return out


@check_arguments
def simulate(problem: Problem | str | os.PathLike, law: str = "II", *,
             gains: str | Sequence[float] | None = None, alpha: float | None = None,
             umax: float | None = None, ideal: bool = False, seed: int = 0,
             modes: int | None = None,
             elements: int = DEFAULT_ELEMENTS, model: str = "fe", duration: float | None = None,
             band: float = 0.02, damping: float | None = None, plant: str = "linear",
             allow_unstable: bool = False, open_loop: bool = False, no_friction: bool = False,
             impulse: Sequence[str | Sequence[float]] = (),
             reference: str | os.PathLike | ReferenceSpec | None = None,
             save_reference: str | os.PathLike | None = None,
             save_reference_rate: float | None = None) -> Simulation:
    """Fly the problem's slew in closed loop (``slewopt simulate``).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    law : str
        ``"I"`` (fixed point), ``"II"`` (rigid torque-shaped reference) or ``"exact"`` (Eq 20).
    gains : str or sequence of float, optional
        ``G1,G2,G3`` in the problem's torque unit per rad, per rad/s, and dimensionless
        (default: the paper's, 600,800,0 for law I and 3000,800,0 for II and exact).
    alpha : float, optional
        Torque-shaping parameter of the reference, in [0, 0.25] (law II and exact only;
        default: the problem's).
    umax : float, optional
        Torque limit of the actuator and the reference, in the problem's torque unit, at most
        1000 times the problem's (default: the problem's).
    ideal : bool
        The exact continuous law on the undamped model: no sampling, sensors, friction, noise
        or disturbance (torque saturation stays).
    seed : int
        Seed of the disturbance and gauge noise.
    modes : int, optional
        Flexible modes of the plant (default 10, or all the model has when fewer).
    elements : int
        Finite elements per beam.
    model : str
        Modal model of the linear plant: finite elements (``"fe"``) or the exact
        characteristic-equation modes (``"exact"``).
    duration : float, optional
        Length of the run [s] (default: ``experiment.duration``).
    band : float
        Settling band, a fraction of the slew in (0, 1).
    damping : float, optional
        Modal damping ratio of the flexible modes (default: ``experiment.damping_ratio``, or
        the structure's when ``ideal``).
    plant : str
        ``"linear"``, or ``"nonlinear"``: the large-slew model with its higher-order terms,
        integrated by CVODES.
    allow_unstable : bool
        Fly gains outside the Lyapunov-stable region.
    open_loop : bool
        No feedback: the law's reference torque alone (law II or exact).
    no_friction : bool
        No bearing friction (Eq 23).
    impulse : sequence
        Impulsive hub disturbances ``T,J`` (a text, or a pair): at ``T`` s, of ``J`` in the
        problem's torque unit times s.
    reference : str, path or ReferenceSpec, optional
        The reference law II or exact flies (:mod:`slewopt.references.spec`: ``torque-shaped``,
        ``bang-bang``, ``versine``, ``zv``, ``zvd``, ``zvdd``, ``ei``, ``mintime``,
        ``frontier:rate=R``, ``robust``, ``robust-models:uncertainty`` or a CSV/NPZ torque
        file), designed by :func:`slewopt.jobs.reference.build_reference` on the structure as
        modelled (rigid + ``modes`` modes); default the problem's torque-shaped profile. Law I
        flies none (only the default is accepted).
    save_reference : str or path, optional
        Write the reference as CSV (:meth:`~slewopt.jobs.reference.SlewReference.save_csv`).
    save_reference_rate : float, optional
        Sample rate of that CSV [Hz] (default: the loop's, ``experiment.sample_rate``).

    Returns
    -------
    Simulation
        Metrics, histories and the run.
    """
    base = as_problem(problem)
    refuse_rate_limit(base, "simulate")
    if law not in LAWS:
        raise ValueError(f"--law = {law!r}: must be one of {', '.join(LAWS)}")
    if plant not in PLANTS:
        raise ValueError(f"--plant = {plant!r}: must be one of {', '.join(PLANTS)}")
    if alpha is not None:
        if law == "I":
            raise ValueError(f"--alpha = {alpha:g}: only for --law II or exact (law I flies no "
                             "reference torque shape)")
        if not 0 <= alpha <= 0.25:
            raise ValueError(f"--alpha = {alpha:g}: must be in [0, 0.25]")
    spec = None if reference is None else parse_reference_spec(reference)
    if law == "I":
        if spec is not None and spec.text != DEFAULT_REFERENCE:
            raise ValueError(f"--reference {spec.text}: law I flies no reference (it regulates "
                             "to the target); use --law II or exact")
        if save_reference is not None:
            raise ValueError("--save-reference: law I flies no reference; use --law II or exact")
        spec = None
    if save_reference is not None:
        check_output_path(save_reference, "--save-reference", ("csv",))
        if save_reference_rate is not None:
            check_positive(save_reference_rate, "--save-reference-rate", "Hz")
        if spec is None:
            spec = parse_reference_spec(DEFAULT_REFERENCE)
    elif save_reference_rate is not None:
        raise ValueError("--save-reference-rate: only with --save-reference")
    if alpha is not None and spec is not None:
        if spec.name not in ("torque-shaped", "versine"):
            raise ValueError(f"--alpha = {alpha:g}: shapes the torque-shaped and versine "
                             f"references, not --reference {spec.text}")
        if spec.get("alpha") is not None:
            raise ValueError(f"--alpha = {alpha:g} with --reference {spec.text}: give alpha "
                             "once")
        spec = parse_reference_spec(f"{spec.text}{',' if spec.params else ':'}alpha={alpha!r}")
    band = check_fraction(band, "--band")
    seed = check_int(seed, "--seed", 0)
    elements = check_elements(elements)
    if duration is not None:
        check_positive(duration, "--duration", "s")
    prob = with_damping(base, damping, ideal=ideal)
    modes = fit_modes(prob, modes, 10, elements)
    u = prob.units
    k_torque = 1.0 / to_display(1.0, u.torque)
    if open_loop:
        g = (0.0, 0.0, 0.0)
    else:
        gd = gains_display(gains, law)
        if not allow_unstable:
            stable_gains(gd, "--gains", u.torque, can_allow=True)
        g = (gd[0] * k_torque, gd[1] * k_torque, gd[2])
    gset = Gains(*g, allow_unstable=True)
    u_max = None if umax is None else check_positive(umax, "--umax", u.torque) * k_torque
    if u_max is not None and u_max > MAX_UMAX_FACTOR * prob.maneuver.torque_limit:
        raise ValueError(f"--umax = {umax:g} {u.torque}: must be at most {MAX_UMAX_FACTOR:g} x "
                         f"the problem's torque limit "
                         f"({MAX_UMAX_FACTOR * to_display(prob.maneuver.torque_limit, u.torque):g}"
                         f" {u.torque})")
    impulses = parse_impulses(impulse, u.torque)
    if plant == "nonlinear" and (impulses or no_friction or open_loop):
        raise ValueError("--open-loop, --no-friction and --impulse: with --plant linear only")
    if plant == "nonlinear" and model != "fe":
        raise ValueError(f"--model {model} with --plant nonlinear: the nonlinear (large-slew) "
                         f"plant is built from the finite elements (its higher-order terms need "
                         f"their shape functions); use --model fe (the default) or --plant "
                         f"linear")
    if plant == "nonlinear" and isinstance(prob.structure, LumpedStructure):
        raise ValueError(f"--plant = 'nonlinear': the large-slew plant is a hub with beams; "
                         f"{prob.name} is a lumped problem (use --plant linear)")
    if plant == "linear" and model not in MODEL_KINDS:
        raise ValueError(f"--model = {model!r}: must be one of {', '.join(MODEL_KINDS)}")
    # the design model: the structure as modelled (its own damping), as Fig 7 and Eq 20 use
    design = modal_model(base, modes, model if plant == "linear" else "fe", elements)
    built: SlewReference | None = None
    fly: dict = {"alpha": alpha, "u_max": u_max}
    if spec is not None:
        # the references are designed with the actuator's torque limit (--umax when given)
        designed = base if u_max is None else dataclasses.replace(
            base, maneuver=dataclasses.replace(base.maneuver, torque_limit=u_max))
        built = build_reference(designed, spec, design, elements=elements)
        fly = {"u_max": u_max, **built.run_kwargs()}
    if plant == "nonlinear":
        from slewopt.loop.nonlinear import run_problem_nonlinear  # CasADi: only when asked

        with flag_names(duration="--duration"):
            result = run_problem_nonlinear(prob, law, gset, n_elements=elements,
                                           n_flexible=modes, hot=True, ideal=ideal, seed=seed,
                                           duration=duration, band_fraction=band, **fly)
        modal = result.modal
    else:
        modal = (design if prob.structure.damping_ratio == base.structure.damping_ratio
                 else modal_model(prob, modes, model, elements))
        with flag_names(duration="--duration"):
            result = run_problem(prob, modal, law, gset, ideal=ideal, seed=seed,
                                 duration=duration, band_fraction=band, impulses=impulses,
                                 friction=not no_friction, open_loop=open_loop, **fly)
    met = result.metrics.member(0)
    cfg = result.config
    continuous = ideal and plant == "linear"  # the nonlinear ideal run is sampled
    if open_loop:
        loop = {"open_loop": True}
    elif continuous:
        poles = np.linalg.eigvals(closed_loop_matrix(modal, gset))
        flex = poles[np.abs(poles) > 1e-9]  # without g1 the rigid angle is a free integrator
        loop = {"continuous": True, "max_real_part": float(np.max(flex.real)) if flex.size
                else 0.0, "stable": bool(flex.size == 0 or np.max(flex.real) < 0)}
    else:
        stab = sampled_loop_stability(modal, gset.as_array(), cfg.sample_rate, cfg.sensors.rate)
        needed = None if stab.stable else critical_damping(modal, gset.as_array(),
                                                           cfg.sample_rate, cfg.sensors.rate)
        loop = {"sample_rate_hz": cfg.sample_rate, "spectral_radius": stab.spectral_radius,
                "worst_frequency_hz": stab.worst_frequency_hz, "stable": stab.stable,
                "damping_needed": needed}
    r = readout(prob)
    over_key, res_key = r.key("overshoot"), r.key("residual_angle", neutral="residual_position")
    d = {
        "problem": prob.name, "law": law, "ideal": ideal, "seed": seed, "plant": plant,
        "gains": [to_display(g[0], u.torque), to_display(g[1], u.torque), g[2]],
        "n_flexible": modal.n_modes - 1,
        over_key: r.pos(met["overshoot"]),
        "settling_time_s": None if not np.isfinite(met["settling_time"]) else met[
            "settling_time"],
        res_key: r.pos(met["residual_angle"]),
        "peak_torque": to_display(met["peak_torque"], u.torque),
        "saturation_time_s": met["saturation_time"],
        "residual_energy": r.en(met["residual_energy"]),
        "peak_root_moment": to_display(met["peak_root_moment"], u.torque)
        if np.isfinite(met["peak_root_moment"]) else None,
        "peak_tip_deflection": to_display(met["peak_tip_deflection"], u.length)
        if np.isfinite(met["peak_tip_deflection"]) else None,
        ("saturation_switches" if continuous else "bearing_events"): result.history.events,
        ("open_loop" if open_loop else "continuous_loop" if continuous
         else "sampled_loop"): loop,
        "band": band, "damping_ratio": prob.structure.damping_ratio,
        "friction": not (no_friction or ideal), "impulses": len(impulses),
        "sample_rate_hz": cfg.sample_rate,
        "coordinate": "rotation" if r.rotation else "translation",
        "units": {"peak_torque": u.torque, "residual_energy": r.energy,
                  over_key: r.position, res_key: r.position,
                  **({"peak_root_moment": u.torque, "peak_tip_deflection": u.length}
                     if np.isfinite(met["peak_root_moment"]) else {}),
                  "gains": f"{u.torque}/rad, {u.torque}*s/rad, -" if r.rotation
                  else f"{u.torque}/m, {u.torque}*s/m, -"},
    }
    if law != "I":
        # the profile flown: law II's rigid one, or Eq 20's (for the model's inertia)
        ref_prof = result.reference.profile if built is None else (
            built.rigid if law == "II" else built.flexible)
        d["reference"] = DEFAULT_REFERENCE if spec is None else spec.text
        d["reference_name"] = "torque-shaped" if built is None else built.name
        d["reference_tf_s"] = float(ref_prof.tf)
    mu_arrays = {}
    if law == "II" and not open_loop and gset.g2 > 0:
        t_mu = mu_times(ref_prof.tf)
        mu, mu_top = mu_history(design, ref_prof, gset, base.beam_inertia, t_mu)
        mu_key = "mu_max_deg_s" if r.rotation else "mu_max"
        d[mu_key] = float(r.pos(mu_top))
        d["units"][mu_key] = r.rate
        d["mu_model"] = f"rigid + {design.n_modes - 1} modes, as modelled (damping "
        d["mu_model"] += f"{base.structure.damping_ratio:g})"
        mu_arrays = {"mu_t": t_mu, "mu": mu}
    if save_reference is not None:
        # the flexible columns: Eq 20's reference as flown, on the run's design model
        path = built.save_csv(save_reference, save_reference_rate, modal=modal)
        d["saved_reference"] = str(path)
    h = result.history
    arrays = {"t": h.t, "theta": h.theta[0], "rate": h.rate[0], "torque": h.torque[0],
              **mu_arrays}
    return Simulation(d, arrays, (result, prob.units, r))
