"""`toc-ros bench plant`: speed of the simulated plant against real time, and its memory
over a long run (figures printed, not asserted)."""

from __future__ import annotations

import dataclasses
import gc
import math
import os
import resource
import statistics
import time

from ..core.model.model import load_model
from ..core.plant.plant import Plant

# (level, driver mode, pwm model)
CASES = (("ideal", "velocity", "averaged"), ("friction", "velocity", "averaged"),
         ("full", "velocity", "averaged"), ("full", "torque", "averaged"),
         ("full", "velocity", "switching"))


def _rss_mb() -> float:
    """Resident set size of this process (MB), from /proc (Linux), else the peak."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _driver(plant, theta0, mode):
    """A bounded 1 Hz motion: velocity mode with a weak position pull, or a square wave."""
    def command(k, m):
        t = k * plant.period
        if mode == "velocity":
            return [0.5 * math.sin(2 * math.pi * t) + 5.0 * (theta0[j] - m.position[j]) for j in range(2)]
        return [5.0 if (t % 1.2) < 0.6 else -5.0, -4.0 if (t % 0.8) < 0.4 else 4.0]
    return command


def _run(plant, theta0, mode, steps):
    m = plant.reset(theta0)
    command = _driver(plant, theta0, mode)
    t0 = time.perf_counter()
    for k in range(steps):
        m = plant.step(command(k, m))
    return time.perf_counter() - t0


def bench_plant(args, progress) -> dict:
    model = load_model(args.config)
    cfg = model.config
    theta0 = model.path.joint([0.5 * model.path.length])[0]
    rows = []
    for level, mode, pwm in CASES:
        c = dataclasses.replace(cfg, driver=dataclasses.replace(cfg.driver, pwm=pwm))
        plant = Plant(model, c, level=level, mode=mode)
        steps = int(round(1.0 / plant.period))
        progress(f"{level} {mode} {pwm}: 1 s simulated, {args.repeats} repeats")
        _run(plant, theta0, mode, steps)  # warm-up
        walls = [_run(plant, theta0, mode, steps) for _ in range(max(args.repeats, 1))]
        wall = statistics.median(walls)
        rows.append({"level": level, "mode": mode, "pwm": pwm, "wall_s_per_simulated_s": wall,
                     "realtime_factor": 1.0 / wall, "step_us": wall / steps * 1e6})
    progress("memory: full plant, 60 s simulated")
    plant = Plant(model, level="full", mode="velocity")
    m = plant.reset(theta0)
    command = _driver(plant, theta0, "velocity")
    samples = []
    for k in range(60000):
        m = plant.step(command(k, m))
        if (k + 1) % 10000 == 0:
            gc.collect()
            samples.append({"simulated_s": (k + 1) * plant.period, "rss_mb": _rss_mb(),
                            "gc_objects": len(gc.get_objects())})
    memory = {"samples": samples, "rss_growth_mb_10_to_60_s": samples[-1]["rss_mb"] - samples[0]["rss_mb"],
              "gc_object_growth_10_to_60_s": samples[-1]["gc_objects"] - samples[0]["gc_objects"]}
    table = [f"{'level':<10}{'mode':<10}{'pwm':<11}{'ms per sim s':>13}{'x real time':>13}"
             f"{'us/step':>9}"]
    for r in rows:
        table.append(f"{r['level']:<10}{r['mode']:<10}{r['pwm']:<11}"
                     f"{r['wall_s_per_simulated_s'] * 1e3:>13.1f}{r['realtime_factor']:>13.1f}"
                     f"{r['step_us']:>9.1f}")
    table.append("memory over 60 s simulated (full plant): " + ", ".join(
        f"{s['simulated_s']:.0f} s: {s['rss_mb']:.1f} MB / {s['gc_objects']} objects" for s in samples))
    table.append(f"growth 10 s -> 60 s: {memory['rss_growth_mb_10_to_60_s']:+.2f} MB RSS, "
                 f"{memory['gc_object_growth_10_to_60_s']:+d} objects")
    return {"rows": rows, "memory": memory, "table": table,
            "note": "median wall time of 1 s of simulated motion (1000 plant.step calls) after a warm-up, "
                    "both joints, motors, drivers, encoders and the arm; in one process"}
