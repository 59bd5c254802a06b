"""Modal analysis, truncation (rigid mode + first n flexible modes) and state-space export.

Modes are mass-normalized, ``Phi^T M Phi = I``, ``Phi^T K Phi = diag(omega^2)``. The rigid mode is
the exact rigid-body motion of the model (not the numerically near-zero eigenvector), and each
mode's sign is fixed so that it moves the slewed coordinate positively (or, if it does not move it,
its largest component is positive), so results are reproducible.

The truncated modal model has state ``x = (eta, eta')``, with
``eta_k'' + 2 zeta omega_k eta_k' + omega_k^2 eta_k = phi_k^T b u``; outputs
``y = Cq q + Cv q' + Ca q''`` become ``y = C x + D u`` with ``q = Phi eta``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from slewopt.model.base import Model

__all__ = [
    "HubRows",
    "ModalBasis",
    "ModalModel",
    "eigh_low_modes",
    "hub_rows",
    "modal_analysis",
    "scale_frequencies",
    "truncate",
    "with_damping",
]


@dataclass(frozen=True)
class ModalBasis:
    """All modes of a model: ``omega`` (rad/s, ascending, ``omega[0] = 0``) and ``Phi``."""

    omega: np.ndarray
    Phi: np.ndarray


def modal_analysis(model: Model) -> ModalBasis:
    """Solve ``K phi = omega^2 M phi`` for every mode of ``model``.

    Parameters
    ----------
    model : Model
        A model with exactly one rigid mode.

    Returns
    -------
    ModalBasis
        Mass-normalized modes, the rigid mode first.

    Raises
    ------
    ValueError
        If the stiffness matrix does not have exactly one rigid mode.
    """
    M, K = model.M, model.K
    r = model.rigid / np.sqrt(model.rigid @ M @ model.rigid)
    residual = np.linalg.norm(K @ r) / max(np.linalg.norm(K) * np.linalg.norm(r), 1e-300)
    if residual > 1e-9:
        raise ValueError(f"the model's rigid motion is not a zero-stiffness mode (|K r| / |K||r| "
                         f"= {residual:.1e}); slewopt needs exactly one rigid mode")
    # Flexible modes on the M-orthogonal complement of the exact rigid mode: a positive definite
    # problem, free of the near-zero eigenvalue and accurate for any mesh size.
    hub = np.flatnonzero(model.rigid)
    if hub.size == 1 and not np.any(K[hub[0]]):
        # The rigid mode is one coordinate (the hub angle) that K does not touch: eliminate it
        # with the free hub equation, M_hh theta'' + M_hw w'' = 0 (a Schur complement).
        i = hub[0]
        w = np.delete(np.arange(model.n_dof), i)
        c = M[w, i]
        Ms = M[np.ix_(w, w)] - np.outer(c, c) / M[i, i]
        lam, V = eigh_low_modes(K[np.ix_(w, w)], Ms)
        modes = np.zeros((model.n_dof, lam.size))
        modes[w] = V
        modes[i] = -(c @ V) / M[i, i]
    else:
        Z = scipy.linalg.null_space((M @ r)[None, :])
        lam, V = eigh_low_modes(Z.T @ K @ Z, Z.T @ M @ Z)
        modes = Z @ V
    Phi = np.column_stack([r, modes])
    omega = np.sqrt(np.concatenate([[0.0], lam]))
    moved = model.slewed @ Phi
    largest = Phi[np.argmax(np.abs(Phi), axis=0), np.arange(Phi.shape[1])]
    tiny = 1e-9 * np.max(np.abs(moved))
    sign = np.where(np.abs(moved) > tiny, np.sign(moved), np.sign(largest))
    Phi = Phi * sign
    for a in (omega, Phi):
        a.setflags(write=False)
    return ModalBasis(omega=omega, Phi=Phi)


def eigh_low_modes(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K v = lam M v`` for symmetric positive definite ``K`` and ``M``, ascending ``lam``.

    Solved in flexibility form, ``L^-1 M L^-T w = (1/lam) w`` with ``K = L L^T``: the lowest
    modes, the ones that matter, then keep full relative precision on fine meshes (the direct
    ``eigh(K, M)`` loses ``eps * lam_max / lam_1`` of it, 1e-8 already at 80 elements).
    Both matrices are first scaled by ``D = diag(M)^-1/2`` on each side (a congruence: the same
    eigenvalues), so a mass that is large on a few coordinates (a heavy tip mass) does not turn
    the highest modes' eigenvalues negative in rounding.
    """
    d = np.diag(M)
    if np.any(d <= 0):
        raise ValueError("mass matrix is not positive definite (a diagonal entry is <= 0)")
    D = 1.0 / np.sqrt(d)
    K = K * D[:, None] * D[None, :]
    M = M * D[:, None] * D[None, :]
    try:
        L = scipy.linalg.cholesky(K, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        raise ValueError("stiffness of the flexible coordinates is not positive definite: "
                         "the model has more than one rigid mode") from None
    X = scipy.linalg.solve_triangular(L, M, lower=True, check_finite=False)
    F = scipy.linalg.solve_triangular(L, X.T, lower=True, check_finite=False)
    mu, W = scipy.linalg.eigh(0.5 * (F + F.T), driver="evd", check_finite=False)
    if mu[0] <= 0:
        raise ValueError("mass matrix is not positive definite")
    V = scipy.linalg.solve_triangular(L.T, W[:, ::-1], lower=False, check_finite=False)
    V /= np.sqrt(np.einsum("ik,ij,jk->k", V, M, V))
    return 1.0 / mu[::-1], V * D[:, None]


@dataclass(frozen=True)
class ModalModel:
    """A truncated modal state-space model: rigid mode plus ``n_flexible`` flexible modes.

    Attributes
    ----------
    model : Model
        The discretized model it was truncated from.
    omega : ndarray, shape (n_modes,)
        Natural frequencies [rad/s], ``omega[0] = 0``.
    zeta : ndarray, shape (n_modes,)
        Damping ratios (0 for the rigid mode).
    Phi : ndarray, shape (n_dof, n_modes)
        Mass-normalized mode shapes.
    A, B, C, D : ndarray
        State space ``x' = A x + B u``, ``y = C x + D u``, ``x = (eta, eta')``.
    output_names : tuple of str
        Names of the rows of ``C`` and ``D``.
    """

    model: Model
    omega: np.ndarray
    zeta: np.ndarray
    Phi: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    output_names: tuple[str, ...] = field(default=())

    @property
    def n_modes(self) -> int:
        """Number of modes kept, rigid included."""
        return self.omega.size

    @property
    def n_states(self) -> int:
        """State dimension ``2 n_modes``."""
        return 2 * self.n_modes

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Flexible natural frequencies [Hz] (rigid mode excluded)."""
        return self.omega[1:] / (2 * np.pi)

    @property
    def input_participation(self) -> np.ndarray:
        """``phi_k^T b`` of each mode kept."""
        return self.Phi.T @ self.model.b

    def output_index(self, name: str) -> int:
        """Row of output ``name`` in ``C`` and ``D``."""
        try:
            return self.output_names.index(name)
        except ValueError:
            raise KeyError(
                f"no output {name!r}; outputs are: {', '.join(self.output_names)}"
            ) from None

    def physical(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical coordinates and rates ``(q, q')`` of modal states ``x`` (last axis)."""
        x = np.asarray(x, float)
        k = self.n_modes
        return x[..., :k] @ self.Phi.T, x[..., k:] @ self.Phi.T

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Total energy ``0.5 |eta'|^2 + 0.5 sum omega^2 eta^2`` (Eq 7 in modal coordinates)."""
        x = np.asarray(x, float)
        k = self.n_modes
        return 0.5 * np.sum(x[..., k:] ** 2 + (self.omega * x[..., :k]) ** 2, axis=-1)

    def vibration_energy(self, x: np.ndarray) -> np.ndarray:
        """Energy of the flexible modes only (rigid-mode kinetic energy excluded)."""
        x = np.asarray(x, float)
        k = self.n_modes
        return 0.5 * np.sum(x[..., k + 1:] ** 2 + (self.omega[1:] * x[..., 1:k]) ** 2, axis=-1)

    def rest_state(self, angle: float) -> np.ndarray:
        """Modal state of the structure at rest, undeformed, with the slewed coordinate at
        ``angle``."""
        x = np.zeros(self.n_states)
        x[0] = angle / (self.model.slewed @ self.Phi[:, 0])
        return x

    def to_statespace(self):
        """Export as a :class:`control.StateSpace` with named inputs, outputs and states."""
        import control

        k = self.n_modes
        states = [f"eta{i}" for i in range(k)] + [f"eta{i}_dot" for i in range(k)]
        return control.ss(
            self.A, self.B, self.C, self.D,
            inputs=["u"], outputs=list(self.output_names), states=states,
        )


@dataclass(frozen=True)
class HubRows:
    """Rows of the modal state ``x = (eta, eta')`` that give the hub quantities the laws feed back.

    ``theta = theta_row @ x`` and ``theta' = rate @ x`` (the slewed coordinate, ``a = Phi^T
    slewed``: ``theta = (a, 0)``, ``rate = (0, a)``), and the root quantity ``rq = rq @ x + d_rq
    u`` (its output row of ``C``, ``D``; zeros if the model has no ``"root_quantity"`` output).

    Attributes
    ----------
    theta, rate, rq : ndarray, shape (n_states,)
        Read-only rows.
    d_rq : float
        Feedthrough of the torque into the root quantity.
    """

    theta: np.ndarray
    rate: np.ndarray
    rq: np.ndarray
    d_rq: float


def hub_rows(modal: ModalModel) -> HubRows:
    """The :class:`HubRows` of ``modal``: angle, rate and root-quantity rows of its state."""
    k = modal.n_modes
    a = modal.Phi.T @ modal.model.slewed
    z = np.zeros(k)
    if "root_quantity" in modal.output_names:
        i = modal.output_index("root_quantity")
        rq, d_rq = np.array(modal.C[i], float), float(modal.D[i, 0])
    else:
        rq, d_rq = np.zeros(modal.n_states), 0.0
    theta, rate = np.concatenate([a, z]), np.concatenate([z, a])
    for r in (theta, rate, rq):
        r.setflags(write=False)
    return HubRows(theta=theta, rate=rate, rq=rq, d_rq=d_rq)


def truncate(model: Model, n_flexible: int, basis: ModalBasis | None = None) -> ModalModel:
    """Keep the rigid mode and the first ``n_flexible`` flexible modes of ``model``.

    Parameters
    ----------
    model : Model
        The discretized model.
    n_flexible : int
        Number of flexible modes kept, ``0 <= n_flexible < n_dof``.
    basis : ModalBasis, optional
        A precomputed :func:`modal_analysis` of ``model``.

    Returns
    -------
    ModalModel
    """
    n_dof = model.n_dof
    if not isinstance(n_flexible, int | np.integer) or not 0 <= n_flexible < n_dof:
        raise ValueError(
            f"n_flexible = {n_flexible!r}: must be an integer in [0, {n_dof - 1}] for a model "
            f"with {n_dof} coordinates (refine the mesh for more modes)"
        )
    basis = basis or modal_analysis(model)
    k = n_flexible + 1
    zeta = np.full(k, float(model.damping_ratio))
    zeta[0] = 0.0
    return _assemble(model, basis.omega[:k].copy(), basis.Phi[:, :k].copy(), zeta)


def scale_frequencies(modal: ModalModel, factor: float) -> ModalModel:
    """The same modal model with every flexible frequency multiplied by ``factor``.

    Exactly the model whose stiffness is scaled by ``factor**2`` (same mode shapes): the plant a
    robustness study compares against when the frequencies are off.
    """
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor = {factor!r}: must be a finite number > 0")
    omega = modal.omega * factor
    return _assemble(modal.model, omega, np.array(modal.Phi), np.array(modal.zeta))


def with_damping(modal: ModalModel, damping_ratio: float) -> ModalModel:
    """The same modal model with every flexible mode damped by ``damping_ratio`` (rigid: 0)."""
    if not (np.isfinite(damping_ratio) and 0 <= damping_ratio < 1):
        raise ValueError(f"damping_ratio = {damping_ratio!r}: must be a finite number in [0, 1)")
    zeta = np.full(modal.omega.size, float(damping_ratio))
    zeta[0] = 0.0
    return _assemble(modal.model, np.array(modal.omega), np.array(modal.Phi), zeta)


def _assemble(model: Model, omega: np.ndarray, Phi: np.ndarray, zeta: np.ndarray) -> ModalModel:
    k = omega.size
    Z = np.zeros((k, k))
    Kd = np.diag(omega**2)
    Dd = np.diag(2 * zeta * omega)
    A = np.block([[Z, np.eye(k)], [-Kd, -Dd]])
    Bm = Phi.T @ model.b
    B = np.concatenate([np.zeros(k), Bm])[:, None]
    rows_C, rows_D = [], []
    for out in model.outputs:
        cq, cv, ca = out.Cq @ Phi, out.Cv @ Phi, out.Ca @ Phi
        # q'' = Phi eta'' with eta'' = Bm u - Kd eta - Dd eta'
        rows_C.append(np.concatenate([cq - ca @ Kd, cv - ca @ Dd]))
        rows_D.append(ca @ Bm)
    C = np.array(rows_C)
    D = np.array(rows_D)[:, None]
    for a in (omega, Phi, zeta, A, B, C, D):
        a.setflags(write=False)
    return ModalModel(
        model=model, omega=omega, zeta=zeta, Phi=Phi, A=A, B=B, C=C, D=D,
        output_names=model.output_names,
    )
