"""The Gaussian boundary terms of every (segment, component) pair in one C pass (segment_basis.c),
compiled on first use into hetcov's cache (hetcov.native). Where no C compiler is found, `kernel()` is
None and geometry.moments computes the same terms with numpy."""

import ctypes
from pathlib import Path

import numpy as np

from .. import native

SOURCE = Path(__file__).resolve().parent / "segment_basis.c"
_state = {}


def kernel():
    """The C function, or None (no compiler; the reason is in `unavailable()`)."""
    if "function" not in _state:
        _state["function"], _state["why"] = native.kernel_function(
            "segment-basis", SOURCE, "hc_segment_basis",
            [ctypes.c_size_t] * 2 + [ctypes.c_void_p] * 3 + [ctypes.c_double, ctypes.c_size_t]
            + [ctypes.c_void_p] * 8, ctypes.c_size_t, "compiling the Gaussian segment kernel")
    return _state["function"]


def unavailable():
    kernel()
    return _state["why"]


class Rules:
    """The Gauss-Legendre rules of moments._LINE_RULES packed for the kernel."""

    def __init__(self, rules):
        sizes = [len(x) for x, *_ in rules]
        self.start = np.cumsum([0] + sizes[:-1]).astype(np.int_)
        self.nodes_count = np.array(sizes, dtype=np.int_)
        self.nodes = np.concatenate([x for x, *_ in rules])
        self.weights = np.concatenate([w for _, w, *_ in rules])
        self.tau = np.array([t for *_, t, _ in rules], dtype=float)
        self.alpha = np.array([a for *_, a in rules], dtype=float)
        self.n = len(rules)


def segment_rows(f, segments, means, chol, cutoff, rules):
    """(rows (6, S * K), todo pair indices) from the kernel `f`; chol: (K, 3) l00, l10, l11."""
    seg = np.ascontiguousarray(segments, dtype=float)
    means = np.ascontiguousarray(means, dtype=float)
    chol = np.ascontiguousarray(chol, dtype=float)
    S, K = len(seg), len(means)
    rows = np.empty((6, S * K))
    todo = np.empty(S * K, dtype=np.int_)
    count = f(S, K, seg.ctypes.data, means.ctypes.data, chol.ctypes.data, float(cutoff) ** 2, rules.n,
              rules.start.ctypes.data, rules.nodes_count.ctypes.data, rules.nodes.ctypes.data,
              rules.weights.ctypes.data, rules.tau.ctypes.data, rules.alpha.ctypes.data,
              rows.ctypes.data, todo.ctypes.data)
    return rows, todo[:count]
