"""A reference from a table of torques: piecewise linear between samples, exact integrals.

A torque history measured on hardware or computed by another tool (CSV or NPZ of time and
torque) becomes a :class:`PiecewiseLinearProfile`: linear between the samples, zero before the
first and after the last, its rigid states the exact integrals of that torque. It is accepted as
a rest-to-rest slew only when it ends at rest on the target (:func:`rest_errors`,
:data:`RATE_TOLERANCE`, :data:`ANGLE_TOLERANCE`); the residual within those tolerances (the
sampling's) is then removed exactly by a small smooth torque over the table, zero at its ends
(:func:`at_rest`, reported by the callers), so that the states flown are a true rest-to-rest
slew.
"""

from __future__ import annotations

import bisect
import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from slewopt.problem.units import unit_factor
from slewopt.references.profile import (
    FloatOrArray,
    Profile,
    Segment,
    as_output,
    as_time_array,
    require_positive,
)

__all__ = ["ANGLE_TOLERANCE", "RATE_TOLERANCE", "TIME_COLUMNS", "TORQUE_COLUMNS",
           "PiecewiseLinearProfile", "at_rest", "read_torque_table", "rest_errors"]

RATE_TOLERANCE = 1e-5
"""Largest net angular impulse ``|int u dt|`` of a table, relative to its peak angular momentum
``max |int_0^t u|``, for it to count as ending at rest."""

ANGLE_TOLERANCE = 1e-5
"""Largest miss of the target, ``|theta(tf) - theta_f|``, relative to the slew."""

TIME_COLUMNS = ("t", "time")
"""Names (before any ``[unit]``) a table's time column may have."""

TORQUE_COLUMNS = ("torque", "u", "force")
"""Names a table's torque column may have."""

_HEADER = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[([^\[\]]*)\])?\s*$")


@dataclass(frozen=True)
class PiecewiseLinearProfile(Profile):
    """A torque linear between samples ``(times[k], torques[k])``, zero outside.

    The rigid states are the exact integrals of that torque for ``inertia`` on ``[0, tf]``
    (``tf = times[-1]``) and, from ``tf`` on, the rest state at the angle reached (within
    :data:`ANGLE_TOLERANCE` of ``start + angle`` for a table :func:`rest_errors` accepts).

    Attributes
    ----------
    times : ndarray
        Sample times [s], strictly increasing, ``times[0] >= 0``.
    torques : ndarray
        Torque at each sample [N m].
    inertia : float
        Rigid inertia the states integrate with [kg m^2].
    start : float
        Initial angle [rad].
    name : str
        Label.
    """

    times: np.ndarray
    torques: np.ndarray
    inertia: float
    start: float = 0.0
    name: str = "table"
    tf: float = field(init=False)
    u_max: float = field(init=False)
    angle: float = field(init=False)

    def __post_init__(self) -> None:
        t = np.array(self.times, dtype=float).ravel()
        u = np.array(self.torques, dtype=float).ravel()
        check_table(t, u, "torque table")
        require_positive("inertia", self.inertia)
        t.setflags(write=False)
        u.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "torques", u)
        dt = np.diff(t)
        s = np.diff(u) / dt
        mom = np.concatenate([[0.0], np.cumsum(u[:-1] * dt + 0.5 * s * dt**2)])
        ang = np.concatenate([[0.0], np.cumsum(mom[:-1] * dt + 0.5 * u[:-1] * dt**2
                                               + s * dt**3 / 6.0)])
        object.__setattr__(self, "_knots", (s, mom, ang))
        object.__setattr__(self, "_times_list", t.tolist())
        object.__setattr__(self, "tf", float(t[-1]))
        object.__setattr__(self, "u_max", float(np.max(np.abs(u))))
        object.__setattr__(self, "angle", float(ang[-1] / self.inertia))

    @property
    def net_impulse(self) -> float:
        """``int u dt`` over the table [N m s] (0 for a slew that ends at rest)."""
        return float(self._knots[1][-1])

    @property
    def peak_momentum(self) -> float:
        """``max |int_0^t u|`` [N m s] (at a knot, or where the torque changes sign)."""
        s, mom, _ = self._knots
        u = self.torques
        best = float(np.max(np.abs(mom)))
        k = np.flatnonzero(u[:-1] * u[1:] < 0)  # a sign change inside the interval
        if k.size:
            tau = -u[k] / s[k]
            best = max(best, float(np.max(np.abs(mom[k] + u[k] * tau + 0.5 * s[k] * tau**2))))
        return best

    def segments(self) -> tuple[Segment, ...]:
        t, u = self.times, self.torques
        s = self._knots[0]
        lead = (Segment(0.0, float(t[0]), (0.0,)),) if t[0] > 0 else ()
        return lead + tuple(Segment(float(a), float(b), (float(v), float(k)))
                            for a, b, v, k in zip(t[:-1], t[1:], u[:-1], s, strict=True))

    def _scalar_states(self, t: float) -> tuple[float, float, float]:
        """:meth:`states` at one time, in plain floats (the continuous loop asks per piece)."""
        times = self.times
        if t < times[0]:
            return self.start, 0.0, 0.0
        if t >= self.tf:
            return self.start + self.angle, 0.0, 0.0
        s, mom, ang = self._knots
        i = min(bisect.bisect_right(self._times_list, t) - 1, times.size - 2)
        d = t - float(times[i])
        u, k, h, a = float(self.torques[i]), float(s[i]), float(mom[i]), float(ang[i])
        j = self.inertia
        return (self.start + (a + h * d + 0.5 * u * d**2 + k * d**3 / 6.0) / j,
                (h + u * d + 0.5 * k * d**2) / j, (u + k * d) / j)

    def torque(self, t: ArrayLike) -> FloatOrArray:
        tt, scalar = as_time_array(t)
        inside = (tt >= self.times[0]) & (tt < self.tf)
        out = np.where(inside, np.interp(tt, self.times, self.torques), 0.0)
        return as_output(out, scalar)

    def states(self, t: ArrayLike) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        if isinstance(t, float | int) and not isinstance(t, bool) and math.isfinite(t):
            return self._scalar_states(float(t))
        tt, scalar = as_time_array(t)
        times, u = self.times, self.torques
        s, mom, ang = self._knots
        j = self.inertia
        c = np.clip(tt, times[0], self.tf)
        i = np.clip(np.searchsorted(times, c, side="right") - 1, 0, u.size - 2)
        d = c - times[i]
        acc = (u[i] + s[i] * d) / j
        rate = (mom[i] + u[i] * d + 0.5 * s[i] * d**2) / j
        th = (ang[i] + mom[i] * d + 0.5 * u[i] * d**2 + s[i] * d**3 / 6.0) / j
        before, after = tt < times[0], tt >= self.tf
        acc = np.where(before | after, 0.0, acc)
        rate = np.where(before | after, 0.0, rate)
        th = self.start + np.where(before, 0.0, np.where(after, self.angle, th))
        return as_output(th, scalar), as_output(rate, scalar), as_output(acc, scalar)


def check_table(t: np.ndarray, u: np.ndarray, what: str, row0: int = 1) -> None:
    """Refuse a torque table that is not a finite, strictly increasing history (one line);
    ``row0`` is the row number errors give the first sample (2 below a CSV header)."""
    if t.size != u.size:
        raise ValueError(f"{what}: {t.size} times but {u.size} torques")
    if t.size < 2:
        raise ValueError(f"{what}: {t.size} sample(s); a torque history needs at least 2")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValueError(f"{what}: time {t[bad[0]]:g} at row {bad[0] + row0} is not a finite "
                         "number (times must be finite and strictly increasing)")
    bad = np.flatnonzero(~np.isfinite(u))
    if bad.size:
        raise ValueError(f"{what}: torque {u[bad[0]]:g} at row {bad[0] + row0} (t = {t[bad[0]]:g} "
                         "s) is not a finite number")
    if t[0] < 0:
        raise ValueError(f"{what}: first time {t[0]:g} s is negative; times start at >= 0")
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = bad[0]
        raise ValueError(f"{what}: times are not strictly increasing: row {k + 1 + row0} has t = "
                         f"{t[k + 1]:g} s after {t[k]:g} s")


def _column(names: list[str], allowed: tuple[str, ...]) -> int | None:
    for k, n in enumerate(names):
        if n in allowed:
            return k
    return None


def read_torque_table(path: str | Path, torque_unit: str, *, dimension: str = "torque",
                      what: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and torques [N m] of a CSV or NPZ torque history.

    CSV: a header row naming a time column (``t`` or ``time``) and a torque column (``torque``,
    ``u`` or ``force``), each optionally with its unit in brackets (``time [s]``,
    ``torque [ozf*in]``; default s and ``torque_unit``); other columns are ignored (so a file
    written by :meth:`~slewopt.jobs.reference.SlewReference.save_csv` reads back). NPZ: arrays
    ``t`` (or ``time``) [s] and ``torque`` (or ``u``) in ``torque_unit``.

    Parameters
    ----------
    path : str or Path
        The file.
    torque_unit : str
        Unit of a torque column that names none (the problem's torque unit).
    dimension : str
        ``"torque"``, or ``"force"`` for a translation problem (the input's kind).
    what : str, optional
        How errors name the file (default ``"reference 'PATH'"``).

    Returns
    -------
    t, u : ndarray
        Times [s] and torques [N m] (SI), checked finite and strictly increasing in time.

    Raises
    ------
    ValueError
        One line: unreadable file, no time or torque column, a bad unit, NaN, non-monotone times.
    """
    p = Path(path)
    what = what or f"reference {str(path)!r}"
    if not p.is_file():
        raise ValueError(f"{what}: no such file")
    if p.suffix.lower() == ".npz":
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: np.asarray(z[k]) for k in z.files}
        except (OSError, ValueError) as exc:
            raise ValueError(f"{what}: not a readable NPZ file ({exc})") from None
        kt = next((k for k in TIME_COLUMNS if k in arrays), None)
        ku = next((k for k in ("torque", "u") if k in arrays), None)
        if kt is None:
            raise ValueError(f"{what}: no time array (one of {', '.join(TIME_COLUMNS)}); "
                             f"arrays: {', '.join(arrays) or 'none'}")
        if ku is None:
            raise ValueError(f"{what}: no torque array (torque or u); arrays: "
                             f"{', '.join(arrays)}")
        try:
            t = np.asarray(arrays[kt], float).ravel()
            u = np.asarray(arrays[ku], float).ravel() * unit_factor(torque_unit, dimension,
                                                                     "torque unit")
        except (TypeError, ValueError):
            raise ValueError(f"{what}: the arrays {kt!r} and {ku!r} must be numbers") from None
        check_table(t, u, what)
        return t, u
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{what}: not a readable CSV file ({exc})") from None
    if not rows:
        raise ValueError(f"{what}: empty file; need a header naming a time and a torque column")
    names, units = [], []
    for cell in rows[0]:
        m = _HEADER.match(cell)
        names.append((m.group(1) if m else cell).strip().lower())
        units.append(m.group(2).strip() if m and m.group(2) else None)
    it, iu = _column(names, TIME_COLUMNS), _column(names, TORQUE_COLUMNS)
    header = ", ".join(repr(c) for c in rows[0])
    if it is None:
        raise ValueError(f"{what}: no time column (a header cell named "
                         f"{' or '.join(TIME_COLUMNS)}, e.g. 'time [s]'); header: {header}")
    if iu is None:
        raise ValueError(f"{what}: no torque column (a header cell named "
                         f"{' or '.join(TORQUE_COLUMNS)}); header: {header}")
    try:
        kt = unit_factor(units[it] or "s", "time", f"{what} time column")
        ku = unit_factor(units[iu] or torque_unit, dimension, f"{what} torque column")
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None
    body = rows[1:]
    t = np.empty(len(body))
    u = np.empty(len(body))
    for k, r in enumerate(body):
        try:
            t[k] = float(r[it])
            u[k] = float(r[iu])
        except (IndexError, ValueError):
            raise ValueError(f"{what}: row {k + 2} ({', '.join(r)}): the time and torque must "
                             "be numbers") from None
    t, u = t * kt, u * ku
    check_table(t, u, what, row0=2)
    return t, u


def rest_errors(profile: PiecewiseLinearProfile, angle: float) -> tuple[float, float]:
    """``(net impulse / peak momentum, (angle reached - angle) / |angle|)`` of a table flown on
    its rigid body: both near zero for a slew that ends at rest on the target."""
    peak = profile.peak_momentum
    rate_err = abs(profile.net_impulse) / peak if peak > 0 else math.inf
    return rate_err, (profile.angle - angle) / abs(angle)


def at_rest(profile: PiecewiseLinearProfile, angle: float
            ) -> tuple[PiecewiseLinearProfile, float]:
    """The table plus the smallest smooth correction that brings its rigid body exactly to
    rest at ``start + angle``: ``c1 q + c2 q (2 s - 1)`` at the knots, ``q = s (1 - s)``,
    ``s = (t - t0) / (tf - t0)`` (zero at both ends, so no jump is added; still piecewise
    linear on the same knots), ``c1, c2`` solved exactly from the two conditions.

    Returns
    -------
    profile : PiecewiseLinearProfile
        The corrected table (same name, inertia, start).
    peak : float
        ``max |correction|`` at the knots [N m].
    """
    t, u, j = profile.times, profile.torques, profile.inertia
    sn = (t - t[0]) / (t[-1] - t[0])
    q = sn * (1.0 - sn)
    basis = [q, q * (2.0 * sn - 1.0)]
    parts = [PiecewiseLinearProfile(t, b, j) for b in basis]
    lhs = np.array([[p.net_impulse for p in parts], [j * p.angle for p in parts]])
    rhs = np.array([-profile.net_impulse, j * (angle - profile.angle)])
    c = np.linalg.solve(lhs, rhs)
    du = c[0] * basis[0] + c[1] * basis[1]
    fixed = PiecewiseLinearProfile(t, u + du, j, profile.start, name=profile.name)
    return fixed, float(np.max(np.abs(du)))
