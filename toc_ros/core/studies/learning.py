"""Repetition studies: the error per repetition with and without learning (`sim.repeat`).

`repetition_rows` turns a `RepeatedMotion` into the JSON rows `toc-ros learn` prints;
`LEARNING_CASES` is the comparison of the experiments report (pd, preshape-friction, and
preshape-friction with learning, also through a payload change), `case_rows` runs one and
`case_summary` gives the figures the learning is judged by.
"""

from __future__ import annotations

import numpy as np

from ..sim.repeat import repeat

ROW_KEYS = ("mean_tracking_error_mm", "max_tracking_error_mm", "mean_geometric_error_mm",
            "max_geometric_error_mm", "max_abs_applied_torque_nm")


def repetition_row(rep) -> dict:
    """One repetition as a JSON row: the metrics of ROW_KEYS and the largest |motor torque|
    per joint over the motion (max_abs_torque_nm, N m)."""
    row = {"repetition": rep.index + 1}
    row.update({k: rep.metrics[k] for k in ROW_KEYS})
    row["max_abs_torque_nm"] = rep.metrics["max_abs_motor_torque_nm"]
    return row


def repetition_rows(result) -> list[dict]:
    return [repetition_row(r) for r in result.repetitions]


def growth(errors) -> float:
    """Largest ratio of an error to the previous repetition's (1.0 for fewer than two)."""
    e = np.asarray(errors, float)
    return float(np.max(e[1:] / e[:-1])) if len(e) > 1 else 1.0


def first_within(errors, bound: float, start: int = 0):
    """Repetitions from index `start` until the error is at most `bound`, counting the one
    that reaches it (None: never)."""
    for i, e in enumerate(errors[start:]):
        if e <= bound:
            return i + 1
    return None


# the comparison of the experiments report: name -> `repeat` arguments
PAYLOAD_AT, PAYLOAD_FACTOR = 10, 1.2
LEARNING_CASES = {
    "pd": dict(mode="pd", learning=False),
    "preshape-friction": dict(mode="preshape-friction", learning=False),
    "learning": dict(mode="preshape-friction", learning=True),
    "learning, payload +20 %": dict(mode="preshape-friction", learning=True,
                                    payload_change=(PAYLOAD_AT, PAYLOAD_FACTOR)),
}


def case_rows(model, name: str, repetitions: int, progress=None) -> list[dict]:
    """The rows of one case of LEARNING_CASES over `repetitions`; `progress(text)` per repetition."""
    def report(rep):
        if progress is not None:
            progress(f"{name}: repetition {rep.index + 1}/{repetitions}, mean tracking error "
                     f"{rep.metrics['mean_tracking_error_mm']:.4f} mm")

    return repetition_rows(repeat(model, repetitions, progress=report, **LEARNING_CASES[name]))


def case_summary(rows: list[dict], reference_rows: list[dict], bound_mm: float,
                 payload_at: int | None = None) -> dict:
    """What the learning is judged by, from one case's rows: repetitions until the mean tracking
    error is at most `bound_mm`, the largest growth from one repetition to the next (over all
    and from the fifth on), the last errors, and the largest motor torque per joint against
    the `reference_rows` case's (preshape-friction without learning). With `payload_at`: the
    same counted from the change, and the growth at the change."""
    track = [r["mean_tracking_error_mm"] for r in rows]
    torque = np.max([r["max_abs_torque_nm"] for r in rows], axis=0)
    base = np.max([r["max_abs_torque_nm"] for r in reference_rows], axis=0)
    out = {"repetitions_to_bound": first_within(track, bound_mm), "largest_growth": growth(track),
           "largest_growth_from_5": growth(track[4:]),
           "last_mean_tracking_error_mm": track[-1],
           "last_mean_geometric_error_mm": rows[-1]["mean_geometric_error_mm"],
           "max_mean_geometric_error_from_5_mm": max((r["mean_geometric_error_mm"] for r in rows[4:]),
                                                     default=None),
           "max_abs_torque_nm": torque.tolist(), "torque_to_reference": (torque / base).tolist()}
    if payload_at is not None and payload_at < len(rows):
        out["repetitions_to_bound_after_change"] = first_within(track, bound_mm, payload_at)
        out["growth_at_change"] = track[payload_at] / track[payload_at - 1] if payload_at > 0 else None
    return out
