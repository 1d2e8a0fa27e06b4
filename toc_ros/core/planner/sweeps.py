"""The two phase-plane sweeps as compiled kernels, for any number of constraint rows.

`integrate.optimal_profile` prepares the per-node rows and calls `backward_sweep` (maximum
deceleration from the end, restarting on the velocity limit curve) and `forward_sweep`
(maximum acceleration from the start, spliced onto the backward curve); the scheme is
described there. The kernels hold plain arrays and floats (numba, `cache=True`); errors come
back as a code and the node, which the caller turns into a `PlanningError`.

Rows. Each constraint row r (a joint's torque, or a joint's acceleration) at the end node of
a trapezoidal step bounds the end node's x = ṡ² to [L_r - D_r y + R_r K, H_r - D_r y + R_r K]
with K = x_start ± h u_start and y the end node's ṡ (D = 0 without viscous friction): the
step ends at the smallest upper end, and it exists if every row's lower end lies below it.
The pointwise bounds are β = min_r (PB_r - Q_r x - Dp_r y), α = max_r (PA_r - Q_r x - Dp_r y).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PINNED = 1.0 - 1e-9  # an α-step this close to x* at a singular node arrives pinned by its row
ALPHA_BETA = 0  # switch kinds, as `integrate.SWITCH_KINDS` names them
BETA_ALPHA = 1
# error codes: the node index comes with them
OK = 0
NO_REST_AT_END = 1
SPLICE_STALLS = 2
STALLS = 3


@njit(cache=True)
def _step_end(H, L, D, R, K, x, visc):
    """The largest end x = ṡ² every row admits, and whether every row's lower end admits it.
    With viscous friction the end node's ṡ in the bound is found by 4 fixed-point iterations
    (the map contracts by about h d / (2 a ṡ), below 0.05 on practical grids)."""
    n = H.shape[0]
    y = 0.0
    if visc:
        y = math.sqrt(x)
        for _ in range(4):
            hi = math.inf
            for r in range(n):
                hi = min(hi, H[r] + R[r] * K - D[r] * y)
            y = math.sqrt(hi) if hi > 0.0 else 0.0
    hi = math.inf
    lo = -math.inf
    for r in range(n):
        hi = min(hi, H[r] + R[r] * K - D[r] * y)
        lo = max(lo, L[r] + R[r] * K - D[r] * y)
    return hi, lo <= hi


@njit(cache=True)
def beta_at(PB, Q, D, x):
    """β at one node for x = ṡ²: the largest s̈ every row admits."""
    y = math.sqrt(max(x, 0.0))
    out = math.inf
    for r in range(PB.shape[0]):
        out = min(out, PB[r] - Q[r] * x - D[r] * y)
    return out


@njit(cache=True)
def alpha_at(PA, Q, D, x):
    """α at one node for x = ṡ²: the smallest s̈ every row admits."""
    y = math.sqrt(max(x, 0.0))
    out = -math.inf
    for r in range(PA.shape[0]):
        out = max(out, PA[r] - Q[r] * x - D[r] * y)
    return out


@njit(cache=True)
def backward_sweep(H, L, D, R, visc, h, x_mvc, u_mvc, singular, follow, PB, PA, Q, Dp):
    """Maximum deceleration backward from rest at the end (node N).

    H, L, D, R (N+1, r): the rows of the backward step into each node (node k from cell k);
    h (N,) cell lengths; x_mvc, u_mvc (N+1,): the MVC and its control; singular (N+1,) bool:
    nodes at a dynamic singularity; follow (N+1,) bool: nodes where the MVC is a curve the
    profile may slide along (a joint velocity limit): an α-step that rises above it there
    ends on it instead, with the constant control of the cell's chord, if the torque allows.

    Returns xb (N+1,), the control at each cell's ends (uL, uR (N,)), restart (N+1,) bool
    (nodes where the sweep restarts on the MVC) with the α-step's own (x, u) there before
    the restart (rx, ru), and (error code, node).
    """
    N = h.shape[0]
    xb = np.zeros(N + 1)
    uL = np.zeros(N)
    uR = np.zeros(N)
    restart = np.zeros(N + 1, np.bool_)
    rx = np.zeros(N + 1)
    ru = np.zeros(N + 1)
    x = 0.0
    u = alpha_at(PA[N], Q[N], Dp[N], 0.0)  # α at rest at the end
    for k in range(N - 1, -1, -1):
        hk = h[k]
        m = x_mvc[k]
        Kp = x - hk * u
        hi, feasible = _step_end(H[k], L[k], D[k], R[k], Kp, x, visc)
        if feasible and 0.0 <= hi <= m and (hi < m * PINNED or not singular[k]):
            uR[k] = u
            x = hi
            u = (Kp - hi) / hk
            uL[k] = u
        else:
            slide = (follow[k] and not singular[k] and feasible and hi > m)
            if slide:  # along the velocity limit: the chord from (m, node k) to the end node
                c = (x - m) / (2.0 * hk)
                slide = (alpha_at(PA[k], Q[k], Dp[k], m) <= c <= beta_at(PB[k], Q[k], Dp[k], m)
                         and alpha_at(PA[k + 1], Q[k + 1], Dp[k + 1], x) <= c
                         <= beta_at(PB[k + 1], Q[k + 1], Dp[k + 1], x))
            if slide:
                uL[k] = c
                uR[k] = c
                x = m
                u = c
                xb[k] = x
                continue
            if singular[k]:  # the profile through a dynamic singularity
                if feasible and hi >= 0.0:
                    rx[k], ru[k] = hi, (Kp - hi) / hk
                else:
                    rx[k], ru[k] = math.inf, 0.0
            elif feasible and hi >= 0.0:  # above the MVC (by rounding, or the α-curve rose above it)
                rx[k], ru[k] = hi, (Kp - hi) / hk
            elif Kp > m + hk * u_mvc[k]:  # the α-curve has risen above the MVC
                rx[k], ru[k] = math.inf, 0.0
            else:
                return xb, uL, uR, restart, rx, ru, NO_REST_AT_END, k
            restart[k] = True
            uR[k] = u
            uL[k] = (Kp - hi) / hk if (feasible and hi >= 0.0) else u_mvc[k]
            x = m
            u = u_mvc[k]
        xb[k] = x
    return xb, uL, uR, restart, rx, ru, OK, 0


@njit(cache=True)
def forward_sweep(H, L, D, R, visc, h, s, xb, ubL, ubR, restart, rx, ru, singular, x_mvc, u_mvc,
                  PB, Q, Dp):
    """Maximum acceleration forward from rest at the start, below the backward curve xb.

    H, L, D, R (N+1, r): the rows of the forward step into each node (node k+1 from cell k);
    xb, ubL, ubR, restart, rx, ru: `backward_sweep`'s; PB, Q, Dp: the pointwise β rows.
    Returns x (N+1,), the controls uL, uR (N,), the junctions (J, 9) (see `splice`), the
    switches (S,) s and (S,) kind, the touches (nodes where the profile leaves the MVC) and
    (error code, node).
    """
    N = h.shape[0]
    xf = np.zeros(N + 1)
    uL = np.zeros(N)
    uR = np.zeros(N)
    junctions = np.zeros((N, 9))
    nj = 0
    switch_s = np.zeros(2 * N)
    switch_kind = np.zeros(2 * N, np.int64)
    ns = 0
    touches = np.zeros(N, np.int64)
    nt = 0
    x = 0.0
    u = beta_at(PB[0], Q[0], Dp[0], 0.0)  # β at rest at the start
    on_b = False
    err, where = OK, 0
    for k in range(N):
        if on_b and not restart[k]:  # on an α-arc of x_b: reuse the backward step
            uL[k] = ubL[k]
            uR[k] = ubR[k]
            x = xb[k + 1]
            xf[k + 1] = x
            continue
        if on_b:  # at an MVC node of x_b: leave the MVC, accelerate again (α -> β)
            u = u_mvc[k] if singular[k] else beta_at(PB[k], Q[k], Dp[k], x)
            switch_s[ns] = s[k]
            switch_kind[ns] = ALPHA_BETA
            ns += 1
            touches[nt] = k
            nt += 1
        hk = h[k]
        K = x + hk * u
        hi, feasible = _step_end(H[k + 1], L[k + 1], D[k + 1], R[k + 1], K, x, visc)
        feasible = feasible and hi >= 0.0
        if feasible and hi <= xb[k + 1]:
            uL[k] = u
            u_next = (hi - K) / hk
            uR[k] = u_next
            if singular[k + 1] and hi >= x_mvc[k + 1] * PINNED:  # arrived at x*: go on with u*
                u_next = u_mvc[k + 1]
            x, u = hi, u_next
            on_b = False
        else:
            if feasible:
                ext_x, ext_u = hi, (hi - K) / hk
            else:  # the β-step leaves the admissible region: extend at constant u
                ext_x, ext_u = K + hk * u, u
            if restart[k]:
                xa, ua = rx[k], ru[k]
            else:
                xa, ua = xb[k], ubL[k]
            ok, row = splice(k, hk, x, u, ext_x, ext_u, xa, ua, xb[k + 1], ubR[k])
            if not ok:
                err, where = SPLICE_STALLS, k
                break
            junctions[nj] = row
            nj += 1
            switch_s[ns] = row[1] + s[k]
            switch_kind[ns] = BETA_ALPHA
            ns += 1
            x = xb[k + 1]
            on_b = True
        xf[k + 1] = x
        if x <= 0.0 and k + 1 < N:
            err, where = STALLS, k + 1
            break
    return (xf, uL, uR, junctions[:nj], switch_s[:ns], switch_kind[:ns], touches[:nt], err, where)


@njit(cache=True)
def splice(k, h, x0, u0, xb1, ub1, xa0, ua0, xe1, ue1):
    """Crossing of the β-arc leaving node k with the α-arc arriving at node k+1.

    β-arc: x(σ) = x0 + 2 u0 σ + (ub1 - u0) σ²/h (reaching xb1 at σ = h); α-arc the same from
    (xa0, ua0) to (xe1, ue1). Returns (found, (k, σ_c, x_c, u_β(σ_c), u_α(σ_c), x0, u0, xe1, ue1));
    not found where the β-arc cannot reach the α-arc within the cell.
    """
    row = np.zeros(9)
    if not math.isfinite(xa0):  # the α-step was not defined: extend at constant u
        ua0 = ue1
        xa0 = xe1 - 2.0 * h * ue1
    A = ((ub1 - u0) - (ue1 - ua0)) / h
    B = 2.0 * (u0 - ua0)
    C = x0 - xa0
    if C >= 0.0:
        sig = 0.0
    elif xb1 - xe1 < 0.0:
        return False, row
    else:
        sig = first_root_in(A, B, C, h)
    x_c = xa0 + 2.0 * ua0 * sig + (ue1 - ua0) * sig * sig / h
    row[0] = k
    row[1] = sig
    row[2] = max(x_c, 0.0)
    row[3] = u0 + (ub1 - u0) * sig / h
    row[4] = ua0 + (ue1 - ua0) * sig / h
    row[5] = x0
    row[6] = u0
    row[7] = xe1
    row[8] = ue1
    return True, row


@njit(cache=True)
def first_root_in(A, B, C, h):
    """Smallest root in [0, h] of A σ² + B σ + C, given C < 0 <= A h² + B h + C."""
    best = math.inf
    if abs(A) * h < 1e-12 * (abs(B) + 1e-300):
        if B != 0.0:
            r = -C / B
            if -1e-12 * h <= r <= h * (1 + 1e-12):
                best = r
    else:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (B + math.copysign(sq, B))
            if q != 0.0:
                for r in (q / A, C / q):
                    if -1e-12 * h <= r <= h * (1 + 1e-12) and r < best:
                        best = r
    if best < math.inf:
        return min(max(best, 0.0), h)
    lo, hi = 0.0, h  # numerically awkward: bisection on the sign change
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (A * mid + B) * mid + C < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
