"""Reproduce the paper: every computable figure and the table of its quantitative claims.

:func:`reproduce` computes Fig 4, Figs 5-7, Fig 8 and Figs 9-10 for a hub-beams problem (the
default is the paper's structure), writes each figure in the problem's units (PNG and PDF) and
``claims.md`` / ``claims.json`` into one directory, showing progress per figure on stderr.
:func:`build_claims` turns the computed numbers into :class:`~slewopt.paper.claims.Claim` rows.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slewopt._io import atomic_write
from slewopt.paper import compute, figures
from slewopt.paper.claims import Assumption, Claim, claims_json, claims_markdown
from slewopt.paper.compute import PAPER_GAINS, PaperConfig
from slewopt.problem.spec import HubBeamStructure, Problem
from slewopt.problem.units import to_display
from slewopt.progress import Reporter, bars_wanted
from slewopt.references.torque_shaped import maneuver_time

__all__ = ["PaperResult", "assumptions", "beyond_markdown", "build_claims", "finite_or_none",
           "reproduce"]

ABOUT = 0.2
"""Relative tolerance of the paper's "about" values read off its experiment plots (~, ≈)."""


@dataclass(frozen=True)
class PaperResult:
    """What :func:`reproduce` wrote and computed."""

    problem: Problem
    config: PaperConfig
    claims: tuple[Claim, ...]
    assumptions: tuple[Assumption, ...]
    files: tuple[Path, ...]
    seconds: float


def finite_or_none(value):
    """``value`` with every non-finite float (and numpy number) made JSON-ready (``None``)."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def assumptions(problem: Problem, cfg: PaperConfig) -> tuple[Assumption, ...]:
    """The values the paper does not give, as this run used them, and where each is
    documented."""
    u = problem.units
    tq = figures.pretty(u.torque)
    e = problem.experiment
    src = str(problem.source) if problem.source else problem.name
    s = problem.structure
    hub = to_display(s.hub_inertia, u.inertia) if isinstance(s, HubBeamStructure) else math.nan
    k = to_display(1.0, u.torque)
    imp = ", ".join(f"{j * problem.maneuver.torque_limit * k:+.3g} {tq}·s at {t:g} s"
                    for t, j in cfg.impulses)
    return (
        Assumption("hub inertia (never printed; Table 1's total is below its own beams')",
                   f"{hub:.4g} {figures.pretty(u.inertia)}",
                   f"{src} [hub] and its header; README 'Hub inertia'"),
        Assumption("design inertia of the references and gains",
                   f"{to_display(problem.design_inertia, u.inertia):.5g} "
                   f"{figures.pretty(u.inertia)} (Table 1's printed total)",
                   f"{src} [design]; docs/paper-notes.md"),
        Assumption("modal damping of the hardware (closed-loop runs)",
                   f"{e.damping_ratio:g}" if e.damping_ratio is not None else "none",
                   f"{src} [experiment] damping_ratio; README 'Why the realistic plant is "
                   "damped'"),
        Assumption("Figs 5-7 model", f"{cfg.surface_modes} flexible modes of {cfg.elements} "
                   "Hermite elements per beam, undamped (the paper: six modes of a Ritz model "
                   "of order 20)", "slewopt.paper.compute.PaperConfig"),
        Assumption("Fig 7 gains", "the law II experiment's 3000, 800, 0 (oz-in/rad, "
                   "oz-in-s/rad, 1)", "slewopt.paper.compute.PaperConfig; README 'Figs 5 and 6'"),
        Assumption("Fig 8 impulses (sizes and times)", imp,
                   "slewopt.paper.compute.PaperConfig.impulses"),
        Assumption("Fig 8 bearing friction", "off (the paper's disturbance model is white "
                   "noise plus impulses)", "slewopt.paper.compute.experiments"),
        Assumption("sensors and disturbance", f"encoder {np.degrees(e.encoder_resolution):g} "
                   f"deg, rate filter {e.rate_filter_cutoff:g} Hz (2nd order), gauges "
                   f"{e.gauge_sample_rate:g} Hz with noise, white torque "
                   f"{e.disturbance_sigma * k:.3g} {tq} (1 sigma), seed {cfg.seed}",
                   f"{src} [experiment]"),
        Assumption("bearing friction of Eq 23 ('~')", f"c1 = {e.friction_coulomb * k:.3g} "
                   f"{tq}, c2 = {e.friction_viscous * k:.3g} {tq}·s/rad, with stick-slip",
                   f"{src} [experiment]"),
        Assumption("g3 of the gauge-feedback claim", f"{cfg.g3:g}",
                   "slewopt.paper.compute.PaperConfig.g3"),
        Assumption("settling band", "2 % of the slew", "slewopt.loop.metrics.slew_metrics"),
    )


def build_claims(problem: Problem, surf: compute.SurfaceStudy, ex: compute.Experiments,
                 cfg: PaperConfig) -> tuple[Claim, ...]:
    """The claims table from the computed numbers (see :mod:`slewopt.paper.claims`)."""
    m = problem.maneuver
    deg = math.degrees
    tq = figures.pretty(problem.units.torque)
    k = to_display(1.0, problem.units.torque)
    rows: list[Claim] = []
    ii = problem.design_inertia
    for a, key in ((0.0, "eq16_tf_bang_bang"), (m.alpha, "eq16_tf"), (0.25, "eq16_tf_fig4")):
        rows.append(Claim(
            key, f"Eqs 15-16: the torque-shaped maneuver time (alpha = {a:g})", "Eqs 15-16",
            f"t_f at which Eq 12 with Eq 13's f, integrated twice by quadrature, reaches "
            f"{deg(abs(m.angle)):.4g} deg (u_max {m.torque_limit * k:.4g} {tq}, design "
            "inertia)", "s", maneuver_time(m.angle, m.torque_limit, ii, a),
            f"{maneuver_time(m.angle, m.torque_limit, ii, a):.11g} s (Eq 16)",
            compute.eq16_by_quadrature(m.angle, m.torque_limit, ii, a), "rel", 1e-9))
    s = problem.structure
    if isinstance(s, HubBeamStructure):
        app = s.appendage_inertia
        rows.append(Claim(
            "table1_inertia", "Table 1: total undeformed system inertia 2128 oz-s²-in",
            "Table 1", "4 [rho (l³ - lo³)/3 + m l²] of the printed beams and tip masses alone "
            "(no hub)", figures.pretty(problem.units.inertia), 2128.0, "2128",
            to_display(app, problem.units.inertia), "at_most", 0.0,
            note="the appendages alone exceed the printed total: it cannot be the plant's "
                 "inertia"))
    ratio_med = float(np.median(surf.ratio_along_umax))
    rows += [
        Claim("fig6_ratio_at_umax", "Fig 6: alpha = 0.1 cuts the residual energy at t_f by 3 "
              "orders against alpha = 0", "Fig 6", f"E(alpha 0) / E(alpha 0.1) at u_max = "
              f"{m.torque_limit * k:.4g} {tq}, rigid + {cfg.surface_modes} modes", "", 1e3,
              "3 orders of magnitude", surf.ratio_at_limit, "log10", 0.5,
              assumed="hub inertia; Figs 5-7 model",
              note="at this u_max bang-bang happens to leave the first mode nearly at rest "
                   "(the lobes of Fig 6)"),
        Claim("fig6_ratio_median", "Fig 6: the same reduction, along the u_max axis", "Fig 6",
              f"median over the {cfg.grid} u_max of the grid of E(alpha 0) / E(alpha 0.1)", "",
              1e3, "3 orders of magnitude", ratio_med, "log10", 0.5,
              assumed="hub inertia; Figs 5-7 model"),
        Claim("fig7_falls_with_alpha", "Fig 7: small alpha (near-bang) references are tracked "
              "less precisely", "Fig 7 and text", "fraction of the u_max of the grid where "
              "max mu at the largest alpha is below max mu at alpha = 0", "", 1.0,
              "all (trend)", surf.mu_falls_with_alpha, "at_least", 0.05,
              assumed="Fig 7 gains"),
        Claim("fig7_follows_fig6", "Fig 7: the tracking bound behaves roughly as the residual "
              "energy of Fig 6", "Fig 7 text", "Spearman rank correlation of log max mu and "
              "log E(t_f) over the grid", "", 0.5, "'roughly analogous' (slewopt asks >= 0.5)",
              surf.rank_correlation, "at_least", 0.1, assumed="Fig 7 gains"),
    ]
    l1, l2 = ex.law1.metrics.member(0), ex.law2.metrics.member(0)
    g3m = ex.law2_g3.metrics.member(0)
    rows += [
        Claim("law1_overshoot", "Fig 9 (law I, 600/800/0): large overshoot ~10 deg", "Fig 9",
              f"overshoot, realistic loop, {cfg.duration:g} s", "deg", 10.0, "~10 deg",
              deg(l1["overshoot"]), "rel", ABOUT, assumed="hub inertia; damping; sensors"),
        Claim("law1_settling", "Fig 9: settled around 12 s", "Fig 9", "settling time (2 % "
              "band)", "s", 12.0, "~12 s", l1["settling_time"], "rel", ABOUT,
              assumed="hub inertia; damping; friction; settling band"),
        Claim("law1_residual", "Fig 9: residual angle typically ~0.25 deg (bearing stiction)",
              "Fig 9 text", "|hub angle - target| at the end of the run", "deg", 0.25,
              "~0.25 deg", abs(deg(l1["residual_angle"])), "rel", ABOUT,
              assumed="friction (Eq 23's '~')",
              note="where the hub sticks depends on the friction level and the last "
                   "oscillation, which Eq 23's '~' values do not pin down"),
        Claim("law2_overshoot", "Fig 10 (law II, 3000/800/0, alpha 0.2): overshoot ≈1.5 deg",
              "Fig 10", "overshoot, realistic loop", "deg", 1.5, "≈1.5 deg",
              deg(l2["overshoot"]), "rel", ABOUT, assumed="hub inertia; damping; sensors",
              note="slewopt tracks the reference more closely than the hardware did"),
        Claim("law2_settling", "Fig 10: maneuver done in 6 s", "Fig 10 text",
              "settling time (2 % band)", "s", 6.0, "6 s", l2["settling_time"], "rel", ABOUT,
              assumed="hub inertia; damping; settling band"),
        Claim("law2_vs_law1_time", "law II: shorter maneuver time, 6 s vs 12 s", "text, Figs "
              "9-10", "settling time law I / law II", "", 2.0, "12 s / 6 s = 2",
              l1["settling_time"] / l2["settling_time"], "rel", ABOUT),
        Claim("law2_vs_law1_vibration", "law II greatly reduced the severity of peak "
              "vibration", "text, Figs 9-10", "peak tip deflection law I / law II", "", 2.0,
              "'greatly' (slewopt asks >= 2)",
              l1["peak_tip_deflection"] / l2["peak_tip_deflection"], "at_least", 0.5,
              note="on the light hub both laws start with the full torque, which sets the "
                   "peak"),
        Claim("g3_marginal", "gauge feedback (g3 != 0) only marginally improved law II",
              "text", f"|relative change of law II's settling time| with g3 = {cfg.g3:g} "
              "(noisy gauges)", "", 0.1, "'marginally' (slewopt asks <= 10 %)",
              abs(g3m["settling_time"] / l2["settling_time"] - 1), "at_most", 0.05,
              assumed="g3 of the gauge-feedback claim; sensors"),
    ]
    st = np.where(np.isfinite(ex.saturation_settling), ex.saturation_settling, np.inf)
    best = float(np.min(st))
    rows.append(Claim(
        "law1_no_saturation", "law I: less than 10 % reduction of the 12 s settling time "
        "without initially saturating the actuator", "text (Fig 9)", f"1 - best settling time "
        f"over {st.size} law I gain sets with g1 |theta_f - theta_o| <= u_max / settling time "
        "of the paper's gains", "", 0.1, "< 10 %",
        1 - best / l1["settling_time"] if math.isfinite(best) else -math.inf, "at_most", 0.02,
        assumed="hub inertia; damping; friction",
        note="on this plant a softer law I (smaller g1, more g2) settles sooner without "
             "saturating: the hub comes to rest inside the band (see slewopt tune --law I)"))
    closed = ex.closed_loop.history
    opened = ex.open_loop.history
    err_c = np.max(np.abs(closed.theta[0] - ex.closed_loop.reference.at(closed.t)[1]))
    err_o = np.max(np.abs(opened.theta[0] - ex.open_loop.reference.at(opened.t)[1]))
    rows.append(Claim(
        "fig8_tracking", "Fig 8: under the disturbances the closed loop follows the rigid "
        "reference closely, the open loop does not", "Fig 8", "max |theta - theta_ref| open "
        "loop / closed loop", "", 3.0, "'closely' (slewopt asks >= 3)", err_o / err_c,
        "at_least", 1.0, assumed="Fig 8 impulses; damping"))
    return tuple(rows)


def reproduce(problem: Problem, out: str | Path, cfg: PaperConfig | None = None, *,
              progress: bool = True) -> PaperResult:
    """Compute every figure and claim, write them into ``out``, return what was written.

    Parameters
    ----------
    problem : Problem
        A hub-beams problem (the paper's structure; ``problems/tamu1991.toml``).
    out : path
        Output directory (created).
    cfg : PaperConfig, optional
        Resolution and the paper's missing values (default: the full run).
    progress : bool
        Progress on stderr: a bar over the figures (with rate and ETA) where stderr is a
        terminal or ``SLEWOPT_PROGRESS=bars`` asks for it, else one line per figure.
    """
    import time

    if not isinstance(problem.structure, HubBeamStructure):
        raise ValueError(f"problem {problem.name!r}: the paper's figures need a hub-beams "
                         "problem (root moment, tip deflection, the Table 1 structure)")
    cfg = cfg or PaperConfig()
    out = Path(out)
    u = problem.units
    t_start = time.perf_counter()
    files: list[Path] = []
    steps = ["Fig 4", "Figs 5-7", "Figs 8-10", *(["beyond the paper"] if cfg.beyond else []),
             "claims"]
    report = Reporter("paper", bars=bars_wanted() if progress else False)
    bar = report.bar(len(steps), "figures", unit="step")

    def step(name: str) -> None:
        if report.bars:
            bar.set_postfix_str(name)
        elif progress:
            report(f"{name} ({steps.index(name) + 1}/{len(steps)})")

    step(steps[0])
    f4 = compute.fig4(problem)
    files += figures.save(figures.fig4_figure(f4, u), out / "fig4", cfg.formats)
    bar.update()
    step(steps[1])
    surf = compute.surface_study(problem, cfg)
    design = (problem.maneuver.alpha, problem.maneuver.torque_limit)
    files += figures.save(figures.fig5_7_figure(surf, u, design), out / "fig5_7", cfg.formats)
    if cfg.three_d:
        files += figures.save(figures.fig5_7_3d_figure(surf, u), out / "fig5_7_3d",
                              cfg.formats)
    bar.update()
    step(steps[2])
    ex = compute.experiments(problem, cfg)
    files += figures.save(figures.fig8_figure(ex, u), out / "fig8", cfg.formats)
    g = PAPER_GAINS
    files += figures.save(figures.experiment_figure(
        ex.law1, u, title=f"Fig 9: 40 deg maneuver, law I, g = {g['I'][0]:g}, {g['I'][1]:g}, 0",
        marks={"overshoot_deg": 10.0, "settling_s": 12.0, "residual_deg": 0.25}),
        out / "fig9", cfg.formats)
    files += figures.save(figures.experiment_figure(
        ex.law2, u, title=f"Fig 10: 40 deg maneuver, law II, g = {g['II'][0]:g}, "
        f"{g['II'][1]:g}, 0, alpha = {problem.maneuver.alpha:g}",
        marks={"overshoot_deg": 1.5, "settling_s": 6.0}), out / "fig10", cfg.formats)
    bar.update()
    extra = None
    if cfg.beyond:
        step("beyond the paper")
        extra = compute.beyond(problem, cfg)
        from slewopt.design.plots import plot_closed_loop_comparison

        for fmt in cfg.formats:
            path = out / f"beyond.{fmt}"
            plot_closed_loop_comparison(extra.data, extra.arrays, path)
            files.append(path)
        atomic_write(out / "beyond.json", lambda tmp: tmp.write_text(json.dumps(
            finite_or_none(extra.data), indent=2, allow_nan=False)))
        files.append(out / "beyond.json")
        bar.update()
    step("claims")
    claims = build_claims(problem, surf, ex, cfg)
    assumed = assumptions(problem, cfg)
    mode = "quick" if cfg.quick else "full"
    pre = (f"`slewopt paper` ({mode} run) on `{problem.source or problem.name}`: Junkins, "
           "Rahman & Bang (1991) against slewopt. Realistic runs: the problem's 75 Hz loop, "
           f"sensors, friction and disturbances over {cfg.duration:g} s, rigid + "
           f"{cfg.loop_modes} modes; surfaces on a {cfg.grid} x {cfg.grid} grid.")
    md = claims_markdown(claims, assumed, title="The paper's claims, reproduced", preamble=pre)
    if extra is not None:
        md = md.rstrip("\n") + "\n\n" + beyond_markdown(extra.data) + "\n"
    atomic_write(out / "claims.md", lambda tmp: tmp.write_text(md))
    data = claims_json(claims, assumed)
    data.update(problem=problem.name, mode=mode)
    atomic_write(out / "claims.json", lambda tmp: tmp.write_text(json.dumps(
        finite_or_none(data), indent=2, allow_nan=False)))
    files += [out / "claims.md", out / "claims.json"]
    bar.update()
    bar.close()
    return PaperResult(problem, cfg, claims, assumed, tuple(files),
                       time.perf_counter() - t_start)


def beyond_markdown(d: dict) -> str:
    """The "beyond the paper" section of ``claims.md``: every reference in the realistic loop
    at the paper's gains and with its own fleet-tuned gains (p95 with 95 % intervals)."""
    u = d["units"]

    def num(x, fmt):
        return "inf" if x is None else format(x, fmt)

    def ci(e, fmt):
        return f"{num(e['value'], fmt)} [{num(e['low'], fmt)}, {num(e['high'], fmt)}]"

    def table(rows, tuned):
        head = ["reference", *(["gains"] if tuned else []), "t_ref [s]", "settling [s]",
                "p95 settling [s]", f"overshoot [{u['overshoot']}]",
                f"p95 overshoot [{u['overshoot']}]", f"p95 peak root moment "
                f"[{u['peak_root_moment']}]", f"max mu [{u['mu_max']}]", "constraints met"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in rows:
            p = r["p95"]
            g = ", ".join(f"{v:.0f}" for v in r["gains"][:2])
            cells = [r["name"], *([g] if tuned else []), f"{r['tf']:.3f}",
                     num(r["nominal"]["settling_time_s"], ".2f"),
                     ci(p["settling_time_s"], ".2f"), num(r["nominal"]["overshoot"], ".2f"),
                     ci(p["overshoot"], ".2f"), num(p["peak_root_moment"]["value"], ".0f"),
                     num(r["mu_max"], ".2f"), "yes" if r["constraints_met"] else "no"]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    g = d["gains"]
    c = ", ".join(f"{k} <= {v:g}" for k, v in d["constraints"].items()) or "none"
    out = ["## Beyond the paper: every reference in the closed loop", "",
           f"The paper flies one reference. Here every reference of `slewopt compare "
           f"--closed-loop` is flown by law II in the realistic loop (rigid + "
           f"{d['n_flexible']} modes), on the nominal plant and on the same {d['draws']} "
           f"fresh plant draws of [uncertainty] (seed {d['seed']}; p95 with its 95 % "
           f"order-statistic interval); constraints {c}, met when each holds in >= 95 % of "
           f"the draws. Reproduce with `slewopt compare {d['problem']} --closed-loop --tuned "
           f"--draws {d['draws']} --fleet {d['fleet']}`.", "",
           f"At the paper's gains {g[0]:g}, {g[1]:g}, {g[2]:g} ({u['gains']}):", "",
           table(d["rows"], False), "", d["winner"]["sentence"] + ".", "",
           f"Each with its own gains (fleet search on {d['fleet']} draws, the same for all):",
           "", table(d["tuned_rows"], True), "", d["tuned_winner"]["sentence"] + "."]
    out += [f"Note: {n}" for n in d.get("notes", [])]
    return "\n".join(out)
