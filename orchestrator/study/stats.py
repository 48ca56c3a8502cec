"""Statistics of a sample of run results: pure numerics, no files.

`describe(values)`: count, mean, sample standard deviation, the 95 % confidence interval of the
mean (Student's t with count - 1 degrees of freedom: mean +- t * std / sqrt(count)), min, median,
max and the quartiles. Values that are missing or not finite are left out (count says how many
remain); booleans count as 0 and 1 (the mean is a fraction).
"""

import math

import numpy as np
from scipy.special import stdtrit

STAT_COLUMNS = ("count", "mean", "std", "ci95_low", "ci95_high", "min", "q1", "median", "q3", "max")


def numeric(values):
    """The finite numbers among `values` as a float array (booleans as 0 / 1)."""
    out = []
    for v in values:
        if isinstance(v, bool):
            out.append(float(v))
        elif isinstance(v, (int, float)) and math.isfinite(v):
            out.append(float(v))
    return np.asarray(out, dtype=float)


def describe(values):
    """{count, mean, std, ci95_low, ci95_high, min, q1, median, q3, max}; None where undefined
    (no values; std and the interval need two)."""
    x = numeric(values)
    n = int(x.size)
    out = dict.fromkeys(STAT_COLUMNS)
    out["count"] = n
    if n == 0:
        return out
    mean = float(np.mean(x))
    q1, median, q3 = (float(v) for v in np.percentile(x, [25, 50, 75]))
    out.update(mean=mean, min=float(x.min()), q1=q1, median=median, q3=q3, max=float(x.max()))
    if n >= 2:
        std = float(np.std(x, ddof=1))
        half = float(stdtrit(n - 1, 0.975)) * std / math.sqrt(n)
        out.update(std=std, ci95_low=mean - half, ci95_high=mean + half)
    return out
