"""The experiment set as data: the table's rows (ours beside the paper's) and the figures.

Each row names the case that produces it, how its number is read from the results, the
paper's number (PAPER_NOTES §5), the agreement we expect and a note; `why` explains a miss
and is printed in the report only when the row is outside its tolerance. Notes and
explanations may use the facts of `facts()` (path curvature, ...) as {fields}.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .cases import Results, cruise_torque
from .tolerance import ABOVE, BELOW, NONE, Tolerance, abs_, factor, rel

CALIBRATED = "[calibrated] "  # prefix of notes on numbers we tuned the reconstruction to match


@dataclass(frozen=True)
class Row:
    key: str
    quantity: str
    unit: str
    needs: tuple[str, ...]  # cases
    value: Callable[[Results], float]
    paper: float | None
    paper_text: str  # the paper's figure as the paper states it
    tolerance: Tolerance
    note: str = ""
    why: str = ""  # why we may differ; shown when outside the tolerance


@dataclass(frozen=True)
class Figure:
    file: str
    paper: str  # the paper's figures
    caption: str
    needs: tuple[str, ...]
    draw: str  # name of the function in experiments.figures: draw(results, model, path)


def _m(key: str, name: str, joint: int | None = None) -> Callable[[Results], float]:
    def get(r: Results) -> float:
        v = r.metrics[key][name]
        if joint is not None:
            return float(v[joint])
        return float(max(v) if isinstance(v, list) else v)
    return get


def _traj_max(attr: str) -> Callable[[Results], float]:
    return lambda r: float(np.max(np.abs(getattr(r.plans["plan10"].trajectory, attr))))


def _trap(name: str) -> Callable[[Results], float]:
    def get(r: Results) -> float:
        v = r.sims["trap10"].trajectory.meta["trapezoid"][name]
        return float(max(v) if isinstance(v, list) else v)
    return get


def _friction(motor: int, direction: str, part: str) -> Callable[[Results], float]:
    return lambda r: float(getattr(r.identification.friction, f"{part}_{direction}")[motor])


def _openloop(*path: str) -> Callable[[Results], float]:
    """Largest of the two motors' values at summary[path...][motorN][last]."""
    def get(r: Results) -> float:
        d = r.openloop.summary
        for p in path[:-1]:
            d = d[p]
        return float(max(d[m][path[-1]] for m in ("motor1", "motor2")))
    return get


def _stiction_share(r: Results) -> float:
    """Torque gap to the full plant left by the motor + stiction model, as a share of the motor-only
    model's gap (larger motor)."""
    d = r.openloop.summary["models_vs_full"]
    return float(max(d["motor_stiction"][m]["torque_gap_rms_nm"] / d["motor"][m]["torque_gap_rms_nm"]
                     for m in ("motor1", "motor2")))


def _joint_ratio(j: int) -> Callable[[Results], float]:
    """Mean error of joint j, pd at ±30 over pd at ±10 N m."""
    return lambda r: (r.metrics["pd30"]["mean_joint_error_mrad"][j]
                      / r.metrics["pd10"]["mean_joint_error_mrad"][j])


def _learn(case: str, index: int, name: str) -> Callable[[Results], float]:
    return lambda r: float(r.learning[case]["rows"][index][name])


def _learn_summary(case: str, name: str) -> Callable[[Results], float]:
    """A summary figure of a learning case; a count that was never reached reads as inf."""
    def get(r: Results) -> float:
        v = r.learning[case]["summary"][name]
        return math.inf if v is None else float(v)
    return get


def _sweep_ratio(name: str) -> Callable[[Results], float]:
    return lambda r: r.sweep[0][name] / r.sweep[-1][name]


PAPER_FRICTION = {  # eq. 19-20
    (0, "pos"): (1.6, 2.208), (0, "neg"): (-1.3, 1.94), (1, "pos"): (1.4, 3.0), (1, "neg"): (-2.0, 2.718)}

_FRICTION_WHY = (
    "the full plant's true friction has what the lines lack (plant.friction_structure: the Stribeck dip, "
    "a position ripple and the trial's drift drawn from plant.seed {seed}); the calibration to eq. 19-20 "
    "holds for the friction without that structure")
_FRICTION_NOTE = (CALIBRATED + "the plant's true friction was chosen so that this identification "
                  "returns eq. 19-20; these rows check the identification, not the physics")
_CLOSED_LOOP_WHY = (
    "our arm, path, motors and gains are reconstructions (the paper gives none of them); "
    "closed-loop errors depend on all of them")

ROWS: tuple[Row, ...] = (
    # ---------------------------------------------------------------- the plans
    Row("t_opt_10", "optimal motion time, ±10 N m", "s", ("plan10",),
        lambda r: r.plans["plan10"].motion_time, 1.17, "1.17", abs_(0.02),
        CALIBRATED + "masses and inertias were scaled so that this holds (config/dda.yaml)"),
    Row("t_opt_30", "optimal motion time, ±30 N m", "s", ("plan30",),
        lambda r: r.plans["plan30"].motion_time, 0.67, "0.67", abs_(0.02),
        "follows from the ±10 N m plan by the scaling below"),
    Row("t_ratio", "ratio of the motion times, ±10 / ±30 N m", "", ("plan10", "plan30"),
        lambda r: r.plans["plan10"].motion_time / r.plans["plan30"].motion_time, math.sqrt(3), "√3 = 1.732",
        rel(0.005), "exact for torque limits alone without gravity: ṡ² scales with the limits, "
        "T with 1/√k; the residual is the grid"),
    Row("mean_tip_speed", "mean tip speed (path length / motion time), ±10 N m", "m/s", ("plan10",),
        lambda r: r.path_length / r.plans["plan10"].motion_time, 1.0, "≈ 1", rel(0.1),
        "1.1 m over 1.17 s"),
    Row("peak_tip_speed", "peak tip speed, ±10 N m", "m/s", ("plan10",), _traj_max("tip_speed"), 1.8, "1.8",
        rel(0.1), "depends on where the path bends (our path is a reconstruction of Fig 12)"),
    Row("peak_tip_accel", "peak tip acceleration (largest s̈) of the optimal, ±10 N m", "m/s²", ("plan10",),
        _traj_max("s_ddot"), 8.0, "8.0", rel(0.2),
        "the paper sets the trapezoid's acceleration to this; we keep the paper's 8.0 m/s² for the trapezoid",
        "the acceleration the torque limits allow depends on the arm's inertia along the path; our path "
        "(max curvature {max_curvature:.1f} 1/m) and arm are reconstructions"),
    # ---------------------------------------------------------------- PD at ±10
    Row("pd10_track", "pd: mean tracking error, ±10 N m", "mm", ("pd10",),
        _m("pd10", "mean_tracking_error_mm"), 2.16, "2.16", factor(1.5),
        "actual vs nominal tip at the same time", _CLOSED_LOOP_WHY),
    Row("pd10_geom", "pd: mean geometric error, ±10 N m", "mm", ("pd10",),
        _m("pd10", "mean_geometric_error_mm"), 0.88, "0.88", factor(1.5),
        "distance of the actual tip to the path",
        "our PD's error is mostly lag along the path (geometric/tracking = {pd10_geom_share:.2f}, "
        "paper 0.41): in velocity mode each joint lags by about K_fv/K_p in time, the gains are designed "
        "for one bandwidth on both joints, and a lag common to both joints leaves the path only where it "
        "bends. The drivers' K_fv errors (plant.model_error) make the lags differ by 16 %; the paper's "
        "share needs joints that lag far more differently (its per-joint gains are not given)"),
    Row("pd10_peak_torque", "pd: peak actual torque (applied, 5 ms mean), ±10 N m", "N m", ("pd10",),
        _m("pd10", "max_abs_applied_torque_nm"), 15.0, "≈ 15 (overshoot after each switch)", abs_(3.0),
        "rigid-body torque of the actual motion; the nominal never exceeds 10", "{switch_why}"),
    Row("pd10_switch_overshoot", "pd: overshoot of the applied torque after a switch of the nominal "
        "(mean over switches), ±10 N m", "N m", ("pd10",), _m("pd10", "mean_switch_overshoot_nm"), 5.0,
        "≈ 5 (peaks ≈ ±15 after each switch)", abs_(3.0),
        "largest excursion beyond the new nominal within 30 ms of each switch ({pd10_switches} switches; "
        "metrics.torque_switches)",
        "{switch_why}"),
    Row("pd10_lag", "pd: delay of the actual torque behind the nominal", "ms", ("pd10",),
        _m("pd10", "torque_lag_ms"), None, "trails the nominal", NONE,
        "the delay that best aligns the two (larger joint)"),
    # ---------------------------------------------------------------- preshaping + friction comp.
    Row("pf10_track", "preshape-friction: mean tracking error, ±10 N m", "mm", ("pf10",),
        _m("pf10", "mean_tracking_error_mm"), 0.30, "0.30", factor(1.5),
        "what the arm as built leaves (the error budget below says which effect costs how much)",
        "preshaping inverts the loop exactly when the plant is the model the preshaper inverts; the "
        "residual is what the arm as built differs by (plant.model_error, drive_dynamics, base, "
        "friction_structure; see the error budget)"),
    Row("pf10_geom", "preshape-friction: mean geometric error, ±10 N m", "mm", ("pf10",),
        _m("pf10", "mean_geometric_error_mm"), 0.13, "0.13", factor(1.5), "",
        "as for the tracking error above"),
    Row("pf10_switch_overshoot", "preshape-friction: overshoot of the applied torque after a switch "
        "(mean over switches), ±10 N m", "N m", ("pf10",), _m("pf10", "mean_switch_overshoot_nm"), None,
        "small (Fig 20)", NONE, "every switch's overshoot is in results.json (metrics.pf10) and marked on "
        "torques_pf10.png; the measure's own floor, from the encoder's counts in the differentiated "
        "motion, is about 2 N m (the friction plant, tracked to micrometres, reads 1.9 N m)"),
    Row("reduction", "error reduction of preshaping (pd / preshape-friction tracking)", "×", ("pd10", "pf10"),
        lambda r: r.metrics["pd10"]["mean_tracking_error_mm"] / r.metrics["pf10"]["mean_tracking_error_mm"],
        2.16 / 0.30, "7.2", factor(1.5), "", "as for the preshaped error above"),
    # ---------------------------------------------------------------- the equivalent trapezoid
    Row("trap_track", "trapezoid: mean tracking error (PD), same time", "mm", ("trap10",),
        _m("trap10", "mean_tracking_error_mm"), 1.86, "1.86", factor(1.5), "",
        "our trapezoid needs more than the motors' {rating:.0f} N m rating for {trap_above_rating_ms:.0f} ms "
        "where it cruises through the path's bend: the drivers saturate there and the arm runs wide of "
        "the bend; that the paper's arm followed its trapezoid to 1.86 mm means its torque peak was brief "
        "enough for the arm to ride it out"),
    Row("trap_geom", "trapezoid: mean geometric error (PD), same time", "mm", ("trap10",),
        _m("trap10", "mean_geometric_error_mm"), None, "–", NONE),
    Row("trap_peak_torque", "trapezoid: peak nominal torque", "N m", ("trap10",),
        _trap("peak_abs_torque_nm"), 90.0, "> 90 (joint 1)", ABOVE,
        "inverse dynamics of the trapezoid's motion",
        "the trapezoid's torque comes from its acceleration and from cruising at constant speed through "
        "the bends (centripetal and Coriolis terms); on our path (max curvature {max_curvature:.1f} 1/m) "
        "the cruise needs {trap_cruise_nm:.1f} N m; Fig 12's exact path is not given"),
    Row("trap_vlc", "trapezoid: crossings of the velocity limit curve", "", ("trap10",),
        _trap("vlc_crossings"), 2, "2", abs_(0)),
    # ---------------------------------------------------------------- PD at ±30
    Row("pd30_track", "pd: mean tracking error, ±30 N m", "mm", ("pd30",),
        _m("pd30", "mean_tracking_error_mm"), None, "rises markedly", NONE,
        "the plan uses the motors' whole rating, leaving nothing for feedback or friction: both joints "
        "saturate for most of the motion, the arm falls behind and leaves the path (mean geometric error "
        "{pd30_geom:.0f} mm); the paper reports the rise, not whether its arm kept the path"),
    Row("pd30_joint1", "pd: joint-1 mean error, ±30 / ±10 N m", "×", ("pd10", "pd30"),
        _joint_ratio(0), 1.0, "> 1 (rises markedly)", ABOVE),
    Row("pd30_joint2", "pd: joint-2 mean error, ±30 / ±10 N m", "×", ("pd10", "pd30"),
        _joint_ratio(1), None, "not stated", NONE,
        "in our run joint 2 is saturated for {pd30_sat2:.0%} of the motion, joint 1 for {pd30_sat1:.0%}"),
    Row("pd30_saturated", "pd: share of the motion with a motor or driver limit active, ±30 N m", "",
        ("pd30",), _m("pd30", "saturated_fraction"), 0.0, "> 0 (saturation)", ABOVE,
        "the paper: the rise is mostly from motor/driver saturation"),
    # ---------------------------------------------------------------- the sweep
    Row("sweep_error", "trapezoid sweep: tracking error at the optimal time / at the longest", "×",
        ("sweep",), _sweep_ratio("mean_tracking_error_mm"), 2.0, "> 2 (grows steeply)", ABOVE,
        "Fig 24 gives curves, not numbers: we read 'steeply' as at least doubling"),
    Row("sweep_torque", "trapezoid sweep: max required torque at the optimal time / at the longest",
        "×", ("sweep",), _sweep_ratio("max_required_torque_nm"), 2.0, "> 2 (grows steeply)", ABOVE,
        "as above (Fig 25)",
        "with the acceleration fixed at 8 m/s², our trapezoid's largest torque is the one that "
        "accelerates the arm from rest ({trap_peak_min:.1f} to {trap_peak_max:.1f} N m over the sweep); the "
        "speed-dependent torque while cruising does grow ({cruise_ratio:.1f}× from the longest to the "
        "optimal time, next row) but stays below it on our path. That the paper's required "
        "torque grows steeply means that there the speed-dependent part dominates"),
    Row("sweep_cruise_torque", "trapezoid sweep: max torque while cruising, optimal time / longest",
        "×", ("sweep",), _sweep_ratio("max_cruise_torque_nm"), None, "–", NONE,
        "the speed-dependent part of the required torque"),
    # ---------------------------------------------------------------- open loop (§5, Figs 5-9)
    Row("ol_torque_gap", "open loop, full plant: nominal − actual torque, rms (larger motor)", "N m",
        ("openloop",), _openloop("levels", "full", "torque_gap_rms_nm"), None,
        "deviates strongly (±5 N m command)", NONE, "actual torque from the encoder and the known load"),
    Row("ol_position_gap", "open loop: rigid-model integration vs actual position, rms (larger joint)",
        "rad", ("openloop",), _openloop("levels", "full", "position_gap_rms_rad"), None, "misses badly",
        NONE),
    Row("ol_stiction", "open loop: gap to the full plant, motor + stiction model / motor-only model",
        "", ("openloop",), _stiction_share, 0.5, "< 0.5 (stiction closes most of the gap)", BELOW,
        "torque gaps rms to the full plant (larger motor)",
        "our motor and driver lose almost no torque: the motor-only model is as far from the full plant "
        "({ol_motor:.2f} N m) as the rigid model ({ol_rigid:.2f} N m; the current loop cancels the back "
        "EMF), so the whole gap is joint friction, and stiction with Coulomb friction closes only its "
        "share; the viscous term calibrated to the slopes of eq. 19-20 remains. The paper suspects "
        "much of that slope is back EMF, which its motor model holds"),
    Row("ol_lines", "open loop: gap to the full plant of the rigid model + eq. 19-20 lines, rms",
        "N m", ("openloop",), _openloop("models_vs_full", "friction_lines", "torque_gap_rms_nm"), None,
        "adequate at these speeds", NONE),
    # ---------------------------------------------------------------- repetition and learning
    Row("learn_track5", "learning: mean tracking error of the 5th repetition, ±10 N m", "mm", ("learning",),
        _learn("learning", 4, "mean_tracking_error_mm"), 0.03, "0.30 fixed preshaper; bound 0.30 / 10",
        BELOW, "the reference's correction learned from the encoder errors of each repetition "
        "(docs/control.md); preshape-friction's own: {pf_rep_track:.3f} mm on every repetition",
        "{learn_why}"),
    Row("learn_geom5", "learning: mean geometric error of the 5th repetition", "mm", ("learning",),
        _learn("learning", 4, "mean_geometric_error_mm"), 0.015, "0.13 fixed preshaper; bound 0.015", BELOW,
        "", "{learn_why}"),
    Row("learn_growth", "learning: largest growth of the tracking error from one repetition to the next",
        "×", ("learning",), _learn_summary("learning", "largest_growth"), 1.10,
        "bound < 1.10", BELOW, "over all {learn_n} repetitions; the floor left is the trial-to-trial "
        "friction drift and the encoder's counts; "
        "largest mean geometric error from the 5th repetition on {learn_geom_max:.4f} mm",
        "{learn_why}"),
    Row("learn_torque", "learning: largest motor torque against preshape-friction's (larger joint)", "×",
        ("learning",), lambda r: max(r.learning["learning"]["summary"]["torque_to_reference"]), 1.0,
        "bound ≤ preshape-friction's", BELOW, "largest |motor torque| over all repetitions, encoder-count "
        "spikes through the PD's derivative included (per repetition in results.json, `learning`)",
        "the peaks are the encoder's counts differentiated by the PD: preshape-friction's own largest "
        "motor torque ranges over {pf_peak_lo:.1f}-{pf_peak_hi:.1f} N m from one repetition to the next "
        "(larger joint), wider than the difference"),
    Row("learn_payload", "learning: repetitions after the payload +20 % until the mean tracking error is "
        "≤ 0.03 mm", "", ("learning",), _learn_summary("learning, payload +20 %",
                                                       "repetitions_to_bound_after_change"),
        6, "bound ≤ 5", BELOW, "counting the first repetition with the heavier payload; the model keeps "
        "the nominal payload", "{learn_why}"),
    # ---------------------------------------------------------------- friction identification
    *(Row(f"friction_m{j + 1}_{d}_{part}",
          f"friction motor {j + 1}, θ̇ {'>' if d == 'pos' else '<'} 0: {part}",
          "N m" if part == "offset" else "N m s/rad", ("friction",), _friction(j, d, part),
          PAPER_FRICTION[(j, d)][0 if part == "offset" else 1],
          f"{PAPER_FRICTION[(j, d)][0 if part == 'offset' else 1]:g} (eq. {19 + j})", rel(0.05),
          _FRICTION_NOTE if (j, d, part) == (0, "pos", "offset") else "", _FRICTION_WHY)
      for j in range(2) for d in ("pos", "neg") for part in ("offset", "slope")),
)


FIGURES: tuple[Figure, ...] = (
    Figure("phase_plane.png", "Fig 13", "Phase plane at ±10 N m: velocity limit curve, time-optimal "
           "ṡ(s) (m/s against s in m), the limit curve's switching points and the equivalent trapezoid "
           "crossing the limit curve; below, the plan's torques u_d (N m) against time with the limits.",
           ("plan10", "trap10"), "phase_plane"),
    Figure("torques_pd10.png", "Fig 14", "pd at ±10 N m: nominal u_d and actual (applied) torques "
           "per joint, N m, against time; the actual trails and overshoots after each switch.",
           ("pd10",), "torques_pd10"),
    Figure("torques_pd30.png", "Fig 18", "pd at ±30 N m: nominal and actual torques per joint; "
           "saturated periods marked.", ("pd30",), "torques_pd30"),
    Figure("torques_pf10.png", "Fig 20", "preshape-friction at ±10 N m: nominal, nominal + friction "
           "model (what the motors are asked for) and actual torques per joint.", ("pf10",), "torques_pf10"),
    Figure("tip_speed.png", "Figs 15, 21", "Tip speed along the path, m/s against s, nominal vs actual, "
           "for pd and preshape-friction at ±10 N m; right axis: their difference at the same s (mm/s).",
           ("pd10", "pf10"), "tip_speed"),
    Figure("joint_errors.png", "Figs 16, 19, 22", "Tracking error per joint θ − θ_d, mrad, against time: "
           "pd at ±10, pd at ±30 and preshape-friction at ±10 N m.", ("pd10", "pd30", "pf10"),
           "joint_errors"),
    Figure("geometric_error.png", "Figs 17, 23", "Geometric error (distance of the actual tip to the "
           "path), mm, along the path, for pd and preshape-friction at ±10 N m.", ("pd10", "pf10"),
           "geometric_error"),
    Figure("friction.png", "Fig 10", "Friction identification: nominal − actual torque against joint "
           "speed per motor, the fitted lines and the paper's eq. 19-20.", ("friction",), "friction"),
    Figure("open_loop.png", "Figs 5-9", "Open loop, ±5 N m square waves in torque mode: nominal vs "
           "actual torque (N m) and position (rad) against time per plant level and plant model.",
           ("openloop",), "open_loop"),
    Figure("trapezoid_sweep.png", "Figs 24, 25", "Trapezoid sweep: mean tracking error (mm) and maximum "
           "required torque (N m, also the largest while cruising) against motion time (s); the "
           "time-optimal point marked.", ("sweep",),
           "sweep"),
    Figure("learning.png", "beyond §6 (repetition)", "Mean tracking and geometric error (mm, log scale) per "
           "repetition of the motion: pd, preshape-friction, preshape-friction learning its reference, and "
           "learning with the true payload +20 % after repetition 10 (dashed); dotted: 0.03 mm.",
           ("learning",), "learning"),
    Figure("budget.png", "§6 (sources of error)", "Error budget of the arm as built at ±10 N m, pd and "
           "preshape-friction: per effect of the full plant, the mean tracking and geometric error (mm) "
           "it alone causes (blue, rising from the all-off level) and adds to the others (red, hanging "
           "from the all-on level); dashed: the all-on and all-off errors.", ("budget",), "budget"),
)


def _switch_why(results: Results) -> str:
    """What the overshoot after the switches is measured on, and what else the torques hold."""
    text = ("the overshoot is measured on the applied torque (inverse dynamics of the actual motion, 5 ms "
            "mean) against u_d, so it holds every effect of the full plant")
    runs = [k for k in ("pd10", "pf10") if k in results.metrics]
    if runs:
        m = results.metrics
        text += ("; the largest after one switch: " + ", ".join(
            f"{k} {m[k]['max_switch_overshoot_nm']:.1f} N m" for k in runs)
            + "; the motor torque itself also carries the encoder's counts through the PD's derivative "
            "(largest: " + ", ".join(f"{k} {max(m[k]['max_abs_motor_torque_nm']):.1f} N m" for k in runs)
            + ")")
    return text


def facts(results: Results, model) -> dict:
    """Numbers the notes refer to."""
    s = np.linspace(0.0, model.path.length, 2001)
    out = {"max_curvature": float(np.max(np.abs(model.path.curvature(s)))), "path_length": model.path.length}
    if "pd10" in results.metrics:
        m = results.metrics["pd10"]
        out["pd10_geom_share"] = m["mean_geometric_error_mm"] / m["mean_tracking_error_mm"]
    out["switch_why"] = _switch_why(results)
    out["seed"] = model.config.plant.seed
    if "pd10" in results.metrics:
        out["pd10_switches"] = sum(results.metrics["pd10"]["switch_count"])
    if "pd30" in results.metrics:
        sim, sat = results.sims["pd30"], results.metrics["pd30"]["saturated_time_s"]
        out["pd30_sat1"], out["pd30_sat2"] = (x / sim.trajectory.duration for x in sat)
        out["pd30_geom"] = results.metrics["pd30"]["mean_geometric_error_mm"]
    if results.sweep:
        peaks = [p["max_required_torque_nm"] for p in results.sweep]
        out["trap_peak_min"], out["trap_peak_max"] = min(peaks), max(peaks)
        out["cruise_ratio"] = _sweep_ratio("max_cruise_torque_nm")(results)
    out["rating"] = min(model.config.motor.peak_torque)
    if "trap10" in results.sims:
        traj = results.sims["trap10"].trajectory
        out["trap_cruise_nm"] = cruise_torque(traj)
        above = (np.abs(traj.torque) > out["rating"]).any(axis=1)
        out["trap_above_rating_ms"] = 1e3 * float(above.sum()) * float(traj.t[1] - traj.t[0])
    if results.learning:
        lr = results.learning
        pf_rows = lr["preshape-friction"]["rows"]
        out["pf_rep_track"] = float(np.mean([r["mean_tracking_error_mm"] for r in pf_rows]))
        out["learn_n"] = len(lr["learning"]["rows"])
        peaks = np.max([r["max_abs_torque_nm"] for r in pf_rows], axis=1)
        out["pf_peak_lo"], out["pf_peak_hi"] = float(peaks.min()), float(peaks.max())
        out["learn_geom_max"] = lr["learning"]["summary"]["max_mean_geometric_error_from_5_mm"]
        out["learn_why"] = ("the trial-to-trial friction drift (plant.friction_structure.drift, correlated "
                            "by drift_correlation between repetitions) and the encoder's counts set the "
                            "floor the learning reaches; a larger learning.gain learns faster and follows "
                            "the drift's noise more")
    if results.openloop is not None:
        d = results.openloop.summary["models_vs_full"]
        for name in ("motor", "rigid"):
            out[f"ol_{name}"] = max(d[name][m]["torque_gap_rms_nm"] for m in ("motor1", "motor2"))
    return out
