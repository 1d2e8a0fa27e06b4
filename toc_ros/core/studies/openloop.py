"""The open-loop experiment of the paper (§5, Figs 5-9).

The ±5 N m square wave of the identification (`identification.run_square_wave`, each motor
in turn, torque mode) is applied to every plant level. For each run:

- nominal vs actual torque: the actual torque is estimated as in the paper from the encoder
  positions and the known load; the plant's own motor torque (1 ms means) shows the ripple;
- nominal vs actual position: the nominal position integrates the nominal torques through
  the rigid-body model (that is the `ideal` level), the actual one is the level's encoder.

Then the `full` plant plays the measured arm, and simpler models of it are compared with
it as in Figs 7-9: the rigid model; the motor model alone (eq. 17-18 and the driver, no
joint friction); the motor model with stiction and Coulomb friction but no viscous term;
the rigid model with the eq. 19-20 lines (the `friction` level).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..config import PLANT_LEVELS, Config, JointFrictionConfig, StictionDirection
from .identification import Estimate, Record, SquareWaveSettings, estimate, run_square_wave

# models of the full plant: name -> (plant level, change of the true friction)
MODELS = {"rigid": ("ideal", None), "motor": ("full", "none"), "motor_stiction": ("full", "stiction"),
          "friction_lines": ("friction", None)}
_RIPPLE_WINDOW = 25  # samples (ms) of the moving average the ripple is measured against


@dataclass
class Run:
    record: Record
    estimate: Estimate


@dataclass
class OpenLoopResult:
    settings: SquareWaveSettings
    runs: dict = field(default_factory=dict)  # name -> [Run motor 1, Run motor 2]
    summary: dict = field(default_factory=dict)


def _friction_variant(config: Config, change: str | None) -> Config:
    if change is None:
        return config
    joints = []
    for j in config.plant.friction:
        if change == "none":
            z = StictionDirection(0.0, 0.0, 0.0)
            joints.append(JointFrictionConfig(z, z, j.stribeck_velocity))
        else:  # stiction and Coulomb only
            joints.append(dataclasses.replace(j, positive=dataclasses.replace(j.positive, viscous=0.0),
                                              negative=dataclasses.replace(j.negative, viscous=0.0)))
    return dataclasses.replace(config, plant=dataclasses.replace(config.plant, friction=tuple(joints)))


def _ripple(torque: np.ndarray, keep: np.ndarray) -> float:
    kernel = np.ones(_RIPPLE_WINDOW) / _RIPPLE_WINDOW
    smooth = np.convolve(torque, kernel, mode="same")
    return float(np.sqrt(np.mean((torque - smooth)[keep] ** 2)))


def _gap(a: np.ndarray, b: np.ndarray, keep=None) -> float:
    d = a - b if keep is None else (a - b)[keep]
    return float(np.sqrt(np.mean(d**2)))


def open_loop(model, config: Config | None = None, settings: SquareWaveSettings | None = None,
              progress=None) -> OpenLoopResult:
    """Run the square wave on each plant level and each model of the full plant."""
    settings = settings if settings is not None else SquareWaveSettings()
    cfg = config if config is not None else model.config
    names = list(PLANT_LEVELS) + [m for m in MODELS if m not in ("rigid", "friction_lines")]
    res = OpenLoopResult(settings)
    total = 2 * len(names)
    done = 0
    for name in names:
        level, change = (name, None) if name in PLANT_LEVELS else MODELS[name]
        variant = _friction_variant(cfg, change)
        res.runs[name] = []
        for j in range(2):
            def prog(f, done=done):
                if progress is not None:
                    progress((done + f) / total)
            rec = run_square_wave(model, variant, level, j, settings, prog)
            res.runs[name].append(Run(rec, estimate(model, rec, settings)))
            done += 1
    res.runs["rigid"] = res.runs["ideal"]
    res.runs["friction_lines"] = res.runs["friction"]
    res.summary = summarise(res)
    return res


def summarise(res: OpenLoopResult) -> dict:
    """Numbers of the experiment (the `toc-ros open-loop --json` form)."""
    s = res.settings
    out = {"amplitude_nm": s.amplitude, "period_s": s.period, "cycles": s.cycles, "levels": {},
           "models_vs_full": {}}
    for level in PLANT_LEVELS:
        per = {}
        for j in range(2):
            run, nominal = res.runs[level][j], res.runs["ideal"][j]
            rec, est = run.record, run.estimate
            keep = est.keep
            gap = rec.command[:, j] - est.torque[:, j]  # nominal - actual on the driven joint
            v = est.velocity[:, j]
            per[f"motor{j + 1}"] = {
                "torque_gap_rms_nm": _gap(rec.command[:, j], est.torque[:, j], keep),
                "torque_gap_mean_positive_nm": float(np.mean(gap[keep & (v > 0)])),
                "torque_gap_mean_negative_nm": float(np.mean(gap[keep & (v < 0)])),
                "ripple_rms_nm": _ripple(rec.torque[:, j], keep),
                "position_gap_rms_rad": _gap(rec.position[:, j], nominal.record.position[:, j]),
                "position_gap_final_rad": float(rec.position[-1, j] - nominal.record.position[-1, j]),
            }
        out["levels"][level] = per
    for name in MODELS:
        per = {}
        for j in range(2):
            a, b = res.runs[name][j], res.runs["full"][j]
            keep = a.estimate.keep & b.estimate.keep
            per[f"motor{j + 1}"] = {
                "torque_gap_rms_nm": _gap(a.estimate.torque[:, j], b.estimate.torque[:, j], keep),
                "position_gap_rms_rad": _gap(a.record.position[:, j], b.record.position[:, j]),
            }
        out["models_vs_full"][name] = per
    return out
