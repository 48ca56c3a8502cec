"""Benchmarks (`hetcov bench`). Each module exposes run(quick=False) -> list of rows
{benchmark, n, method, median_ms, error}; none of them asserts on wall time."""
