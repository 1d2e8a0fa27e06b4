"""`lfilter`: scipy.signal.lfilter for the first-order filters of the controller and the preshaper,
without importing scipy.signal (about 0.8 s of a node's start-up, for two calls).

A filter of at most two coefficients in `b` and in `a` (zero initial state) runs here, with the
operations of scipy's direct form II transposed in the same order (the coefficients divided by
a[0] once, then per sample y = z + b0 x, z = x b1 − y a1), so the results are bit-identical;
test/core/test_first_order.py checks them against scipy. Higher orders go to scipy.signal,
imported on that first call.
"""

from __future__ import annotations

import numpy as np


def lfilter(b, a, x, axis: int = -1) -> np.ndarray:
    """y = `scipy.signal.lfilter(b, a, x, axis=axis)` (zero initial conditions)."""
    b = np.atleast_1d(np.asarray(b, float))
    a = np.atleast_1d(np.asarray(a, float))
    x = np.asarray(x)
    if b.ndim != 1 or a.ndim != 1 or len(b) > 2 or len(a) > 2 or x.dtype.kind != "f" \
            or x.dtype.itemsize != 8 or x.ndim == 0 or a[0] == 0.0:
        from scipy.signal import lfilter as scipy_lfilter

        return scipy_lfilter(b, a, x, axis=axis)
    a0 = float(a[0])
    b0 = float(b[0]) / a0
    b1 = float(b[1]) / a0 if len(b) > 1 else 0.0
    a1 = float(a[1]) / a0 if len(a) > 1 else 0.0
    order = len(a) > 1 or len(b) > 1
    moved = np.moveaxis(x, axis, -1)
    rows = moved.reshape(-1, moved.shape[-1]).tolist()
    out = []
    for row in rows:
        y = []
        z = 0.0
        if order:
            for xn in row:
                yn = z + b0 * xn
                z = xn * b1 - yn * a1
                y.append(yn)
        else:
            y = [xn * b0 for xn in row]
        out.append(y)
    return np.moveaxis(np.array(out, float).reshape(moved.shape), -1, axis)
