"""Piecewise cubics in numpy: the natural C2 spline through points and the cubic Hermite
interpolant, with their derivatives.

They are scipy.interpolate's `CubicSpline(x, y, bc_type="natural")` and
`CubicHermiteSpline(x, y, dydx)`, the same formulas (the natural spline's slopes from its
tridiagonal system, then the Hermite pieces; test/core/test_spline.py compares both with
scipy's within 1e-12), written here because importing scipy.interpolate takes 1.2 s of CPU on
this 2-core VM (it loads scipy.special, scipy.optimize and scipy.linalg): each node that builds
a path paid it at every start of the node graph.
"""

from __future__ import annotations

import numpy as np


class PiecewiseCubic:
    """y(x) = c0 + c1 d + c2 d² + c3 d³ on [x_i, x_i+1], d = x − x_i; the first and the last
    piece extend beyond the knots.

    x : knots (k,), increasing; coefficients (4, k − 1, ...) ordered c3, c2, c1, c0 (scipy's
    `PPoly` layout), the trailing axes those of the values.
    """

    def __init__(self, x, coefficients):
        self.x = np.asarray(x, float)
        self.c = np.asarray(coefficients, float)
        # the piece of a point is the number of inner knots at or below it: the end pieces
        # extend, with no clip (np.clip costs 5-9 µs a call, more than the search)
        self._inner = self.x[1:-1].copy()

    def __call__(self, x) -> np.ndarray:
        """Values at x (any shape): (x.shape + the values' shape)."""
        x = np.asarray(x, float)
        i = np.searchsorted(self._inner, x, side="right")
        d = (x - self.x[i]).reshape(x.shape + (1,) * (self.c.ndim - 2))
        c3, c2, c1, c0 = self.c[:, i]
        return ((c3 * d + c2) * d + c1) * d + c0

    def derivative(self, nu: int = 1) -> PiecewiseCubic:
        """The `nu`-th derivative, as a piecewise cubic (leading coefficients zero)."""
        c = self.c
        for _ in range(nu):
            c = np.stack([np.zeros_like(c[0]), 3.0 * c[0], 2.0 * c[1], c[2]])
        return PiecewiseCubic(self.x, c)


def hermite(x, y, dydx) -> PiecewiseCubic:
    """The cubic through the values y (k, ...) with the slopes dydx (k, ...) at the knots x (k,)."""
    x, y, m = (np.asarray(v, float) for v in (x, y, dydx))
    h = np.diff(x).reshape((-1,) + (1,) * (y.ndim - 1))
    slope = np.diff(y, axis=0) / h
    t = (m[:-1] + m[1:] - 2.0 * slope) / h
    return PiecewiseCubic(x, np.stack([t / h, (slope - m[:-1]) / h - t, m[:-1], y[:-1]]))


def natural_spline(x, y) -> PiecewiseCubic:
    """The C2 cubic spline through y (k, ...) at the knots x (k,), k ≥ 2, with zero second
    derivative at both ends.

    Its slopes s solve the tridiagonal system (Thomas' algorithm; the matrix is diagonally
    dominant) 2 s_0 + s_1 = 3 δ_0, h_i s_i−1 + 2 (h_i−1 + h_i) s_i + h_i−1 s_i+1 =
    3 (h_i δ_i−1 + h_i−1 δ_i), s_k−2 + 2 s_k−1 = 3 δ_k−2, with h_i = x_i+1 − x_i and δ_i the
    chord slopes.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    k = len(x)
    if k < 2 or y.shape[0] != k or not np.all(np.diff(x) > 0.0):
        raise ValueError(f"natural_spline: expected k >= 2 increasing knots and k values, got "
                         f"{x.shape} knots and values of shape {y.shape}")
    h = np.diff(x)
    hb = h.reshape((-1,) + (1,) * (y.ndim - 1))
    delta = np.diff(y, axis=0) / hb
    # rows i = 0 .. k−1: sub[i] s_i−1 + diag[i] s_i + sup[i] s_i+1 = rhs[i]
    sub = [0.0, *h[1:].tolist(), 1.0]
    diag = [2.0, *(2.0 * (h[:-1] + h[1:])).tolist(), 2.0]
    sup = [1.0, *h[:-1].tolist(), 0.0]
    rhs = np.empty_like(y)
    rhs[0], rhs[-1] = 3.0 * delta[0], 3.0 * delta[-1]
    rhs[1:-1] = 3.0 * (hb[1:] * delta[:-1] + hb[:-1] * delta[1:])
    r = rhs.reshape(k, -1).tolist()  # rows of Python floats: k small steps, each cheap
    for i in range(1, k):  # forward elimination
        w = sub[i] / diag[i - 1]
        diag[i] -= w * sup[i - 1]
        r[i] = [a - w * b for a, b in zip(r[i], r[i - 1])]
    r[-1] = [a / diag[-1] for a in r[-1]]
    for i in range(k - 2, -1, -1):  # back substitution: r becomes the slopes
        r[i] = [(a - sup[i] * b) / diag[i] for a, b in zip(r[i], r[i + 1])]
    return hermite(x, y, np.reshape(r, y.shape))
