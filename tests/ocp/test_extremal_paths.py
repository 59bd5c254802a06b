"""The costate search's two evaluation paths agree, and its evaluation budget is enforced.

A modal plant is evaluated in closed form (:class:`slewopt.ocp.modalflow.ModalFlow`); the same
plant with its states permuted is not modal in form, so it goes through the matrix exponentials
of each arc and the Taylor-series polish of the zeros. The minimum time and the switch times do
not depend on how the states are ordered: both paths must give the same answer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slewopt.model import modal_model
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.extremal import (
    CostateShootingError,
    costate_from_switches,
    extremal_min_time,
)
from slewopt.ocp.modalflow import ModalFlow
from slewopt.problem import load_problem

TAMU = Path(__file__).resolve().parents[2] / "problems" / "tamu1991.toml"


@pytest.fixture(scope="module")
def one_mode():
    """Rigid + 1 mode of the default problem and the rigid body's costate padded with zeros."""
    p = load_problem(TAMU)
    m = p.maneuver
    modal = modal_model(p, 1, "fe")
    A, b = np.asarray(modal.A), np.asarray(modal.B[:, 0])
    x0, xf = modal.rest_state(m.start), modal.rest_state(m.start + m.angle)
    J = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    tf = 2.0 * np.sqrt(J * abs(m.angle) / m.torque_limit)
    idx = [0, 2]
    rigid = BangBang(m.torque_limit, 1, (tf / 2,), tf)
    lam_r, _, _ = costate_from_switches(A[np.ix_(idx, idx)], b[idx], xf[idx], rigid)
    guess = np.array([lam_r[0], 0.0, lam_r[1], 0.0])
    return A, b, x0, xf, m.torque_limit, guess, tf


def test_closed_form_and_matrix_exponential_paths_agree(one_mode):
    A, b, x0, xf, u_max, guess, tf0 = one_mode
    assert ModalFlow.of(A, b) is not None
    bang, _, info = extremal_min_time(A, b, x0, xf, u_max, guess, tf0)
    P = np.eye(4)[[2, 0, 3, 1]]  # (p_r, q_r, p_1, q_1): no longer (positions, velocities)
    Ap, bp = P @ A @ P.T, P @ b
    assert ModalFlow.of(Ap, bp) is None
    bang_p, _, info_p = extremal_min_time(Ap, bp, P @ x0, P @ xf, u_max, P @ guess, tf0)
    assert info.converged and info_p.converged
    assert bang_p.tf == pytest.approx(bang.tf, rel=1e-13)
    assert bang_p.n_switches == bang.n_switches == 3
    np.testing.assert_allclose(bang_p.switch_times, bang.switch_times, rtol=0, atol=1e-11)
    assert 0 < info.evaluations < 200


def test_evaluation_budget_is_enforced_and_named(one_mode):
    A, b, x0, xf, u_max, guess, tf0 = one_mode
    with pytest.raises(CostateShootingError, match=r"and 4 evaluations \(the limit\)"):
        extremal_min_time(A, b, x0, xf, u_max, guess, tf0, max_evaluations=4)
