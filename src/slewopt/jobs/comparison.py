"""The compare job: bang-bang against shaped torque, open loop on the flexible model (and
with ``closed_loop=True`` in the realistic loop, :mod:`slewopt.jobs.loop_comparison`).

``slewopt.compare(problem)`` is ``slewopt compare PROBLEM``: every standard profile designed with
the problem's design inertia and torque limit, and the certified minimum-time slew of a smaller
model, flown on the same plant and evaluated exactly.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from slewopt.jobs.checks import (
    check_arguments,
    check_elements,
    check_int,
    check_positive,
    fit_modes,
)
from slewopt.jobs.inputs import as_problem, refuse_rate_limit
from slewopt.jobs.loop_comparison import ClosedLoopComparison, compare_closed_loop
from slewopt.jobs.timescales import time_scales
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, modal_model
from slewopt.ocp.solve import solve_min_time
from slewopt.problem.readout import readout
from slewopt.problem.spec import LumpedStructure, Problem
from slewopt.problem.units import to_display
from slewopt.references.catalog import design_inertia_sweep, standard_profiles
from slewopt.references.compare import compare_profiles
from slewopt.results import JobResult, text_table

__all__ = ["MAX_ROBUSTNESS", "ProfileComparison", "compare"]

_COLUMNS = ("tf", "time_penalty", "residual_energy", "peak_root_moment", "peak_tip_deflection",
            "peak_torque", "angle_error", "robustness_width")


MAX_ROBUSTNESS = 10_001
"""Most frequency factors of the robustness study (each is an open-loop run per profile)."""

class ProfileComparison(JobResult):
    """Open-loop metrics of every profile on one plant (``slewopt.compare``).

    ``to_dict()`` is what ``slewopt compare --json`` prints (``profiles``, the design-inertia
    sweep, the band level; display units in ``units``); ``live`` is
    ``(Comparison, InertiaSweep)``; :meth:`table` has one row per profile.
    """

    kind = "comparison"

    def summary(self) -> str:
        """The table ``slewopt compare`` prints."""
        d = self.data
        u = d["units"]
        e_unit = u["residual_energy"]
        head = (f"{d['problem']}: open-loop profiles on rigid + {d['n_flexible']} flexible modes "
                f"(designed with inertia {d['design_inertia']:.6g} {u['design_inertia']}, plant "
                f"{d['plant_inertia']:.6g})")
        rows = []
        for r in d["profiles"]:
            band = r["robustness_band"]
            rows.append([
                r["name"], f"{r['tf']:.4f}", f"{100 * r['time_penalty']:.1f}",
                f"{r['residual_energy']:.3e}",
                "-" if r["peak_root_moment"] is None else f"{r['peak_root_moment']:.2f}",
                "-" if r["peak_tip_deflection"] is None else f"{r['peak_tip_deflection']:.3f}",
                f"{r['angle_error']:+.3f}",
                "none" if band is None else f"{band[0]:.3f}-{band[1]:.3f}",
            ])
        tab = text_table(["profile", "tf [s]", "+t %", f"E(tf) [{e_unit}]",
                          f"|M0| [{u['peak_root_moment']}]",
                          f"|y_tip| [{u['peak_tip_deflection']}]", f"err [{u['angle_error']}]",
                          "band"], rows)
        tail = (f"band: frequency factors around 1 where E(tf) < {d['level']:.3g} {e_unit}; "
                f"peaks over [0, tf + {d['after_s']:.2f} s]")
        return "\n".join([head, tab, tail])

    def table(self) -> dict[str, list]:
        """One row per profile: name and every metric (display units, as :attr:`units`)."""
        rows = self.data["profiles"]
        cols: dict[str, list] = {"name": [r["name"] for r in rows]}
        for c in _COLUMNS:
            cols[c] = [np.nan if r[c] is None else r[c] for r in rows]
        return cols

    def figure(self, file=None):
        """Torque, tip deflection, root moment and the robustness curves of every profile."""
        cmp, sweep = self.live
        unit = self.data["units"]["angle_error"]
        u = self.data["units"]
        effort = "force" if self.data.get("coordinate") == "translation" else "torque"
        return cmp.plot(file, sweep=sweep, angle_unit=unit, angle_scale=to_display(1.0, unit),
                        torque_unit=u["peak_torque"],
                        torque_scale=to_display(1.0, u["peak_torque"]),
                        length_unit=u["peak_tip_deflection"],
                        length_scale=to_display(1.0, u["peak_tip_deflection"]),
                        energy_unit=u["residual_energy"],
                        energy_scale=to_display(1.0, u["residual_energy"]), effort=effort)


@check_arguments
def compare(problem: Problem | str | os.PathLike, *, modes: int | None = None,
            elements: int | None = None, model: str = "fe", alpha: float | None = None,
            level: float | None = None, mintime_modes: int = 2,
            robustness_points: int = 201, closed_loop: bool = False, law: str = "II",
            gains: str | Sequence[float] | None = None, tuned: bool = False,
            draws: int = 1000, seed: int = 0, fleet: int = 32,
            references: Sequence[str] | str | None = None, duration: float | None = None,
            popsize: int | None = None, generations: int | None = None, workers: int = 1,
            progress: Callable[[str], None] | None = None
            ) -> ProfileComparison | ClosedLoopComparison:
    """Compare bang-bang, torque-shaped and input-shaped profiles open loop
    (``slewopt compare``), or with ``closed_loop`` every reference flown in the realistic
    loop (``slewopt compare --closed-loop``).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    modes : int, optional
        Flexible modes of the plant, >= 1 (default 10, or all the model has when fewer).
    elements : int, optional
        Finite elements per beam (default 20; closed loop 12, as ``tune``).
    model : str
        Modal model of the plant and the minimum-time row: finite elements (``"fe"``) or the
        exact characteristic-equation modes (``"exact"``; open loop only).
    alpha : float, optional
        Shaping parameter of the torque-shaped and versine profiles (default: the problem's).
    level : float, optional
        Residual-energy level of the robustness band, the problem's torque unit times rad
        (a translation problem: J, or its force unit times its length unit; default: 1e-3 of
        bang-bang's).
    mintime_modes : int
        Also compare the certified minimum-time slew of the rigid + K-mode model, flown on the
        full plant (-1: leave it out).
    robustness_points : int
        Frequency factors of the robustness study, evenly spaced over [0.5, 1.5] (3 to
        MAX_ROBUSTNESS).
    closed_loop : bool
        Fly every reference (:data:`~slewopt.jobs.loop_comparison.CATALOGUE`) in the
        problem's realistic loop, nominal and over ``draws`` fresh plant draws
        (:func:`~slewopt.jobs.loop_comparison.compare_closed_loop`); the options below are
        for it alone. ``modes`` then defaults to 6; ``alpha`` and ``mintime_modes`` shape
        the default catalogue.
    law : str
        ``"II"`` (the rigid reference) or ``"exact"`` (Eq 20).
    gains : str or sequence of float, optional
        The gains every reference flies, ``G1,G2,G3`` in the problem's torque unit per rad,
        per rad/s and dimensionless (default the paper's, 3000,800,0).
    tuned : bool
        Also give each reference its own gains, searched over a fleet of ``fleet`` plant
        draws as ``slewopt tune --fleet`` does (the same fleet for all), and fly them on the
        same fresh draws.
    draws : int
        Fresh plant draws of ``[uncertainty]`` every reference is flown on.
    seed : int
        Seed of the noise, the fresh draws (its root stream) and the fleet (its own stream).
    fleet : int
        With ``tuned``: the search fleet's size.
    references : sequence of str or str, optional
        The references to fly instead of the catalogue, in the order given: reference specs
        (:mod:`slewopt.references.spec`, as ``slewopt.reference`` and ``simulate
        --reference`` take them), a sequence or one text with ``;`` between specs.
    duration : float, optional
        Length of every run [s] (default ``experiment.duration``).
    popsize, generations : int, optional
        With ``tuned``: the differential evolution's (default 4 and 8, as ``tune --fleet``).
    workers : int
        Processes the references are flown (and tuned) on; the numbers do not depend on it.
    progress : callable, optional
        Called with a line per stage (e.g. print to stderr).

    Returns
    -------
    ProfileComparison or ClosedLoopComparison
        The metrics of every profile and the design-inertia sweep; closed loop, every
        reference's nominal metrics and statistics over the draws, and the winner.
    """
    prob = as_problem(problem)
    refuse_rate_limit(prob, "compare")
    loop_only = [f for f, on in (("--law", law != "II"), ("--gains", gains is not None),
                                 ("--tuned", tuned), ("--draws", draws != 1000),
                                 ("--seed", seed != 0), ("--fleet", fleet != 32),
                                 ("--reference", references is not None),
                                 ("--duration", duration is not None),
                                 ("--popsize", popsize is not None),
                                 ("--generations", generations is not None),
                                 ("--workers", workers != 1)) if on]
    if closed_loop:
        open_only = [f for f, on in (("--level", level is not None),
                                     ("--robustness-points", robustness_points != 201)) if on]
        if open_only:
            raise ValueError(f"{', '.join(open_only)}: open-loop options (the robustness "
                             "study), not for --closed-loop")
        return compare_closed_loop(prob, law=law, gains=gains, tuned=tuned, draws=draws,
                                   seed=seed, fleet=fleet, modes=modes, elements=elements,
                                   model=model, alpha=alpha, mintime_modes=mintime_modes,
                                   references=references, duration=duration, popsize=popsize,
                                   generations=generations, workers=workers,
                                   progress=progress)
    if loop_only:
        raise ValueError(f"{', '.join(loop_only)}: only with --closed-loop (the open-loop "
                         "comparison flies no feedback)")
    elements = DEFAULT_ELEMENTS if elements is None else elements
    elements = check_elements(elements)
    modes = fit_modes(prob, modes, 10, elements, lowest=1)
    mintime_modes = check_int(mintime_modes, "--mintime-modes", -1)
    if alpha is not None and not 0 <= alpha <= 0.25:
        raise ValueError(f"--alpha = {alpha:g}: must be in [0, 0.25]")
    if level is not None:
        check_positive(level, "--level", f"{prob.units.torque} x rad")
    if not (isinstance(robustness_points, int) and 3 <= robustness_points <= MAX_ROBUSTNESS):
        raise ValueError(f"--robustness-points = {robustness_points!r}: must be an integer "
                         f"in [3, {MAX_ROBUSTNESS}] (the factors must bracket 1)")
    if model not in MODEL_KINDS:
        raise ValueError(f"--model = {model!r}: must be one of {', '.join(MODEL_KINDS)}")
    say = progress or (lambda _m: None)
    say(f"modal model: rigid + {modes} modes ({model})")
    modal = modal_model(prob, modes, model, elements)
    say("reference profiles")
    profiles = standard_profiles(prob, modal, alpha=alpha)
    notes = []
    if mintime_modes >= 0:
        k = min(mintime_modes, modes)
        m = prob.maneuver
        small = modal_model(prob, k, model, elements)
        trouble = time_scales(small, m.angle, m.torque_limit).problem(
            "--mintime-modes",
            model_hint=model != "exact" and not isinstance(prob.structure, LumpedStructure))
        if trouble:
            opt = None
            notes.append(f"minimum-time ({k} modes) left out: {trouble}")
        else:
            say(f"minimum-time slew of rigid + {k} modes")
            opt = solve_min_time(small, m.start, m.angle, m.torque_limit)
        if opt is None:
            pass
        elif opt.certified:
            profiles.append(dataclasses.replace(opt.profile(), name=f"minimum-time ({k} modes)"))
        else:
            notes.append(f"minimum-time ({k} modes) not certified, left out: "
                         f"{'; '.join(opt.reasons)}")
    u = prob.units
    r = readout(prob)
    energy_unit = r.energy  # torque x angle (rad), or force x length
    lvl = None if level is None else level / to_display(1.0, energy_unit)
    say(f"responses and robustness of {len(profiles)} profiles over {robustness_points} "
        "frequency factors")
    cmp = compare_profiles(modal, profiles, reference_tf=profiles[0].tf, level=lvl,
                           factors=np.linspace(0.5, 1.5, robustness_points), progress=progress)
    has_moment = "root_moment" in modal.output_names
    rows = []
    for pm in cmp.metrics:
        lo, hi = pm.robustness.band
        rows.append({
            "name": pm.name, "tf": pm.tf, "time_penalty": pm.time_penalty,
            "residual_energy": to_display(pm.residual_energy, energy_unit),
            "peak_root_moment": to_display(pm.peak_root_moment, u.torque) if has_moment
            else None,
            "peak_tip_deflection": to_display(pm.peak_tip_deflection, u.length) if has_moment
            else None,
            "peak_torque": to_display(pm.peak_torque, u.torque),
            "angle_error": to_display(pm.angle_error, u.angle),
            "robustness_band": None if math.isnan(lo) else [lo, hi],
            "robustness_width": pm.robustness.width,
        })
    ratios = np.linspace(0.9, 1.1, 21)
    say(f"design-inertia sweep ({ratios.size} ratios)")
    sweep = design_inertia_sweep(prob, modal, ratios, alpha=alpha)
    d = {
        "problem": prob.name, "n_flexible": modes, "n_elements": elements,
        "units": {"tf": "s", "residual_energy": energy_unit, "peak_root_moment": u.torque,
                  "peak_tip_deflection": u.length, "peak_torque": u.torque,
                  "angle_error": u.angle, "robustness_band": "frequency factor",
                  "design_inertia": u.inertia, "plant_inertia": u.inertia, "level": energy_unit},
        "level": to_display(cmp.level, energy_unit),
        "profiles": rows,
        "design_inertia_sweep": {
            "ratio": ratios,
            "angle_error": {k: to_display(1.0, u.angle) * v
                            for k, v in sweep.angle_error.items()},
            "residual_energy": {k: to_display(1.0, energy_unit) * v
                                for k, v in sweep.residual_energy.items()},
        },
        "design_inertia": to_display(prob.design_inertia, u.inertia),
        "plant_inertia": to_display(prob.structure.total_inertia, u.inertia),
        "after_s": cmp.after, "notes": notes,
        "coordinate": "rotation" if r.rotation else "translation",
    }
    say("done")
    return ProfileComparison(d, {}, (cmp, sweep))
