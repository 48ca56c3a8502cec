"""Timing helpers shared by the benchmarks."""

import time

import numpy as np


def median_ms(fn, repeat=7, min_time=0.05):
    """Median wall time of fn() in milliseconds, each sample looping until min_time has passed."""
    fn()
    samples = []
    for _ in range(repeat):
        loops, start = 0, time.perf_counter()
        while True:
            fn()
            loops += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_time:
                break
        samples.append(elapsed / loops * 1e3)
    return float(np.median(samples))


def row(benchmark, n, method, median, error=None, **extra):
    return {"benchmark": benchmark, "n": n, "method": method, "median_ms": median,
            "error": error, **extra}
