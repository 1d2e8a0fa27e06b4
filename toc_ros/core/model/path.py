"""Specified tip path, parametrised by tip arc length s, and its joint-space image θ = f(s).

The tip waypoints are joined by a C2 cubic spline P(u) (natural end conditions, chord-length
parameter u), so the tip curvature is continuous and zero at both ends. The arc length
s(u) = ∫|P′(u)| du is integrated per spline piece with 8-point Gauss-Legendre quadrature on a
fine table; between table entries s(u) is the entry plus the Gauss-Legendre integral up to u,
so ds/du = |P′(u)| holds to quadrature precision. u(s) starts from a cubic Hermite interpolant
of the inverted table and is refined by Newton's method on that s(u); derivatives in s follow
by the chain rule (exact given u(s)):

    dP/ds = P_u u′,  d²P/ds² = P_uu u′² + P_u u″,  u′ = 1/|P_u|,  u″ = -(P_u·P_uu)/|P_u|⁴

Joint space: θ = IK(P(s)), f′ = J⁻¹ dP/ds, f″ = J⁻¹ (d²P/ds² - J̇(θ, f′) f′).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import PathConfig
from ..errors import KinematicsError, PathError
from .arm import FiveBarArm
from .spline import hermite, natural_spline

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _clamp(x, lo: float, hi: float):
    """np.clip(x, lo, hi), at a third of its cost on the few points of a call here."""
    return np.minimum(np.maximum(x, lo), hi)


@dataclass(frozen=True)
class PathSample:
    """Path quantities at arc lengths s (n,): tip (n, 2), θ, f′, f″ (n, 2)."""

    s: np.ndarray
    tip: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray


class TipPath:
    """Tip path through waypoints, with its joint-space image for a given arm.

    Raises PathError at construction when the path leaves the workspace or comes closer to
    a singular configuration than `config.min_singularity_margin`, naming s and the nearest
    waypoint.
    """

    def __init__(self, config: PathConfig, arm: FiveBarArm, table_per_piece: int = 64):
        self.config = config
        self.arm = arm
        pts = np.asarray(config.waypoints, float)
        chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chord < 1e-9):
            i = int(np.argmax(chord < 1e-9))
            raise PathError(f"path.waypoints[{i + 1}]: coincides with waypoint {i} "
                            f"({pts[i].tolist()} m); waypoints must be distinct")
        self.waypoints = pts
        self._u_knots = np.concatenate([[0.0], np.cumsum(chord)])
        self._spline = natural_spline(self._u_knots, pts)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        # arc-length table: knots subdivided, each sub-interval integrated by Gauss-Legendre
        u = np.concatenate([np.linspace(a, b, table_per_piece, endpoint=False)
                            for a, b in zip(self._u_knots[:-1], self._u_knots[1:])])
        u = np.append(u, self._u_knots[-1])
        mid, half = 0.5 * (u[1:] + u[:-1]), 0.5 * np.diff(u)
        nodes = mid[:, None] + half[:, None] * _GL_X[None, :]
        speed = np.linalg.norm(self._d1(nodes), axis=-1)
        seg = half * (speed @ _GL_W)
        s_tab = np.concatenate([[0.0], np.cumsum(seg)])
        if np.any(np.linalg.norm(self._d1(u), axis=-1) < 1e-9):
            raise PathError("path.waypoints: the spline has a cusp (zero tip speed in u)")
        self._u_tab, self._s_tab = u, s_tab
        self._u_inner = u[1:-1].copy()  # (the table entry below u: as `PiecewiseCubic` finds its piece)
        self._u_of_s = hermite(s_tab, u, 1.0 / np.linalg.norm(self._d1(u), axis=-1))
        self.length = float(s_tab[-1])
        self.knots_s = self.s_of_u(self._u_knots)
        self.knots_s[[0, -1]] = 0.0, self.length  # exact ends, not the Hermite's rounding
        self._check()

    # ---------------------------------------------------------------- parametrisation

    def s_of_u(self, u) -> np.ndarray:
        """Arc length at spline parameters u: the table entry below u plus the Gauss-Legendre
        integral of |P′| from that entry to u (exact to quadrature precision, so that ds/du is
        |P′(u)| itself and not the slope of an interpolant of the table)."""
        u = _clamp(np.asarray(u, float), 0.0, self._u_knots[-1])
        k = np.searchsorted(self._u_inner, u, side="right")
        half = 0.5 * (u - self._u_tab[k])
        nodes = (self._u_tab[k] + half)[..., None] + half[..., None] * _GL_X
        speed = np.linalg.norm(self._d1(nodes), axis=-1)
        return self._s_tab[k] + half * (speed @ _GL_W)

    def u_of_s(self, s) -> np.ndarray:
        """Spline parameter at arc lengths s: Hermite guess refined by Newton on the exact s(u)."""
        s = _clamp(np.asarray(s, float), 0.0, self.length)
        u = self._u_of_s(s)
        for _ in range(2):
            u = u - (self.s_of_u(u) - s) / np.linalg.norm(self._d1(u), axis=-1)
        return _clamp(u, 0.0, self._u_knots[-1])

    def tip_derivatives(self, s):
        """Tip position, dP/ds and d²P/ds² at arc lengths s, each (..., 2)."""
        u = self.u_of_s(s)
        p, pu, puu = self._spline(u), self._d1(u), self._d2(u)
        sp2 = np.sum(pu * pu, axis=-1)
        up = 1.0 / np.sqrt(sp2)
        upp = -np.sum(pu * puu, axis=-1) / sp2**2
        return p, pu * up[..., None], puu * (up**2)[..., None] + pu * upp[..., None]

    def tip(self, s) -> np.ndarray:
        return self._spline(self.u_of_s(s))

    def curvature(self, s) -> np.ndarray:
        """Signed tip-path curvature (1/m) at s."""
        _, d1, d2 = self.tip_derivatives(s)
        return d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]

    # ---------------------------------------------------------------- joint space

    def sample(self, s) -> PathSample:
        """θ = f(s), f′(s), f″(s) at arc lengths s (n,), vectorised."""
        s = np.atleast_1d(np.asarray(s, float))
        p, dp, ddp = self.tip_derivatives(s)
        theta = self._continuous(s, self.arm.inverse_kinematics(p))
        jac = self.arm.tip_jacobian(theta)
        fp = np.linalg.solve(jac, dp[..., None])[..., 0]
        bias = self.arm.tip_acceleration_bias(theta, fp)
        fpp = np.linalg.solve(jac, (ddp - bias)[..., None])[..., 0]
        return PathSample(s, p, theta, fp, fpp)

    def _continuous(self, s, theta):
        """Shift IK angles by whole turns onto the branch continuous from θ(0) along the path."""
        ref = np.stack([np.interp(s, self._s_ref, self._theta_ref[:, j]) for j in range(2)], axis=-1)
        return theta + 2.0 * np.pi * np.round((ref - theta) / (2.0 * np.pi))

    def joint(self, s) -> np.ndarray:
        return self.sample(s).theta

    def closest_s(self, points, grid: int = 4001) -> np.ndarray:
        """Arc length of the point on the path closest to each of `points` (..., 2).

        Dense search on a grid, then Newton steps on (P(s) - x)·P′(s) = 0. The search ranks the
        grid points by |g|² − 2 x·g, the squared distance less |x|² (the same for every g of
        one x), as one matrix product.
        """
        points = np.asarray(points, float)
        sg, g2, minus_2g = self._search_grid(grid)
        flat = points.reshape(-1, 2)
        out = np.empty(len(flat))
        for start in range(0, len(flat), 128):  # rows of the distance matrix a few at a time:
            rank = flat[start:start + 128] @ minus_2g  # in cache (3x faster than 2048 rows)
            rank += g2
            out[start:start + 128] = sg[np.argmin(rank, axis=1)]
        for _ in range(3):
            p, d1, d2 = self.tip_derivatives(out)
            r = p - flat
            g = np.sum(r * d1, axis=-1)
            h = np.sum(d1 * d1, axis=-1) + np.sum(r * d2, axis=-1)
            out = _clamp(out - g / np.where(np.abs(h) > 1e-12, h, 1.0), 0.0, self.length)
        return out.reshape(points.shape[:-1])

    def _search_grid(self, grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arc lengths of the dense search grid, its tip points' |g|² and −2 gᵀ (2, grid),
        computed once per size (the evaluator node asks for a few points at a time, where
        evaluating the grid was most of the cost)."""
        cache = self.__dict__.setdefault("_grids", {})
        if grid not in cache:
            sg = np.linspace(0.0, self.length, grid)
            pg = self.tip(sg)
            cache[grid] = (sg, np.sum(pg * pg, axis=1), -2.0 * pg.T)
        return cache[grid]

    def distance_to_path(self, points) -> np.ndarray:
        """Distance (m) from each point to the closest point of the path curve."""
        points = np.asarray(points, float)
        return np.linalg.norm(points - self.tip(self.closest_s(points)), axis=-1)

    # ---------------------------------------------------------------- checks

    def nearest_waypoint(self, s: float) -> int:
        return int(np.argmin(np.abs(self.knots_s - s)))

    def _check(self):
        s = np.linspace(0.0, self.length, self.config.check_samples)
        tips = self.tip(s)
        margin_ws = self.arm.workspace_margin(tips)
        if np.any(margin_ws <= 0.0):
            i = int(np.argmax(margin_ws <= 0.0))
            raise PathError(f"path leaves the workspace at s={s[i]:.4f} m (tip {tips[i].round(4).tolist()}"
                            f" m, near waypoint {self.nearest_waypoint(s[i])})")
        try:
            theta = self.arm.inverse_kinematics(tips)
            sing = self.arm.singularity_margin(theta)
        except KinematicsError as exc:
            raise PathError(f"path cannot be followed: {exc}") from None
        if np.any(sing < self.config.min_singularity_margin):
            i = int(np.argmin(sing))  # report the closest approach
            raise PathError(
                f"path comes within {sing[i]:.3f} rad of a singular configuration at s={s[i]:.4f} m "
                f"(tip {tips[i].round(4).tolist()} m, near waypoint {self.nearest_waypoint(s[i])}); "
                f"path.min_singularity_margin is {self.config.min_singularity_margin} rad")
        self._s_ref, self._theta_ref = s, np.unwrap(theta, axis=0)
        jumps = np.abs(np.diff(self._theta_ref, axis=0)).max()
        if jumps > 0.2:
            raise PathError("path: joint angles jump between neighbouring samples "
                            f"({jumps:.3f} rad); the path crosses a branch of the kinematics")
        self.min_singularity_margin = float(sing.min())
        self.s_min_singularity_margin = float(s[int(np.argmin(sing))])
        self.min_workspace_margin = float(margin_ws.min())
