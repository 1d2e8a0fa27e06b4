"""Period jitter of a periodic loop run on the wall clock (the real-time mode's 1 kHz loops).

A loop ticks at deadlines t_k = t_0 + k T. `PeriodStats` records, for each tick, the actual
interval since the previous tick and its error from T, and counts overruns: ticks that
started a whole period or more after their deadline (a slot was missed; the loop then skips
to the next deadline in the future). Percentiles cover the last `window` ticks; the maximum
and the counts cover the whole run.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError


class PeriodStats:
    """Streaming statistics of a loop's tick times.

    Examples
    --------
    >>> s = PeriodStats(1e-3)
    >>> for t in (0.0, 0.001, 0.0021, 0.003):
    ...     s.tick(t)
    >>> s.summary()["max_period_error_us"]
    100.0
    """

    def __init__(self, period: float, window: int = 10000):
        if not (np.isfinite(period) and period > 0):
            raise ConfigError(f"period: expected a positive time in s, got {period!r}")
        self.period = float(period)
        self._errors = np.zeros(int(window))
        self.reset()

    def reset(self) -> None:
        self.ticks = 0
        self.overruns = 0
        self.max_error = 0.0
        self._last = None
        self._n = 0

    def tick(self, t: float, lateness: float = 0.0) -> None:
        """A tick that started at wall time `t` (s), `lateness` s after its deadline."""
        if self._last is not None:
            err = (t - self._last) - self.period
            self._errors[self._n % len(self._errors)] = err
            self._n += 1
            self.max_error = max(self.max_error, abs(err))
        if lateness >= self.period:
            self.overruns += 1
        self._last = t
        self.ticks += 1

    def summary(self) -> dict:
        """Median, 99th percentile and maximum of |interval − T| (µs), overrun count."""
        e = np.abs(self._errors[: min(self._n, len(self._errors))])
        med = float(np.median(e)) if len(e) else 0.0
        p99 = float(np.percentile(e, 99)) if len(e) else 0.0
        return {"ticks": self.ticks, "median_period_error_us": round(1e6 * med, 3),
                "p99_period_error_us": round(1e6 * p99, 3),
                "max_period_error_us": round(1e6 * self.max_error, 3), "overruns": self.overruns}
