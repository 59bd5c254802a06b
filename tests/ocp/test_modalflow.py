"""Closed-form modal flows (:mod:`slewopt.ocp.modalflow`) against the matrix exponential.

Independent answers: :func:`scipy.linalg.expm` of ``A tau`` and of the augmented matrix of each
arc (:func:`slewopt.ocp.bangbang.propagate`), on a rigid mode plus damped and undamped modes whose
frequencies span three decades, and the rejection of matrices that are not modal.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from slewopt.ocp.bangbang import BangBang, propagate
from slewopt.ocp.modalflow import ModalFlow, modal_structure


def _modal(omega, zeta, beta):
    k = len(omega)
    omega, zeta = np.asarray(omega, float), np.asarray(zeta, float)
    A = np.zeros((2 * k, 2 * k))
    A[:k, k:] = np.eye(k)
    A[k:, :k] = -np.diag(omega**2)
    A[k:, k:] = -np.diag(2 * zeta * omega)
    b = np.concatenate([np.zeros(k), beta])
    return A, b


@pytest.fixture(params=[0.0, 0.03], ids=["undamped", "damped"])
def plant(request):
    omega = [0.0, 3.1, 47.0, 2900.0]
    zeta = [0.0, request.param, request.param, request.param]
    return _modal(omega, zeta, [0.7, -1.3, 0.4, 2.2])


def test_impulse_step_and_free_response_match_expm(plant):
    A, b = plant
    flow = ModalFlow.of(A, b)
    assert flow is not None and flow.n_modes == 4
    taus = np.array([0.0, 1e-7, 0.013, 0.5, 3.7])
    x0 = np.array([0.3, -0.2, 1e-3, 2e-6, 0.1, 0.05, -0.02, 4e-3])
    n = A.shape[0]
    for tau, v, F in zip(taus, flow.impulse(taus), flow.step(taus), strict=True):
        E = scipy.linalg.expm(A * tau)
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n] = A * tau, b * tau
        Fx = scipy.linalg.expm(M)[:n, n]  # int_0^tau expm(A s) b ds
        scale = np.abs(E @ b) + np.abs(Fx) + 1e-300
        np.testing.assert_allclose(v, E @ b, rtol=1e-11, atol=1e-13 * np.max(np.abs(b)))
        np.testing.assert_allclose(F, Fx, rtol=1e-10, atol=1e-13 * np.max(scale))
        np.testing.assert_allclose(flow.free(x0, tau), E @ x0, rtol=1e-11, atol=1e-14)


def test_bang_bang_terminal_state_matches_arc_exponentials(plant):
    A, b = plant
    flow = ModalFlow.of(A, b)
    bang = BangBang(2.0, -1, (0.11, 0.1100004, 0.9, 1.7), 2.3)
    x0 = np.array([0.3, -0.2, 1e-3, 2e-6, 0.1, 0.05, -0.02, 4e-3])
    x_tf, free, v0, V = flow.bang_bang(x0, bang)
    ref = propagate(A, b, x0, bang)
    np.testing.assert_allclose(x_tf, ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref)))
    # expm's own round-off grows like eps |A| tf (2900 rad/s over 2.3 s: about 1e-11 relative,
    # where the closed form is within 3e-13 of a 40-digit cos)
    np.testing.assert_allclose(free, scipy.linalg.expm(A * bang.tf) @ x0, rtol=1e-10,
                               atol=1e-13)
    np.testing.assert_allclose(v0, scipy.linalg.expm(A * bang.tf) @ b, rtol=1e-10, atol=1e-13)
    for t_i, row in zip(bang.switch_times, V, strict=True):
        np.testing.assert_allclose(row, scipy.linalg.expm(A * (bang.tf - t_i)) @ b, rtol=1e-10,
                                   atol=1e-13)


def test_non_modal_systems_are_refused():
    A, b = _modal([0.0, 5.0], [0.0, 0.1], [1.0, 1.0])
    coupled = A.copy()
    coupled[2, 1] = 0.5  # stiffness coupling between the modes
    assert modal_structure(coupled) is None and ModalFlow.of(coupled, b) is None
    on_position = b.copy()
    on_position[0] = 1.0  # input on a position row
    assert ModalFlow.of(A, on_position) is None
    over = _modal([5.0], [1.2], [1.0])[0]  # overdamped: no oscillatory closed form
    assert modal_structure(over) is None
    assert ModalFlow.of(np.zeros((3, 3)), np.ones(3)) is None
