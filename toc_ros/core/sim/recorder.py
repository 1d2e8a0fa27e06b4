"""Assemble a `RunResult` from the per-tick records a distributed loop delivers.

The node graph splits the offline runner's loop over processes: the plant reports each
sample (true state, the torque and driver limits of the period just ended) stamped with its
time, the controller each tick's command (with the reference it followed and whether its
limit clipped) stamped with the time of the state it answered, counted from the start of
the reference. Records arrive in any order; `RunRecorder` keys them by integer nanoseconds
and, once the motion and its settle time are covered, lays them out as `run_closed_loop` does, so that
`metrics.evaluate` gives the offline numbers for a lock-step run.

In real time the plant's samples are not exactly one period apart and a tick may answer an
older state; samples are then taken as they come and each interval gets the limit flags of
the tick that answered the sample opening it.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .result import RunResult


class RunRecorder:
    """Records of one motion of `n_ticks` control periods of `period` s.

    Parameters
    ----------
    n_ticks : number of controller ticks of the motion (the reference's length, settle
        time included); the run has n_ticks + 1 samples
    period : control period, s
    start_ns : stamp of the state the first tick answered, ns
    """

    def __init__(self, n_ticks: int, period: float, start_ns: int):
        if n_ticks < 1:
            raise InputError(f"recorder: expected at least one tick, got {n_ticks}")
        self.n = int(n_ticks)
        self.period = float(period)
        self.period_ns = int(round(period * 1e9))
        self.start_ns = int(start_ns)
        self.end_ns = self.start_ns + self.n * self.period_ns
        self._samples: dict[int, tuple] = {}
        self._ticks: dict[int, tuple] = {}
        self._last_ns = self.start_ns - 1
        self._max_index = -1

    def add_sample(self, ns: int, theta, theta_dot, torque, saturated) -> None:
        """Plant sample stamped `ns`: true θ, θ̇ (n,), the motor torque (n,) and the driver
        limit flags (n,) of the period that ended at it."""
        if self.start_ns <= ns <= self.end_ns + self.period_ns // 2:
            self._samples[int(ns)] = (theta, theta_dot, torque, saturated)
            self._last_ns = max(self._last_ns, int(ns))

    def add_tick(self, index: int, ns: int, reference, command, saturated, position=None,
                 velocity=None) -> None:
        """Controller tick number `index` (0 at the start), answering the state stamped `ns`:
        reference y, command, limit flags (n,); optionally the encoder position and the
        driver's velocity estimate it read (else the run reports the true state there)."""
        self._max_index = max(self._max_index, int(index))
        if 0 <= index < self.n:
            self._ticks[int(index)] = (int(ns), reference, position, velocity, command, saturated)

    @property
    def samples(self) -> int:
        return len(self._samples)

    @property
    def complete(self) -> bool:
        """The last tick (or a later one) is in and a sample at or past the end of the motion."""
        return self._max_index >= self.n - 1 and self._last_ns >= self.end_ns - self.period_ns // 2

    def progress(self) -> float:
        """Fraction of the motion covered by samples, 0 .. 1."""
        return min(1.0, max(0.0, (self._last_ns - self.start_ns) / (self.end_ns - self.start_ns)))

    def result(self, model, motion_time: float, lockstep: bool = True) -> RunResult:
        """The run as `run_closed_loop` returns it. With `lockstep`, every sample must be
        there, exactly one period apart (InputError naming the first gap otherwise). The
        last sample, which no tick answers, repeats the last tick's reference and encoder
        readings; encoder readings not recorded are the true state."""
        ns = np.array(sorted(self._samples), np.int64)
        ns = ns[ns <= self.end_ns + self.period_ns // 2]
        if lockstep:
            want = self.start_ns + self.period_ns * np.arange(self.n + 1)
            if len(ns) != len(want) or np.any(ns != want):
                missing = np.setdiff1d(want, ns)
                raise InputError(f"recorder: {len(missing)} of {self.n + 1} samples missing, first at "
                                 f"t = {(missing[0] - self.start_ns) / 1e9 if len(missing) else 0:.4f} s "
                                 "after the start")
        if len(ns) < 2:
            raise InputError(f"recorder: expected at least 2 samples, got {len(ns)}")
        rows = [self._samples[k] for k in ns]
        theta = np.array([r[0] for r in rows], float)
        theta_dot = np.array([r[1] for r in rows], float)
        torque = np.array([r[2] for r in rows[1:]], float)
        plant_sat = np.array([r[3] for r in rows[1:]], bool)
        by_state = {}
        for k in sorted(self._ticks):  # the latest tick answering a state wins
            by_state[self._ticks[k][0]] = self._ticks[k]
        m, n_j = len(ns) - 1, theta.shape[1]
        reference = np.empty((m + 1, n_j))
        position = np.empty((m + 1, n_j))
        velocity = np.empty((m + 1, n_j))
        command = np.zeros((m, n_j))
        ctrl_sat = np.zeros((m, n_j), bool)
        last = self._ticks[min(self._ticks)] if self._ticks else None
        for i, k in enumerate(ns):
            tick = by_state.get(int(k), last)
            if tick is None:
                raise InputError("recorder: no controller tick recorded")
            last = tick
            reference[i] = tick[1]
            position[i] = theta[i] if tick[2] is None else tick[2]
            velocity[i] = theta_dot[i] if tick[3] is None else tick[3]
            if i < m:
                command[i] = tick[4]
                ctrl_sat[i] = tick[5] if int(k) in by_state else False
        t = (ns - self.start_ns) / 1e9
        # a serial arm's model has no tip path: its run is scored in joint space
        fk = getattr(model.arm, "forward_kinematics", None) if model is not None else None
        tip = fk(theta) if fk is not None else None
        meta = {"samples": int(len(ns)), "ticks": len(self._ticks), "lockstep": bool(lockstep)}
        return RunResult(t, theta, theta_dot, position, velocity, reference, tip, command,
                         torque, plant_sat | ctrl_sat, float(motion_time), meta)
