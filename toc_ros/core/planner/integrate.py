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
Where the MVC is a joint velocity limit (a curve the profile may run along, unlike the torque
MVC, on which α = β), the backward sweep slides along it: the cell becomes the chord between
its nodes on the limit, at constant s̈, wherever the torque admits that s̈ at both ends.

The rows are the constraints of any number of joints (their torque and, optionally, their
acceleration); the sweeps run as compiled kernels (`sweeps.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import PlanningError
from . import sweeps

_EPS_E = 1e-300
SWITCH_KINDS = ("alpha->beta", "beta->alpha")  # by `sweeps.ALPHA_BETA`, `sweeps.BETA_ALPHA`


class SweepError(PlanningError):
    """A sweep that cannot go on at arc length `s` (the message says why)."""

    def __init__(self, message: str, s: float):
        super().__init__(message)
        self.s = s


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


def _step_rows(bounds, h_cells, forward: bool):
    """Per-node coefficients of the implicit step's bounds on the end node's x.

    Row (constraint r, side) at the end node with u = (x - K)/h (forward) or u = (K - x)/h
    (backward) reads e x <= C - h d y ± a K with e = a ± h b. Returns arrays (m, r) Hc, Lc,
    Dy, R so that row r bounds x to [Lc - Dy y + R K, Hc - Dy y + R K].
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
    return Hc, Lc, Dy, R


def _point_rows(bounds):
    """Per-node arrays (m, r) for the pointwise bounds: β = min_r(PB - Q x - D y), α = max_r(PA - ...)."""
    pos = bounds.a >= 0.0
    a = np.where(np.abs(bounds.a) < _EPS_E, np.where(pos, _EPS_E, -_EPS_E), bounds.a)
    tB = np.where(pos, bounds.tmax, bounds.tmin) - bounds.c
    tA = np.where(pos, bounds.tmin, bounds.tmax) - bounds.c
    with np.errstate(over="ignore"):  # a row with a ~ 0 (a joint at rest) bounds s̈ by ±inf
        return tB / a, tA / a, bounds.b / a, bounds.d / a


def _contiguous(*arrays):
    """C-contiguous, writable float arrays: one signature of the compiled kernels."""
    return tuple(np.require(v, float, ["C", "W"]) for v in arrays)


def optimal_profile(bounds, h_cells: np.ndarray, x_mvc: np.ndarray, u_mvc: np.ndarray,
                    singular=(), follow=None) -> Profile:
    """Backward and forward sweeps (rest to rest) on a grid with cell lengths h_cells (N,).

    bounds: `Bounds` at the N + 1 nodes; x_mvc, u_mvc: MVC and the control on it per node.
    singular: nodes at a dynamic singularity (some a_i = 0 there, u_mvc the profile's control
    through it): the backward sweep restarts there from (x_mvc, u_mvc) whenever its α-step
    arrives pinned to x* by row i (every α-curve with joint i at its limit passes through
    x*, all but one with s̈ unbounded), and the forward sweep leaves there with u_mvc rather
    than with β, which is degenerate at a_i = 0 (and so does a β-step that arrives there pinned).
    follow: (N+1,) bool, nodes where the MVC is a joint velocity limit, along which the
    profile slides (constant s̈ on each cell's chord) where the torque allows it.
    Raises PlanningError where the motion must stop or cannot continue.
    """
    s, h = _contiguous(bounds.s, h_cells)
    N = len(s) - 1
    visc = bounds.viscous
    sing = np.zeros(N + 1, np.bool_)
    sing[list(singular)] = True
    follow = np.zeros(N + 1, np.bool_) if follow is None else np.require(follow, np.bool_, ["C", "W"])
    x_mvc, u_mvc = _contiguous(x_mvc, u_mvc)
    PB, PA, Q, D = _contiguous(*_point_rows(bounds))
    back = _contiguous(*_step_rows(bounds, h, forward=False))
    xb, ubL, ubR, restart, rx, ru, err, k = sweeps.backward_sweep(*back, visc, h, x_mvc, u_mvc, sing,
                                                                  follow, PB, PA, Q, D)
    if err:
        raise SweepError(
            f"the motion cannot come to rest at the end: maximum deceleration backward from "
            f"the end falls to zero speed at s={s[k]:.4f} m (the limits cannot decelerate "
            f"the arm there)", float(s[k]))
    fwd = _contiguous(*_step_rows(bounds, h, forward=True))
    xf, uL, uR, junctions, sw_s, sw_kind, touches, err, k = sweeps.forward_sweep(
        *fwd, visc, h, s, xb, ubL, ubR, restart, rx, ru, sing, x_mvc, u_mvc, PB, Q, D)
    if err == sweeps.SPLICE_STALLS:
        raise SweepError(
            f"maximum acceleration from s={s[k]:.4f} m cannot reach the decelerating arc before "
            f"s={s[k + 1]:.4f} m (speed {math.sqrt(max(xf[k], 0.0)):.4g} m/s): the profile stalls",
            float(s[k]))
    if err == sweeps.STALLS:
        raise SweepError(
            f"the motion stalls at s={s[k]:.4f} m: the fastest admissible profile reaches zero "
            f"speed before the end (the limits cannot move the arm along the path there)", float(s[k]))
    junction_rows = [(int(j[0]), *map(float, j[1:])) for j in junctions]
    switches = [(float(a), SWITCH_KINDS[int(b)]) for a, b in zip(sw_s, sw_kind)]
    return Profile(xf, uL, uR, junction_rows, np.nonzero(restart)[0].tolist(), switches,
                   touches.tolist())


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
