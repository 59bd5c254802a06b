"""The bounded collocation fallback and the adaptive continuation (issue 25).

The budget is made to bite on the two-mass benchmark (one mode, a second of work) with a budget
far below what IPOPT needs; the continuation's answer is made uncertified by a certificate that
demands an exact terminal state. Independent answer for the adaptive continuation: the
one-mode-at-a-time continuation (same extremal, so the same tf and switches).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import slewopt.ocp.solve as solve_mod
from slewopt.model import build_model, truncate
from slewopt.ocp import solve_min_time
from slewopt.ocp.certificate import certify
from slewopt.ocp.problem import OCPSolveError
from slewopt.ocp.solve import modal_continuation
from slewopt.problem import load_problem


@pytest.fixture(scope="module")
def two_mass():
    p = load_problem("problems/two_mass.toml")
    return p, truncate(build_model(p), 1)


def test_collocation_stops_at_its_budget_and_says_so(two_mass):
    p, modal = two_mass
    m = p.maneuver
    lines: list[str] = []
    with pytest.raises(OCPSolveError, match=r"stopped at its time budget of 0 s after \d+ "
                                            r"IPOPT iterations") as err:
        solve_min_time(modal, m.start, m.angle, m.torque_limit, method="collocation",
                       time_budget=1e-6, progress=lines.append)
    assert err.value.status == "Time_Budget_Exceeded"
    assert any("IPOPT budget 0 s" in s for s in lines)
    assert any("NLP of" in s and "IPOPT running" in s for s in lines)


def test_auto_keeps_the_continuation_answer_when_the_fallback_runs_out(two_mass, monkeypatch):
    p, modal = two_mass
    m = p.maneuver
    strict = lambda *a, **k: certify(*a, **{**k, "terminal_tol": 0.0})  # noqa: E731
    monkeypatch.setattr(solve_mod, "certify", strict)
    lines: list[str] = []
    res = solve_min_time(modal, m.start, m.angle, m.torque_limit, time_budget=1e-6,
                         progress=lines.append)
    assert not res.certified
    assert res.seed == "costate continuation"
    assert any("target is missed" in r for r in res.reasons)
    assert any("stopped at its time budget" in t for t in res.tried)
    assert any(s.startswith("falling back to collocation (budget 0 s)") for s in lines)
    # the kept answer is still the extremal: tf of the certified two-mass optimum
    monkeypatch.undo()
    ok = solve_min_time(modal, m.start, m.angle, m.torque_limit)
    assert ok.certified and res.tf == pytest.approx(ok.tf, rel=1e-14)


def test_time_budget_must_be_positive(two_mass):
    p, modal = two_mass
    m = p.maneuver
    with pytest.raises(ValueError, match="time_budget = 0"):
        solve_min_time(modal, m.start, m.angle, m.torque_limit, time_budget=0)


def test_adaptive_continuation_finds_the_same_extremal():
    p = load_problem("problems/tamu1991.toml")
    m = p.maneuver
    modal = truncate(build_model(p, 8), 6)
    lines: list[str] = []
    one = modal_continuation(modal, m.start, m.angle, m.torque_limit)
    fast = modal_continuation(modal, m.start, m.angle, m.torque_limit, adaptive=True,
                              progress=lines.append)
    assert len(one) == 7 and len(fast) < len(one)
    a, b = one[-1][0], fast[-1][0]
    assert b.tf == pytest.approx(a.tf, rel=1e-13)
    assert b.n_switches == a.n_switches
    np.testing.assert_allclose(b.switch_times, a.switch_times, atol=1e-9)
    assert all(re.search(r"\(\d+ Newton steps, \d+\.\d\d s\)$", s) for s in lines
               if "flexible modes, tf" in s)


def test_collocation_says_how_far_it_got_while_it_runs(two_mass, monkeypatch):
    """The progress thread's lines (every HEARTBEAT_SECONDS; shortened here) name the phase."""
    import slewopt.ocp.nlp as nlp

    p, modal = two_mass
    m = p.maneuver
    monkeypatch.setattr(nlp, "HEARTBEAT_SECONDS", 0.002)
    lines: list[str] = []
    res = solve_min_time(modal, m.start, m.angle, m.torque_limit, method="collocation",
                         progress=lines.append)
    assert res.certified
    ticks = [s for s in lines if "IPOPT at iteration" in s or "building the NLP" in s]
    assert ticks and all(s.startswith("trapezoidal collocation: ") for s in ticks)
    n = len(lines)
    import time

    time.sleep(0.02)  # the thread ended with the solve
    assert len(lines) == n


def test_one_progress_thread_per_solve(two_mass, monkeypatch):
    """Its lines come at the heartbeat's pace, not twice as often (one thread, not two)."""
    import threading

    import slewopt.ocp.nlp as nlp

    p, modal = two_mass
    m = p.maneuver
    monkeypatch.setattr(nlp, "HEARTBEAT_SECONDS", 0.002)
    seen: list[int] = []

    def say(_msg: str) -> None:
        seen.append(sum(t.name == "ipopt-heartbeat" for t in threading.enumerate()))

    solve_min_time(modal, m.start, m.angle, m.torque_limit, method="collocation", progress=say)
    assert seen and max(seen) == 1
