"""Trajectory preshaping (paper §3, eq. 13-16, 21-22): the reference an unmodified PD tracks.

From a nominal trajectory (θ_d, θ̇_d, u_d) the preshaper builds, per joint and sample k:

1. friction compensation (eq. 21):  T_d = u_d + T_f(θ̇_d)          (stage `friction_compensation`)
2. velocity-mode feedforward (eq. 15): v = K_fv ω̂_d + T_d / (K_va K_t)   (stage `feedforward`);
   off: v = T_d / (K_va K_t), i.e. the driver is taken for a pure current amplifier.
   In torque mode the controller output is the torque command itself: v = T_d.
3. inverse of the controller (eq. 13-14, 16): the correction z for which the discrete PD, fed
   z, outputs exactly v (`controller.invert_pd`), and y = θ_d + z   (stage `invert_controller`);
   off: y = θ_d.

With the arm on the nominal (encoder p_k = θ_d,k) the PD's error is then z_k and its output
v_k, so the driver forms K_va (v_k − K_fv ω̂_k) = T_d / K_t: the nominal torque. Two details
make this exact at the sample level rather than only in continuous time:

- ω̂_d is the velocity the *driver* estimates on the nominal (`velocity_estimate`):
  "difference" = (θ_d,k − θ_d,k−1)/T through the driver's velocity filter, as the driver
  computes it from the encoder; "nominal" = θ̇_d(t_k) as eq. 15 is written.
- the driver holds its current for a whole period, while time-optimal torques switch between
  samples (`torque_hold`): "sample" holds T_d(t_k); "interval" holds the mean of T_d over
  [t_k, t_k+1), which gives the interval the nominal impulse. The switch instant inside an
  interval is recovered from the sampled velocities: Δθ̇ = T ((1 − w) θ̈_k + w θ̈_k+1).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..config import DRIVE_MODES, check_choice
from ..errors import ConfigError, InputError
from ..model.friction import LinearFriction
from ..trajectory import Trajectory
from .controller import PDGains, invert_pd
from .first_order import lfilter  # scipy.signal.lfilter, bit for bit, without its 0.8 s import

log = logging.getLogger(__name__)


def _per_joint(where: str, value, n: int) -> np.ndarray:
    a = np.asarray(value, float)
    if a.ndim > 1 or a.size not in (1, n):
        raise ConfigError(f"{where}: expected {n} numbers (one per joint) or one for all, got {a.tolist()}")
    v = np.broadcast_to(a, (n,)).copy()
    if not np.all(np.isfinite(v)):
        raise ConfigError(f"{where}: expected finite numbers, got {v.tolist()}")
    return v


@dataclass(frozen=True)
class DriverGains:
    """What the preshaper assumes about the driver's velocity loop, arrays (n,), one value per
    joint (n: the longest of the three; a single value applies to every joint).

    velocity_loop_gain : K_va, A s/rad (current per rad/s of velocity error)
    velocity_feedback_gain : K_fv, - (weight of the velocity estimate)
    torque_constant : K_t, N m/A
    velocity_filter : time constant τ of the driver's velocity-estimate filter, s
        (ω̂ += α (raw − ω̂) each period, α = 1 − exp(−T/τ); 0: no filter)
    """

    velocity_loop_gain: np.ndarray
    velocity_feedback_gain: np.ndarray
    torque_constant: np.ndarray
    velocity_filter: float = 0.0

    def __post_init__(self):
        names = ("velocity_loop_gain", "velocity_feedback_gain", "torque_constant")
        n = max(np.asarray(getattr(self, name)).size for name in names)
        for name in names:
            object.__setattr__(self, name, _per_joint(f"driver gains.{name}", getattr(self, name), n))
        if not np.all(self.velocity_loop_gain * self.torque_constant > 0):
            raise ConfigError("driver gains: expected K_va K_t > 0, got "
                              f"{(self.velocity_loop_gain * self.torque_constant).tolist()}")

    @classmethod
    def from_config(cls, config) -> DriverGains:
        """From a full `Config` (sections `driver` and `motor`, written by the plant)."""
        drv, mot = config.driver, config.motor
        return cls(drv.velocity_loop_gain, drv.velocity_feedback_gain, mot.torque_constant,
                   float(getattr(drv, "velocity_filter", 0.0)))

    @property
    def torque_gain(self) -> np.ndarray:
        """K_va K_t, N m s/rad: torque per rad/s of velocity command."""
        return self.velocity_loop_gain * self.torque_constant


@dataclass(frozen=True)
class Reference:
    """A preshaped reference, sampled at the controller period; arrays (m, n) (m samples of the
    n joints) unless noted.

    t : (m,) s
    y : reference positions fed to the PD, rad
    theta_d, theta_dot_d : the nominal (extended at rest by the settle time), rad, rad/s
    u_d : nominal rigid-body torque, N m
    T_d : desired motor torque held over each period (friction-compensated when on), N m
    v : controller output that y asks for (velocity mode rad/s, torque mode N m)
    mode : "velocity" or "torque"
    motion_time : s, end of the nominal motion (later samples hold the end point)
    meta : stages used, count of samples whose v exceeds the command limit
    correction : learned correction already added to y, rad (zeros without learning;
        `control.learning`)
    """

    t: np.ndarray
    y: np.ndarray
    theta_d: np.ndarray
    theta_dot_d: np.ndarray
    u_d: np.ndarray
    T_d: np.ndarray
    v: np.ndarray
    mode: str
    motion_time: float
    meta: dict = field(default_factory=dict)
    correction: np.ndarray | None = None

    def __post_init__(self):
        if self.correction is None:
            object.__setattr__(self, "correction", np.zeros_like(self.y))

    def __len__(self) -> int:
        return len(self.t)


def extend_at_rest(traj: Trajectory, duration: float) -> Trajectory:
    """The trajectory followed by `duration` s at rest at its end point (zero torque)."""
    period = traj.sample_period
    extra = int(round(duration / period))
    if extra <= 0:
        return traj
    t = np.concatenate([traj.t, traj.t[-1] + period * np.arange(1, extra + 1)])

    def hold(a, zero=False):
        tail = np.zeros((extra,) + a.shape[1:]) if zero else np.repeat(a[-1:], extra, axis=0)
        return np.concatenate([a, tail])

    meta = dict(traj.meta)
    if "rigid_torque" in meta:
        meta["rigid_torque"] = hold(np.asarray(meta["rigid_torque"], float), zero=True)
    return Trajectory(t, hold(traj.theta), hold(traj.theta_dot, True), hold(traj.theta_ddot, True),
                      hold(traj.torque, True), joint_names=traj.joint_names, meta=meta)


def _switch_weights(theta_dot, theta_ddot, period) -> np.ndarray:
    """Fraction w_k (m,) of each interval [t_k, t_k+1) spent at the values of sample k+1.

    From Δθ̇ = T ((1 − w) θ̈_k + w θ̈_k+1), solved on the joint with the largest jump in θ̈;
    where the acceleration is smooth (jump below 1% of the largest) w = 1/2, the trapezoid
    rule. The last sample gets w = 0.
    """
    n = len(theta_dot)
    w = np.full(n, 0.5)
    w[-1] = 0.0
    jump = np.diff(theta_ddot, axis=0)  # (m-1, n)
    mean_acc = np.diff(theta_dot, axis=0) / period
    j = np.argmax(np.abs(jump), axis=1)
    rows = np.arange(n - 1)
    dj = jump[rows, j]
    big = np.abs(dj) > 0.01 * max(np.abs(jump).max(), 1e-12)
    frac = (mean_acc[rows, j] - theta_ddot[:-1][rows, j]) / np.where(big, dj, 1.0)
    w[:-1] = np.where(big, np.clip(frac, 0.0, 1.0), 0.5)
    return w


def _check_finite(traj: Trajectory, results: dict) -> None:
    """InputError naming the first sample and field of the reference that is not finite."""
    for name, a in results.items():
        bad = ~np.isfinite(a)
        if bad.any():
            k = int(np.argmax(bad.any(axis=1)))
            j = int(np.argmax(bad[k]))
            raise InputError(f"preshaper: reference {name} at sample {k}, joint {j + 1}: non-finite "
                             f"value {a[k, j]} (the trajectory there: theta {traj.theta[k].tolist()} rad, "
                             f"theta_dot {traj.theta_dot[k].tolist()} rad/s, torque "
                             f"{traj.torque[k].tolist()} N m; too large to preshape)")


class Preshaper:
    """Pure map Trajectory -> Reference for one controller and driver.

    Parameters
    ----------
    config : PreshaperConfig
        Stage switches and the discretisation choices (module docstring).
    driver : DriverGains
        Velocity-loop gains the feedforward compensates (velocity mode only).
    gains : PDGains
        The PD being inverted (must be the gains the controller runs with).
    period : float
        Controller period T, s; the trajectory must be sampled at it.
    friction : LinearFriction or None
        Friction model for stage 1 (None: the stage adds nothing).
    mode : {"velocity", "torque"}
    """

    def __init__(self, config, driver: DriverGains | None, gains: PDGains, period: float,
                 friction: LinearFriction | None = None, mode: str = "velocity"):
        self.config = config
        self.mode = check_choice("controller.mode", mode, DRIVE_MODES)
        if self.mode == "velocity" and driver is None:
            raise ConfigError("preshaper: velocity mode needs the driver gains (K_va, K_fv, K_t)")
        self.driver = driver
        self.gains = gains
        self.period = float(period)
        self.friction = friction

    def shape(self, traj: Trajectory, settle_time: float = 0.0, correction=None) -> Reference:
        """Preshape `traj` (sampled at the controller period), extended `settle_time` s at rest;
        `correction` (samples of the extended trajectory, joints), rad, is added to y (a learned
        correction, `control.learning`)."""
        cfg, period = self.config, self.period
        if abs(traj.sample_period - period) > 1e-9 * period or abs(traj.t[0]) > 1e-12:
            raise InputError(f"preshaper: trajectory sampled every {traj.sample_period:.6g} s from "
                             f"t = {traj.t[0]:.6g} s; expected every {period:.6g} s (the controller "
                             "period) from t = 0")
        motion_time = traj.duration
        traj = extend_at_rest(traj, settle_time)
        with np.errstate(all="ignore"):  # an overflow shows as a non-finite result, refused below
            u_d = np.asarray(traj.meta.get("rigid_torque", traj.torque), float)
            T_d = u_d.copy()
            if cfg.friction_compensation and self.friction is not None:
                T_d = T_d + self.friction.torque(traj.theta_dot)
            if cfg.torque_hold == "interval":
                w = _switch_weights(traj.theta_dot, traj.theta_ddot, period)[:, None]
                T_d = (1.0 - w) * T_d + w * np.concatenate([T_d[1:], T_d[-1:]])
            y, v = self.positions_for(traj.theta, traj.theta_dot, T_d)
            if correction is not None:
                correction = np.asarray(correction, float)
                if correction.shape != y.shape:
                    raise InputError(f"preshaper: correction: expected {y.shape[0]} samples of "
                                     f"{y.shape[1]} joints (the trajectory and its settle time), got "
                                     f"shape {correction.shape}")
                y = y + correction
        _check_finite(traj, {"positions y": y, "effort T_d": T_d, "controller output v": v})
        beyond = int(np.count_nonzero(np.any(np.abs(v) > self.gains.limit, axis=1)))
        if beyond and cfg.invert_controller:
            log.warning("preshaper: %d samples ask for a command beyond the controller limit %s",
                        beyond, self.gains.limit.tolist())
        meta = {"friction_compensation": bool(cfg.friction_compensation and self.friction is not None),
                "feedforward": bool(cfg.feedforward and self.mode == "velocity"),
                "invert_controller": bool(cfg.invert_controller), "torque_hold": cfg.torque_hold,
                "velocity_estimate": cfg.velocity_estimate, "samples_beyond_limit": beyond}
        return Reference(traj.t, y, traj.theta, traj.theta_dot, u_d, T_d, v, self.mode, motion_time, meta,
                         correction)

    def positions_for(self, theta, theta_dot, torque) -> tuple[np.ndarray, np.ndarray]:
        """Stages 2-3 for positions θ, velocities θ̇ and the torque T_d to deliver (m, n): the
        reference y that the PD turns into the output v, and v. Linear in its arguments: the
        learning law (`control.learning`) applies it to small deviations."""
        cfg = self.config
        if self.mode == "velocity":
            v = torque / self.driver.torque_gain
            if cfg.feedforward:
                v = v + self.driver.velocity_feedback_gain * self._driver_velocity(theta, theta_dot)
        else:
            v = torque
        if cfg.invert_controller:
            return theta + invert_pd(self.gains, self.period, v), v
        return np.array(theta, float), v

    def _driver_velocity(self, th, theta_dot) -> np.ndarray:
        """The velocity estimate the driver forms on the positions th (m, n), velocities θ̇."""
        if self.config.velocity_estimate == "nominal":
            return theta_dot
        diff = np.diff(th, axis=0, prepend=th[:1]) / self.period
        tau = self.driver.velocity_filter
        if tau <= 0.0:
            return diff
        alpha = 1.0 - np.exp(-self.period / tau)  # the driver's exponential smoothing
        return lfilter([alpha], [1.0, -(1.0 - alpha)], diff, axis=0)
