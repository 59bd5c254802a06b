"""The surfaces job: the paper's Figs 5 and 6 (and 7, with ``mu_gains``) over (alpha, u_max).

``slewopt.surfaces(problem)`` is ``slewopt surfaces PROBLEM``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from slewopt._io import atomic_write
from slewopt.design.sweeps import MuSurface, mu_surface
from slewopt.jobs.checks import (
    check_arguments,
    check_elements,
    check_int,
    check_positive,
    fit_modes,
    parse_pair,
)
from slewopt.jobs.inputs import as_problem, gains_display, gains_si, refuse_rate_limit
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.progress import bar
from slewopt.references.response import final_states
from slewopt.references.surfaces import profile_surfaces
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.references.versine import VersineProfile
from slewopt.results import JobResult

__all__ = ["FAMILIES", "SurfaceGrid", "surfaces"]

FAMILIES = {"torque-shaped": TorqueShapedProfile, "versine": VersineProfile}


class SurfaceGrid(JobResult):
    """Maneuver time, residual energy (and max mu) over the (alpha, u_max) grid.

    ``to_dict()`` is what ``slewopt surfaces --json`` prints (display units); ``live`` is
    ``(Surfaces, MuSurface or None)``; :meth:`table` has one row per grid point.
    """

    kind = "surfaces"

    def summary(self) -> str:
        """The text ``slewopt surfaces`` prints."""
        d = self.data
        u = d["units"]
        tf = np.asarray(d["tf"], float)
        e = np.asarray(d["residual_energy"], float)
        umax = d["u_max"]
        ratios = np.asarray(d["ratio_alpha0_over_alpha01_along_umax"], float)
        n = len(d["alpha"])
        lines = [f"{d['problem']}: {d['family']} surfaces on a {n} x {len(umax)} grid, rigid + "
                 f"{d['n_flexible']} flexible modes",
                 f"  alpha in [0, {d['alpha'][-1]:g}], u_max in [{umax[0]:.4g}, "
                 f"{umax[-1]:.4g}] {u['u_max']}",
                 f"  t_f from {tf.min():.3f} to {tf.max():.3f} s; residual energy from "
                 f"{e.min():.3e} to {e.max():.3e} {u['residual_energy']}",
                 f"  at u_max = {d['torque_limit']:.4g} {u['u_max']}: E(t_f) = "
                 f"{d['energy_alpha0']:.3e} {u['residual_energy']} at alpha = 0, "
                 f"{d['energy_alpha01']:.3e} at alpha = 0.1: ratio "
                 f"{d['ratio_alpha0_over_alpha01']:.1f}"]
        q = np.percentile(ratios, [10, 50, 90])
        lines.append(f"  E(alpha = 0) / E(alpha = 0.1) along the u_max axis: median "
                     f"{q[1]:.3g}, 10-90 % range {q[0]:.3g} to {q[2]:.3g}")
        key = _mu_key(d)
        if key in d:
            md = np.asarray(d[key], float)
            rate = u.get(key, "deg/s")
            g = ",".join(f"{v:g}" for v in d["mu_gains"])
            col = d[key.replace("mu_max", "mu_max_at_torque_limit")]
            lines.append(f"  Fig 7, gains {g}: max mu from {md.min():.3g} to {md.max():.3g} "
                         f"{rate}; at u_max = {d['torque_limit']:.4g} {u['u_max']}: "
                         f"{col['alpha_0']:.3g} {rate} at alpha = 0, {col['alpha_max']:.3g} at "
                         f"alpha = {d['alpha'][-1]:g}")
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """One row per grid point: alpha, u_max, t_f, residual energy (and max mu), display
        units."""
        d = self.data
        A, U = np.meshgrid(np.asarray(d["alpha"], float), np.asarray(d["u_max"], float),
                           indexing="ij")
        cols = {"alpha": A.ravel(), "u_max": U.ravel(),
                "tf": np.asarray(d["tf"], float).ravel(),
                "residual_energy": np.asarray(d["residual_energy"], float).ravel()}
        key = _mu_key(d)
        if key in d:
            cols[key] = np.asarray(d[key], float).ravel()
        return cols

    def figure(self, file=None):
        """Figs 5 and 6 side by side."""
        surf, _ = self.live
        u = self.data["units"]
        return surf.plot(file, torque_unit=u["u_max"],
                         torque_scale=to_display(1.0, u["u_max"]),
                         energy_unit=u["residual_energy"],
                         energy_scale=to_display(1.0, u["residual_energy"]))

    def plot_mu(self, file=None):
        """Fig 7 (needs ``mu_gains``)."""
        _, mu = self.live
        if mu is None:
            raise ValueError("plot_mu: needs mu_gains (Fig 7 depends on the gains)")
        d = self.data
        units = d["units"]
        unit, rate = units["u_max"], units.get(_mu_key(d), "deg/s")
        fig = mu.plot(None, torque_unit=unit, torque_scale=to_display(1.0, unit),
                      rate_unit=rate, rate_scale=to_display(1.0, rate.removesuffix("/s")))
        ax = fig.axes[0]
        per = "m" if d.get("coordinate") == "translation" else "rad"
        g = d["mu_gains"]
        ax.set_title(f"Fig 7: tracking bound of Eq 22, rigid + {mu.n_flexible} modes\n"
                     f"law II gains g1 = {g[0]:.4g} {unit}/{per}, g2 = {g[1]:.4g} "
                     f"{unit}*s/{per}, g3 = {g[2]:.3g}", fontsize=10)
        if "problem_alpha" in d:  # a result saved before the operating point was recorded
            a, u = d["problem_alpha"], d["torque_limit"]
            ax.plot(u, a, "o", mfc="none", mec="r", ms=10, mew=1.6, gid="operating_point",
                    label=f"{d['problem']}: alpha {a:g}, u_max {u:.4g} {unit}")
            ax.legend(fontsize=8, loc="upper right")
        if file is not None:
            atomic_write(file, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                       format=str(file).rsplit(".", 1)[-1]))
        return fig


def _mu_key(d: dict) -> str:
    """The JSON key of Fig 7's max mu: ``mu_max_deg_s`` (rotation) or ``mu_max``
    (translation, in the problem's length unit per s)."""
    return "mu_max" if d.get("coordinate") == "translation" else "mu_max_deg_s"


@check_arguments
def surfaces(problem: Problem | str | os.PathLike, *, modes: int | None = None,
             elements: int = DEFAULT_ELEMENTS, grid: int = 50, alpha_max: float = 0.24,
             umax_range: str | Sequence[float] = (0.25, 2.5), family: str = "torque-shaped",
             mu_gains: str | Sequence[float] | None = None,
             mu_rate: float = 1000.0,
             progress: Callable[[str], None] | None = None) -> SurfaceGrid:
    """Maneuver time (Fig 5) and residual energy (Fig 6) over alpha and u_max
    (``slewopt surfaces``).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    modes : int, optional
        Flexible modes (default 6, or all the model has when fewer).
    elements : int
        Finite elements per beam.
    grid : int
        Points per axis, in [2, 1000].
    alpha_max : float
        Largest alpha, in (0, 0.25).
    umax_range : str or pair of float
        ``LO, HI`` (or a text ``"LO,HI"``) of u_max as multiples of the problem's torque limit.
    family : str
        ``"torque-shaped"`` or ``"versine"``.
    mu_gains : str or sequence of float, optional
        Also Fig 7, max mu of Eq 22 along each reference, for these law II gains (problem
        units, g2 > 0).
    mu_rate : float
        Samples per second along each reference for Fig 7.
    progress : callable, optional
        Called with a line per stage and, for Fig 7, about every tenth of the grid's rows
        (e.g. print to stderr).

    Returns
    -------
    SurfaceGrid
        The surfaces and their headline ratios.
    """
    prob = as_problem(problem)
    refuse_rate_limit(prob, "surfaces")
    grid = check_int(grid, "--grid", 2, 1000)
    if not 0 < alpha_max < 0.25:
        raise ValueError(f"--alpha-max = {alpha_max:g}: must be in (0, 0.25)")
    lo, hi = parse_pair(umax_range, "--umax-range")
    if not 0 < lo < hi:
        raise ValueError(f"--umax-range = {lo:g},{hi:g}: need 0 < LO < HI (multiples of the "
                         "problem's torque limit)")
    check_positive(mu_rate, "--mu-rate", "Hz")
    elements = check_elements(elements)
    modes = fit_modes(prob, modes, 6, elements)
    if family not in FAMILIES:
        raise ValueError(f"--family = {family!r}: must be one of {', '.join(sorted(FAMILIES))}")
    say = progress or (lambda _m: None)
    m = prob.maneuver
    say(f"modal model: rigid + {modes} modes")
    modal = truncate(build_model(prob, elements), modes)
    inertia = prob.design_inertia
    make = FAMILIES[family]
    alpha = np.linspace(0.0, alpha_max, grid)
    u_max = np.linspace(lo, hi, grid) * m.torque_limit
    say(f"Figs 5 and 6: {grid} x {grid} {family} profiles")
    surf = profile_surfaces(modal, lambda a, u: make(m.angle, u, inertia, a, m.start),
                            alpha, u_max, family=family)
    un = prob.units
    r = readout(prob)
    e_scale = to_display(1.0, un.torque)  # the effort (torque or force)
    en_scale = to_display(1.0, r.energy)
    # the paper's headline: alpha = 0.1 against alpha = 0 at the problem's u_max
    pair = [make(m.angle, m.torque_limit, inertia, a, m.start) for a in (0.0, 0.1)]
    e0, e1 = modal.energy(final_states(modal, pair))
    # ... and along the whole u_max axis (the ratio swings with where the modes' lobes fall)
    line = [make(m.angle, u, inertia, a, m.start) for a in (0.0, 0.1) for u in u_max]
    e_line = modal.energy(final_states(modal, line)).reshape(2, -1)
    d = {
        "problem": prob.name, "family": family, "n_flexible": modes,
        "alpha": alpha, "u_max": u_max * e_scale,
        "units": {"u_max": un.torque, "tf": "s", "residual_energy": r.energy,
                  "energy_alpha0": r.energy, "energy_alpha01": r.energy,
                  "torque_limit": un.torque},
        "coordinate": "rotation" if r.rotation else "translation",
        "tf": surf.tf, "residual_energy": surf.residual_energy * en_scale,
        "ratio_alpha0_over_alpha01": float(e0 / e1),
        "ratio_alpha0_over_alpha01_along_umax": e_line[0] / e_line[1],
        "torque_limit": m.torque_limit * e_scale, "problem_alpha": m.alpha,
        "energy_alpha0": float(e0) * en_scale,
        "energy_alpha01": float(e1) * en_scale,
    }
    mu = None
    if mu_gains is not None:
        g = np.array(gains_si(mu_gains, "II", un.torque, flag="--mu-gains"))
        if not g[1] > 0:
            raise ValueError(f"--mu-gains = {mu_gains!r}: g2 must be > 0 (Eq 22)")
        jb = prob.beam_inertia
        shape = lambda a, u: make(m.angle, u, inertia, a, m.start)  # noqa: E731
        rows, step = [], max(1, grid // 10)
        with bar(progress, grid, "Fig 7 rows", unit="row") as steps:
            for i in range(grid):  # row by row (the same numbers) to show progress
                if i % step == 0:
                    say(f"Fig 7 (max mu of Eq 22): row {i + 1}/{grid} of alpha")
                rows.append(mu_surface(modal, shape, alpha[i:i + 1], u_max, g, jb,
                                       rate=mu_rate).mu_max)
                steps.update()
        mu = MuSurface(alpha, u_max, np.vstack(rows), g, modal.n_modes - 1)
        mu_line = mu_surface(modal, lambda a, u: make(m.angle, u, inertia, a, m.start),
                             alpha[[0, -1]], np.array([m.torque_limit]), g, jb,
                             rate=mu_rate).mu_max[:, 0]
        key = _mu_key(d)
        d[key] = r.pos(mu.mu_max)  # deg/s, or the problem's length unit per s
        d["units"][key] = d["units"][key.replace("mu_max", "mu_max_at_torque_limit")] = r.rate
        d["mu_gains"] = list(gains_display(mu_gains, "II", "--mu-gains"))
        d[key.replace("mu_max", "mu_max_at_torque_limit")] = {
            "alpha_0": float(r.pos(mu_line[0])), "alpha_max": float(r.pos(mu_line[1]))}
    say("done")
    return SurfaceGrid(d, {}, (surf, mu))
