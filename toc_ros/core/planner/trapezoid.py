"""The trapezoidal tip-speed profile along the path (paper §6.3), the usual alternative.

Constant tip acceleration A up to the cruise speed v, cruise, constant deceleration A to
rest: with path length L the motion time is T = L/v + v/A (v <= √(A L); above that the
profile is a triangle with T = 2√(L/A)). Given T instead, v = (A T - √(A²T² - 4 A L))/2,
which needs T >= 2√(L/A). The "equivalent trapezoid" has the optimal motion time.

The torques are the inverse dynamics of the resulting motion; `vlc_crossings` counts how
often ṡ crosses the velocity limit curve of the given limits (the paper's trapezoid at
1.17 s crosses it twice and needs a peak torque above 90 N m where the plan uses 10).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..config import check_samples
from ..errors import InputError
from .bounds import limit_arrays, make_bounds
from .grid import path_grid
from .sampling import build_trajectory


@dataclass(frozen=True)
class TrapezoidInfo:
    max_tip_speed_m_s: float
    accel_m_s2: float
    motion_time_s: float
    peak_abs_torque_nm: tuple[float, ...]
    max_torque_ratio: float      # max |τ| / limit over samples and joints
    vlc_crossings: int           # sign changes of ṡ - ṡ_lim(s)
    above_vlc_fraction: float    # fraction of samples above the velocity limit curve

    def to_dict(self) -> dict:
        d = asdict(self)
        d["peak_abs_torque_nm"] = list(self.peak_abs_torque_nm)
        return d


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise InputError(f"trapezoid.{name}: expected a finite number > 0, got {value!r}")
    return float(value)


def trapezoid(model, max_speed: float | None = None, motion_time: float | None = None,
              accel: float = 8.0, sample_period: float = 1e-3, limits=None,
              grid_points: int = 1000):
    """Trapezoidal tip-speed profile given the cruise speed (m/s) or the motion time (s).

    Returns a Trajectory whose `meta["trapezoid"]` is a `TrapezoidInfo` (as a dict).
    """
    if (max_speed is None) == (motion_time is None):
        raise InputError("trapezoid: give exactly one of max_speed (m/s) and motion_time (s)")
    A = _positive("accel", accel)
    dt = _positive("sample_period", sample_period)
    L = float(model.path.length)
    if max_speed is not None:
        v = min(_positive("max_speed", max_speed), math.sqrt(A * L))
    else:
        T = _positive("motion_time", motion_time)
        t_min = 2.0 * math.sqrt(L / A)
        if T < t_min * (1 - 1e-12):
            raise InputError(f"trapezoid.motion_time: {T:.4g} s is too short for accel={A:g} m/s^2 over "
                             f"{L:.4g} m; the triangle profile needs at least {t_min:.4g} s")
        disc = max(A * A * T * T - 4.0 * A * L, 0.0)
        # the smaller root of v² − A T v + A L = 0, in the form without cancellation
        # ((A T − √disc) / 2 loses digits when the cruise is long: v ≪ A T)
        v = 2.0 * A * L / (A * T + math.sqrt(disc))
    t1 = v / A                    # end of acceleration
    if motion_time is None:
        T = L / v + v / A
    t2 = T - t1                   # start of deceleration
    check_samples(f"trapezoid: motion time {T:.4g} s (from motion_time, or max_speed and accel) / "
                  f"sample period {dt:g} s", T / dt + 1)
    m = int(math.ceil(T / dt - 1e-9)) + 1
    t = np.arange(m) * dt
    tc = np.minimum(t, T)
    s = np.where(tc < t1, 0.5 * A * tc**2,
                 np.where(tc < t2, 0.5 * A * t1**2 + v * (tc - t1), L - 0.5 * A * (T - tc) ** 2))
    sd = np.where(tc < t1, A * tc, np.where(tc < t2, v, A * (T - tc)))
    sdd = np.where(tc < t1, A, np.where(tc < t2, 0.0, -A))
    done = t >= T * (1 - 1e-12)
    s, sd, sdd = np.clip(s, 0.0, L), np.maximum(sd, 0.0), sdd
    s[done], sd[done], sdd[done] = L, 0.0, 0.0
    grid = path_grid(model, grid_points)
    traj = build_trajectory(model, grid, t, s, sd, sdd, meta={"method": "trapezoid"})
    info = _assess(model, grid, traj, limits, v, A, T)
    traj.meta["trapezoid"] = info.to_dict()
    traj.meta["motion_time_s"] = T
    return traj


def equivalent_trapezoid(model, motion_time: float, accel: float = 8.0, sample_period: float = 1e-3,
                         limits=None, grid_points: int = 1000):
    """The trapezoid with the given (usually the optimal) motion time; see `trapezoid`."""
    return trapezoid(model, motion_time=motion_time, accel=accel, sample_period=sample_period,
                     limits=limits, grid_points=grid_points)


def _assess(model, grid, traj, limits, v, A, T) -> TrapezoidInfo:
    if limits is None:
        limits = model.config.limits
    tmin, tmax = limit_arrays(limits, traj.torque.shape[1])
    a, b, c = grid.coefficients(traj.s)
    x_mvc = make_bounds(traj.s, a, b, c, tmin, tmax).mvc()
    gap = np.sign(traj.s_dot**2 - x_mvc)
    moving = (traj.s_dot > 0) & np.isfinite(x_mvc)
    g = gap[moving]
    g = g[g != 0]
    crossings = int(np.count_nonzero(g[1:] != g[:-1]))
    ratio = np.maximum(traj.torque / tmax, traj.torque / tmin)
    above = float(np.mean(gap[moving] > 0)) if moving.any() else 0.0
    return TrapezoidInfo(float(v), float(A), float(T), tuple(np.abs(traj.torque).max(axis=0).tolist()),
                         float(ratio.max()), crossings, above)
