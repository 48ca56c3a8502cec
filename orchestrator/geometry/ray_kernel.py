"""The radial integrals of a Gaussian mixture along rays in one C pass (gaussian_rays.c), compiled on
first use into hetcov's cache (hetcov.native). Where no C compiler is found, `kernel()` is None and
density.gaussian computes the same terms with numpy."""

import ctypes
from pathlib import Path

import numpy as np

from .. import native

SOURCE = Path(__file__).resolve().parent / "gaussian_rays.c"
_state = {}


def kernel():
    """The C function, or None (no compiler; the reason is in `unavailable()`)."""
    if "function" not in _state:
        _state["function"], _state["why"] = native.kernel_function(
            "gaussian-rays", SOURCE, "hc_gaussian_rays",
            [ctypes.c_size_t] * 2 + [ctypes.c_void_p] * 7 + [ctypes.c_double, ctypes.c_size_t]
            + [ctypes.c_void_p] * 3, None, "compiling the Gaussian ray kernel")
    return _state["function"]


def unavailable():
    kernel()
    return _state["why"]


def ray_moments(f, origins, cos, sin, lengths, weights, means, chol, short, nodes, node_weights):
    """(m, 3) from the kernel `f`; chol: (K, 3) l00, l10, l11."""
    arrays = [np.ascontiguousarray(v, dtype=float) for v in
              (origins, cos, sin, lengths, weights, means, chol, nodes, node_weights)]
    o, c, s, R, w, mu, L, x, wt = arrays
    out = np.empty((len(R), 3))
    f(len(R), len(w), o.ctypes.data, c.ctypes.data, s.ctypes.data, R.ctypes.data, w.ctypes.data,
      mu.ctypes.data, L.ctypes.data, float(short), len(x), x.ctypes.data, wt.ctypes.data, out.ctypes.data)
    return out
