"""A geometric path in joint space: waypoints joined by a C2 cubic spline (as MoveIt hands them out).

The path parameter s is the chord length in joint space: waypoint i sits at
s_i = Σ_(k<i) |q_(k+1) − q_k| (Euclidean norm over the joints, in rad), so s runs from 0 to the
polygon's length and ds ≈ |dq| near the waypoints. q(s) is the natural cubic spline through
(s_i, q_i): C2, with q″ = 0 at both ends. `sample(s)` gives q, q′ = dq/ds and q″ = d²q/ds², the
inputs of the planner's coefficients, as the five-bar's tip path does.

Checks at construction, each refusal naming the waypoint or the path position: finite
waypoints of the arm's joint count, distinct consecutive waypoints, every waypoint and the
spline between them (sampled densely) within the joint limits. `check_start` refuses a path
that does not start where the arm is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PathError
from .spline import natural_spline


@dataclass(frozen=True)
class JointPathSample:
    """Path quantities at s (m,): θ, θ′, θ″ (m, n)."""

    s: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray


class JointPath:
    """C2 spline through joint-space waypoints (k, n), parametrised by chord length s (rad).

    lower, upper : (n,) joint limits the whole path must keep, rad (None: no check)
    joint_names : names for the messages of refusals
    check_samples : samples per spline piece for the limit check
    """

    s_unit = "rad"  # the unit of s in messages (the chord length in joint space)

    def __init__(self, waypoints, lower=None, upper=None, joint_names=None, check_samples: int = 50):
        q = np.asarray(waypoints, float)
        if q.ndim != 2 or len(q) < 2:
            raise PathError(f"path.waypoints: expected at least 2 joint-space points, got shape {q.shape}")
        n = q.shape[1]
        names = tuple(joint_names) if joint_names is not None else tuple(f"joint{j + 1}" for j in range(n))
        if len(names) != n:
            raise PathError(f"path.waypoints: {n} joints per waypoint, the arm has {len(names)} ({names})")
        bad = ~np.isfinite(q)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise PathError(f"path.waypoints[{i}]: {names[j]} is {q[i, j]!r}; expected a finite angle")
        chord = np.linalg.norm(np.diff(q, axis=0), axis=1)
        if np.any(chord < 1e-9):
            i = int(np.argmax(chord < 1e-9))
            raise PathError(f"path.waypoints[{i + 1}]: coincides with waypoint {i}; consecutive waypoints "
                            "must differ")
        self.joint_names = names
        self.waypoints = q
        self.knots_s = np.concatenate([[0.0], np.cumsum(chord)])
        self.length = float(self.knots_s[-1])
        self._spline = natural_spline(self.knots_s, q)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self.lower = None if lower is None else np.asarray(lower, float)
        self.upper = None if upper is None else np.asarray(upper, float)
        self._check_limits(check_samples)

    def _check_limits(self, per_piece: int) -> None:
        if self.lower is None and self.upper is None:
            return
        lo = self.lower if self.lower is not None else np.full(len(self.joint_names), -np.inf)
        hi = self.upper if self.upper is not None else np.full(len(self.joint_names), np.inf)
        for i, p in enumerate(self.waypoints):
            out = (p < lo) | (p > hi)
            if out.any():
                j = int(np.argmax(out))
                raise PathError(f"path.waypoints[{i}]: {self.joint_names[j]} = {p[j]:.6g} rad is outside its "
                                f"limits [{lo[j]:.6g}, {hi[j]:.6g}] rad")
        s = np.concatenate([np.linspace(a, b, per_piece, endpoint=False)
                            for a, b in zip(self.knots_s[:-1], self.knots_s[1:])] + [[self.length]])
        q = self._spline(s)
        out = (q < lo) | (q > hi)
        if out.any():
            k, j = np.argwhere(out)[0]
            near = int(np.argmin(np.abs(self.knots_s - s[k])))
            raise PathError(f"path at s = {s[k]:.6g} rad (near waypoint {near}): the spline takes "
                            f"{self.joint_names[j]} to {q[k, j]:.6g} rad, outside its limits [{lo[j]:.6g}, "
                            f"{hi[j]:.6g}] rad (it overshoots between waypoints: add one or move them)")

    def _s(self, s) -> np.ndarray:
        s = np.asarray(s, float)
        if not np.all(np.isfinite(s)) or np.any(s < -1e-12) or np.any(s > self.length * (1 + 1e-12)):
            raise PathError(f"path: s outside [0, {self.length:.6g}] rad")
        return np.clip(s, 0.0, self.length)

    def joint(self, s) -> np.ndarray:
        """θ(s) (m, n), rad."""
        return self._spline(self._s(s))

    def sample(self, s) -> JointPathSample:
        """θ, θ′, θ″ at s (m,)."""
        s = self._s(s)
        out = JointPathSample(s, self._spline(s), self._d1(s), self._d2(s))
        for name, a in (("theta", out.theta), ("dtheta", out.dtheta), ("ddtheta", out.ddtheta)):
            if not np.all(np.isfinite(a)):
                k = int(np.argmax(~np.all(np.isfinite(a), axis=1)))
                raise PathError(f"path at s = {s[k]:.6g} rad: {name} is not finite")
        return out


def check_start(path: JointPath, position, tolerance: float, where: str = "path") -> None:
    """PathError when the path's first waypoint is more than `tolerance` rad from the arm's
    `position` (n,) rad in some joint; the message names the joint farthest off and its distance."""
    position = np.asarray(position, float)
    d = np.abs(path.waypoints[0] - position)
    j = int(np.argmax(d))
    if d[j] > tolerance:
        raise PathError(f"{where}.waypoints[0]: {path.joint_names[j]} is {d[j]:.6g} rad from the arm's "
                        f"position {position[j]:.6g} rad (start tolerance {tolerance:g} rad); a path "
                        "starts where the arm is")
