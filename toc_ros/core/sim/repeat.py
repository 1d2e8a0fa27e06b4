"""Repeat one motion on the plant: motion, return, motion, ... with optional learning.

Each repetition j runs the preshaped motion along the path, then the time-optimal return
along the reversed path (`model.reversed_model`), each followed by the settle time at rest; the
next repetition starts where the return left the arm. The motion is scored (`metrics.evaluate`),
the return is not. With learning on, the correction of the motion's reference is updated after
each repetition from the encoder errors it measured (`control.learning.LearningLaw`).

One plant runs the whole sequence, its state carrying on from each run to the next; at the
start of repetition j it takes the friction drift of trial j (`Plant.new_trial`, correlated
with the previous one). `payload_change` = (j0, factor) multiplies the true payload from
repetition j0 on (the arm as built changes, the model keeps its own).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..control.learning import LearningLaw
from ..errors import ConfigError
from ..model.model import reversed_model
from ..plant.plant import Plant
from .metrics import evaluate
from .nominal import config_friction, nominal_plan
from .runner import make_controller, make_preshaper, run_closed_loop


@dataclass(frozen=True)
class Repetition:
    """One repetition: its index, the motion's metrics (`metrics.evaluate`), the correction its
    reference carried (n, 2) rad, and of the return: the largest |motor torque| per joint
    (N m) and where it left the arm against the path's start (rad)."""

    index: int
    metrics: dict
    correction: np.ndarray
    return_metrics: dict = field(default_factory=dict)


@dataclass(frozen=True)
class RepeatedMotion:
    """Everything `repeat` produced: the repetitions, the final learned correction and the
    motion's and the return's nominal trajectories and references (without correction)."""

    repetitions: list
    correction: np.ndarray
    trajectory: object
    reference: object
    return_trajectory: object
    meta: dict = field(default_factory=dict)


def shifted(run):
    """`run` with its times counted from its first sample (a run that continues the plant's
    clock), as the metrics compare them with the nominal's."""
    return replace(run, t=run.t - run.t[0])


def repeat(model, repetitions: int, mode: str = "preshape-friction", plant_level: str = "full",
           learning: bool = True, learning_config=None, torque_limit: float | None = None,
           correction=None, payload_change: tuple[int, float] | None = None, progress=None) -> RepeatedMotion:
    """Run `repetitions` repetitions of the default motion (see the module docstring).

    Parameters
    ----------
    model : Model
    repetitions : number of motions (each followed by its return)
    mode : the preshaper mode of the motion and the return (runner.MODES)
    plant_level : "ideal", "friction" or "full"
    learning : update the motion's correction after each repetition
    learning_config : LearningConfig (default `model.config.learning`)
    torque_limit : N m, ±limit for both joints (default: the config's limits)
    correction : (n, 2) rad, the correction of the first repetition (e.g. a saved one)
    payload_change : (j0, factor): the true payload times `factor` from repetition j0 on
    progress : callable(Repetition) after each repetition
    """
    if not (isinstance(repetitions, int) and repetitions >= 1):
        raise ConfigError(f"repetitions: expected a whole number >= 1, got {repetitions!r}")
    if payload_change is not None:
        at, factor = payload_change
        if not (isinstance(at, int) and at >= 0 and np.isfinite(factor) and factor > 0):
            raise ConfigError("payload_change: expected (repetition >= 0, factor > 0), "
                              f"got {payload_change!r}")
    cfg = model.config
    lcfg = learning_config or cfg.learning
    drive = cfg.controller.mode
    settle = cfg.runner.settle_time
    back_model = reversed_model(model)
    friction = config_friction(model)
    traj = nominal_plan(model, torque_limit=torque_limit).trajectory
    back = nominal_plan(back_model, torque_limit=torque_limit).trajectory
    preshaper = make_preshaper(model, mode, drive, friction)
    reference = preshaper.shape(traj, settle)
    back_reference = make_preshaper(back_model, mode, drive, friction).shape(back, settle)
    law = LearningLaw.for_reference(lcfg, preshaper, model.arm, reference) if learning else None
    c = np.zeros_like(reference.y) if correction is None else np.asarray(correction, float)
    if c.shape != reference.y.shape:
        raise ConfigError(f"correction: expected shape {reference.y.shape} (the motion's reference), "
                          f"got {c.shape}")

    out = []
    plant = Plant(model, cfg, plant_level, drive)
    plant.reset(reference.theta_d[0])
    for j in range(repetitions):
        factor = payload_change[1] if payload_change is not None and j >= payload_change[0] else 1.0
        plant.new_trial(j, factor)
        ref_j = preshaper.shape(traj, settle, correction=c)
        run = run_closed_loop(model, traj, ref_j, plant, make_controller(model, drive),
                              start=plant.measurement())
        metrics = evaluate(model, traj, shifted(run), ref_j)
        error = reference.theta_d - run.position[:len(reference)]
        ret = run_closed_loop(back_model, back, back_reference, plant, make_controller(back_model, drive),
                              start=plant.measurement())
        end = ret.theta[-1] - reference.theta_d[0]
        rep = Repetition(j, metrics, c, {"max_abs_motor_torque_nm": np.abs(ret.torque).max(axis=0).tolist(),
                                         "final_position_error_rad": end.tolist()})
        out.append(rep)
        if progress is not None:
            progress(rep)
        if law is not None:
            c = law.update(c, error)
    meta = {"mode": mode, "plant": plant_level, "learning": bool(learning), "payload_change": payload_change,
            "gain": lcfg.gain, "q_cutoff_hz": lcfg.q_cutoff, "q_order": lcfg.q_order}
    return RepeatedMotion(out, c, traj, reference, back, meta)
