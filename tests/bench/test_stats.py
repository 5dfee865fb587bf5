"""IQM, the stratified bootstrap and the rule of three against hand-computed cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from baselines.bench.stats import Rate, bootstrap, iqm, ratio


@pytest.mark.parametrize("n", range(1, 13))
def test_iqm_is_the_mean_after_cutting_a_quarter_from_each_end(n):
    rng = np.random.default_rng(n)
    x = rng.normal(size=n)
    cut = math.floor(n * 0.25)
    expected = float(np.mean(sorted(x)[cut : n - cut]))  # scipy.stats.trim_mean(x, 0.25)
    assert iqm(x) == pytest.approx(expected)
    assert iqm(list(reversed(x))) == pytest.approx(expected)


def test_iqm_ignores_outliers():
    assert iqm([1, 2, 3, 4, 1000, -1000, 2, 3]) == pytest.approx(2.5)


def test_stratified_bootstrap_keeps_each_stratum_size():
    # two constant strata: every stratified resample pools the same values, so the CI is a point;
    # an unstratified bootstrap of the pooled values would spread
    e = bootstrap([[1.0] * 6, [3.0] * 6], statistic=lambda x: float(np.mean(x)))
    assert (e.value, e.low, e.high, e.n) == (2.0, 2.0, 2.0, 12)


def test_bootstrap_ci_covers_the_estimate_and_is_reproducible():
    x = list(np.random.default_rng(0).exponential(size=40))
    a, b = bootstrap([x]), bootstrap([x])
    assert a == b
    assert a.low <= a.value <= a.high and a.low < a.high


def test_ratio_of_scaled_samples():
    x = [1.0, 2.0, 3.0, 4.0, 5.0]
    e = ratio([2 * v for v in x], x)
    assert e.value == pytest.approx(2.0)
    assert e.low <= 2.0 <= e.high


def test_rule_of_three_for_zero_events_and_wilson_otherwise():
    assert Rate(0, 1000).bounds() == (0.0, 0.003)
    assert "rule of three" in Rate(0, 1000).text()
    low, high = Rate(5, 20).bounds()
    assert low == pytest.approx(0.1119, abs=1e-3) and high == pytest.approx(0.4687, abs=1e-3)
    for events, n in itertools.product(range(5), range(1, 6)):
        if events <= n:
            lo, hi = Rate(events, n).bounds()
            assert 0.0 <= lo <= events / n <= hi <= 1.0
