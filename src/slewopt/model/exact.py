"""Exact natural frequencies of the hub-beam structure (the ground truth for the FE model).

The linear equations (Junkins, Rahman & Bang 1991, Eqs 5-6) of a rigid hub (inertia ``I_h``)
carrying ``count`` identical uniform Euler-Bernoulli beams, clamped at radius ``lo`` and free
(with tip mass ``m`` and tip rotary inertia ``J``) at radius ``l``, all deforming in unison::

    I_h theta'' = u + count (M0 - lo S0),     M0 = EI y''(lo),  S0 = EI y'''(lo)
    rho (y_tt + x theta'') + EI y'''' = 0,    lo < x < l
    y(lo) = y'(lo) = 0
    EI y''(l) = -J (theta'' + y'_tt(l)),      EI y'''(l) = m (l theta'' + y_tt(l))

Derivation
----------
The inertial deflection ``z = y + x theta`` obeys ``EI z'''' + rho z_tt = 0`` and the boundary
conditions become ``z(lo) = lo theta``, ``z'(lo) = theta``, ``EI z''(l) = -J z'_tt(l)``,
``EI z'''(l) = m z_tt(l)``. For harmonic motion ``z = Z(xi) e^{i omega t}``,
``theta = Theta e^{i omega t}`` (``xi = x - lo`` in ``[0, L]``, ``L = l - lo``),
``Z'''' = beta^4 Z`` with ``beta^4 = rho omega^2 / EI``. Write ``lambda = beta L``,
``u = beta xi`` and expand ``Z`` in the basis, bounded by one on ``[0, lambda]``::

    phi = (cos u, sin u, exp(-u), exp(u - lambda))

Let ``D_k(u)`` be the row ``(d^k phi / du^k)(u)`` (the ``k``-th derivative divided by
``beta^k``), ``c = cos lambda``, ``s = sin lambda``, ``E = exp(-lambda)``::

    D0(0) = [ 1,  0,  1, E]      D0(lambda) = [ c,  s,  E, 1]
    D1(0) = [ 0,  1, -1, E]      D1(lambda) = [-s,  c, -E, 1]
    D2(0) = [-1,  0,  1, E]      D2(lambda) = [-c, -s,  E, 1]
    D3(0) = [ 0, -1, -1, E]      D3(lambda) = [ s, -c, -E, 1]

With the dimensionless groups ``mu = m / (rho L)``, ``j = J / (rho L^3)``, ``r = lo / L``,
``h = I_h / (count rho L^3)`` and the scaled hub unknown ``t = Theta / beta`` (so that
``m omega^2 / (EI beta^3) = mu lambda``, ``J omega^2 / (EI beta) = j lambda^3`` and
``I_h omega^2 / (count EI beta^3) = h lambda^3``) the coupled problem is ``A(lambda) [a; t] = 0``
with the 5 x 5 matrix (each row divided by the positive normalizer on its right)::

    [ D0(0)                        , -r lambda  ] / (1 + r lambda)       root deflection
    [ D1(0)                        , -1         ]                        root slope
    [ D2(lambda) - j lambda^3 D1(lambda), 0     ] / (1 + j lambda^3)     tip moment
    [ D3(lambda) + mu lambda D0(lambda),  0     ] / (1 + mu lambda)      tip shear
    [ D2(0) - r lambda D3(0)       , h lambda^3 ] / (1 + r lambda + h lambda^3)   hub

and the clamped problem (hub held, ``Theta = 0``) is the leading 4 x 4 block. Every entry is
bounded by one and ``exp(-lambda)`` is the only exponential, so the determinant is smooth and
O(1) for any ``lambda`` (no ``cosh``/``sinh``, no overflow, no cancellation). The change of basis
to ``(cosh, sinh, cos, sin)`` has a nonzero determinant for every ``lambda > 0``, so the scaled
determinant has exactly the roots of the classical one.

Root finding
------------
The determinant is scanned on a grid (step 0.05 in ``lambda``) and every sign change is refined
with :func:`scipy.optimize.brentq`. That no root is skipped is *verified* on the same grid with
the Wittrick-Williams algorithm: the number of natural frequencies below ``omega`` is
``J0 + s{K(omega)}``, with ``J0`` the closed-form count of clamped-clamped beam frequencies below
``omega`` and ``s{K}`` the number of negative eigenvalues of the exact dynamic stiffness matrix of
the tip (and hub) degrees of freedom, computed in the same bounded basis. Grid intervals whose
count disagrees with their sign changes are subdivided until every root is isolated. The scan
starts below the Dunkerley bound ``lambda_1^4 >= 1 / (1/12 + mu/3 + j)`` of the clamped problem;
by Rayleigh's constraint theorem ``clamped_k <= coupled_k <= clamped_{k+1}``, so no flexible
coupled root lies below it either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from slewopt.problem.spec import BeamSpec, HubBeamStructure

__all__ = [
    "clamped_characteristic",
    "clamped_frequencies",
    "clamped_lambdas",
    "count_below",
    "coupled_characteristic",
    "coupled_frequencies",
    "coupled_lambdas",
    "lambda_to_omega",
    "mode_shape",
    "omega_to_lambda",
]

#: Beyond this ``lambda`` ``exp(-lambda)`` is below 2e-22 and is set to zero (no underflow).
_EXP_CUTOFF = 50.0
#: Grid step in ``lambda`` of the root scan (the roots are asymptotically ``pi`` apart).
_STEP = 0.05
#: Sub-intervals per subdivision, and the maximal depth, of an inconsistent scan interval.
_SPLIT = 8
_MAX_DEPTH = 14
#: Largest number of grid points evaluated at once.
_BLOCK = 4096
#: First root of ``cos(lambda) cosh(lambda) = 1`` (clamped-clamped beam), rounded down.
_CC1 = 4.7300


@dataclass(frozen=True)
class _Groups:
    """Dimensionless groups of the beam (and hub) problem."""

    mu: float  # m / (rho L)
    j: float  # J / (rho L^3)
    r: float  # lo / L
    h: float  # I_h / (count rho L^3)
    coupled: bool


def _check_beams(beams: BeamSpec) -> None:
    if not beams.length > 0:
        raise ValueError(f"beam length l - lo must be positive, got {beams.length}")
    if not (beams.EI > 0 and beams.mass_per_length > 0):
        raise ValueError("EI and mass_per_length must be positive")
    if beams.tip_mass < 0 or beams.tip_rotary_inertia < 0 or beams.root_radius < 0:
        raise ValueError("tip_mass, tip_rotary_inertia and root_radius must be non-negative")
    if beams.count < 1:
        raise ValueError(f"count must be >= 1, got {beams.count}")


def _groups(obj: HubBeamStructure | BeamSpec) -> _Groups:
    coupled = isinstance(obj, HubBeamStructure)
    beams = obj.beams if coupled else obj
    _check_beams(beams)
    L, rho = beams.length, beams.mass_per_length
    h = 0.0
    if coupled:
        if obj.hub_inertia < 0:
            raise ValueError(f"hub_inertia must be non-negative, got {obj.hub_inertia}")
        h = obj.hub_inertia / (beams.count * rho * L**3)
    return _Groups(
        mu=beams.tip_mass / (rho * L),
        j=beams.tip_rotary_inertia / (rho * L**3),
        r=beams.root_radius / L,
        h=h,
        coupled=coupled,
    )


def _beams_of(obj: HubBeamStructure | BeamSpec) -> BeamSpec:
    return obj.beams if isinstance(obj, HubBeamStructure) else obj


def lambda_to_omega(lam: ArrayLike, beams: BeamSpec) -> np.ndarray:
    """Convert ``lambda = beta L`` to the natural frequency ``omega`` [rad/s].

    Parameters
    ----------
    lam : array_like
        Frequency parameter ``beta L`` with ``beta^4 = rho omega^2 / EI``.
    beams : BeamSpec
        The beams (``L = l - lo``, ``EI``, ``rho``).

    Returns
    -------
    ndarray
        ``omega = (lambda / L)^2 sqrt(EI / rho)``.
    """
    lam = np.asarray(lam, dtype=float)
    return (lam / beams.length) ** 2 * math.sqrt(beams.EI / beams.mass_per_length)


def omega_to_lambda(omega: ArrayLike, beams: BeamSpec) -> np.ndarray:
    """Convert ``omega`` [rad/s] to ``lambda = beta L``; inverse of :func:`lambda_to_omega`."""
    omega = np.asarray(omega, dtype=float)
    return beams.length * np.sqrt(omega) * (beams.mass_per_length / beams.EI) ** 0.25


# ----------------------------------------------------------------------------------------------
# The bounded basis and the characteristic matrices
# ----------------------------------------------------------------------------------------------


def _rows(lam: np.ndarray) -> tuple[np.ndarray, ...]:
    """Rows ``D_k(0)`` and ``D_k(lambda)``, k = 0..3, each of shape ``lam.shape + (4,)``."""
    c, s = np.cos(lam), np.sin(lam)
    small = lam < _EXP_CUTOFF
    E = np.where(small, np.exp(-np.where(small, lam, 0.0)), 0.0)
    one, zero = np.ones_like(lam), np.zeros_like(lam)
    st = np.stack
    return (
        st([one, zero, one, E], -1),  # D0(0)
        st([zero, one, -one, E], -1),  # D1(0)
        st([-one, zero, one, E], -1),  # D2(0)
        st([zero, -one, -one, E], -1),  # D3(0)
        st([c, s, E, one], -1),  # D0(lambda)
        st([-s, c, -E, one], -1),  # D1(lambda)
        st([-c, -s, E, one], -1),  # D2(lambda)
        st([s, -c, -E, one], -1),  # D3(lambda)
    )


def _matrix(lam: np.ndarray, g: _Groups) -> np.ndarray:
    """Row-normalized characteristic matrices, shape ``lam.shape + (5, 5)`` or ``(4, 4)``."""
    lam = np.asarray(lam, dtype=float)
    d00, d10, d20, d30, d0L, d1L, d2L, d3L = _rows(lam)
    e = lam[..., None]
    jl3, mul, rl = g.j * e**3, g.mu * e, g.r * e
    tip_moment = (d2L - jl3 * d1L) / (1.0 + jl3)
    tip_shear = (d3L + mul * d0L) / (1.0 + mul)
    if not g.coupled:
        return np.stack([d00, d10, tip_moment, tip_shear], -2)
    hl3 = g.h * e**3
    zero = np.zeros_like(e)
    rows = [
        np.concatenate([d00, -rl], -1) / (1.0 + rl),
        np.concatenate([d10, -np.ones_like(e)], -1),
        np.concatenate([tip_moment, zero], -1),
        np.concatenate([tip_shear, zero], -1),
        np.concatenate([d20 - rl * d30, hl3], -1) / (1.0 + rl + hl3),
    ]
    return np.stack(rows, -2)


def _characteristic(lam: ArrayLike, g: _Groups) -> np.ndarray | float:
    lam_arr = np.asarray(lam, dtype=float)
    if np.any(lam_arr <= 0):
        raise ValueError("lambda must be positive")
    det = np.linalg.det(_matrix(lam_arr, g))
    return float(det) if det.ndim == 0 else det


def coupled_characteristic(lam: ArrayLike, structure: HubBeamStructure) -> np.ndarray | float:
    """Scaled characteristic determinant of the hub-free (coupled) problem.

    Parameters
    ----------
    lam : array_like
        ``lambda = beta L > 0`` (``L = l - lo``, ``beta^4 = rho omega^2 / EI``); any shape.
    structure : HubBeamStructure
        Hub and beams.

    Returns
    -------
    float or ndarray
        ``det A(lambda)`` of the row-normalized 5 x 5 matrix of the module docstring; O(1),
        smooth, zero exactly at the flexible natural frequencies (and at ``lambda -> 0``, the
        rigid mode). Same shape as ``lam``.
    """
    return _characteristic(lam, _groups(structure))


def clamped_characteristic(lam: ArrayLike, beams: BeamSpec) -> np.ndarray | float:
    """Scaled characteristic determinant with the hub held fixed (cantilever with tip body).

    Parameters
    ----------
    lam : array_like
        ``lambda = beta L > 0``; any shape.
    beams : BeamSpec
        The beams.

    Returns
    -------
    float or ndarray
        ``det`` of the row-normalized 4 x 4 matrix; O(1) and smooth. For ``m = J = 0`` it is
        ``4 exp(-lambda) (1 + cos(lambda) cosh(lambda)) = 2 (1 + exp(-2 lambda)) cos(lambda)
        + 4 exp(-lambda)``. Same shape as ``lam``.
    """
    return _characteristic(lam, _groups(beams))


# ----------------------------------------------------------------------------------------------
# Wittrick-Williams count
# ----------------------------------------------------------------------------------------------


def _count_below(lam: np.ndarray, g: _Groups) -> np.ndarray:
    """Number of natural frequencies strictly below each ``lambda`` (rigid mode included)."""
    lam = np.asarray(lam, dtype=float)
    d00, d10, d20, d30, d0L, d1L, d2L, d3L = _rows(lam)
    # End displacements (w0, psi0/beta, wL, psiL/beta) = A a and end forces
    # (F0/(EI beta^3), M0/(EI beta^2), FL/(EI beta^3), ML/(EI beta^2)) = B a, the forces applied
    # *to* the beam, work-conjugate to the displacements: F0 = EI w'''(0), M0 = -EI w''(0),
    # FL = -EI w'''(L), ML = EI w''(L). The scaled dynamic stiffness B A^{-1} is congruent to the
    # physical one (positive diagonal scaling), so it has the same inertia.
    A = np.stack([d00, d10, d0L, d1L], -2)
    B = np.stack([d30, -d20, -d3L, d2L], -2)
    K = np.swapaxes(np.linalg.solve(np.swapaxes(A, -1, -2), np.swapaxes(B, -1, -2)), -1, -2)
    K = 0.5 * (K + np.swapaxes(K, -1, -2))
    if g.coupled:
        # Root (w0, psi0/beta) = (r lambda, 1) * (Theta / beta); DOFs (Theta/beta, wL, psiL/beta).
        T = np.zeros((*lam.shape, 4, 3))
        T[..., 0, 0] = g.r * lam
        T[..., 1, 0] = 1.0
        T[..., 2, 1] = 1.0
        T[..., 3, 2] = 1.0
        Ks = np.swapaxes(T, -1, -2) @ K @ T
        mass = np.stack([g.h * lam**3, g.mu * lam, g.j * lam**3], -1)
    else:
        Ks = K[..., 2:, 2:].copy()
        mass = np.stack([g.mu * lam, g.j * lam**3], -1)
    idx = np.arange(mass.shape[-1])
    Ks[..., idx, idx] -= mass
    d = 1.0 / np.sqrt(1.0 + np.abs(Ks[..., idx, idx]))
    Ks = d[..., :, None] * Ks * d[..., None, :]
    negative = np.count_nonzero(np.linalg.eigvalsh(Ks) < 0, axis=-1)
    # Clamped-clamped beam frequencies below lambda: roots of cos(lambda) cosh(lambda) = 1,
    # J0 = i - (1 - (-1)^i sgn(1 - cos cosh)) / 2, i = floor(lambda / pi) (Wittrick & Williams).
    small = lam < _EXP_CUTOFF
    E = np.where(small, np.exp(-np.where(small, lam, 0.0)), 0.0)
    sgn = np.where(2.0 * E / (1.0 + E * E) - np.cos(lam) >= 0, 1, -1)
    i = np.floor(lam / np.pi).astype(int)
    j0 = i - (1 - np.where(i % 2 == 0, 1, -1) * sgn) // 2
    j0 = np.where(lam < _CC1, 0, j0)
    return j0 + negative


def count_below(lam: ArrayLike, structure: HubBeamStructure | BeamSpec) -> np.ndarray:
    """Number of natural frequencies below ``lambda`` (Wittrick-Williams), an exact integer count.

    Parameters
    ----------
    lam : array_like
        ``lambda = beta L > 0``; any shape.
    structure : HubBeamStructure or BeamSpec
        A hub-beam structure (hub free; the rigid mode is counted, so the count is at least one)
        or the beams alone (hub held fixed).

    Returns
    -------
    ndarray of int
        Same shape as ``lam``. Undefined exactly at a natural frequency.
    """
    lam = np.asarray(lam, dtype=float)
    if np.any(lam <= 0):
        raise ValueError("lambda must be positive")
    return _count_below(lam, _groups(structure))


# ----------------------------------------------------------------------------------------------
# Root finding
# ----------------------------------------------------------------------------------------------


def _det(lam: np.ndarray, g: _Groups) -> np.ndarray:
    return np.linalg.det(_matrix(lam, g))


def _matrix_scalar(lam: float, g: _Groups) -> list[list[float]]:
    """:func:`_matrix` for one ``lambda`` with plain floats (fast inside ``brentq``)."""
    c, s = math.cos(lam), math.sin(lam)
    E = math.exp(-lam) if lam < _EXP_CUTOFF else 0.0
    jl3, mul, rl = g.j * lam**3, g.mu * lam, g.r * lam
    nj, nm = 1.0 + jl3, 1.0 + mul
    tip_moment = [(-c + jl3 * s) / nj, (-s - jl3 * c) / nj, E * (1.0 + jl3) / nj, (1.0 - jl3) / nj]
    tip_shear = [(s + mul * c) / nm, (-c + mul * s) / nm, E * (mul - 1.0) / nm, (1.0 + mul) / nm]
    if not g.coupled:
        return [[1.0, 0.0, 1.0, E], [0.0, 1.0, -1.0, E], tip_moment, tip_shear]
    hl3 = g.h * lam**3
    nr, nh = 1.0 + rl, 1.0 + rl + hl3
    return [
        [1.0 / nr, 0.0, 1.0 / nr, E / nr, -rl / nr],
        [0.0, 1.0, -1.0, E, -1.0],
        [*tip_moment, 0.0],
        [*tip_shear, 0.0],
        [-1.0 / nh, rl / nh, (1.0 + rl) / nh, E * (1.0 - rl) / nh, hl3 / nh],
    ]


def _refine(a: float, b: float, fa: float, fb: float, g: _Groups) -> float:
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    det = np.linalg.det

    def f(x: float) -> float:
        return float(det(np.array(_matrix_scalar(x, g))))

    return float(brentq(f, a, b, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200))


def _resolve(
    lam: np.ndarray, f: np.ndarray, N: np.ndarray, g: _Groups, depth: int = 0
) -> list[float]:
    """Roots on the grid ``lam`` with determinants ``f`` and counts ``N``."""
    roots: list[float] = []
    dN = np.diff(N)
    change = np.signbit(f[:-1]) != np.signbit(f[1:])
    ok1 = (dN == 1) & change
    bad = ~(ok1 | ((dN == 0) & ~change))
    for i in np.flatnonzero(ok1 | bad):
        a, b = lam[i], lam[i + 1]
        if ok1[i]:
            roots.append(_refine(a, b, f[i], f[i + 1], g))
            continue
        if depth >= _MAX_DEPTH or b - a <= 8 * np.finfo(float).eps * b:
            if dN[i] == 1:  # a root within round-off of an end point
                roots.append(float(a if abs(f[i]) <= abs(f[i + 1]) else b))
                continue
            raise RuntimeError(
                f"exact.py: could not isolate the roots in [{a!r}, {b!r}] "
                f"(count difference {dN[i]}, sign change {bool(change[i])})"
            )
        sub = np.linspace(a, b, _SPLIT + 1)
        sub_f = np.concatenate([[f[i]], _det(sub[1:-1], g), [f[i + 1]]])
        sub_N = np.concatenate([[N[i]], _count_below(sub[1:-1], g), [N[i + 1]]])
        roots.extend(_resolve(sub, sub_f, sub_N, g, depth + 1))
    return roots


def _lambdas(g: _Groups, n: int) -> np.ndarray:
    if int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    n = int(n)
    if n == 0:
        return np.empty(0)
    rigid = 1 if g.coupled else 0
    # Dunkerley: sum_k 1/lambda_k^4 = 1/12 + mu/3 + j for the clamped problem.
    start = 0.9 * (1.0 / 12.0 + g.mu / 3.0 + g.j) ** -0.25
    N0 = int(_count_below(np.array([start]), g)[0])
    for _ in range(60):  # never expected to loop; guards the bound
        if N0 <= rigid:
            break
        start *= 0.5
        N0 = int(_count_below(np.array([start]), g)[0])
    else:
        raise RuntimeError(f"exact.py: {N0 - rigid} roots below lambda = {start}")
    roots: list[float] = []
    a, fa, Na = start, float(_det(np.array(start), g)), N0
    while len(roots) < n:
        needed = (n - len(roots) + 2) * np.pi
        m = int(min(_BLOCK, max(64, math.ceil(needed / _STEP))))
        lam = a + _STEP * np.arange(m + 1)
        f = _det(lam[1:], g)
        N = _count_below(lam[1:], g)
        roots.extend(_resolve(lam, np.concatenate([[fa], f]), np.concatenate([[Na], N]), g))
        a, fa, Na = float(lam[-1]), float(f[-1]), int(N[-1])
        if Na - rigid != len(roots):
            raise RuntimeError(
                f"exact.py: found {len(roots)} roots below lambda = {a} but the "
                f"Wittrick-Williams count is {Na - rigid}"
            )
    out = np.sort(np.asarray(roots))[:n]
    if np.any(np.diff(out) <= 0):
        raise RuntimeError("exact.py: roots are not strictly increasing")
    return out


def coupled_lambdas(structure: HubBeamStructure, n: int) -> np.ndarray:
    """First ``n`` flexible roots ``lambda_k = beta_k L`` of the hub-free problem, ascending.

    Parameters
    ----------
    structure : HubBeamStructure
        Hub and beams.
    n : int
        Number of flexible modes (the rigid mode ``lambda = 0`` is excluded).

    Returns
    -------
    ndarray, shape (n,)
    """
    return _lambdas(_groups(structure), n)


def clamped_lambdas(beams: BeamSpec, n: int) -> np.ndarray:
    """First ``n`` roots ``lambda_k = beta_k L`` with the hub held fixed, ascending.

    Parameters
    ----------
    beams : BeamSpec
        The beams (cantilever with tip mass and tip rotary inertia).
    n : int
        Number of modes.

    Returns
    -------
    ndarray, shape (n,)
    """
    return _lambdas(_groups(beams), n)


def coupled_frequencies(structure: HubBeamStructure, n: int) -> np.ndarray:
    """First ``n`` flexible natural frequencies of the hub free to rotate (zero control).

    Parameters
    ----------
    structure : HubBeamStructure
        Hub and beams (the beams deform antisymmetrically in unison).
    n : int
        Number of flexible modes; the rigid mode is excluded.

    Returns
    -------
    ndarray, shape (n,)
        ``omega_k`` [rad/s], strictly ascending, to full double precision.
    """
    return lambda_to_omega(coupled_lambdas(structure, n), structure.beams)


def clamped_frequencies(beams: BeamSpec, n: int) -> np.ndarray:
    """First ``n`` natural frequencies with the hub held fixed (cantilever with tip body).

    Parameters
    ----------
    beams : BeamSpec
        The beams.
    n : int
        Number of modes.

    Returns
    -------
    ndarray, shape (n,)
        ``omega_k`` [rad/s], strictly ascending, to full double precision.
    """
    return lambda_to_omega(clamped_lambdas(beams, n), beams)


# ----------------------------------------------------------------------------------------------
# Mode shapes
# ----------------------------------------------------------------------------------------------


def mode_shape(
    lam: float, structure: HubBeamStructure | BeamSpec, x: ArrayLike, derivative: int = 0
) -> tuple[np.ndarray, float]:
    """Mass-normalized mode shape at a characteristic root ``lambda``.

    Parameters
    ----------
    lam : float
        A root ``lambda_k`` (from :func:`coupled_lambdas` or :func:`clamped_lambdas`).
    structure : HubBeamStructure or BeamSpec
        Hub and beams (hub free) or the beams alone (hub held fixed, ``theta = 0``).
    x : array_like
        Radii ``lo <= x <= l`` [m] at which the rotating-frame deflection is evaluated.
    derivative : {0, 1}, optional
        Return the deflection (0) or its slope ``y'(x)`` (1).

    Returns
    -------
    y : ndarray
        Deflection ``y(x)`` of each beam in the rotating frame [m], shaped like ``x``.
    theta : float
        Hub rotation [rad] (0 for the clamped problem).

    Notes
    -----
    The shape is normalized to unit generalized mass,
    ``I_h theta^2 + count (int rho z^2 dx + m z(l)^2 + J z'(l)^2) = 1`` with ``z = y + x theta``
    (for the clamped problem ``count`` times the cantilever's modal mass is one), and signed so
    that the tip deflection ``y(l)`` is non-negative.
    """
    g = _groups(structure)
    beams = _beams_of(structure)
    lam = float(lam)
    if lam <= 0:
        raise ValueError("lambda must be positive")
    L, lo = beams.length, beams.root_radius
    beta = lam / L
    _, _, vt = np.linalg.svd(_matrix(np.array(lam), g))
    v = vt[-1]
    a, t = v[:4], (v[4] if g.coupled else 0.0)
    theta = beta * t

    def basis(u: np.ndarray, k: int) -> np.ndarray:
        """Columns ``d^k phi / du^k`` at ``u``; exponentials below exp(-50) are zero."""
        e1 = np.where(u < _EXP_CUTOFF, np.exp(-np.minimum(u, _EXP_CUTOFF)), 0.0)
        w = lam - u
        e2 = np.where(w < _EXP_CUTOFF, np.exp(-np.minimum(w, _EXP_CUTOFF)), 0.0)
        c, s = np.cos(u), np.sin(u)
        trig = [(c, s), (-s, c), (-c, -s), (s, -c)][k]
        return np.stack([trig[0], trig[1], (-1) ** k * e1, e2], -1)

    def z(xx: np.ndarray, k: int = 0) -> np.ndarray:
        u = np.clip(beta * (xx - lo), 0.0, lam)
        return beta**k * (basis(u, k) @ a)

    # Generalized mass by Gauss-Legendre quadrature (resolves cos^2 of lam / pi half-waves).
    nq = int(lam) + 40
    s, wq = np.polynomial.legendre.leggauss(nq)
    xq = lo + 0.5 * L * (s + 1.0)
    zq = z(xq)
    zl, zpl = float(z(np.array(beams.tip_radius))), float(z(np.array(beams.tip_radius), 1))
    hub = structure.hub_inertia if g.coupled else 0.0
    mass = hub * theta**2 + beams.count * (
        beams.mass_per_length * 0.5 * L * float(wq @ zq**2)
        + beams.tip_mass * zl**2
        + beams.tip_rotary_inertia * zpl**2
    )
    scale = 1.0 / math.sqrt(mass)
    yl = zl - beams.tip_radius * theta
    if yl < 0 or (yl == 0 and theta < 0):
        scale = -scale
    xx = np.asarray(x, dtype=float)
    if derivative not in (0, 1):
        raise ValueError(f"derivative = {derivative!r}: must be 0 or 1")
    y = scale * (z(xx) - xx * theta) if derivative == 0 else scale * (z(xx, 1) - theta)
    return y, scale * theta
