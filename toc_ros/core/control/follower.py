"""Feed a preshaped reference to the PD controller tick by tick, as the offline runner does.

The controller node calls this once per control period, in lock-step or in real time, and
keeps the order of `runner.run_closed_loop` exactly: `controller.reset()` when the reference
starts, then at tick i `command = controller.update(y_i, p_i)` with p_i the encoder position
of the state for that tick; after the last sample y is held (the arm holds the end point).
Starting needs the arm at the reference's first point; a controller restarted in the middle
of a motion may instead rejoin the reference at the sample whose nominal position is nearest
the arm, if the arm is moving and that sample is within the rejoin tolerance. (The nominal
θ_d, not y, fixes the time: the preshaped y runs ahead of the nominal by the correction z,
some mrad at peak torque, which would put the rejoin several samples late.)
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError, InputError


class ReferenceFollower:
    """Tick-by-tick driver of a `PDController` along reference positions y (m, n): m samples
    of the controller's n joints.

    Parameters
    ----------
    controller : PDController
    start_tolerance : float
        Largest |p − y_0| per joint, rad, at which a reference may start.
    rejoin_speed : float
        Smallest joint speed, rad/s, at which a moving arm may rejoin a reference mid-way
        (inf: never).
    rejoin_tolerance : float
        Largest |p − y_k| per joint, rad, at the sample a moving arm rejoins.

    Examples
    --------
    >>> from toc_ros.core.control.controller import PDController, PDGains
    >>> pd = PDController(PDGains([100.0, 100.0], [0.0, 0.0], [np.inf, np.inf]), 1e-3)
    >>> f = ReferenceFollower(pd, start_tolerance=0.01)
    >>> y = np.array([[0.0, 0.0], [0.01, 0.0]])
    >>> f.start(y, f.start_index(y, [0.0, 0.0], [0.0, 0.0]))
    >>> f.tick([0.0, 0.0]).tolist(), f.tick([0.0, 0.0]).tolist(), f.finished
    ([0.0, 0.0], [1.0, 0.0], True)
    """

    def __init__(self, controller, start_tolerance: float, rejoin_speed: float = np.inf,
                 rejoin_tolerance: float = 0.02):
        for name, v in (("start_tolerance", start_tolerance), ("rejoin_tolerance", rejoin_tolerance)):
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"{name}: expected a positive angle in rad, got {v!r}")
        if not rejoin_speed > 0:
            raise ConfigError(f"rejoin_speed: expected a positive speed in rad/s, got {rejoin_speed!r}")
        self.controller = controller
        self.start_tolerance = float(start_tolerance)
        self.rejoin_speed = float(rejoin_speed)
        self.rejoin_tolerance = float(rejoin_tolerance)
        self.y = None
        self.index = 0

    @property
    def active(self) -> bool:
        return self.y is not None

    @property
    def finished(self) -> bool:
        """True once every sample of the reference has been commanded (then y is held)."""
        return self.y is not None and self.index >= len(self.y)

    def start_index(self, y, position, velocity, rejoin: bool = True, nominal=None) -> int:
        """Tick at which reference `y` can start for an arm at `position` (rad) moving at
        `velocity` (rad/s): 0 at its first point, or (with `rejoin`) the sample whose
        `nominal` position (m, 2) — default y — is nearest a moving arm. Raises InputError
        with the reason otherwise."""
        y = np.asarray(y, float)
        p = np.asarray(position, float)
        gap = np.abs(p - y[0])
        moving = np.max(np.abs(velocity)) >= self.rejoin_speed
        if rejoin and moving:  # a moving arm is somewhere along it, not at its start
            path = y if nominal is None else np.asarray(nominal, float)
            dist = np.max(np.abs(path - p), axis=1)
            k = int(np.argmin(dist))
            if dist[k] <= self.rejoin_tolerance:
                return k
        elif np.all(gap <= self.start_tolerance):
            return 0
        raise InputError(f"first point {np.round(y[0], 6).tolist()} rad is {np.round(gap, 6).tolist()} "
                         f"rad from the arm at {np.round(p, 6).tolist()} rad (start tolerance "
                         f"{self.start_tolerance:g} rad)")

    def start(self, y, index: int = 0) -> None:
        """Follow `y` (m, n) from tick `index`; the PD starts afresh (a rejoin takes the first
        error as the previous one, so there is no derivative kick)."""
        y = np.asarray(y, float)
        n = self.controller.gains.joints
        if y.ndim != 2 or y.shape[1] != n or len(y) < 1:
            raise InputError(f"reference: expected positions of shape (m, {n}) (m samples of the "
                             f"controller's {n} joints), got {y.shape}")
        self.y = y
        self.index = int(index)
        if index == 0:
            self.controller.reset()
        else:
            self.controller.reset(previous_error=None)

    def tick(self, position, index: int | None = None) -> np.ndarray:
        """Command (n,) for this tick from the encoder position (rad); advances one sample.
        A real-time loop passes the `index` of the sample due now (its ticks may be late or
        missed; the reference must follow time, not the count of ticks)."""
        if self.y is None:
            raise InputError("follower.tick: no reference started")
        if index is not None:
            self.index = max(int(index), 0)
        y = self.y[min(self.index, len(self.y) - 1)]
        self.index += 1
        return self.controller.update(y, position)

    @property
    def current(self) -> np.ndarray:
        """Reference position (n,) the last tick used."""
        return self.y[min(max(self.index - 1, 0), len(self.y) - 1)]

    def stop(self) -> None:
        self.y = None
        self.index = 0
