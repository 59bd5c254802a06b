"""Meshes of the normalized time ``tau = t / tf`` in [0, 1] and the layout of a transcription's
unknowns on them (where the states and controls live and how the defects combine them)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["as_mesh", "uniform_mesh"]


# --------------------------------------------------------------------------------------------
# Mesh


def uniform_mesh(n_intervals: int) -> np.ndarray:
    """``n_intervals`` equal intervals of [0, 1]."""
    if not isinstance(n_intervals, int | np.integer) or n_intervals < 1:
        raise ValueError(f"n_intervals = {n_intervals!r}: must be an integer >= 1")
    return np.linspace(0.0, 1.0, int(n_intervals) + 1)


def as_mesh(mesh: int | Sequence[float] | np.ndarray) -> np.ndarray:
    """A mesh from a number of uniform intervals or an array of fractions of ``tf``.

    Raises
    ------
    ValueError
        Unless the fractions increase strictly from 0 to 1.
    """
    if isinstance(mesh, int | np.integer):
        return uniform_mesh(int(mesh))
    m = np.asarray(mesh, dtype=float).ravel()
    if m.size < 2 or m[0] != 0.0 or m[-1] != 1.0 or np.any(np.diff(m) <= 0):
        raise ValueError("mesh: fractions of tf must increase strictly from 0 to 1")
    return m


# --------------------------------------------------------------------------------------------
# Layout of a transcription on a mesh


@dataclass(frozen=True, eq=False)
class MeshLayout:
    """Where the unknowns live and how the defects combine them.

    Defects (one block of ``nx`` rows per column) are ``X @ Mx - tf * Fm @ Mf`` with ``X`` the
    state variables (nx, P) and ``Fm`` the derivatives at the f-points, which are the state
    points ``fx`` with controls ``fu`` followed, for compressed Hermite-Simpson, by the computed
    midpoints ``X @ Hx + tf * F[:, :N+1] @ Hf`` with controls ``hu``.
    """

    tau_x: np.ndarray  # (P,)
    tau_u: np.ndarray  # (Q,)
    fx: np.ndarray  # (Pf,)
    fu: np.ndarray  # (Pf,)
    Mx: np.ndarray
    Mf: np.ndarray
    weights: np.ndarray  # quadrature weight of each f-point (fractions of tf)
    ctrl_local: np.ndarray  # (nc,) local coordinates of an interval's controls
    interval_ctrl: np.ndarray  # (N, nc) indices into the controls
    nodes: np.ndarray  # (N+1,) indices of the mesh nodes among the output points
    Hx: np.ndarray | None = None  # compressed HS midpoints
    Hf: np.ndarray | None = None
    hu: np.ndarray | None = None


def lagrange_matrix(nodes: np.ndarray, at: np.ndarray) -> np.ndarray:
    """``L[i, j] = l_j(at_i)`` for the Lagrange basis on ``nodes``."""
    L = np.ones((at.size, nodes.size))
    for j, nj in enumerate(nodes):
        for m, nm in enumerate(nodes):
            if m != j:
                L[:, j] *= (at - nm) / (nj - nm)
    return L


def ctrl_of_state_point(lay: MeshLayout) -> np.ndarray:
    """Control index reported at each state point (the f-point's, else the next point's)."""
    P = lay.tau_x.size
    out = np.full(P, -1)
    out[lay.fx] = lay.fu
    for p in range(P - 1, -1, -1):
        if out[p] < 0:
            out[p] = out[p + 1] if p + 1 < P else lay.fu[-1]
    return out


def control_free(lay: MeshLayout) -> set[int]:
    """Output points without a control of their own (the Radau initial point)."""
    return set(range(lay.tau_x.size)) - set(lay.fx.tolist())


def fpoint_of_point(lay: MeshLayout, npts: int) -> np.ndarray:
    out = np.full(npts, -1)
    out[lay.fx] = np.arange(lay.fx.size)
    if lay.Hx is not None:
        P = lay.tau_x.size
        out[P:] = lay.fx.size + np.arange(npts - P)
    return out


def all_taus(lay: MeshLayout) -> np.ndarray:
    if lay.Hx is None:
        return lay.tau_x
    mid = 0.5 * (lay.tau_x[:-1] + lay.tau_x[1:])
    return np.concatenate([lay.tau_x, mid])


def node_points(lay: MeshLayout) -> np.ndarray:
    return lay.nodes
