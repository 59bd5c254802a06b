#!/usr/bin/env python3
"""Minimum-time solves: slewopt's certified pipelines against two peers a user would pick.

Problems of the default structure, in the same process:

* the plain minimum-time slew with 1, 2, 3, 6 and 10 flexible modes (``solve_min_time``);
* the torque-rate-limited slew, rigid + 2 modes, at the torque-shaped profile's rate
  (``solve_rate_limited``);
* the robust slew (terminal state and its frequency derivatives zero), rigid + 1 and 2 modes
  (``solve_robust``).

Peers, each refined (mesh doubled from 50) until it has used ``BUDGET`` seconds on a problem:

* **Opti**: a trapezoidal transcription written directly with CasADi Opti and IPOPT;
* **rockit** (``rockit-meco``, the ``bench`` extra): multiple shooting (RK4, enough steps per
  interval for ``omega h <= 0.5`` on the fastest mode) on the same linear modal model, free
  final time.

Printed side by side: slewopt's time, tf and certificate; for each peer the finest mesh reached
within the budget, the relative error of its tf against slewopt's certified tf, and the time it
first reached 1e-6. Nothing is asserted.

Run: ``.venv/bin/python bench/bench_mintime.py [BUDGET_SECONDS]`` (default 20).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from slewopt.model import build_model, truncate
from slewopt.ocp import solve_min_time
from slewopt.ocp.frontier import shaped_family
from slewopt.ocp.ratelimit import solve_rate_limited
from slewopt.ocp.robust import robust_system, solve_robust
from slewopt.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-12, "max_iter": 3000}


def _guess(x0, xf, n, u_max, rate):
    tg = np.linspace(0, 1, n + 1)
    X = np.outer(x0, 1 - tg) + np.outer(xf, tg)
    U = u_max * np.where(tg < 0.5, 1.0, -1.0)
    if rate is not None:
        U = u_max * np.clip(np.minimum(tg, 1 - tg) * 8, 0, 1) * np.where(tg < 0.5, 1.0, -1.0)
    return X, U


def opti_trapezoidal(A, B, x0, xf, u_max, rate, n: int, tf_guess: float) -> float:
    """Plain Opti transcription: minimize tf, trapezoidal defects, |u| <= u_max (|u'| <= r)."""
    A, B = ca.DM(A), ca.DM(B.reshape(-1, 1))
    opti = ca.Opti()
    X = opti.variable(A.shape[0], n + 1)
    U = opti.variable(1, n + 1)
    T = opti.variable()
    h = T / n
    for k in range(n):
        f0 = A @ X[:, k] + B @ U[:, k]
        f1 = A @ X[:, k + 1] + B @ U[:, k + 1]
        opti.subject_to(X[:, k + 1] == X[:, k] + h / 2 * (f0 + f1))
    opti.subject_to(X[:, 0] == x0)
    opti.subject_to(X[:, n] == xf)
    opti.subject_to(opti.bounded(-u_max, U, u_max))
    if rate is not None:
        opti.subject_to(opti.bounded(-rate * h, U[:, 1:] - U[:, :-1], rate * h))
        opti.subject_to(U[:, 0] == 0)
        opti.subject_to(U[:, n] == 0)
    opti.subject_to(T >= 0.1 * tf_guess)
    opti.minimize(T)
    opti.set_initial(T, tf_guess)
    Xg, Ug = _guess(x0, xf, n, u_max, rate)
    opti.set_initial(X, Xg)
    opti.set_initial(U, Ug)
    opti.solver("ipopt", {"print_time": False}, IPOPT)
    return float(opti.solve().value(T))


def rockit_shooting(A, B, x0, xf, u_max, rate, n: int, tf_guess: float) -> float:
    """rockit: multiple shooting, free final time, the same linear model (torque as a state
    when rate-limited)."""
    from rockit import FreeTime, MultipleShooting, Ocp

    ocp = Ocp(T=FreeTime(tf_guess))
    x = ocp.state(A.shape[0])
    Bc = B.reshape(-1, 1)
    if rate is None:
        u = ocp.control()
        ocp.set_der(x, A @ x + Bc @ u)
        ocp.subject_to(-u_max <= (u <= u_max))
    else:
        u = ocp.state()
        v = ocp.control()
        ocp.set_der(x, A @ x + Bc @ u)
        ocp.set_der(u, v)
        ocp.subject_to(-rate <= (v <= rate))
        ocp.subject_to(-u_max <= (u <= u_max))
        ocp.subject_to(ocp.at_t0(u) == 0)
        ocp.subject_to(ocp.at_tf(u) == 0)
    ocp.subject_to(ocp.at_t0(x) == x0)
    ocp.subject_to(ocp.at_tf(x) == xf)
    ocp.subject_to(ocp.T >= 0.1 * tf_guess)
    ocp.add_objective(ocp.T)
    ocp.solver("ipopt", {"print_time": False, **{f"ipopt.{k}": v for k, v in IPOPT.items()}})
    # RK4 steps per interval so that the fastest mode gets omega h <= 0.5 (stable, accurate)
    omega = float(np.max(np.abs(np.linalg.eigvals(A))))
    steps = max(1, int(np.ceil(omega * tf_guess / (0.5 * n))))
    ocp.method(MultipleShooting(N=n, M=steps, intg="rk"))
    Xg, Ug = _guess(x0, xf, n, u_max, rate)
    ocp.set_initial(x, Xg)
    ocp.set_initial(u, Ug)
    return float(ocp.solve().value(ocp.T))


def refine_until(peer, budget, ref, *args):
    """Run ``peer`` on meshes 50, 100, 200, ... until ``budget`` seconds are used."""
    spent, n, best, first = 0.0, 50, None, None
    while spent < budget:
        t0 = time.perf_counter()
        try:
            tf = peer(*args, n, ref)
        except RuntimeError:
            tf = float("nan")
        spent += time.perf_counter() - t0
        err = abs(tf / ref - 1)
        best = (n, spent, err)
        if first is None and err < 1e-6:
            first = spent
        n *= 2
    return best, first


def main() -> None:
    budget = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    p = load_problem(ROOT / "problems" / "tamu1991.toml")
    m = p.maneuver
    model = build_model(p, 20)
    try:
        import rockit  # noqa: F401

        peers = [("Opti", opti_trapezoidal), ("rockit", rockit_shooting)]
    except ImportError:
        print("rockit not installed (pip install -e '.[bench]'): Opti only")
        peers = [("Opti", opti_trapezoidal)]
    head = f"{'problem':>22}  {'slewopt s':>9}  {'tf [s]':>15}  {'cert':>5}"
    for name, _ in peers:
        head += f"  {name + ': N, s, err':>22}  {'s to 1e-6':>9}"
    print(head)
    cases = []
    for n in (1, 2, 3, 6, 10):
        cases.append((f"plain, {n} modes", n, "plain"))
    cases.append(("rate-limited, 2 modes", 2, "rate"))
    cases += [("robust, 1 mode", 1, "robust"), ("robust, 2 modes", 2, "robust")]
    for label, n, kind in cases:
        modal = truncate(model, n)
        inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
        A, B = np.asarray(modal.A), np.asarray(modal.B[:, 0])
        x0, xf = modal.rest_state(0.0), modal.rest_state(m.angle)
        rate = None
        t0 = time.perf_counter()
        if kind == "plain":
            res = solve_min_time(modal, 0.0, m.angle, m.torque_limit)
        elif kind == "rate":
            rate = next(q.max_rate for q in shaped_family(m.angle, m.torque_limit, inertia,
                                                          [m.alpha]))
            res = solve_rate_limited(modal, 0.0, m.angle, m.torque_limit, rate)
        else:
            res = solve_robust(modal, 0.0, m.angle, m.torque_limit)
            rs = robust_system(modal, 0.0, m.angle)
            A, B, x0, xf = rs.A, rs.b, rs.x0, rs.xf
        t_new = time.perf_counter() - t0
        line = f"{label:>22}  {t_new:>9.2f}  {res.tf:>15.12f}  {res.certified!s:>5}"
        for _, peer in peers:
            best, first = refine_until(peer, budget, res.tf, A, B, x0, xf, m.torque_limit, rate)
            reach = f"{first:.1f}" if first is not None else f"> {best[1]:.0f}"
            line += f"  {f'{best[0]}, {best[1]:.1f}, {best[2]:.1e}':>22}  {reach:>9}"
        print(line, flush=True)
    print("err: |tf / slewopt's tf - 1| on the finest mesh the peer reached within the budget; "
          "slewopt's tf is certified where cert is True.")


if __name__ == "__main__":
    main()
