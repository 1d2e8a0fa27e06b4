"""The path and its dynamics on a grid in s: what the planner needs that does not
depend on the torque limits, evaluated once per (model, grid) and cached.

For N grid intervals the grid has N + 1 nodes (toppra's convention), plus 2 (m - 1) nodes
grading the first and last cell towards the rest ends (`END_GRADING`). The nodes include the
path's spline knots, where f‴ jumps (the path is C2): each spline piece gets a share of the
N intervals in proportion to its length and is divided uniformly, so no grid cell straddles
a knot and the integration keeps its second order there. At each node: θ = f(s), f′, f″
(from `model.path.sample`) and the coefficients of the torque along the path
τ = a s̈ + b ṡ² + c (from `model.arm.path_coefficients`).

Between the nodes θ is a quintic Hermite interpolant of (θ, f′, f″) at both ends (below
1e-9 rad from the path on the default path at N = 1000), and f′, f″, a, b, c are cubic
Hermite interpolants: this is how the 1 kHz samples are evaluated without a second pass
through the path's inverse kinematics.
"""

from __future__ import annotations

import threading
import time
import weakref
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError, PathError

MIN_GRID = 10
# The first and the last cell are split into END_GRADING sub-cells at h (j/m)², j = 0..m. At
# rest x = ṡ² grows like s, and with viscous friction like s + s^1.5, which a uniform step
# resolves only to O(h^1.5); the grading confines that to a cell of length h/m².
END_GRADING = 8
MAX_GRID = 1_000_000
# a grid step must resolve each spline piece of the path with this many intervals
MIN_INTERVALS_PER_PIECE = 8


@dataclass(frozen=True)
class PathGrid:
    """Path and dynamics at the grid nodes (M = N + 2 END_GRADING - 1 of them; arrays (M,) or
    (M, n); a, b, c are (M, r), one column per constraint row: the n joint torques, and with
    `with_acceleration_rows` the n joint accelerations after them)."""

    s: np.ndarray
    h: np.ndarray  # (M-1,) cell lengths
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    piece_nodes: np.ndarray  # node indices of the spline knots (0 and M-1 included)
    eval_time_s: float
    tip: tuple | None = None  # tip position, dP/ds, d²P/ds² at the nodes (each (M, 2)) if known

    def with_acceleration_rows(self) -> PathGrid:
        """This grid with the joint accelerations θ̈ = f′ s̈ + f″ ṡ² as constraint rows after
        the torques: a, b, c (M, 2n) = [a | f′], [b | f″], [c | 0], so that joint acceleration
        limits are rows n..2n-1 of the planner's bounds."""
        return replace(self, a=np.concatenate([self.a, self.dtheta], axis=1),
                       b=np.concatenate([self.b, self.ddtheta], axis=1),
                       c=np.concatenate([self.c, np.zeros_like(self.c)], axis=1))

    @property
    def n_intervals(self) -> int:
        return len(self.s) - 1

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def locate(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Cell index k (s_k <= s <= s_k+1) and local coordinate w = (s - s_k)/h_k in [0, 1]."""
        s = np.asarray(s, float)
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, self.n_intervals - 1)
        return k, np.clip((s - self.s[k]) / self.h[k], 0.0, 1.0)

    def evaluate(self, s):
        """θ, f′, f″, a, b, c at arc lengths s (m,), each (m, n), and the tip (m, 2) or None.

        θ: quintic Hermite through (θ, f′, f″) at the cell ends; f′: cubic Hermite through
        (f′, f″); f″, a, b, c: cubic Hermite with second-order slopes (one-sided at the
        knots, where they jump). Each is interpolated from its own node values rather than
        differentiated, so that the path's own rounding and quadrature error is not amplified
        by 1/h. The tip is quintic Hermite like θ.
        The polynomial coefficients per cell are computed once per grid.
        """
        k, w = self.locate(s)
        quintic, cubic = self._polynomials()  # (N, 6, ·), (N, 4, 5n): coefficients of w^0..w^5
        powers = np.stack([np.ones_like(w), w, w * w, w**3, w**4, w**5], axis=1)
        q = np.einsum("mij,mi->mj", quintic[k], powers)
        c = np.einsum("mij,mi->mj", cubic[k], powers[:, :4])
        n, r = self.theta.shape[1], self.a.shape[1]
        tip = q[:, n:] if self.tip is not None else None
        return (q[:, :n], *np.split(c, [n, 2 * n, 2 * n + r, 2 * n + 2 * r], axis=1), tip)

    def position(self, s):
        """θ, dθ/ds, d²θ/ds² at arc lengths s (m,), each (m, n), and the tip with its two
        derivatives (each (m, 2)) or None: the quintic Hermite interpolant of `evaluate` and
        its exact derivatives, so that θ̇ = θ′ṡ and θ̈ = θ′s̈ + θ″ṡ² are the time derivatives
        of the sampled θ (at the nodes θ′ = f′ and θ″ = f″)."""
        k, w = self.locate(s)
        quintic = self._polynomials()[0][k]  # (m, 6, ·)
        one, zero = np.ones_like(w), np.zeros_like(w)
        powers = np.stack([one, w, w * w, w**3, w**4, w**5], axis=1)
        d1 = np.stack([zero, one, 2 * w, 3 * w * w, 4 * w**3, 5 * w**4], axis=1)
        d2 = np.stack([zero, zero, 2 * one, 6 * w, 12 * w * w, 20 * w**3], axis=1)
        h = self.h[k][:, None]
        q, q1, q2 = (np.einsum("mij,mi->mj", quintic, p) for p in (powers, d1, d2))
        q1, q2 = q1 / h, q2 / (h * h)
        n = self.theta.shape[1]
        tip = (q[:, n:], q1[:, n:], q2[:, n:]) if self.tip is not None else None
        return q[:, :n], q1[:, :n], q2[:, :n], tip

    def check_points(self, arm, w):
        """Points inside every cell at the fractions w (k,), with f′ and the torque coefficients
        a, b, c of the interpolated θ there, from `arm.path_coefficients(Q, Q′, Q″)` of the
        quintic: (s (N, k), f′, a, b, c (N, k, n)). Cached per grid and w (limit-independent):
        the torque a u + b x + c at a state (x, u) is then the arm's inverse dynamics of the
        samples a motion through that point would publish."""
        w = np.asarray(w, float)
        key = (id(arm), w.tobytes())
        cached = getattr(self, "_check_cache", None)
        if cached is None or cached[0] != key:
            s = (self.s[:-1, None] + self.h[:, None] * w[None, :])
            theta, d1, d2, _ = self.position(s.ravel())
            a, b, c = arm.path_coefficients(theta, d1, d2)
            shape = s.shape + (theta.shape[1],)
            cached = (key, (s, d1.reshape(shape), *(np.asarray(v, float).reshape(shape) for v in (a, b, c))))
            object.__setattr__(self, "_check_cache", cached)
        return cached[1]

    def joint(self, s):
        """θ, f′, f″ at arc lengths s (m,); see `evaluate`."""
        return self.evaluate(s)[:3]

    def coefficients(self, s):
        """a, b, c at arc lengths s (m,); see `evaluate`."""
        return self.evaluate(s)[3:6]

    def _polynomials(self):
        cached = getattr(self, "_poly_cache", None)
        if cached is None:
            cached = (np.stack(self._quintic(), axis=1), np.stack(self._cubic(), axis=1))
            object.__setattr__(self, "_poly_cache", cached)
        return cached

    def _quintic(self):
        """Coefficients (in w = (s - s_k)/h_k) of θ (and the tip) on each cell: 6 arrays (N, ·)."""
        h = self.h[:, None]
        y, dy, ddy = self.theta, self.dtheta, self.ddtheta
        if self.tip is not None:
            y, dy, ddy = (np.concatenate([u, v], axis=1) for u, v in zip((y, dy, ddy), self.tip))
        p0, p1 = y[:-1], y[1:]
        v0, v1 = dy[:-1] * h, dy[1:] * h
        a0, a1 = ddy[:-1] * h * h, ddy[1:] * h * h
        d = p1 - p0
        return [p0, v0, 0.5 * a0,
                10 * d - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
                -15 * d + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
                6 * d - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1]

    def _cubic(self):
        """Coefficients (in w) of f′, f″, a, b, c side by side: list of 4 arrays (N, 5n)."""
        y = np.concatenate([self.dtheta, self.ddtheta, self.a, self.b, self.c], axis=1)
        left = np.empty((self.n_intervals, y.shape[1]))
        right = np.empty_like(left)
        for lo, hi in zip(self.piece_nodes[:-1], self.piece_nodes[1:]):
            seg = slice(lo, hi + 1)
            d = np.gradient(y[seg], self.s[seg], axis=0, edge_order=2 if hi - lo >= 2 else 1)
            left[lo:hi], right[lo:hi] = d[:-1], d[1:]
        n = self.theta.shape[1]
        left[:, :n], right[:, :n] = self.ddtheta[:-1], self.ddtheta[1:]  # f′ has its exact slope
        h = self.h[:, None]
        y0, y1, m0, m1 = y[:-1], y[1:], left * h, right * h
        return [y0, m0, 3 * (y1 - y0) - 2 * m0 - m1, 2 * (y0 - y1) + m0 + m1]


_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_lock = threading.Lock()
_KEEP = 8  # grids kept per path


def check_grid_points(model, grid_points) -> int:
    """Validate the number of grid intervals against the path; raise InputError if unusable."""
    if isinstance(grid_points, bool) or not isinstance(grid_points, (int, np.integer)):
        raise InputError(f"planner.grid_points: expected an integer, got {grid_points!r}")
    n = int(grid_points)
    if not MIN_GRID <= n <= MAX_GRID:
        raise InputError(f"planner.grid_points: expected an integer in [{MIN_GRID}, {MAX_GRID}], got {n}")
    knots = getattr(model.path, "knots_s", None)
    if knots is not None and len(knots) > 1:
        pieces = np.diff(np.asarray(knots, float))
        i = int(np.argmin(pieces))
        h = model.path.length / n
        if h * MIN_INTERVALS_PER_PIECE > pieces[i]:
            need = int(np.ceil(MIN_INTERVALS_PER_PIECE * model.path.length / pieces[i]))
            raise InputError(
                f"planner.grid_points: {n} is too coarse to resolve the path: grid step {h:.4g} m, "
                f"but the spline piece between waypoints {i} and {i + 1} is only {pieces[i]:.4g} m "
                f"long (need {MIN_INTERVALS_PER_PIECE} steps per piece: grid_points >= {need})")
    return n


def _nodes(length, knots, n):
    """Grid nodes (n+1,) with the interior knots as nodes, and the knots' node indices."""
    edges = np.array([0.0, length])
    if knots is not None:
        k = np.asarray(knots, float)
        tol = 1e-9 * length  # end knots may round a few ulps inside [0, length]
        edges = np.unique(np.concatenate([[0.0], k[(k > tol) & (k < length - tol)], [length]]))
    pieces = np.diff(edges)
    share = pieces / length * n
    counts = np.maximum(np.floor(share).astype(int), 1)
    while counts.sum() < n:  # largest remainder first
        counts[int(np.argmax(share - counts))] += 1
    while counts.sum() > n:
        counts[int(np.argmax(np.where(counts > 1, counts - share, -np.inf)))] -= 1
    nodes = [np.linspace(lo, hi, c, endpoint=False) for lo, hi, c in zip(edges[:-1], edges[1:], counts)]
    s = np.concatenate(nodes + [[length]])
    piece_nodes = np.concatenate([[0], np.cumsum(counts)])
    # graded sub-cells in the first and last cell (see END_GRADING)
    g = (np.arange(1, END_GRADING) / END_GRADING) ** 2
    head, tail = s[1] * g, length - (length - s[-2]) * g[::-1]
    s = np.concatenate([[0.0], head, s[1:-1], tail, [length]])
    piece_nodes = piece_nodes + (END_GRADING - 1)
    piece_nodes[0] = 0
    piece_nodes[-1] = len(s) - 1
    return s, piece_nodes


def _check_cusps(s, fp):
    """Refuse a path on which every joint stops at once (θ′(s) = 0): it cannot be timed there."""
    fp = np.where(np.abs(fp) <= 1e-12 * np.max(np.abs(fp)), 0.0, fp)
    flip = np.sign(fp[:-1]) * np.sign(fp[1:]) <= 0  # reverses in the cell, or stands at an end
    cusp = np.all(flip, axis=1)
    if np.any(cusp):  # the joints that reverse must do so at the same place in the cell
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(flip, fp[:-1] / (fp[:-1] - fp[1:]), np.nan)  # nan: a joint at rest
        spread = np.nanmax(w, axis=1, initial=0.0) - np.nanmin(w, axis=1, initial=1.0)
        cusp &= spread < 0.1
    if np.any(cusp):
        k = int(np.argmax(cusp))
        raise PathError(f"path: all joints stop at once (θ′(s) = 0) between s={s[k]:.4f} and "
                        f"{s[k + 1]:.4f} m, a cusp in joint space; the path cannot be timed through it")


def path_grid(model, grid_points: int) -> PathGrid:
    """The `PathGrid` of `model` with `grid_points` intervals (cached per path and arm)."""
    n = check_grid_points(model, grid_points)
    path, arm = model.path, model.arm
    key = (id(arm), n)
    with _lock:
        try:
            per_path = _cache.setdefault(path, {})
        except TypeError:  # an object that cannot be weakly referenced: no caching
            per_path = {}
        grid = per_path.get(key)
    if grid is not None:
        return grid
    t0 = time.perf_counter()
    length = float(path.length)
    if not (np.isfinite(length) and length > 0.0):
        raise PathError(f"path.length: expected a finite length > 0, got {length!r}")
    s, piece_nodes = _nodes(length, getattr(path, "knots_s", None), n)
    ps = path.sample(s)
    a, b, c = arm.path_coefficients(ps.theta, ps.dtheta, ps.ddtheta)
    # the path's inverse kinematics wraps angles to a 2π range; the quintic interpolant between
    # two nodes either side of a wrap would sweep through the whole turn (torques off by 3x)
    theta = np.unwrap(np.asarray(ps.theta, float), axis=0)
    arrays = [np.asarray(v, float) for v in (theta, ps.dtheta, ps.ddtheta, a, b, c)]
    for name, v in zip(("theta", "dtheta", "ddtheta", "a", "b", "c"), arrays):
        if not np.all(np.isfinite(v)):
            k = int(np.argmax(~np.all(np.isfinite(v.reshape(len(s), -1)), axis=1)))
            raise PathError(f"path: non-finite {name} at s={s[k]:.4f} m (a singular configuration?)")
    _check_cusps(s, arrays[1])
    tip = None
    if hasattr(path, "tip_derivatives"):
        tip = tuple(np.asarray(v, float) for v in path.tip_derivatives(s))
    grid = PathGrid(s, np.diff(s), *arrays, piece_nodes=piece_nodes, eval_time_s=time.perf_counter() - t0,
                    tip=tip)
    with _lock:
        if len(per_path) >= _KEEP:
            per_path.pop(next(iter(per_path)))
        per_path[key] = grid
    return grid
