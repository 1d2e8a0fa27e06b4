"""The velocity limit curve of `bounds.Bounds.mvc_and_control` as a compiled kernel.

Per node and per ordered pair of rows (i, j), lo_i <= hi_j multiplied by |a_i| |a_j| reads
P + Q y + R y² >= 0 with y = ṡ (the closed form of `bounds.py`); the MVC is the smallest y
over the pairs where that turns negative, and its control the one s̈ on it (the row of the
binding pair with the larger |a|). The arithmetic is that of the array form, operation for
operation, so both give the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _first_root(P, Q, R, viscous):
    """Smallest y >= 0 where P + Q y + R y² turns negative (inf if never); 0 where P < 0."""
    if P < 0.0:
        return 0.0
    if not viscous:  # y² = P / (-R) where R < 0
        y = math.sqrt(P / -R) if R < 0.0 else math.inf
    else:
        disc = Q * Q - 4.0 * R * P
        if abs(R) <= 1e-14 * (abs(Q) + abs(P) + 1e-300):
            y = -P / Q if Q < 0.0 else math.inf
        elif (R < 0.0) or ((Q < 0.0) and (disc >= 0.0)):
            den = -Q + math.sqrt(max(disc, 0.0))
            y = 2.0 * P / den if den != 0.0 else (math.inf if P > 0.0 else math.nan)
        else:
            y = math.inf
    if math.isnan(y):
        y = math.inf
    return max(y, 0.0)


@njit(cache=True)
def mvc_and_control(a, b, c, d, tmin, tmax):
    """(x_mvc, u*) (m,) from the rows (m, r) of τ_min <= a u + b x + d y + c <= τ_max."""
    m, n = a.shape
    tB = np.empty((m, n))
    tA = np.empty((m, n))
    sgn = np.empty((m, n))
    absa = np.abs(a)
    for k in range(m):
        for r in range(n):
            pos = a[k, r] >= 0.0
            tB[k, r] = tmax[k, r] if pos else tmin[k, r]
            tA[k, r] = tmin[k, r] if pos else tmax[k, r]
            sgn[k, r] = 1.0 if pos else -1.0
    y_lim = np.full(m, np.inf)
    pi = np.zeros(m, np.int64)
    pj = np.zeros(m, np.int64)
    P = np.empty(m)
    Q = np.empty(m)
    R = np.empty(m)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            viscous = False
            for k in range(m):
                wi = absa[k, i] * sgn[k, j]
                wj = absa[k, j] * sgn[k, i]
                P[k] = wi * (tB[k, j] - c[k, j]) - wj * (tA[k, i] - c[k, i])
                Q[k] = -wi * d[k, j] + wj * d[k, i]
                R[k] = -wi * b[k, j] + wj * b[k, i]
                viscous = viscous or Q[k] != 0.0
            for k in range(m):
                y = _first_root(P[k], Q[k], R[k], viscous)
                if y < y_lim[k]:
                    y_lim[k] = y
                    pi[k] = i
                    pj[k] = j
    x = y_lim * y_lim
    u = np.zeros(m)
    for k in range(m):
        if not math.isfinite(x[k]):
            continue
        i, j = pi[k], pj[k]
        yf = math.sqrt(x[k])
        if absa[k, j] >= absa[k, i]:
            row, lim = j, tB[k, j]
        else:
            row, lim = i, tA[k, i]
        r = b[k, row] * x[k] + d[k, row] * yf + c[k, row]
        if a[k, row] != 0.0:
            v = (lim - r) / a[k, row]
            if math.isfinite(v):
                u[k] = v
    return x, u
