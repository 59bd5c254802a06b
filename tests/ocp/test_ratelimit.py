"""Rate-limited minimum time: closed forms, limits, an independent grid LP, monotonicity."""

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from slewopt.cli.main import main
from slewopt.model import build_model, truncate
from slewopt.ocp.frontier import shaped_family
from slewopt.ocp.ratelimit import rigid_rate_limited_time, solve_rate_limited
from slewopt.problem import load_problem
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.references.versine import VersineProfile

TWO_MASS = Path("problems/two_mass.toml")


def two_mass(tmp_path, k=1.0, extra="", **maneuver):
    """The two-mass problem with stiffness k and maneuver fields replaced."""
    text = TWO_MASS.read_text().replace(
        "stiffness = [[1.0, -1.0], [-1.0, 1.0]]", f"stiffness = [[{k}, -{k}], [-{k}, {k}]]")
    for key, val in maneuver.items():
        lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} =")]
        text = "\n".join(lines) + "\n"
        text = text.replace("[maneuver]\n", f"[maneuver]\n{key} = \"{val}\"\n")
    text += extra
    path = tmp_path / f"two_mass_{k:g}.toml"
    path.write_text(text)
    return path


def modal_of(path, n=1):
    p = load_problem(path)
    return p, truncate(build_model(p, 20), n)


def grid_lp_bisection(modal, angle, u_max, rate, n, lo, hi, iters=22):
    """Independent upper bound: torque piecewise linear on n equal steps (first-order hold,
    exact discretization), |u_k| <= u_max, |u_k+1 - u_k| <= rate h, u_0 = u_n = 0; bisection on
    feasibility of the LP."""
    A, b = modal.A, modal.B[:, 0]
    ns = A.shape[0]
    x0, xf = modal.rest_state(0.0), modal.rest_state(angle)

    def feasible(T):
        h = T / n
        M = np.zeros((ns + 2, ns + 2))
        M[:ns, :ns] = A * h
        M[:ns, ns] = b * h  # in step time s in [0, 1]: u = u_k + (u_k+1 - u_k) s
        M[ns, ns + 1] = 1.0
        E = scipy.linalg.expm(M)
        Phi, G0, G1 = E[:ns, :ns], E[:ns, ns], E[:ns, ns + 1]
        # x_n = Phi^n x0 + sum_k Phi^(n-1-k) (G0 u_k + G1 (u_k+1 - u_k))
        cols = np.zeros((ns, n + 1))
        P = np.eye(ns)
        for k in range(n - 1, -1, -1):
            cols[:, k] += P @ (G0 - G1)
            cols[:, k + 1] += P @ G1
            P = P @ Phi
        Aeq = np.vstack([cols, np.eye(n + 1)[[0, n]]])
        beq = np.concatenate([xf - P @ x0, [0.0, 0.0]])
        D = np.diff(np.eye(n + 1), axis=0)
        Aub = np.vstack([D, -D])
        bub = np.full(2 * n, rate * h)
        res = scipy.optimize.linprog(np.zeros(n + 1), A_ub=Aub, b_ub=bub, A_eq=Aeq, b_eq=beq,
                                     bounds=[(-u_max, u_max)] * (n + 1), method="highs")
        return res.status == 0

    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def test_rigid_closed_form_both_regimes():
    # triangle regime: |angle| = r T^3 / (32 I); trapezoid: tf = tau + sqrt(tau^2 + 4 th I / u)
    assert rigid_rate_limited_time(1.0, 10.0, 1.0, 2.0) == pytest.approx(4.0, rel=1e-14)
    tau = 0.2
    assert rigid_rate_limited_time(-1.0, 1.0, 5.0, 2.0) == pytest.approx(
        tau + math.sqrt(tau**2 + 8.0), rel=1e-14)
    # the two pieces meet at tf = 4 tau (peak torque exactly u_max)
    r = 1.0
    assert rigid_rate_limited_time(1.0, 1.0, r * (1 + 1e-9), 2.0) == pytest.approx(
        rigid_rate_limited_time(1.0, 1.0, r * (1 - 1e-9), 2.0), rel=1e-8)


@pytest.mark.parametrize("rate", [0.5, 5.0])
def test_rigid_model_solves_to_the_closed_form(rate):
    p, modal = modal_of(TWO_MASS, 0)
    res = solve_rate_limited(modal, 0.0, p.maneuver.angle, p.maneuver.torque_limit, rate)
    assert res.certified
    assert res.tf == pytest.approx(rigid_rate_limited_time(1.0, 1.0, rate, 2.0), rel=1e-11)
    assert res.n_holds == (2 if rate == 5.0 else 0)


def test_rigid_limit_k_to_infinity(tmp_path):
    excess = []
    for k in (100.0, 1e4):
        _p, modal = modal_of(two_mass(tmp_path, k))
        res = solve_rate_limited(modal, 0.0, 1.0, 1.0, 5.0)
        assert res.certified, res.reasons
        excess.append(res.tf / rigid_rate_limited_time(1.0, 1.0, 5.0, 2.0) - 1)
    assert 0 < excess[1] < 0.1 * excess[0]
    assert excess[1] < 1e-4


def test_mode_left_at_rest_by_the_rigid_profile_gives_the_rigid_time(tmp_path):
    # triangle torque u' = r, -r, r on quarters of T: its spectrum vanishes where omega T / 4 = pi;
    # omega = sqrt(2) on the two-mass, so T = 4 pi / sqrt(2) and |angle| = r T^3 / (32 I)
    T = 4 * math.pi / math.sqrt(2)
    angle = T**3 / 64.0
    path = two_mass(tmp_path, displacement=f"{angle!r} m", force_limit="5 N")
    p, modal = modal_of(path)
    res = solve_rate_limited(modal, 0.0, p.maneuver.angle, 5.0, 1.0)
    assert res.certified and res.method == "rigid-body bound"
    assert res.tf == pytest.approx(T, rel=1e-10)


@pytest.mark.parametrize(("rate", "holds"), [(0.5, False), (5.0, True)])
def test_agrees_with_an_independent_grid_lp(rate, holds):
    _p, modal = modal_of(TWO_MASS)
    res = solve_rate_limited(modal, 0.0, 1.0, 1.0, rate)
    assert res.certified, res.reasons
    assert (res.n_holds > 0) == holds
    assert res.method == ("convex duality" if holds else "Pontryagin")
    assert res.relative_gap < 1e-9
    up = grid_lp_bisection(modal, 1.0, 1.0, rate, 300, res.tf_rigid, 1.5 * res.tf)
    assert up >= res.tf * (1 - 1e-9)  # a grid control is admissible: never below the optimum
    assert up == pytest.approx(res.tf, rel=3e-3)


def test_monotone_in_rate_and_above_the_rigid_bound():
    _p, modal = modal_of(TWO_MASS)
    rates = [0.3, 1.0, 3.0, 20.0]
    tfs = []
    for r in rates:
        res = solve_rate_limited(modal, 0.0, 1.0, 1.0, r)
        assert res.certified, res.reasons
        assert res.tf > rigid_rate_limited_time(1.0, 1.0, r, 2.0)
        assert res.max_torque <= 1.0 * (1 + 1e-9)
        tfs.append(res.tf)
    assert all(a > b for a, b in itertools.pairwise(tfs))
    # large rate: just above the certified unlimited two-mass minimum time (3 switches)
    assert 0 < tfs[-1] - 4.217866510451 < 0.25


def test_shaped_max_rates_match_the_profiles():
    fam = shaped_family(0.7, 2.0, 3.0, [0.1, 0.2])
    for pt in fam:
        cls = TorqueShapedProfile if pt.name == "torque-shaped" else VersineProfile
        prof = cls(0.7, 2.0, 3.0, pt.alpha)
        t = np.linspace(0, prof.tf, 400001)
        du = np.max(np.abs(np.diff(prof.torque(t)) / np.diff(t)))
        assert prof.tf == pytest.approx(pt.tf, rel=1e-12)
        assert du == pytest.approx(pt.max_rate, rel=1e-6)


def test_mintime_honours_the_files_rate_limit(tmp_path, capsys):
    path = two_mass(tmp_path, extra="")
    text = path.read_text().replace("[maneuver]\n", "[maneuver]\nforce_rate_limit = \"5 N/s\"\n")
    path.write_text(text)
    assert main(["mintime", str(path), "--modes", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] and out["n_holds"] == 4
    assert out["tf"] == pytest.approx(4.431065030743, rel=1e-9)
    for key in ("tf", "tf_rigid", "switch_times", "terminal_error", "certified",
                "solve_seconds", "model", "n_switches"):
        assert key in out


def test_frontier_command_json(capsys):
    assert main(["frontier", str(TWO_MASS), "--modes", "1", "--rates", "0.5,5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [p["rate"] for p in out["points"]] == [0.5, 5.0]
    assert all(p["certified"] for p in out["points"])
    assert out["points"][0]["tf"] > out["points"][1]["tf"]
    names = {p["name"] for p in out["profiles"]}
    assert names == {"torque-shaped", "versine"}
    assert all({"name", "tf", "max_rate"} <= set(p) for p in out["profiles"])


def test_frontier_rejects_bad_rates_and_plot_names(capsys):
    assert main(["frontier", str(TWO_MASS), "--modes", "1", "--rates", "1,-2"]) == 2
    assert "--rates" in capsys.readouterr().err
    assert main(["frontier", str(TWO_MASS), "--plot", "out"]) == 2
    assert "--plot" in capsys.readouterr().err
