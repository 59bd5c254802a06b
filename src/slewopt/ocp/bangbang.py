"""The bang-bang control of a linear plant and its exact propagation.

For ``x' = A x + B u`` (one input, ``|u| <= u_max``) under a bang-bang control
:class:`BangBang`, :func:`propagate` maps the switch times and ``tf`` to ``x(tf)`` *exactly* (one
matrix exponential of the augmented matrix ``[[A, B u], [0, 0]]`` per constant arc) and
:func:`terminal_jacobian` gives its exact derivatives; :func:`state_weights` and
:func:`terminal_error` measure terminal errors relative to the slew. How these serve the
minimum-time problem is described in :mod:`slewopt.ocp.switching`.

States are assumed to be laid out as ``x = (positions, velocities)`` (as in
:class:`slewopt.model.modal.ModalModel`) for the relative error measure: position errors are
divided by the size of the slew ``D = |q_f - q_0|`` and velocity errors by ``D / tf``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BangBang",
    "propagate",
    "state_weights",
    "terminal_error",
    "terminal_jacobian",
]


# --------------------------------------------------------------------------------------------
# The bang-bang control
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BangBang:
    """A bang-bang control ``u(t) = first_sign * u_max * (-1)^(number of switches <= t)``.

    Attributes
    ----------
    u_max : float
        Control bound, ``> 0``.
    first_sign : int
        Sign of the first arc, ``+1`` or ``-1``.
    switch_times : tuple of float
        Switch times, strictly increasing in ``(0, tf)`` (may be empty).
    tf : float
        Final time, ``> 0``.

    Raises
    ------
    ValueError
        For any inadmissible field.
    """

    u_max: float
    first_sign: int
    switch_times: tuple[float, ...]
    tf: float

    def __post_init__(self) -> None:
        u_max = float(self.u_max)
        tf = float(self.tf)
        if not (math.isfinite(u_max) and u_max > 0):
            raise ValueError(f"u_max = {self.u_max!r}: must be a finite number > 0")
        if not (math.isfinite(tf) and tf > 0):
            raise ValueError(f"tf = {self.tf!r}: must be a finite number > 0")
        if self.first_sign not in (1, -1):
            raise ValueError(f"first_sign = {self.first_sign!r}: must be +1 or -1")
        ts = tuple(float(t) for t in np.atleast_1d(np.asarray(self.switch_times, float)))
        if not all(math.isfinite(t) for t in ts):
            raise ValueError(f"switch_times = {ts!r}: must be finite")
        if ts and not (0 < ts[0] and ts[-1] < tf and all(np.diff(ts) > 0)):
            raise ValueError(
                f"switch_times = {ts!r}: must be strictly increasing inside (0, tf = {tf!r})"
            )
        object.__setattr__(self, "u_max", u_max)
        object.__setattr__(self, "tf", tf)
        object.__setattr__(self, "first_sign", int(self.first_sign))
        object.__setattr__(self, "switch_times", ts)

    @property
    def n_switches(self) -> int:
        """Number of switches ``N``."""
        return len(self.switch_times)

    @property
    def arc_values(self) -> NDArray[np.float64]:
        """Control on each of the ``N + 1`` arcs."""
        n = self.n_switches + 1
        return self.first_sign * self.u_max * (-1.0) ** np.arange(n)

    @property
    def breakpoints(self) -> NDArray[np.float64]:
        """``(0, t_1, ..., t_N, tf)``."""
        return np.array([0.0, *self.switch_times, self.tf])

    def control(self, t: ArrayLike) -> NDArray[np.float64] | float:
        """The control at ``t`` (vectorized).

        Right-continuous on ``[0, tf)``, ``u(tf) = u(tf-)``, and 0 outside ``[0, tf]``.

        Parameters
        ----------
        t : float or array_like
            Times [s].

        Returns
        -------
        float or ndarray
            ``u(t)``, a float for scalar input.
        """
        t_arr = np.asarray(t, float)
        n = np.searchsorted(np.asarray(self.switch_times), t_arr, side="right")
        n = np.minimum(n, self.n_switches)
        u = self.first_sign * self.u_max * np.where(n % 2 == 0, 1.0, -1.0)
        u = np.where((t_arr >= 0) & (t_arr <= self.tf), u, 0.0)
        return float(u) if u.ndim == 0 else u

    def segments(self) -> list[tuple[float, float, float]]:
        """Constant arcs as ``(t_start, t_end, u)``."""
        b = self.breakpoints
        return [(float(b[i]), float(b[i + 1]), float(v)) for i, v in enumerate(self.arc_values)]

    def with_times(self, switch_times: Sequence[float], tf: float) -> BangBang:
        """The same structure with other switch times and final time."""
        return BangBang(self.u_max, self.first_sign, tuple(switch_times), tf)


# --------------------------------------------------------------------------------------------
# Exact propagation and its derivatives
# --------------------------------------------------------------------------------------------


def as_system(A: ArrayLike, B: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    A = np.asarray(A, float)
    b = np.asarray(B, float).reshape(-1)
    n = A.shape[0]
    if A.shape != (n, n) or b.shape != (n,):
        raise ValueError(f"need A (n, n) and B (n,) or (n, 1); got {A.shape} and "
                         f"{np.shape(B)} (slewopt's switching tools handle one input)")
    return A, b


def arc_map(A: NDArray[np.float64], b: NDArray[np.float64], h: float,
             u: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Phi, g)`` with ``x(h) = Phi x(0) + g`` under constant ``u``: expm of the augmented
    matrix ``[[A, b u], [0, 0]] h``."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * h
    M[:n, n] = b * (u * h)
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n]


def arc_maps(A: NDArray[np.float64], b: NDArray[np.float64],
              bang: BangBang) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """:func:`arc_map` of every arc of ``bang``."""
    return [arc_map(A, b, t1 - t0, u) for t0, t1, u in bang.segments()]


_Maps = list[tuple[NDArray[np.float64], NDArray[np.float64]]]


def final_state(x0: NDArray[np.float64], maps: _Maps) -> NDArray[np.float64]:
    x = np.array(x0, float)
    for Phi, g in maps:
        x = Phi @ x + g
    return x


def switch_jacobian(A: NDArray[np.float64], b: NDArray[np.float64], bang: BangBang,
              maps: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
              x_tf: NDArray[np.float64]) -> NDArray[np.float64]:
    """Terminal Jacobian from the arc maps: ``expm(A (tf - t_i))`` is the product of the
    exponentials of the arcs after ``t_i``."""
    u = bang.arc_values
    n_sw = bang.n_switches
    J = np.empty((A.shape[0], n_sw + 1))
    P = np.eye(A.shape[0])
    for i in range(n_sw, 0, -1):  # switch i starts arc i
        P = P @ maps[i][0]
        J[:, i - 1] = -(P @ b) * (u[i] - u[i - 1])
    J[:, -1] = A @ x_tf + b * u[-1]
    return J


def propagate(A: ArrayLike, B: ArrayLike, x0: ArrayLike, bang: BangBang) -> NDArray[np.float64]:
    """Exact ``x(tf)`` of ``x' = A x + B u`` under the bang-bang control ``bang``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n,) or (n, 1)
    x0 : array_like, shape (n,)
        Initial state.
    bang : BangBang
        The control.

    Returns
    -------
    ndarray, shape (n,)
        The state at ``bang.tf``: one :func:`scipy.linalg.expm` of the augmented matrix
        ``[[A, B u], [0, 0]] h`` per arc of length ``h``, exact to round-off.
    """
    A, b = as_system(A, B)
    return final_state(np.asarray(x0, float), arc_maps(A, b, bang))


def terminal_jacobian(A: ArrayLike, B: ArrayLike, x0: ArrayLike,
                      bang: BangBang) -> NDArray[np.float64]:
    """Exact derivatives of ``x(tf)`` with respect to ``(t_1, ..., t_N, tf)``.

    ``d x(tf) / d t_i = -expm(A (tf - t_i)) B (u(t_i+) - u(t_i-))`` and
    ``d x(tf) / d tf = A x(tf) + B u(tf-)``; ``expm(A (tf - t_i))`` is formed as the product
    of the arcs' exponentials after ``t_i`` (the ones :func:`propagate` uses).

    Parameters
    ----------
    A, B, x0, bang
        As in :func:`propagate`.

    Returns
    -------
    ndarray, shape (n, N + 1)
        Columns for ``t_1, ..., t_N`` and last ``tf``.
    """
    A, b = as_system(A, B)
    maps = arc_maps(A, b, bang)
    return switch_jacobian(A, b, bang, maps, final_state(np.asarray(x0, float), maps))


def state_weights(x0: ArrayLike, xf: ArrayLike, tf: float) -> NDArray[np.float64]:
    """Weights that make a terminal error relative to the slew.

    For ``x = (q, q')`` (even dimension): ``1 / D`` on positions and ``tf / D`` on velocities,
    ``D = |q_f - q_0|`` (or ``|x_f - x_0|`` if the positions do not move, or 1 if nothing
    moves). For an odd state dimension every weight is ``1 / |x_f - x_0|``.

    Parameters
    ----------
    x0, xf : array_like, shape (n,)
        Initial and target states.
    tf : float
        Time scale [s] of the velocities.

    Returns
    -------
    ndarray, shape (n,)
    """
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    n = x0.size
    dx = xf - x0
    if n % 2:
        d = np.linalg.norm(dx) or 1.0
        return np.full(n, 1.0 / d)
    k = n // 2
    d = np.linalg.norm(dx[:k]) or np.linalg.norm(dx) or 1.0
    return np.concatenate([np.full(k, 1.0 / d), np.full(k, tf / d)])


def terminal_error(x: ArrayLike, x0: ArrayLike, xf: ArrayLike, tf: float) -> float:
    """Relative terminal error ``|W (x - x_f)|`` with :func:`state_weights` ``W``."""
    w = state_weights(x0, xf, tf)
    return float(np.linalg.norm(w * (np.asarray(x, float) - np.asarray(xf, float))))


def _powers(E: NDArray[np.float64], count: int) -> NDArray[np.float64]:
    """``E^0, E^1, ..., E^(count - 1)`` by repeated multiplication."""
    out = np.empty((count, *E.shape))
    out[0] = np.eye(E.shape[0])
    for i in range(1, count):
        out[i] = out[i - 1] @ E
    return out


def expm_grid(A: NDArray[np.float64], tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """``expm(A tau_j)`` for a uniform grid ``tau_j = j h``.

    Two matrix exponentials and about ``2 sqrt(m)`` small products: ``expm(A (a q + i) h) =
    expm(A q h)^a expm(A h)^i`` with ``q ~ sqrt(m)``, so the round-off of the repeated products
    grows like ``sqrt(m) eps`` only. (Scipy's batched ``expm`` would be ``m`` LAPACK solves,
    slow for many tiny matrices.)
    """
    m = tau.size
    h = tau[1] - tau[0] if m > 1 else 0.0
    block = max(1, math.isqrt(m))
    n_anchor = -(-m // block)
    anchors = _powers(scipy.linalg.expm(A * (block * h)), n_anchor)
    inner = _powers(scipy.linalg.expm(A * h), block)
    E = np.einsum("aij,bjk->abik", anchors, inner).reshape(n_anchor * block, *A.shape)
    return E[:m]
