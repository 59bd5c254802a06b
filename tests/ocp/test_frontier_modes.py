"""The rate-limited frontier beyond three modes on the default problem (issue 10).

Independent answers: the certified unlimited minimum time of the same truncation (the torque-rate
limit only removes controls, so it bounds every rate-limited time from below), the rigid body's
rate-limited time in closed form (another lower bound), and the smaller truncation (its modes are
a subset, so its rate-limited time cannot be longer).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from slewopt.model import modal_model
from slewopt.ocp import solve_min_time
from slewopt.ocp.ratelimit import rigid_rate_limited_time, solve_rate_limited
from slewopt.problem import load_problem
from slewopt.problem.units import to_display

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"
RATES = (604.711, 2925.36)  # ozf*in/s: the alpha = 0.2 and 0.05 torque-shaped profiles' rates


@pytest.fixture(scope="module")
def tamu():
    return load_problem(TAMU)


def test_four_modes_certified_monotone_and_bounded(tamu):
    """At 2925 ozf*in/s the optimizer's KKT multipliers left a duality gap of 2e-9; the switch
    and junction conditions' costate proves the bound (the better of the two is taken)."""
    m = tamu.maneuver
    per = to_display(1.0, tamu.units.torque)
    four, two = modal_model(tamu, 4, "fe"), modal_model(tamu, 2, "fe")
    unlimited = solve_min_time(four, m.start, m.angle, m.torque_limit)
    assert unlimited.certified
    inertia = 1.0 / float(four.Phi[:, 0] @ four.model.slewed) ** 2
    tfs = []
    for rate in RATES:
        res = solve_rate_limited(four, m.start, m.angle, m.torque_limit, rate / per)
        assert res.certified, res.reasons
        assert res.relative_gap <= 1e-9
        assert res.max_torque <= m.torque_limit * (1 + 1e-9)
        assert res.tf > unlimited.tf
        assert res.tf >= rigid_rate_limited_time(m.angle, m.torque_limit, rate / per, inertia)
        fewer = solve_rate_limited(two, m.start, m.angle, m.torque_limit, rate / per)
        assert fewer.certified
        assert res.tf >= fewer.tf * (1 - 1e-12)
        tfs.append(res.tf)
    assert tfs[0] > tfs[1]  # a lower rate limit costs time


def test_a_rate_without_candidate_is_reported_not_fatal(monkeypatch):
    """One rate whose solver finds no candidate: that point says why (tf nan, never a guessed
    time) and the other rates are solved as without it."""
    import slewopt.ocp.frontier as frontier

    lumped = load_problem(TAMU.parent / "two_mass.toml")
    modal = modal_model(lumped, 1)
    real = frontier.solve_rate_limited

    def flaky(modal, start, angle, u_max, rate, **kw):
        if rate == 1.0:
            raise RuntimeError("rate-limited minimum time: no candidate; test")
        return real(modal, start, angle, u_max, rate, **kw)

    monkeypatch.setattr(frontier, "solve_rate_limited", flaky)
    fr = frontier.solve_frontier(modal, 0.0, 1.0, 1.0, [1.0, 3.0])
    bad, good = fr.points
    assert bad.method == "failed" and not bad.certified and bad.tf != bad.tf  # nan
    assert "no candidate; test" in bad.reasons[0]
    assert bad.tf_rigid == pytest.approx(rigid_rate_limited_time(1.0, 1.0, 1.0, 2.0), rel=1e-12)
    alone = real(modal, 0.0, 1.0, 1.0, 3.0)
    assert good.certified and good.tf == pytest.approx(alone.tf, rel=1e-12)
    # the frontier job prints, tabulates and plots it (the JSON holds null for the time)
    from slewopt.jobs.frontier import frontier as frontier_job

    job = frontier_job(lumped, rates="1,3")
    text = job.summary()
    assert "rate 1: no solution: rate-limited minimum time: no candidate; test" in text
    assert job.table()["tf"][0] is None and job.table()["method"] == ["failed", good.method]
    job.figure()


def test_two_modes_at_a_high_rate_certified(tamu):
    """At 5000 ozf*in/s the duality certificate crashed: the batched and the scalar switching
    function disagreed in sign at round-off next to a zero (now a zero at the sample)."""
    m = tamu.maneuver
    per = to_display(1.0, tamu.units.torque)
    two = modal_model(tamu, 2, "fe")
    res = solve_rate_limited(two, m.start, m.angle, m.torque_limit, 5000 / per)
    assert res.certified and res.relative_gap <= 1e-9
    inertia = 1.0 / float(two.Phi[:, 0] @ two.model.slewed) ** 2
    rigid = rigid_rate_limited_time(m.angle, m.torque_limit, 5000 / per, inertia)
    assert rigid < res.tf < rigid * (1 + 1e-3)
