"""Phase-plane integration on the grid: maximum deceleration backward, maximum acceleration
forward, spliced where they cross.

Scheme. In x = ṡ² the dynamics are dx/ds = 2u. One grid step uses the trapezoidal rule
x_k+1 = x_k + h (u_k + u_k+1) with u_k, u_k+1 the pointwise controls at the two nodes, so the
profile is second-order accurate. The step is implicit in the end node's control; since each
joint's torque is affine in (u, x), the implicit step has a closed form: with u_k+1 =
(x - K)/h the torque rows at the end node are linear in x and bound it to an interval,
whose upper end is the maximum-acceleration (forward) or maximum-deceleration (backward)
step. The rows are used in torque form (no division by a_i), so the step stays exact at a
dynamic singularity (a_i = 0), where the row reduces to the bound x <= x*. The viscous term
d_i ṡ is handled by a short fixed-point iteration on ṡ at the end node.

Structure. The backward sweep from the end at rest integrates α; wherever the α-curve would
rise above the velocity limit curve (MVC) it restarts from the MVC node, so x_b is the lower
envelope of the α-curves from the end and from every MVC point - among them the tangent,
discontinuity and singular switching points, which are the only restarts the optimum uses.
The forward sweep from the start at rest integrates β while it stays below x_b; where it
would cross x_b the two arcs are spliced at the exact crossing inside the cell (each arc is
quadratic in s there), and it follows x_b until an MVC node lets it accelerate again
(α -> β at a switching point). Cells of x_b are backward α-steps and are reused as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import PlanningError

_BIG = 1e300
_EPS_E = 1e-300
_PINNED = 1.0 - 1e-9  # an α-step this close to x* at a singular node arrives pinned by row i


@dataclass
class Profile:
    """Result of the two sweeps on a grid of N cells."""

    x: np.ndarray          # (N+1,) ṡ² at the nodes
    u_left: np.ndarray     # (N,) control at the left node of each cell (m/s²)
    u_right: np.ndarray    # (N,) control at the right node
    junctions: list = field(default_factory=list)  # see _splice; these cells are split in `pieces`
    restarts: list = field(default_factory=list)  # nodes where x_b restarts on the MVC
    switches: list = field(default_factory=list)  # (s, "alpha->beta" | "beta->alpha")
    touches: list = field(default_factory=list)  # nodes where the profile leaves the MVC (α -> β)


def _pad2(v):
    """Pad a one-joint array (m, 1) to two joints with a joint that never binds."""
    return v if v.shape[1] == 2 else np.concatenate([v, np.zeros_like(v)], axis=1)


def _step_rows(bounds, h_cells, forward: bool):
    """Per-node coefficients of the implicit step's bounds on the end node's x.

    Row (joint i, side) at the end node with u = (x - K)/h (forward) or u = (K - x)/h
    (backward) reads e x <= C - h d y ± a K with e = a ± h b. Returns arrays (m, 2) Hc, Lc,
    Dy, R so that joint i bounds x to [Lc - Dy y + R K, Hc - Dy y + R K].
    """
    a, b, d = bounds.a, bounds.b, bounds.d
    # the step into node j comes from cell j-1 (forward) or cell j (backward)
    h = (np.concatenate([h_cells[:1], h_cells]) if forward else np.concatenate([h_cells, h_cells[-1:]]))
    h = h[:, None]
    e = a + h * b if forward else h * b - a
    e = np.where(np.abs(e) < _EPS_E, np.where(e >= 0, _EPS_E, -_EPS_E), e)
    cu = h * (bounds.tmax - bounds.c)
    cl = h * (bounds.tmin - bounds.c)
    pos = e > 0
    Hc = np.where(pos, cu, cl) / e
    Lc = np.where(pos, cl, cu) / e
    Dy = h * d / e
    R = (a if forward else -a) / e
    if a.shape[1] == 1:  # a second joint that never binds
        Hc = np.concatenate([Hc, np.full_like(Hc, _BIG)], axis=1)
        Lc = np.concatenate([Lc, np.full_like(Lc, -_BIG)], axis=1)
        Dy, R = _pad2(Dy), _pad2(R)
    return Hc, Lc, Dy, R


def _point_rows(bounds):
    """Per-node arrays (m, 2) for the pointwise bounds: β = min_i(PB - Q x - D y), α = max_i(PA - ...)."""
    pos = bounds.a >= 0.0
    a = np.where(np.abs(bounds.a) < _EPS_E, np.where(pos, _EPS_E, -_EPS_E), bounds.a)
    tB = np.where(pos, bounds.tmax, bounds.tmin) - bounds.c
    tA = np.where(pos, bounds.tmin, bounds.tmax) - bounds.c
    PB, PA, Q, D = tB / a, tA / a, bounds.b / a, bounds.d / a
    if a.shape[1] == 1:
        PB = np.concatenate([PB, np.full_like(PB, _BIG)], axis=1)
        PA = np.concatenate([PA, np.full_like(PA, -_BIG)], axis=1)
        Q, D = _pad2(Q), _pad2(D)
    return PB, PA, Q, D


def _rows(visc, Hc, Lc, Dy, R, *extra):
    """One row of plain floats per node for the loop: (H0, L0, [D0,] R0, H1, L1, [D1,] R1, *extra),
    the D columns only with viscous friction."""
    if visc:
        cols = [Hc[:, 0], Lc[:, 0], Dy[:, 0], R[:, 0], Hc[:, 1], Lc[:, 1], Dy[:, 1], R[:, 1]]
    else:
        cols = [Hc[:, 0], Lc[:, 0], R[:, 0], Hc[:, 1], Lc[:, 1], R[:, 1]]
    return np.column_stack(cols + list(extra)).tolist()


def _solve_y(hi0, hi1, D0, D1, y):
    """Fixed point of the viscous term: the end node's ṡ in the bound it sets (4 iterations;
    the map contracts by about h d / (2 a ṡ), below 0.05 on practical grids)."""
    for _ in range(4):
        hi = min(hi0 - D0 * y, hi1 - D1 * y)
        y = math.sqrt(hi) if hi > 0.0 else 0.0
    return y


def _step_end(H0, L0, D0, R0, H1, L1, D1, R1, K, x, visc):
    """End of one trapezoidal step from speed² `x` with K = x ± h u: the largest end speed²
    both joints' bounds admit, and whether the other joint's lower bound admits it too (each
    joint's own interval is never empty, L < H, so only the other joint's can cut)."""
    hi0 = H0 + R0 * K
    hi1 = H1 + R1 * K
    if visc:
        y = _solve_y(hi0, hi1, D0, D1, math.sqrt(x))
        hi0, hi1, L0, L1 = hi0 - D0 * y, hi1 - D1 * y, L0 - D0 * y, L1 - D1 * y
    if hi0 < hi1:
        return hi0, L1 + R1 * K <= hi0
    return hi1, L0 + R0 * K <= hi1


def optimal_profile(bounds, h_cells: np.ndarray, x_mvc: np.ndarray, u_mvc: np.ndarray,
                    singular=()) -> Profile:
    """Backward and forward sweeps (rest to rest) on a grid with cell lengths h_cells (N,).

    bounds: `Bounds` at the N + 1 nodes; x_mvc, u_mvc: MVC and the control on it per node.
    singular: nodes at a dynamic singularity (some a_i = 0 there, u_mvc the profile's control
    through it): the backward sweep restarts there from (x_mvc, u_mvc) whenever its α-step
    arrives pinned to x* by row i (every α-curve with joint i at its limit passes through
    x*, all but one with s̈ unbounded), and the forward sweep leaves there with u_mvc rather
    than with β, which is degenerate at a_i = 0 (and so does a β-step that arrives there pinned).
    Raises PlanningError where the motion must stop or cannot continue.
    """
    s = bounds.s
    N = len(s) - 1
    visc = bounds.viscous
    hn = np.concatenate([h_cells, h_cells[-1:]])
    back = _rows(visc, *_step_rows(bounds, h_cells, forward=False), hn, x_mvc, u_mvc)
    fwd = _rows(visc, *_step_rows(bounds, h_cells, forward=True))
    PB, PA, Q, D = _point_rows(bounds)
    D0 = D1 = 0.0
    singular = set(singular)

    # ---------------------------------------------------------------- backward sweep (α)
    xb = [0.0] * (N + 1)
    ub = [0.0] * (N + 1)
    restarts = {}  # node -> the α-step's own (x, u) there before the restart on the MVC
    x = 0.0
    u = float(max(PA[N]))  # α at rest at the end
    ub[N] = u
    k = N
    for row in reversed(back[:N]):
        k -= 1
        if visc:
            H0, L0, D0, R0, H1, L1, D1, R1, h, m, um = row
        else:
            H0, L0, R0, H1, L1, R1, h, m, um = row
        Kp = x - h * u
        hi, feasible = _step_end(H0, L0, D0, R0, H1, L1, D1, R1, Kp, x, visc)
        if feasible and 0.0 <= hi <= m and (hi < m * _PINNED or k not in singular):
            x = hi
            u = (Kp - hi) / h
        else:
            if k in singular:  # the profile through a dynamic singularity
                restarts[k] = (hi, (Kp - hi) / h) if feasible and hi >= 0.0 else (math.inf, 0.0)
            elif feasible and hi >= 0.0:  # above the MVC by rounding only
                restarts[k] = (hi, (Kp - hi) / h)
            elif Kp > m + h * um:  # the α-curve has risen above the MVC
                restarts[k] = (math.inf, 0.0)
            else:
                raise PlanningError(
                    f"the motion cannot come to rest at the end: maximum deceleration backward from "
                    f"the end falls to zero speed at s={s[k]:.4f} m (the limits cannot decelerate "
                    f"the arm there)")
            x, u = m, um
        xb[k] = x
        ub[k] = u

    # ---------------------------------------------------------------- forward sweep (β)
    xf = [0.0] * (N + 1)
    uL = [0.0] * N
    uR = [0.0] * N
    junctions = []
    switches = []
    touches = []
    x = 0.0
    u = float(min(PB[0]))  # β at rest at the start
    hs = h_cells.tolist()
    um_nodes, xm_nodes = (u_mvc.tolist(), x_mvc.tolist()) if singular else (None, None)
    on_b = False
    for k in range(N):
        if on_b and k not in restarts:  # on an α-arc of x_b: reuse the backward step
            uL[k] = ub[k]
            uR[k] = ub[k + 1]
            x = xb[k + 1]
            xf[k + 1] = x
            continue
        if on_b:  # at an MVC node of x_b: leave the MVC, accelerate again (α -> β)
            u = um_nodes[k] if k in singular else float(np.min(PB[k] - Q[k] * x - D[k] * math.sqrt(x)))
            switches.append((float(s[k]), "alpha->beta"))
            touches.append(k)
        if visc:
            H0, L0, D0, R0, H1, L1, D1, R1 = fwd[k + 1]
        else:
            H0, L0, R0, H1, L1, R1 = fwd[k + 1]
        h = hs[k]
        K = x + h * u
        hi, feasible = _step_end(H0, L0, D0, R0, H1, L1, D1, R1, K, x, visc)
        feasible = feasible and hi >= 0.0
        if feasible and hi <= xb[k + 1]:
            uL[k] = u
            u_next = (hi - K) / h
            uR[k] = u_next
            if k + 1 in singular and hi >= xm_nodes[k + 1] * _PINNED:  # arrived at x*: go on with u*
                u_next = um_nodes[k + 1]
            x, u = hi, u_next
            on_b = False
        else:
            if feasible:
                ext_x, ext_u = hi, (hi - K) / h
            else:  # the β-step leaves the admissible region: extend at constant u
                ext_x, ext_u = K + h * u, u
            xa, ua = restarts.get(k, (xb[k], ub[k]))
            junctions.append(_splice(k, s, h, x, u, ext_x, ext_u, xa, ua, xb[k + 1], ub[k + 1]))
            switches.append((junctions[-1][1] + float(s[k]), "beta->alpha"))
            x = xb[k + 1]
            on_b = True
        xf[k + 1] = x
        if x <= 0.0 and k + 1 < N:
            raise PlanningError(
                f"the motion stalls at s={s[k + 1]:.4f} m: the fastest admissible profile reaches zero "
                f"speed before the end (the limits cannot move the arm along the path there)")
    return Profile(np.array(xf), np.array(uL), np.array(uR), junctions, sorted(restarts), switches,
                   touches)


def _splice(k, s, h, x0, u0, xb1, ub1, xa0, ua0, xe1, ue1):
    """Crossing of the β-arc leaving node k with the α-arc arriving at node k+1.

    β-arc: x(σ) = x0 + 2 u0 σ + (ub1 - u0) σ²/h (reaching xb1 at σ = h); α-arc the same from
    (xa0, ua0) to (xe1, ue1). Returns (k, σ_c, x_c, u_β(σ_c), u_α(σ_c), x0, u0, xe1, ue1).
    """
    if not math.isfinite(xa0):  # the α-step was not defined: extend at constant u
        ua0 = ue1
        xa0 = xe1 - 2.0 * h * ue1
    A = ((ub1 - u0) - (ue1 - ua0)) / h
    B = 2.0 * (u0 - ua0)
    C = x0 - xa0
    d_end = xb1 - xe1
    if C >= 0.0:
        sig = 0.0
    elif d_end < 0.0:
        raise PlanningError(
            f"maximum acceleration from s={s[k]:.4f} m cannot reach the decelerating arc before "
            f"s={s[k + 1]:.4f} m (speed {math.sqrt(max(x0, 0.0)):.4g} m/s): the profile stalls")
    else:
        sig = _first_root_in(A, B, C, h)
    x_c = xa0 + 2.0 * ua0 * sig + (ue1 - ua0) * sig * sig / h
    return (k, sig, max(x_c, 0.0), u0 + (ub1 - u0) * sig / h, ua0 + (ue1 - ua0) * sig / h,
            x0, u0, xe1, ue1)


def _first_root_in(A, B, C, h):
    """Smallest root in [0, h] of A σ² + B σ + C, given C < 0 <= A h² + B h + C."""
    roots = []
    if abs(A) * h < 1e-12 * (abs(B) + 1e-300):
        if B != 0.0:
            roots.append(-C / B)
    else:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (B + math.copysign(sq, B))
            if q != 0.0:
                roots += [q / A, C / q]
    inside = [r for r in roots if -1e-12 * h <= r <= h * (1 + 1e-12)]
    if inside:
        return min(max(min(inside), 0.0), h)
    lo, hi = 0.0, h  # numerically awkward: bisection on the sign change
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (A * mid + B) * mid + C < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def pieces(profile: Profile, s: np.ndarray, h_cells: np.ndarray):
    """Constant-acceleration pieces of the profile (junction cells split at the crossing).

    Returns arrays (P,): s0, length, x0, x1, u_left, u_right.
    """
    x = profile.x
    cols = [s[:-1], h_cells, x[:-1], x[1:], profile.u_left, profile.u_right]
    if profile.junctions:
        subs = []
        for k, sig, xc, ubc, uac, x0, u0, x1, u1 in profile.junctions:
            h = h_cells[k]
            rows = [r for keep, r in ((sig > 0.0, (s[k], sig, x0, xc, u0, ubc)),
                                      (sig < h, (s[k] + sig, h - sig, xc, x1, uac, u1))) if keep]
            subs.append([np.array(c, float) for c in zip(*rows)])
        cols = _replace_rows(cols, [j[0] for j in profile.junctions], subs)
    return _refine_rest(cols)


def _replace_rows(cols, idx, subs):
    """Replace row idx[i] (sorted) of the column arrays by the rows of subs[i]."""
    out = []
    for c_i, col in enumerate(cols):
        parts, start = [], 0
        for k, sub in zip(idx, subs):
            parts += [col[start:k], sub[c_i]]
            start = k + 1
        parts.append(col[start:])
        out.append(np.concatenate(parts))
    return out


def _refine_rest(cols, m: int = 8):
    """Split pieces that start or end at rest along the cell's quadratic x(σ).

    A constant-u piece has x linear in s; the cell's trapezoidal profile is quadratic.
    Away from rest the difference in time is O(h³) per cell, but a cell touching x = 0
    takes O(√h) time and its O(h) relative error would make the motion time converge as
    h^1.5. Sub-pieces graded towards the rest end (σ_j ∝ (j/m)²) restore O(h²).
    """
    s0, ell, x0, x1, uL, uR = cols
    rest = np.nonzero((x0 <= 0.0) | (x1 <= 0.0))[0]
    if len(rest) == 0:
        return cols
    g = (np.arange(m + 1) / m) ** 2
    subs = []
    for p in rest:
        w = g if x0[p] <= 0.0 else 1.0 - g[::-1]
        sig = w * ell[p]
        u = uL[p] + (uR[p] - uL[p]) * w
        x = np.maximum(x0[p] + 2.0 * uL[p] * sig + (uR[p] - uL[p]) * sig * w, 0.0)
        x[0], x[-1] = x0[p], x1[p]
        subs.append((s0[p] + sig[:-1], np.diff(sig), x[:-1], x[1:], u[:-1], u[1:]))
    return _replace_rows(cols, rest.tolist(), subs)
