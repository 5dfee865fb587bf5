"""Aggregates as the reporting practice asks: interquartile means with stratified-bootstrap 95 %
confidence intervals, rates with the rule of three when nothing happened.

The bootstrap draws from its own generator with a fixed seed, so a report is reproducible.
Strata are the groups whose sizes are kept when resampling (one stratum per scene when an
aggregate spans several scenes, as in rliable: a resample never trades one scene's episodes
for another's).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

BOOTSTRAP = 2000
SEED = 20261216


def iqm(values: Sequence[float] | NDArray[np.float64]) -> float:
    """The interquartile mean: the mean of the middle half (``scipy.stats.trim_mean(x, 0.25)``:
    ``floor(n / 4)`` values cut from each end)."""
    x = np.sort(np.asarray(values, dtype=np.float64))
    n = len(x)
    if n == 0:
        raise ValueError("iqm of no values")
    cut = n // 4
    return float(x[cut : n - cut].mean())


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float
    n: int

    def text(self, digits: int = 1) -> str:
        if math.isnan(self.value):
            return "n/a"
        return f"{self.value:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def bootstrap(
    strata: Sequence[Sequence[float]],
    statistic: Callable[[NDArray[np.float64]], float] = iqm,
    reps: int = BOOTSTRAP,
    seed: int = SEED,
) -> Estimate:
    """``statistic`` of the pooled values, with a stratified-bootstrap percentile 95 % CI."""
    groups = [np.asarray(s, dtype=np.float64) for s in strata if len(s)]
    n = sum(len(s) for s in groups)
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    pooled = np.concatenate(groups)
    value = statistic(pooled)
    rng = np.random.default_rng(seed)
    draws = np.empty(reps)
    for i in range(reps):
        sample = np.concatenate([s[rng.integers(0, len(s), len(s))] for s in groups])
        draws[i] = statistic(sample)
    low, high = np.percentile(draws, [2.5, 97.5])
    return Estimate(value, float(low), float(high), n)


def ratio(
    top: Sequence[float], bottom: Sequence[float], reps: int = BOOTSTRAP, seed: int = SEED
) -> Estimate:
    """IQM(top) / IQM(bottom) with a bootstrap CI, each sample resampled on its own."""
    a, b = np.asarray(top, dtype=np.float64), np.asarray(bottom, dtype=np.float64)
    if not len(a) or not len(b):
        return Estimate(math.nan, math.nan, math.nan, 0)
    rng = np.random.default_rng(seed)
    draws = np.empty(reps)
    for i in range(reps):
        draws[i] = iqm(a[rng.integers(0, len(a), len(a))]) / iqm(b[rng.integers(0, len(b), len(b))])
    low, high = np.percentile(draws, [2.5, 97.5])
    return Estimate(iqm(a) / iqm(b), float(low), float(high), len(a) + len(b))


@dataclass(frozen=True)
class Rate:
    events: int
    n: int

    @property
    def value(self) -> float:
        return self.events / self.n if self.n else math.nan

    def bounds(self) -> tuple[float, float]:
        """95 %: the rule of three (0, 3/n) for no events, else Wilson's score interval."""
        if self.n == 0:
            return math.nan, math.nan
        if self.events == 0:
            return 0.0, min(1.0, 3.0 / self.n)
        z, n, p = 1.959964, self.n, self.value
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        high = 1.0 if self.events == n else min(1.0, centre + half)  # exact at p = 1
        return max(0.0, centre - half), high

    def text(self) -> str:
        if self.n == 0:
            return "n/a"
        low, high = self.bounds()
        if self.events == 0:
            return f"0/{self.n} (< {high:.2%}, rule of three)"
        return f"{self.events}/{self.n} ({self.value:.1%} [{low:.1%}, {high:.1%}])"
