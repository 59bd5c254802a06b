"""How sure a Monte Carlo result is: intervals for a fraction and for quantiles.

* :func:`wilson` and :func:`clopper_pearson`: two-sided intervals for a binomial fraction
  ``k / n`` (Clopper-Pearson is exact, i.e. conservative: coverage >= the nominal level for
  every true fraction; Wilson is close to nominal on average and never leaves [0, 1]).
* :func:`quantile_interval`: a distribution-free interval for the ``q``-quantile from order
  statistics: ``[x_(l), x_(u)]`` covers the true quantile of any continuous distribution with
  probability ``P(l <= B < u) >= level``, ``B ~ Binomial(n, q)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["QuantileEstimate", "clopper_pearson", "order_statistic_ranks", "quantile_interval",
           "wilson"]


def _check(k: int, n: int, level: float) -> None:
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n = {n!r}: must be an integer >= 1")
    if not 0 <= k <= n:
        raise ValueError(f"k = {k!r}: must be in [0, n = {n}]")
    if not 0 < level < 1:
        raise ValueError(f"level = {level!r}: must be in (0, 1)")


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial fraction ``k / n`` at confidence ``level``."""
    from scipy.stats import norm

    _check(k, n, level)
    z = float(norm.ppf(0.5 + level / 2))
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # at k = 0 (k = n) the lower (upper) end is exactly 0 (1): centre and half are then equal
    # in exact arithmetic, and their rounded difference must not read 1 - 1e-16 as a bound
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial fraction ``k / n`` at ``level``."""
    from scipy.stats import beta

    _check(k, n, level)
    a = 1 - level
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


@dataclass(frozen=True)
class QuantileEstimate:
    """A sample quantile and its order-statistic interval.

    Attributes
    ----------
    q : float
        The probability (0.95 for p95).
    value : float
        The sample quantile (``inverted_cdf``: the smallest sample with ECDF >= q).
    lo, hi : float
        The interval ``[x_(l), x_(u)]``; ``-inf`` / ``inf`` where ``n`` is too small for an
        order statistic to bound the quantile at this level.
    level : float
        Its confidence level.
    """

    q: float
    value: float
    lo: float
    hi: float
    level: float


def order_statistic_ranks(n: int, q: float, level: float = 0.95) -> tuple[int, int]:
    """1-based ranks ``(l, u)`` with ``P(x_(l) <= xi_q <= x_(u)) >= level`` for ``n`` draws of
    a continuous distribution; ``l = 0`` / ``u = n + 1`` where no order statistic bounds it.

    ``x_(l) <= xi_q`` iff ``B >= l`` and ``x_(u) >= xi_q`` iff ``B <= u - 1``, with
    ``B ~ Binomial(n, q)`` the draws below the quantile: ``l`` is the smallest rank with
    ``F(l) >= a`` (so ``P(B < l) < a``), ``u - 1`` the smallest with ``F(u - 1) >= 1 - a``,
    ``a = (1 - level) / 2``.
    """
    from scipy.stats import binom

    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n = {n!r}: must be an integer >= 1")
    if not 0 < q < 1:
        raise ValueError(f"q = {q!r}: must be in (0, 1)")
    if not 0 < level < 1:
        raise ValueError(f"level = {level!r}: must be in (0, 1)")
    a = (1 - level) / 2
    return int(binom.ppf(a, n, q)), int(binom.ppf(1 - a, n, q)) + 1


def quantile_interval(x: np.ndarray, q: float, level: float = 0.95) -> QuantileEstimate:
    """The ``q``-quantile of the sample ``x`` with a distribution-free interval.

    The interval is ``[x_(l), x_(u)]`` of :func:`order_statistic_ranks` (coverage at least
    ``level`` for a continuous distribution); infinite values (a run that never settles) are
    ordered last, as values larger than any finite one.
    """
    x = np.sort(np.asarray(x, float).ravel())
    n = x.size
    if n == 0:
        raise ValueError("x: an empty sample has no quantile")
    l_, u_ = order_statistic_ranks(n, q, level)
    value = float(x[max(0, math.ceil(q * n) - 1)])
    lo = float(x[l_ - 1]) if l_ >= 1 else -math.inf
    hi = float(x[u_ - 1]) if u_ <= n else math.inf
    return QuantileEstimate(float(q), value, lo, hi, float(level))
