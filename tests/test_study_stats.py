"""The statistics of a study point against independent computations (the statistics module, scipy's
t interval) and the cases where they are not defined."""

import math
import statistics

import numpy as np
import pytest
from scipy import stats as st

from hetcov.study.stats import STAT_COLUMNS, describe


@pytest.mark.parametrize("seed, n", [(0, 2), (1, 5), (2, 30), (3, 50)])
def test_describe_against_independent_computations(seed, n):
    x = np.random.default_rng(seed).normal(3.0, 0.7, n).tolist()
    d = describe(x)
    assert d["count"] == n
    assert d["mean"] == pytest.approx(statistics.fmean(x), rel=1e-14)
    assert d["std"] == pytest.approx(statistics.stdev(x), rel=1e-12)
    low, high = st.t.interval(0.95, n - 1, loc=statistics.fmean(x), scale=st.sem(x))
    assert (d["ci95_low"], d["ci95_high"]) == (pytest.approx(low, rel=1e-12), pytest.approx(high, rel=1e-12))
    assert (d["min"], d["max"], d["median"]) == (min(x), max(x), pytest.approx(statistics.median(x), rel=1e-14))
    q = statistics.quantiles(x, n=4, method="inclusive")
    assert (d["q1"], d["q3"]) == (pytest.approx(q[0], rel=1e-13), pytest.approx(q[2], rel=1e-13))


def test_the_interval_of_two_values_by_hand():
    d = describe([1.0, 3.0])                          # mean 2, s = sqrt(2), t(0.975, 1) = 12.7062...
    half = 12.706204736174698 * math.sqrt(2) / math.sqrt(2)
    assert d["ci95_low"] == pytest.approx(2 - half, rel=1e-12) and d["ci95_high"] == pytest.approx(2 + half, rel=1e-12)


def test_missing_values_are_left_out_and_booleans_are_fractions():
    d = describe([1.0, None, float("nan"), 3.0, float("inf"), "text"])
    assert d["count"] == 2 and d["mean"] == 2.0
    assert describe([True, False, True, True])["mean"] == 0.75
    one = describe([4.5])
    assert (one["count"], one["mean"], one["std"], one["ci95_low"], one["min"]) == (1, 4.5, None, None, 4.5)
    empty = describe([])
    assert empty["count"] == 0 and all(empty[k] is None for k in STAT_COLUMNS if k != "count")


def test_identical_values_have_zero_spread():
    d = describe([0.5] * 10)
    assert d["std"] == 0.0 and d["ci95_low"] == d["ci95_high"] == 0.5
