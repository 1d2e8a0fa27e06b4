"""The phase-plane solver behind `plan(method="ni")`: the nodes, the sweeps, the refinements.

`solve_ni(grid, tmin, tmax, friction, sample_period, arm)` follows the limits from the grid
to the profile:

1. the nodes: the grid's, and with friction a pair of nodes COULOMB_GAP apart at each zero
   of a joint's velocity θ′_i(s) (where the Coulomb term of eq. 19-20 jumps, a
   discontinuity of the MVC), so that the cell that holds the jump is too short for any
   sample to fall inside it and each side of the jump has a node with its own friction;
2. the bounds at the nodes (`bounds.make_bounds`) and the MVC with its control;
3. the sweeps (`integrate.optimal_profile`);
4. around the MVC touches of that profile, the cells refined REFINE x (dynamic
   singularities inside them made nodes, with the L'Hôpital control `singular_control`),
   and the sweeps again;
5. with friction, a band of BAND_MARGIN sample periods either side of each Coulomb jump
   where the joint keeps the limits for both directions of its friction (`static_band`;
   its width from a first solve, its edges made nodes);
6. the torque of the motion inside every grid cell (`sampling.interior_torque`: the
   exact path coefficients of the interpolated θ at 1/4, 1/2, 3/4 of the cell); where it
   exceeds a limit by more than TIGHTEN_TOL, the limits at that cell's nodes moved in by
   TIGHTEN_GAIN x the excess and the sweeps run again on the same nodes (`_tighten`, at
   most TIGHTEN_ROUNDS rounds); the joint speed |f′ ṡ| at the same points likewise against
   the joint velocity limits (`_slowed`).

The result is an `NISolution`: the nodes with their bounds, the MVC and the profile, from
which `integrate.pieces` makes the pieces of the motion (`motion.PathMotion`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .bounds import Bounds, friction_terms, make_bounds, speed_limit
from .integrate import Profile, SweepError, optimal_profile, pieces
from .motion import PathMotion
from .phase_plane import row_bound, singular_control
from .sampling import INTERIOR, interior_torque, torque_at

REFINE = 8  # sub-cells per cell around an MVC touch
COULOMB_GAP = 2e-9  # m, relative to the path length: the cell around a Coulomb jump
BAND_MARGIN = 1.05  # the band around a Coulomb jump, in sample periods at the profile's speed
TIGHTEN_ROUNDS = 8  # re-solves with the limits moved in where a cell's inside exceeds them
TIGHTEN_TOL = 1e-4  # relative excess inside a cell that is let stand
TIGHTEN_GAIN = 1.5  # the limits at a cell's nodes move in by this times the excess inside it
RESCUE_ROUNDS = 8  # where a sweep stops, the cells around it split REFINE x, at most this often
RESCUE_WINDOW = 16  # cells either side of the stop


@dataclass(frozen=True)
class NISolution:
    """The solver's nodes (m,) and what it found there: s, cell lengths h (m-1,), f′ (m, n)
    (the velocity's sign at the Coulomb pairs), the bounds, the MVC x_mvc and its control
    u_mvc, the profile, and the worst torque / limit inside the grid cells."""

    s: np.ndarray
    h: np.ndarray
    dtheta: np.ndarray
    bounds: Bounds
    x_mvc: np.ndarray
    u_mvc: np.ndarray
    profile: Profile
    coefficients: tuple = ()  # a, b, c at the nodes
    singular: dict = field(default_factory=dict)  # singular node -> the profile's u* there
    interior_max_torque_ratio: float | None = None  # inside the grid cells, after the tightening
    tightened_cells: int = 0  # grid cells whose node limits were moved in (summed over rounds)
    follow: np.ndarray | None = None  # (m,) bool: nodes where a joint velocity limit caps the MVC


def solve_ni(grid, tmin, tmax, friction, sample_period: float | None = None, arm=None,
             velocity_max=None) -> NISolution:
    """The time-optimal profile on the grid under the limits (see the module docstring).

    tmin, tmax (r,): the limits of the grid's constraint rows (the joint torques, then the
    joint accelerations of `PathGrid.with_acceleration_rows`, if any).
    velocity_max: (n,) rad/s joint velocity limits or None; they cap the MVC
    (`bounds.speed_limit`), and the profile slides along that cap (`integrate.optimal_profile`).

    sample_period: s, the clock the motion is published on. With friction, the motion keeps
    the limits for both directions of a joint's friction for BAND_MARGIN x one period either
    side of each zero of that joint's velocity (`static_band`); None: no band.
    arm: the arm (its `path_coefficients`), for the torque inside the cells
    (`_interior_check`); None: no tightening.
    """
    s, fp, a, b, c = grid.s, grid.dtheta, grid.a, grid.b, grid.c
    band = None
    if friction is not None:
        s, fp, a, b, c, z, joint = _coulomb_nodes(grid)
        if sample_period is not None and len(z):
            sol = _sweeps(grid, s, np.diff(s), fp, a, b, c, tmin, tmax, friction, vmax=velocity_max)
            half = BAND_MARGIN * sample_period * np.sqrt(np.interp(z, sol.s, np.maximum(sol.profile.x, 0.0)))
            band = (z - half, z + half, joint)
            edges = np.setdiff1d(np.clip(np.concatenate([z - half, z + half]), 0.0, grid.length), s)
            if len(edges):
                s, fp, a, b, c = _with_nodes(grid, s, fp, a, b, c, edges)
    cuts = []
    sol = _sweeps(grid, s, np.diff(s), fp, a, b, c, tmin, tmax, friction, band, vmax=velocity_max)
    if arm is None:
        return sol
    for attempt in range(TIGHTEN_ROUNDS + 1):
        ratio, cut = _interior_check(sol, grid, arm, tmin, tmax, friction, velocity_max)
        if cut is None or attempt == TIGHTEN_ROUNDS:
            break
        cuts.append(cut)  # on the nodes of the first solve, refined around its MVC touches
        sol = _sweeps(grid, sol.s, sol.h, sol.dtheta, *sol.coefficients, tmin, tmax, friction, band, cuts,
                      singular=sol.singular, vmax=velocity_max)
    return replace(sol, interior_max_torque_ratio=ratio, tightened_cells=sum(len(k[0]) for k in cuts))


def _interior_check(sol, grid, arm, tmin, tmax, friction, vmax=None):
    """The worst |τ|/limit of the profile's motion inside the grid cells
    (`sampling.interior_torque`), and the cells beyond a limit by more than TIGHTEN_TOL:
    (lo, hi, up, down, fast), their ends (k,), the excess (k, n) above τ_max and below τ_min
    (N m) and the relative excess of the joint speed |f′ ṡ| over `vmax` (0 where within);
    None if none."""
    motion = PathMotion.from_pieces(pieces(sol.profile, sol.s, sol.h), grid.length)
    tau = interior_torque(motion, grid, arm, friction)  # (N, k, n)
    n = tau.shape[2]  # the torque rows (acceleration rows, if any, follow them)
    tmin, tmax = tmin[:n], tmax[:n]
    ratio = float(np.max(np.maximum(tau / tmax, tau / tmin)))
    up = np.maximum(np.max(tau - tmax, axis=1), 0.0)
    down = np.maximum(np.max(tmin - tau, axis=1), 0.0)
    fast = np.zeros_like(up)
    if vmax is not None:
        s_check, fp = grid.check_points(arm, INTERIOR)[:2]
        x, _ = motion.state_at(s_check)
        speed = np.abs(fp) * np.sqrt(np.maximum(x, 0.0))[..., None]  # (N, k, n)
        fast = np.maximum(np.max(speed, axis=1) / vmax - 1.0, 0.0)
    # the pieces of the motion inside a grid cell (the solver's refined cells, Coulomb pairs,
    # the halves of a splice, the graded rest pieces), whose own insides the grid cells'
    # check points do not see
    ends = motion.s0 + motion.ell
    sub = np.nonzero(~(np.isin(motion.s0, grid.s) & np.isin(ends, grid.s)))[0]
    if len(sub):
        pts = (motion.s0[sub][:, None] + motion.ell[sub][:, None] * INTERIOR).ravel()
        cell = np.clip(np.searchsorted(grid.s, pts, side="right") - 1, 0, len(up) - 1)
        tau_p, speed_p = torque_at(motion, grid, arm, pts, friction)
        ratio = max(ratio, float(np.max(np.maximum(tau_p / tmax, tau_p / tmin))))
        np.maximum.at(up, cell, np.maximum(tau_p - tmax, 0.0))
        np.maximum.at(down, cell, np.maximum(tmin - tau_p, 0.0))
        if vmax is not None:
            np.maximum.at(fast, cell, np.maximum(np.abs(speed_p) / vmax - 1.0, 0.0))
    bad = np.any((up > TIGHTEN_TOL * tmax) | (down > -TIGHTEN_TOL * tmin) | (fast > TIGHTEN_TOL), axis=1)
    bad = np.nonzero(bad)[0]
    if len(bad) == 0:
        return ratio, None
    return ratio, (grid.s[bad], grid.s[bad + 1], up[bad], down[bad], fast[bad])


def _tighten(bounds, cuts):
    """`bounds` with the limits at the nodes of each cut cell (its ends and the refined or
    Coulomb nodes inside it) moved in by TIGHTEN_GAIN x the excess inside it (the largest
    over the cells a node belongs to, summed over rounds)."""
    if not cuts:
        return bounds
    tmin, tmax = np.array(bounds.tmin, float), np.array(bounds.tmax, float)
    for lo, hi, up, down, _ in cuts:
        du, dd = np.zeros_like(tmax), np.zeros_like(tmin)
        n = up.shape[1]  # the torque rows
        for k in range(len(lo)):
            nodes = (bounds.s >= lo[k]) & (bounds.s <= hi[k])
            du[nodes, :n] = np.maximum(du[nodes, :n], up[k])
            dd[nodes, :n] = np.maximum(dd[nodes, :n], down[k])
        tmax -= TIGHTEN_GAIN * du
        tmin += TIGHTEN_GAIN * dd
    return Bounds(bounds.s, bounds.a, bounds.b, bounds.c, bounds.d, tmin, tmax)


def static_band(bounds, fp, band, friction):
    """`bounds` with joint i held to the limits for both directions of its Coulomb friction at
    the nodes inside each band (lo, hi, i): tmin - off_neg <= a u + b x + d y + c_rigid <=
    tmax - off_pos, with d y the node's own viscous term.

    Where a joint's velocity changes sign the torque of its friction jumps, and a controller
    (or a user differentiating the positions) at the sample period sees the accelerations of
    both sides within one period of the jump, each with the friction of the sample's own
    direction; inside the band either direction is within the limits."""
    if band is None or len(band[0]) == 0:
        return bounds
    c, tmin, tmax = bounds.c.copy(), np.array(bounds.tmin, float), np.array(bounds.tmax, float)
    off, _ = friction_terms(friction, fp)
    for lo, hi, i in zip(*band):
        nodes = (bounds.s >= lo) & (bounds.s <= hi)
        c[nodes, i] -= off[nodes, i]
        tmax[nodes, i] -= friction.offset_pos[i]
        tmin[nodes, i] -= friction.offset_neg[i]
    return Bounds(bounds.s, bounds.a, bounds.b, c, bounds.d, tmin, tmax)


def _coulomb_nodes(grid):
    """The grid's nodes with a pair z ∓ gap/2 at each zero z of some θ′_i(s) inside a cell (the
    quintic interpolant's derivative, which is the sign of the sampled velocity), and f′, a, b,
    c there; f′_i at the pair is the quintic's, so each side carries its own direction."""
    s, fp = grid.s, grid.dtheta
    k, i = np.nonzero(np.sign(fp[:-1]) * np.sign(fp[1:]) < 0)
    arrays = (grid.s, grid.dtheta, grid.a, grid.b, grid.c)
    if len(k) == 0:
        return (*arrays, np.empty(0), np.empty(0, int))
    z = s[k] + grid.h[k] * fp[k, i] / (fp[k, i] - fp[k + 1, i])
    rows = np.arange(len(k))
    for _ in range(30):  # Newton on θ′_i of the quintic, kept inside the cell
        _, d1, d2, _ = grid.position(z)
        step = d1[rows, i] / np.where(d2[rows, i] != 0.0, d2[rows, i], 1.0)
        z = np.clip(z - step, s[k], s[k + 1])
        if np.all(np.abs(step) <= 1e-15 * grid.length):
            break
    half = 0.5 * COULOMB_GAP * grid.length
    keep = (z - half > s[k] + half) & (z + half < s[k + 1] - half)
    z, i = z[keep], i[keep]
    order = np.argsort(z)
    z, i = z[order], i[order]
    pts = np.column_stack([z - half, z + half]).ravel()
    _, fp_e, _, a_e, b_e, c_e, _ = grid.evaluate(pts)
    d1 = grid.position(pts)[1]
    j = np.repeat(i, 2)
    fp_e[np.arange(len(pts)), j] = d1[np.arange(len(pts)), j]
    at = np.searchsorted(s, pts)
    out = tuple(np.insert(v, at, e, axis=0) for v, e in zip(arrays, (pts, fp_e, a_e, b_e, c_e)))
    return (*out, z, i)


def _sweeps(grid, s, h, fp, a, b, c, tmin, tmax, friction, band=None, cuts=(), singular=None, vmax=None):
    """Sweeps on the nodes s, then once more with the cells around MVC touches refined
    (`singular` given: the nodes are refined already, with these singular nodes -> u*; one
    pass).

    Where the profile touches the MVC (α -> β at an MVC node) the touch is resolved to the
    node: at a corner of the MVC (the binding pair of joints changes, a spline knot, a
    dynamic singularity) the true touch lies between nodes, and a profile through the node
    can cross the MVC inside the cell. The four cells around each touch are split into
    REFINE sub-cells (coefficients from the grid's interpolants, accurate to O(h⁴)) and the
    sweeps are run again on the refined nodes. A zero of some a_i inside those cells (a
    dynamic singularity) becomes a node itself, with a_i = 0 there, the MVC x* and the
    profile's control from L'Hôpital (`singular_control`): at such a corner the node beside
    s* lies above the profile through it, and the MVC's own control there (the other joint's
    limit, a different one on each side of s*) is not the profile's, which would make the
    trapezoidal steps ring around s*.
    """
    refined = singular is not None
    singular = dict(singular or {})
    attempt = rescues = 0
    while True:
        bounds = make_bounds(s, a, b, c, tmin, tmax, friction, fp)
        bounds = _tighten(static_band(bounds, fp, band, friction), cuts)
        x_mvc, u_mvc = bounds.mvc_and_control()
        for j, u_star in singular.items():
            if np.isfinite(x_mvc[j]):
                u_mvc[j] = u_star
        follow = None
        if vmax is not None:
            x_mvc, u_mvc, follow = _speed_capped(bounds, fp, _slowed(s, vmax, cuts), x_mvc, u_mvc)
        try:
            profile = optimal_profile(bounds, h, x_mvc, u_mvc, singular=singular.keys(), follow=follow)
        except SweepError as exc:
            if rescues == RESCUE_ROUNDS:
                raise
            rescues += 1
            s, fp, a, b, c, singular = _split_near(grid, s, fp, a, b, c, singular, exc.s)
            h = np.diff(s)
            continue
        if not profile.touches or attempt or refined:
            return NISolution(s, h, fp, bounds, x_mvc, u_mvc, profile, (a, b, c), singular, follow=follow)
        attempt = 1
        gap = 2.0 * COULOMB_GAP * grid.length  # the cells of the Coulomb pairs stay as they are
        cells = np.array(sorted({k + d for k in profile.touches for d in (-2, -1, 0, 1)
                                 if 0 <= k + d < len(h) and h[k + d] > gap}), int)
        if len(cells) == 0:
            return NISolution(s, h, fp, bounds, x_mvc, u_mvc, profile, (a, b, c), singular, follow=follow)
        w = np.arange(1, REFINE) / REFINE
        extra = (s[cells][:, None] + h[cells][:, None] * w).ravel()
        z, joint, delta = _singular_zeros(grid, s, h, a, cells)
        new = np.setdiff1d(z, s)  # a zero at a node already (or of both joints at once) is one node
        near = np.abs(extra[:, None] - new).min(axis=1, initial=np.inf) < np.min(h[cells]) / (3 * REFINE)
        extra = np.sort(np.concatenate([extra[~near], new]))
        s, fp, a, b, c = _with_nodes(grid, s, fp, a, b, c, extra)
        h = np.diff(s)
        if len(z):
            _, fp_z, _, a_z, b_z, c_z, _ = grid.evaluate(np.concatenate([z - delta, z + delta]))
            nodes = np.searchsorted(s, z)
            a[nodes, joint] = 0.0
            sides = [np.concatenate([e, v[nodes]]) for e, v in ((fp_z, fp), (a_z, a), (b_z, b), (c_z, c))]
            u_star, alone = _singular_u(z, delta, joint, *sides, tmin, tmax, friction)
            singular = {k: u for k, u, keep in zip(nodes.tolist(), u_star.tolist(), alone) if keep}


def _slowed(s, vmax, cuts):
    """The joint velocity limits (m, n) at the nodes s: `vmax` moved in at the nodes of each cut
    cell by TIGHTEN_GAIN x the relative excess of the speed inside it (compounded over rounds)."""
    out = np.broadcast_to(np.asarray(vmax, float), (len(s), len(vmax))).copy()
    for lo, hi, _, _, fast in cuts:
        scale = np.ones_like(out)
        for k in np.nonzero(np.any(fast > 0.0, axis=1))[0]:
            nodes = (s >= lo[k]) & (s <= hi[k])
            scale[nodes] = np.minimum(scale[nodes], 1.0 - TIGHTEN_GAIN * fast[k])
        out *= scale
    return out


def _split_near(grid, s, fp, a, b, c, singular, s_fail):
    """The nodes with the RESCUE_WINDOW cells either side of `s_fail` split into REFINE
    sub-cells each (coefficients from the grid's interpolants; the singular nodes carried over).

    Where the MVC bends within a cell by more than its own height (a path that nearly stops in
    joint space, f′ -> 0 for every joint, makes ṡ² on the MVC change by its magnitude over a
    fraction of a cell) a trapezoidal step cannot follow it and the sweep stops; on finer
    cells it goes through."""
    h = np.diff(s)
    k = int(np.clip(np.searchsorted(s, s_fail), 0, len(h) - 1))
    gap = 2.0 * COULOMB_GAP * grid.length  # the cells of the Coulomb pairs stay as they are
    cells = np.array([j for j in range(k - RESCUE_WINDOW, k + RESCUE_WINDOW + 1)
                      if 0 <= j < len(h) and h[j] > gap], int)
    extra = (s[cells][:, None] + h[cells][:, None] * (np.arange(1, REFINE) / REFINE)).ravel()
    sing_s = s[list(singular)]
    s, fp, a, b, c = _with_nodes(grid, s, fp, a, b, c, extra)
    return s, fp, a, b, c, dict(zip(np.searchsorted(s, sing_s).tolist(), singular.values()))


def _with_nodes(grid, s, fp, a, b, c, extra):
    """The node arrays s, f′, a, b, c with the points `extra` (sorted, none a node already)
    inserted, their f′, a, b, c from the grid's interpolants."""
    _, fp_e, _, a_e, b_e, c_e, _ = grid.evaluate(extra)
    at = np.searchsorted(s, extra)
    return tuple(np.insert(v, at, e, axis=0)
                 for v, e in ((s, extra), (fp, fp_e), (a, a_e), (b, b_e), (c, c_e)))


def _speed_capped(bounds, fp, vmax, x_mvc, u_mvc):
    """The MVC capped by the joint velocity limits, its control there (half the slope of the cap,
    dx/ds = 2 s̈, clipped into [α, β]) and where the cap binds (m,) bool."""
    x_cap = speed_limit(fp, vmax)
    follow = x_cap < x_mvc
    if not np.any(follow):
        return x_mvc, u_mvc, follow
    finite = np.isfinite(x_cap)
    slope = np.zeros_like(x_cap)
    if np.count_nonzero(finite) > 2:
        slope[finite] = np.gradient(x_cap[finite], bounds.s[finite])
    alpha, beta = bounds.alpha_beta(np.where(follow, x_cap, 0.0))
    u_cap = np.clip(0.5 * slope, alpha, np.maximum(alpha, beta))
    return np.where(follow, x_cap, x_mvc), np.where(follow, u_cap, u_mvc), follow


def _singular_zeros(grid, s, h, a, cells):
    """Zeros s* (k,) of the a_i (joints (k,)) on the grid's interpolant inside `cells` (sign
    changes between the nodes, then a Newton step with the cell's mean slope), and δ (k,), half
    a refined cell, for the slope there."""
    k, i = np.nonzero((a[cells] * a[cells + 1] <= 0.0) & (a[cells] != a[cells + 1]))
    if len(k) == 0:
        return np.empty(0), np.empty(0, int), np.empty(0)
    k = cells[k]
    a0, a1 = a[k, i], a[k + 1, i]
    slope = (a1 - a0) / h[k]
    z = s[k] - a0 / slope
    z = np.clip(z - grid.coefficients(z)[0][np.arange(len(z)), i] / slope, s[k], s[k + 1])
    order = np.argsort(z)
    return z[order], i[order], h[k][order] / (2 * REFINE)


def _singular_u(z, delta, joint, fp, a, b, c, tmin, tmax, friction):
    """The profile's control at the singular points z (k,) (`singular_control`), and whether
    the MVC there is row i's own bound x* (k,) bool (with three or more rows another pair can
    be tighter; then z is an ordinary MVC point); fp, a, b, c (3k, r) at z - δ, z + δ and z
    (a_i = 0 there)."""
    k = len(z)
    pts = np.concatenate([z - delta, z + delta, z])
    bounds = make_bounds(pts, a, b, c, tmin, tmax, friction, fp)
    x_mvc = bounds.mvc()[2 * k:]
    mid = np.arange(2 * k, 3 * k)
    alone = row_bound(*(v[mid, joint] for v in (bounds.b, bounds.d, bounds.c, bounds.tmin, bounds.tmax)))
    return singular_control(bounds, joint, x_mvc), x_mvc >= alone * (1.0 - 1e-9)
