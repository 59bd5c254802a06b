"""Which plant draws fail: the weakest corner of the uncertainty box, in words.

For each factor of the draws (stiffness, tip mass, hub inertia, friction), the Spearman rank
correlation of failure (0/1) against the factor says whether failures sit at its low or high end
and how strongly (with its p-value). A factor drives the failures when the correlation is
significant (``p < alpha``) and at least ``min_rho`` in size; its threshold is the factor value
that ``coverage`` of the failing draws lie beyond (below it for a low-end driver). The sentence
names the drivers, strongest first, with their thresholds and the failure rate inside the
region they bound against outside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slewopt.design.robust import FACTOR_NAMES

__all__ = ["FailureDriver", "FailureReport", "failure_drivers"]


@dataclass(frozen=True)
class FailureDriver:
    """One factor's relation to failure.

    Attributes
    ----------
    factor : str
        Its name.
    rho : float
        Spearman rank correlation of failure against the factor (> 0: high values fail).
    p_value : float
        Two-sided p-value of ``rho``.
    end : str
        ``"low"`` or ``"high"``: where the failures are.
    threshold : float
        The factor value ``coverage`` of the failing draws lie beyond.
    """

    factor: str
    rho: float
    p_value: float
    end: str
    threshold: float


@dataclass(frozen=True)
class FailureReport:
    """The drivers of failure over a set of draws.

    Attributes
    ----------
    draws, failures : int
        Draws, and how many fail.
    drivers : tuple of FailureDriver
        The significant drivers, strongest first.
    factors : tuple of FailureDriver
        Every factor's correlation (drivers or not), in the input order.
    rate_inside, rate_outside : float
        Failure rate of the draws inside the region the drivers bound (every driver beyond its
        threshold) and outside it (``nan`` when a side is empty or there is no driver).
    sentence : str
        The weakest corner in words.
    """

    draws: int
    failures: int
    drivers: tuple[FailureDriver, ...]
    factors: tuple[FailureDriver, ...]
    rate_inside: float
    rate_outside: float
    sentence: str

    def to_dict(self) -> dict:
        """Plain values (for ``--json``)."""
        return {"draws": self.draws, "failures": self.failures, "sentence": self.sentence,
                "rate_inside": self.rate_inside, "rate_outside": self.rate_outside,
                "factors": [{"factor": d.factor, "rho": d.rho, "p_value": d.p_value,
                             "end": d.end, "threshold": d.threshold,
                             "driver": d in self.drivers} for d in self.factors]}


def failure_drivers(factors: np.ndarray, failed: np.ndarray, *,
                    names: tuple[str, ...] = FACTOR_NAMES, alpha: float = 0.01,
                    min_rho: float = 0.1, coverage: float = 0.9) -> FailureReport:
    """Which factors the failing draws share (see the module's description).

    Parameters
    ----------
    factors : ndarray, shape (draws, n_factors)
        Each draw's factors.
    failed : ndarray of bool, shape (draws,)
        Whether each draw fails.
    names : tuple of str
        The factors' names.
    alpha : float
        Significance level of a driver's correlation.
    min_rho : float
        Smallest ``|rho|`` of a driver.
    coverage : float
        Fraction of the failing draws a driver's threshold keeps on its side.
    """
    import scipy.stats

    f = np.asarray(factors, float)
    bad = np.asarray(failed, bool)
    if f.ndim != 2 or f.shape[0] != bad.size or f.shape[1] != len(names):
        raise ValueError(f"factors {f.shape} and failed {bad.shape}: need (draws, "
                         f"{len(names)}) and (draws,)")
    n, k = bad.size, int(bad.sum())
    if k == 0 or k == n:
        what = "no draw fails" if k == 0 else "every draw fails"
        return FailureReport(n, k, (), (), float("nan"), float("nan"), what)
    rows = []
    for j, name in enumerate(names):
        col = f[:, j]
        if np.ptp(col) == 0:  # a factor without spread cannot explain anything
            rows.append(FailureDriver(name, 0.0, 1.0, "high", float(col[0])))
            continue
        rho, p = scipy.stats.spearmanr(col, bad.astype(float))
        end = "high" if rho > 0 else "low"
        fail_vals = col[bad]
        t = float(np.quantile(fail_vals, 1 - coverage if end == "high" else coverage))
        rows.append(FailureDriver(name, float(rho), float(p), end, t))
    drivers = tuple(sorted((d for d in rows if d.p_value < alpha and abs(d.rho) >= min_rho),
                           key=lambda d: -abs(d.rho)))
    pct = 100 * k / n
    if not drivers:
        return FailureReport(n, k, drivers, tuple(rows), float("nan"), float("nan"),
                             f"{pct:.1f} % of draws fail, with no factor of the box "
                             "significantly behind it (noise, or a combination)")
    inside = np.ones(n, bool)
    for d in drivers:
        col = f[:, names.index(d.factor)]
        inside &= col >= d.threshold if d.end == "high" else col <= d.threshold
    r_in = float(bad[inside].mean()) if inside.any() else float("nan")
    r_out = float(bad[~inside].mean()) if (~inside).any() else float("nan")
    parts = [f"{d.factor.replace('_', ' ')} {d.end} (factor {'>' if d.end == 'high' else '<'} "
             f"{d.threshold:.3g}, rho {d.rho:+.2f})" for d in drivers]
    rates = (f": {100 * r_in:.0f} % fail there against {100 * r_out:.0f} % elsewhere"
             if np.isfinite(r_in) and np.isfinite(r_out) else "")
    sentence = f"{pct:.1f} % of draws fail, mostly when " + " and ".join(parts) + rates
    return FailureReport(n, k, drivers, tuple(rows), r_in, r_out, sentence)
