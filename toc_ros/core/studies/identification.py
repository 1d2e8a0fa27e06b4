"""Friction identification as in the paper (§5.2, Fig 10).

In torque mode each motor in turn is driven with a ±5 N m square-wave torque command (the
other motor commanded zero). The actual joint torque is estimated from the encoder
positions the host reads, differentiated twice (Savitzky-Golay), and the known load:
τ_est = M(θ) θ̈ + h(θ, θ̇) + G(θ). The friction estimate is the nominal minus the actual,
T_f = τ_cmd − τ_est, plotted against the joint speed; one least-squares line per direction
per motor gives offsets and slopes in the paper's eq. 19-20 form, as a `LinearFriction`.

Samples are left out near command switches (the filter window and the current loop's
transient straddle them) and below a minimum speed (sticking, the Stribeck region).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter

from ..errors import InputError
from ..model.friction import LinearFriction
from ..plant.plant import Plant

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SquareWaveSettings:
    """The identification experiment. Defaults: the paper's ±5 N m; the rest [ours]."""

    amplitude: float = 5.0  # N m [paper]
    period: float = 1.2  # s, square-wave period [ours]
    cycles: int = 3  # [ours]
    window: int = 41  # samples of the Savitzky-Golay differentiator [ours]
    polyorder: int = 3  # [ours]
    guard: float = 0.03  # s left out after each switch and at the ends [ours]
    min_speed: float = 0.1  # rad/s, slower samples are not fitted [ours]
    start_s: float = 0.5  # start pose: the path point at this fraction of its length [ours]

    def validate(self) -> None:
        checks = [("amplitude", self.amplitude > 0), ("period", self.period > 0),
                  ("cycles", self.cycles >= 1), ("window", self.window >= 5 and self.window % 2 == 1),
                  ("polyorder", 2 <= self.polyorder < self.window), ("guard", self.guard >= 0),
                  ("min_speed", self.min_speed >= 0), ("start_s", 0.0 <= self.start_s <= 1.0)]
        for name, ok in checks:
            if not ok:
                raise InputError(f"identification.{name}: invalid value {getattr(self, name)!r} "
                                 "(amplitude, period > 0; cycles >= 1; odd window >= 5; "
                                 "2 <= polyorder < window; start_s in [0, 1])")


@dataclass
class Record:
    """One square-wave run: samples at the control period (arrays (n,) or (n, 2))."""

    motor: int
    t: np.ndarray
    command: np.ndarray
    position: np.ndarray  # encoder, host
    theta: np.ndarray  # true, for plots
    theta_dot: np.ndarray
    torque: np.ndarray  # actual motor torque (plant's own, for plots)
    saturated: np.ndarray


@dataclass
class Estimate:
    """Torque estimate of one run and the samples kept for the fit (joint = record.motor)."""

    velocity: np.ndarray  # (n, 2) rad/s
    acceleration: np.ndarray  # (n, 2) rad/s²
    torque: np.ndarray  # (n, 2) N m, actual torque from the motion and the load
    friction: np.ndarray  # (n,) N m, nominal − actual on the driven joint
    keep: np.ndarray  # (n,) bool


@dataclass
class Identification:
    """Result: the fitted lines, the runs and the estimates (for plots and reports)."""

    friction: LinearFriction
    records: list[Record] = field(default_factory=list)
    estimates: list[Estimate] = field(default_factory=list)
    residual_rms: np.ndarray | None = None  # (2, 2): motor, direction (positive, negative), N m
    points: np.ndarray | None = None  # (2, 2) numbers of fitted samples


def square_wave(settings: SquareWaveSettings, t: np.ndarray) -> np.ndarray:
    """±amplitude square wave starting with a quarter period positive, so that the motion
    oscillates about the start pose."""
    phase = (t / settings.period + 0.25) % 1.0
    return np.where(phase < 0.5, settings.amplitude, -settings.amplitude)


def run_square_wave(model, config=None, level: str = "full", motor: int = 0,
                    settings: SquareWaveSettings | None = None, progress=None) -> Record:
    """Drive `motor` (0 or 1) with the square wave in torque mode; the other gets zero."""
    settings = settings if settings is not None else SquareWaveSettings()
    settings.validate()
    plant = Plant(model, config, level=level, mode="torque")
    n = int(round(settings.cycles * settings.period / plant.period))
    theta0 = model.path.joint([settings.start_s * model.path.length])[0]
    m = plant.reset(theta0)
    t = np.arange(n + 1) * plant.period
    cmd = np.zeros((n + 1, 2))
    cmd[:, motor] = square_wave(settings, t)
    out = {k: np.empty((n + 1, 2)) for k in ("position", "theta", "theta_dot", "torque")}
    sat = np.zeros((n + 1, 2), bool)
    for k in range(n + 1):
        for key in out:
            out[key][k] = getattr(m, key)
        sat[k] = m.saturated
        if k < n:
            m = plant.step(cmd[k])
        if progress is not None and k % 200 == 0:
            progress(k / n)
    return Record(motor, t, cmd, out["position"], out["theta"], out["theta_dot"], out["torque"], sat)


def estimate(model, record: Record, settings: SquareWaveSettings | None = None) -> Estimate:
    """Actual torque from the encoder positions (twice differentiated) and the arm model."""
    settings = settings if settings is not None else SquareWaveSettings()
    dt = float(record.t[1] - record.t[0])
    pos = record.position
    if len(pos) < settings.window:
        raise InputError(f"identification: run of {len(pos)} samples is shorter than the "
                         f"differentiation window {settings.window}")
    sg = dict(window_length=settings.window, polyorder=settings.polyorder, delta=dt, axis=0)
    theta = savgol_filter(pos, deriv=0, **sg)
    vel = savgol_filter(pos, deriv=1, **sg)
    acc = savgol_filter(pos, deriv=2, **sg)
    tau = model.arm.inverse_dynamics(theta, vel, acc)
    j = record.motor
    cmd = record.command[:, j]
    friction = cmd - tau[:, j]
    # samples clear of the command switches (the command applies from its sample onwards)
    switches = record.t[1:][np.diff(cmd) != 0.0]
    t = record.t
    near = np.zeros(len(t), bool)
    for ts in switches:
        near |= (t > ts - settings.guard) & (t < ts + settings.guard)
    near |= (t < t[0] + settings.guard) | (t > t[-1] - settings.guard)
    keep = ~near & (np.abs(vel[:, j]) >= settings.min_speed) & ~record.saturated[:, j]
    return Estimate(vel, acc, tau, friction, keep)


def fit_lines(velocity: np.ndarray, friction: np.ndarray) -> tuple[tuple[float, float, float, int], ...]:
    """Least-squares line T_f = offset + slope v for each direction.

    Returns ((offset, slope, rms residual, count) positive, (...) negative). Raises
    InputError when a direction has fewer than 10 samples.
    """
    out = []
    for name, mask in (("positive", velocity > 0), ("negative", velocity < 0)):
        v, f = velocity[mask], friction[mask]
        if len(v) < 10:
            raise InputError(f"identification: only {len(v)} samples with {name} velocity; "
                             "lengthen the square-wave period or lower min_speed")
        if np.ptp(v) < 1e-6:
            raise InputError(f"identification: the {name}-velocity samples all have the same "
                             f"speed {v[0]!r} rad/s; no line can be fitted")
        slope, offset = np.polyfit(v, f, 1)
        rms = float(np.sqrt(np.mean((offset + slope * v - f) ** 2)))
        out.append((float(offset), float(slope), rms, len(v)))
    return tuple(out)


def identify_friction(model, config=None, level: str = "full",
                      settings: SquareWaveSettings | None = None, progress=None) -> Identification:
    """Run the square-wave test on both motors and fit eq. 19-20-style lines.

    The result's `friction` is a `LinearFriction` (its `to_dict()` is the `--json` form).
    """
    settings = settings if settings is not None else SquareWaveSettings()
    records, estimates = [], []
    fits = []
    for j in range(2):
        prog = None if progress is None else (lambda f, j=j: progress((j + f) / 2.0))
        rec = run_square_wave(model, config, level, j, settings, prog)
        est = estimate(model, rec, settings)
        v = est.velocity[est.keep, j]
        fits.append(fit_lines(v, est.friction[est.keep]))
        records.append(rec)
        estimates.append(est)
        log.info("motor %d: fitted %s", j + 1, fits[-1])
    lines = LinearFriction(np.array([f[0][0] for f in fits]), np.array([f[0][1] for f in fits]),
                           np.array([f[1][0] for f in fits]), np.array([f[1][1] for f in fits]))
    rms = np.array([[f[0][2], f[1][2]] for f in fits])
    count = np.array([[f[0][3], f[1][3]] for f in fits])
    return Identification(lines, records, estimates, rms, count)
