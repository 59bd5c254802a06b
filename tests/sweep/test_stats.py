"""Intervals of the sweep statistics: closed forms, and coverage at the nominal rate over
repeated synthetic draws (Monte Carlo) and exactly (summed over the binomial law)."""

import math

import numpy as np
import pytest
from scipy.stats import binom, norm

from slewopt.sweep.stats import (
    clopper_pearson,
    order_statistic_ranks,
    quantile_interval,
    wilson,
)

LEVEL = 0.95


def test_closed_forms_at_the_edges():
    n, z = 40, norm.ppf(0.975)
    # k = 0: Wilson's upper end is z^2 / (n + z^2); Clopper-Pearson's is 1 - (a/2)^(1/n)
    assert wilson(0, n) == pytest.approx((0.0, z * z / (n + z * z)), abs=1e-15)
    # k = n mirrors k = 0; the ends that are exactly 0 and 1 read so for any n (not 1 - 1e-16)
    for m in (1, 7, 1000, 100_000):
        assert wilson(m, m)[1] == 1.0 and wilson(0, m)[0] == 0.0
    assert wilson(n, n) == pytest.approx((n / (n + z * z), 1.0), abs=1e-15)
    assert clopper_pearson(0, n) == pytest.approx((0.0, 1 - 0.025 ** (1 / n)), rel=1e-12)
    assert clopper_pearson(n, n) == pytest.approx((0.025 ** (1 / n), 1.0), rel=1e-12)
    lo, hi = wilson(n // 2, n)
    assert lo + hi == pytest.approx(1.0, abs=1e-15)  # symmetric about 1/2
    # the exact interval's ends are where the binomial tails equal a/2
    lo, hi = clopper_pearson(7, n)
    assert binom.sf(6, n, lo) == pytest.approx(0.025, rel=1e-9)
    assert binom.cdf(7, n, hi) == pytest.approx(0.025, rel=1e-9)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="k = 5"):
        wilson(5, 4)
    with pytest.raises(ValueError, match="n = 0"):
        clopper_pearson(0, 0)
    with pytest.raises(ValueError, match="level"):
        wilson(1, 4, level=1.0)


def _intervals(interval, n: int) -> np.ndarray:
    return np.array([interval(k, n, LEVEL) for k in range(n + 1)])


def _exact_coverage(ends: np.ndarray, p: float) -> float:
    n = len(ends) - 1
    inside = (ends[:, 0] <= p) & (p <= ends[:, 1])
    return float(np.sum(binom.pmf(np.arange(n + 1), n, p)[inside]))


N = 200
ENDS = {}


@pytest.mark.parametrize("p", [0.003, 0.05, 0.5, 0.9, 0.99])
def test_fraction_intervals_cover_a_known_fraction(p):
    if not ENDS:
        ENDS.update(wilson=_intervals(wilson, N), cp=_intervals(clopper_pearson, N))
    reps = 4000
    k = np.random.default_rng(11).binomial(N, p, size=reps)
    w, cp = ENDS["wilson"][k], ENDS["cp"][k]
    cover_w = np.mean((w[:, 0] <= p) & (p <= w[:, 1]))
    cover_cp = np.mean((cp[:, 0] <= p) & (p <= cp[:, 1]))
    se = math.sqrt(LEVEL * (1 - LEVEL) / reps)  # ~0.0034
    # Clopper-Pearson is exact: never below the nominal level (up to sampling noise)
    assert cover_cp >= LEVEL - 3 * se
    assert _exact_coverage(ENDS["cp"], p) >= LEVEL
    # Wilson: near nominal (its exact coverage oscillates either side of it, most for rare
    # events: 0.98 at p = 0.003 here); a 90 % interval would be far off
    assert abs(cover_w - LEVEL) < 0.04
    assert abs(_exact_coverage(ENDS["wilson"], p) - LEVEL) < 0.04


def test_a_wrong_interval_would_fail_the_coverage_check():
    # a normal-approximation interval at a rare event undercovers badly: the check sees it
    def wald(k, n, level):
        p = k / n
        h = norm.ppf(0.5 + level / 2) * math.sqrt(p * (1 - p) / n)
        return p - h, p + h

    assert _exact_coverage(_intervals(wald, N), 0.003) < 0.9


@pytest.mark.parametrize("q", [0.5, 0.95, 0.99])
def test_quantile_intervals_cover_the_true_quantile(q):
    n, reps = 400, 4000
    xs = np.sort(np.random.default_rng(5).exponential(size=(reps, n)), axis=1)
    truth = -math.log(1 - q)  # quantile of Exp(1)
    lo, hi = order_statistic_ranks(n, q, LEVEL)
    assert 1 <= lo < hi <= n  # n = 400 is enough for both ends at p99
    cover = np.mean((xs[:, lo - 1] <= truth) & (truth <= xs[:, hi - 1]))
    se = math.sqrt(LEVEL * (1 - LEVEL) / reps)
    assert cover >= LEVEL - 3 * se
    # exactly: P(lo <= B <= hi - 1) for B ~ Bin(n, q)
    assert binom.cdf(hi - 1, n, q) - binom.cdf(lo - 1, n, q) >= LEVEL
    # the interval of one sample is those order statistics; its point estimate the
    # inverted-CDF sample quantile (as slewopt.design.validate)
    rng = np.random.default_rng(1)
    row = rng.permutation(xs[0])
    e = quantile_interval(row, q)
    assert (e.lo, e.hi) == (xs[0, lo - 1], xs[0, hi - 1])
    assert e.value == np.percentile(row, 100 * q, method="inverted_cdf")


def test_quantile_interval_order_statistics_by_hand():
    # n = 10, q = 0.5, level 0.95: B ~ Bin(10, 1/2); P(B <= 1) = 11/1024 <= 0.025 < P(B <= 2)
    # so l = 2, and u = 9 (P(B >= 9) = 11/1024): [x_(2), x_(9)], coverage 1 - 22/1024
    x = np.arange(10.0, 0.0, -1.0)  # unsorted on purpose: 1..10
    e = quantile_interval(x, 0.5)
    assert (e.lo, e.value, e.hi) == (2.0, 5.0, 9.0)
    # too few draws to bound a p99.9 from above: the interval says so
    assert quantile_interval(x, 0.999).hi == math.inf
