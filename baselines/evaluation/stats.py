"""Confidence intervals, from scipy: Wilson for rates, Student-t for means.

Shared by the tournament's leaderboard, training evaluation and the learned-policy report
(one definition each). All intervals are two-sided at `level` (default 95%).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from scipy import stats as sstats


def wilson(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (scipy's `binomtest`); (0, 1) when n == 0."""
    if n <= 0:
        return (0.0, 1.0)
    ci = sstats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return (max(0.0, float(ci.low)), min(1.0, float(ci.high)))


def t_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): mean +- t_{(1+level)/2, n-1} s / sqrt(n) (the quantile from scipy);
    low = high = nan when n < 2.

    Raises:
        ValueError: for no values.
    """
    n = len(values)
    if n == 0:
        raise ValueError("t_interval needs at least one value")
    mean = math.fsum(values) / n
    if n < 2:
        return mean, math.nan, math.nan
    var = math.fsum((v - mean) ** 2 for v in values) / (n - 1)
    half = float(sstats.t.ppf(0.5 + level / 2, n - 1)) * math.sqrt(var / n)
    return mean, mean - half, mean + half


def mean_ci(values: Sequence[float]) -> tuple[float, float, float]:
    """(mean, low, high) of `t_interval`, nan for no values, degenerate (low = high = mean) for one."""
    x = [float(v) for v in values]
    if not x:
        return (math.nan, math.nan, math.nan)
    if len(x) < 2:
        return (x[0], x[0], x[0])
    return t_interval(x)
