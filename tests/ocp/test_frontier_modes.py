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
