"""The three transcription strategies: :class:`Trapezoidal`, :class:`HermiteSimpson` and
:class:`Radau` (described in :mod:`slewopt.ocp.transcription`). Each only lays out its unknowns
and defects on a mesh; the NLP itself is the :class:`~slewopt.ocp.nlp.Transcription` base's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np
import scipy.sparse as sps

from slewopt.ocp.mesh import MeshLayout
from slewopt.ocp.nlp import Transcription

__all__ = ["HermiteSimpson", "Radau", "Trapezoidal"]


# --------------------------------------------------------------------------------------------
# Strategies


@dataclass(frozen=True, kw_only=True)
class Trapezoidal(Transcription):
    """Trapezoidal collocation: ``x_{k+1} - x_k = h_k/2 (f_k + f_{k+1})``, control at the nodes
    (piecewise linear). Second order for smooth solutions; bang-bang switches between nodes
    limit the accuracy of ``tf`` (see the tests for the observed order)."""

    name: ClassVar[str] = "trapezoidal"

    def _layout(self, mesh: np.ndarray) -> MeshLayout:
        N = mesh.size - 1
        h = np.diff(mesh)
        Mx = np.zeros((N + 1, N))
        Mf = np.zeros((N + 1, N))
        for k in range(N):
            Mx[k, k], Mx[k + 1, k] = -1.0, 1.0
            Mf[k, k] = Mf[k + 1, k] = 0.5 * h[k]
        W = np.zeros(N + 1)
        W[:-1] += 0.5 * h
        W[1:] += 0.5 * h
        idx = np.arange(N + 1)
        return MeshLayout(
            tau_x=mesh.copy(), tau_u=mesh.copy(), fx=idx, fu=idx, Mx=Mx, Mf=Mf, weights=W,
            ctrl_local=np.array([0.0, 1.0]),
            interval_ctrl=np.column_stack([idx[:-1], idx[1:]]), nodes=idx,
        )


@dataclass(frozen=True, kw_only=True)
class HermiteSimpson(Transcription):
    """Hermite-Simpson collocation (states and control at nodes and midpoints; quadratic
    control per interval).

    Parameters
    ----------
    compressed : bool
        Substitute the Hermite midpoint state instead of making it a variable constrained by
        the interpolation condition (separated form, the default: sparser, more robust).
    """

    compressed: bool = False
    name: ClassVar[str] = "hermite-simpson"

    def _layout(self, mesh: np.ndarray) -> MeshLayout:
        N = mesh.size - 1
        h = np.diff(mesh)
        tau_mid = 0.5 * (mesh[:-1] + mesh[1:])
        # controls: nodes then midpoints
        tau_u = np.concatenate([mesh, tau_mid])
        ctrl = np.column_stack([np.arange(N), N + 1 + np.arange(N), np.arange(1, N + 1)])
        Wq = np.zeros(2 * N + 1)
        Wq[:N] += h / 6
        Wq[1:N + 1] += h / 6
        Wq[N + 1:] = 2 * h / 3
        if self.compressed:
            # state variables at nodes; f-points: nodes (0..N) then midpoints (N+1..2N)
            Mx = np.zeros((N + 1, N))
            Mf = np.zeros((2 * N + 1, N))
            Hx = np.zeros((N + 1, N))
            Hf = np.zeros((N + 1, N))
            for k in range(N):
                Mx[k, k], Mx[k + 1, k] = -1.0, 1.0
                Mf[k, k] = Mf[k + 1, k] = h[k] / 6
                Mf[N + 1 + k, k] = 4 * h[k] / 6
                Hx[k, k] = Hx[k + 1, k] = 0.5
                Hf[k, k], Hf[k + 1, k] = h[k] / 8, -h[k] / 8
            idx = np.arange(N + 1)
            return MeshLayout(
                tau_x=mesh.copy(), tau_u=tau_u, fx=idx, fu=idx, Mx=Mx, Mf=Mf, weights=Wq,
                ctrl_local=np.array([0.0, 0.5, 1.0]), interval_ctrl=ctrl, nodes=idx,
                Hx=Hx, Hf=Hf, hu=N + 1 + np.arange(N),
            )
        # separated: state variables at nodes (0..N) then midpoints (N+1..2N)
        P = 2 * N + 1
        Mx = np.zeros((P, 2 * N))
        Mf = np.zeros((P, 2 * N))
        for k in range(N):
            mid = N + 1 + k
            # Simpson
            Mx[k, k], Mx[k + 1, k] = -1.0, 1.0
            Mf[k, k] = Mf[k + 1, k] = h[k] / 6
            Mf[mid, k] = 4 * h[k] / 6
            # Hermite interpolation: x_m - (x_k + x_{k+1})/2 - h/8 (f_k - f_{k+1}) = 0
            c = N + k
            Mx[mid, c], Mx[k, c], Mx[k + 1, c] = 1.0, -0.5, -0.5
            Mf[k, c], Mf[k + 1, c] = h[k] / 8, -h[k] / 8
        idx = np.arange(P)
        return MeshLayout(
            tau_x=np.concatenate([mesh, tau_mid]), tau_u=tau_u, fx=idx, fu=idx, Mx=Mx, Mf=Mf,
            weights=Wq, ctrl_local=np.array([0.0, 0.5, 1.0]), interval_ctrl=ctrl,
            nodes=np.arange(N + 1),
        )


@dataclass(frozen=True)
class Radau(Transcription):
    """Legendre-Gauss-Radau orthogonal collocation of degree ``degree`` per interval.

    Parameters
    ----------
    degree : int
        Collocation points per interval (``casadi.collocation_points(degree, 'radau')``); the
        state is a polynomial of that degree, the control is known at the collocation points.
    """

    degree: int = 3
    name: ClassVar[str] = "radau"

    def __post_init__(self) -> None:
        if not isinstance(self.degree, int) or not 1 <= self.degree <= 9:
            raise ValueError(f"degree = {self.degree!r}: must be an integer in [1, 9]")

    def _layout(self, mesh: np.ndarray) -> MeshLayout:
        d = self.degree
        N = mesh.size - 1
        h = np.diff(mesh)
        s = np.array(ca.collocation_points(d, "radau"), dtype=float)
        s_all = np.concatenate([[0.0], s])
        # derivative matrix D[i, j] = l_j'(s_i), i over collocation points, j over s_all
        Dm = np.zeros((d, d + 1))
        for j in range(d + 1):
            others = np.delete(s_all, j)
            coef = np.poly(others) / np.prod(s_all[j] - others)
            Dm[:, j] = np.polyval(np.polyder(coef), s)
        # Radau IIA quadrature weights on the collocation points
        wq = np.zeros(d)
        for i in range(d):
            others = np.delete(s, i)
            coef = np.poly(others) / np.prod(s[i] - others)
            ci = np.polyint(coef)
            wq[i] = np.polyval(ci, 1.0) - np.polyval(ci, 0.0)
        P = 1 + N * d
        tau_x = np.concatenate([[0.0], (mesh[:-1, None] + h[:, None] * s[None, :]).ravel()])
        # Mx[k d + j, k d + i] = D[i, j] (start point shared with the previous interval)
        ii, jj = np.meshgrid(np.arange(d), np.arange(d + 1), indexing="ij")
        rows = (np.arange(N)[:, None, None] * d + jj[None]).ravel()
        cols = (np.arange(N)[:, None, None] * d + ii[None]).ravel()
        Mx = sps.csc_matrix((np.tile(Dm.ravel(), N), (rows, cols)), shape=(P, N * d))
        hk = np.repeat(h, d)
        Mf = sps.diags(hk).tocsc()
        W = hk * np.tile(wq, N)
        fx = 1 + np.arange(N * d)
        fu = np.arange(N * d)
        return MeshLayout(
            tau_x=tau_x, tau_u=tau_x[1:].copy(), fx=fx, fu=fu, Mx=Mx, Mf=Mf, weights=W,
            ctrl_local=s, interval_ctrl=np.arange(N * d).reshape(N, d),
            nodes=np.arange(N + 1) * d,
        )
