"""The report of a run of the set: results.json (everything, machine-readable) and results.md
(the table ours beside the paper's, the rows that differ and why, the figures with captions)."""

from __future__ import annotations

import json
import math
import os
import platform
from pathlib import Path

import numpy as np

from .. import __version__
from .budget_table import budget_markdown
from .cases import describe
from .runner import Outcome
from .table import facts

BACKEND_TEXT = {"offline": "closed-loop runs by the offline runner",
                "ros": "closed-loop runs through the ROS node graph in lock-step"}
STATUS_TEXT = {"ok": "ok", "differs": "**differs**", "info": "–", "failed": "**no value**"}


def _finite(x):
    """JSON-safe copy: non-finite floats become None (no output ever holds NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):  # numpy scalars
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def evaluate_rows(outcome: Outcome) -> list[dict]:
    """Each selected row with our value, the paper's and the status."""
    res, model = outcome.context.results, outcome.context.model
    fx = facts(res, model)
    out = []
    for row in outcome.rows:
        ours = float(row.value(res))
        ok = row.tolerance.check(ours, row.paper)
        status = "failed" if not math.isfinite(ours) else "info" if ok is None else "ok" if ok else "differs"
        out.append({"key": row.key, "quantity": row.quantity, "unit": row.unit, "cases": list(row.needs),
                    "ours": ours if math.isfinite(ours) else None, "paper": row.paper,
                    "paper_text": row.paper_text, "expected": row.tolerance.text(row.unit),
                    "tolerance": {"kind": row.tolerance.kind, "value": row.tolerance.value},
                    "status": status, "note": row.note.format(**fx),
                    "why": row.why.format(**fx) if status in ("differs", "failed") else ""})
    return out


def compare(pairs: dict) -> dict:
    """Per run, the largest relative difference between the back end's metrics and the offline
    runner's (over every number of `metrics.evaluate`), and which metric it is."""
    out = {}
    for key, (ours, offline) in pairs.items():
        worst, name = 0.0, None
        for k, ref in offline.items():
            a, b = np.atleast_1d(np.asarray(ours[k], float)), np.atleast_1d(np.asarray(ref, float))
            d = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))
            if d > worst or name is None:
                worst, name = d, k
        out[key] = {"max_relative_difference": worst, "metric": name}
    return out


def machine() -> dict:
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "python": platform.python_version()}


def report_dict(outcome: Outcome, config_file: str | None = None) -> dict:
    ctx = outcome.context
    res = ctx.results
    runs = {}
    for key, sim in res.sims.items():
        runs[key] = {"mode": sim.mode, "plant": sim.plant_level, "torque_limit_nm": sim.torque_limit,
                     "optimal_motion_time_s": sim.plan_motion_time, **res.metrics[key]}
        runs[key].pop("loop_wall_time_s", None)
    plans = {k: {"motion_time_s": p.motion_time, "method": p.method, "grid_points": p.grid_points,
                 "switching_points": [{"s_m": sp.s, "s_dot_m_s": sp.s_dot, "kind": sp.kind}
                                      for sp in p.phase.switching_points],
                 "switches": [{"s_m": s, "kind": k} for s, k in p.phase.switches]}
             for k, p in res.plans.items()}
    out = {
        "version": __version__,
        "backend": outcome.backend,
        "plant": ctx.plant,
        "config": config_file or "default (config/dda.yaml)",
        "seed": ctx.model.config.plant.seed,
        "settings": vars(ctx.settings),
        "cases": [{"key": c.key, "what": describe(c, ctx.settings)} for c in outcome.cases],
        "rows": evaluate_rows(outcome),
        "figures": [{"file": f.file, "paper": f.paper, "caption": f.caption} for f in outcome.figures],
        "plans": plans,
        "runs": runs,
        "sweep": res.sweep,
        "friction_identification": (res.identification.friction.to_dict()
                                    if res.identification is not None else None),
        "open_loop": res.openloop.summary if res.openloop is not None else None,
        "budget": res.budget or None,
        "learning": res.learning or None,
        "backend_vs_offline": compare(res.comparisons),
        "wall_time_s": outcome.wall_time_s,
        "steps": [{"label": label, "wall_time_s": dt} for label, dt in outcome.step_times],
        "load_average_before": list(outcome.load_before),
        "load_average_after": list(outcome.load_after),
        "machine": machine(),
    }
    return _finite(out)


def _num(x, unit: str = "") -> str:
    if x is None:
        return "–"
    if isinstance(x, int) or float(x).is_integer() and abs(x) >= 1:
        return f"{x:.0f}"
    a = abs(x)
    return f"{x:.3g}" if a < 0.1 else f"{x:.3f}" if a < 10 else f"{x:.2f}" if a < 100 else f"{x:.1f}"


def learning_table(learning: dict) -> list[str]:
    """Per case: the mean tracking error of repetitions 1, 2, 5, 10 and the last, the largest
    growth, and the largest motor torque against preshape-friction's."""
    lines = ["| case | rep. 1 mm | rep. 2 mm | rep. 5 mm | rep. 10 mm | last mm | last geometric mm | "
             "largest growth | torque / preshape-friction |", "|---|---|---|---|---|---|---|---|---|"]
    for name, entry in learning.items():
        track = [r["mean_tracking_error_mm"] for r in entry["rows"]]
        pick = [f"{track[i]:.4f}" if i < len(track) else "–" for i in (0, 1, 4, 9)]
        s = entry["summary"]
        lines.append(f"| {name} | " + " | ".join(pick) + f" | {track[-1]:.4f} (rep. {len(track)}) | "
                     f"{s['last_mean_geometric_error_mm']:.4f} | {s['largest_growth']:.3f} | "
                     + " / ".join(f"{x:.3f}" for x in s["torque_to_reference"]) + " |")
    return lines


def markdown(rep: dict, command: str) -> str:
    rows = rep["rows"]
    n_diff = sum(r["status"] in ("differs", "failed") for r in rows)
    lines = [
        "# Experiments: Shiller, Chang & Wong (1996) §5-6, reproduced",
        "",
        f"Command: `{command}`; backend: **{rep['backend']}** ({BACKEND_TEXT[rep['backend']]}); "
        f"plant level `{rep['plant']}`; config {rep['config']}; plant.seed {rep['seed']}; "
        f"toc_ros {rep['version']}.",
        f"Wall time {rep['wall_time_s']:.1f} s on {rep['machine']['cpus']} CPUs "
        f"({rep['machine']['processor']}, {rep['machine']['platform']}); load average before "
        f"{', '.join(f'{x:.2f}' for x in rep['load_average_before'])}, after "
        f"{', '.join(f'{x:.2f}' for x in rep['load_average_after'])}.",
        "",
        "Our arm, path, motors and gains are reconstructions: the paper gives the path's length, the "
        "limits, the friction lines and the results, not the arm's parameters or the path itself "
        "(see config/dda.yaml, where each number is marked [paper] or [ours]). "
        "Status: ok = within the expected agreement, **differs** = outside it (explained below), "
        "– = nothing to compare.",
        "",
        "| # | quantity | unit | paper | ours | expected | status | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, r in enumerate(rows, 1):
        cells = [str(i), r["quantity"], r["unit"], r["paper_text"], _num(r["ours"]), r["expected"],
                 STATUS_TEXT[r["status"]], r["note"]]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines += ["", f"## Rows that differ from the paper by more than expected ({n_diff})", ""]
    for i, r in enumerate(rows, 1):
        if r["status"] in ("differs", "failed"):
            lines.append(f"- **{i}. {r['quantity']}**: ours {_num(r['ours'])} {r['unit']}, paper "
                         f"{r['paper_text']}. {r['why'] or 'No explanation recorded.'}")
    if not n_diff:
        lines.append("None.")
    if rep["backend_vs_offline"]:
        worst = max(v["max_relative_difference"] for v in rep["backend_vs_offline"].values())
        lines += ["", "## ROS node graph vs offline runner", "",
                  f"Every closed-loop number above comes from the node graph's evaluator. The same runs "
                  f"on the offline runner agree to a relative {worst:.1e} at worst (over every metric "
                  "of every run); the figures are drawn from the offline runs (the evaluator's CSV "
                  "has no velocities). Node logs and each run's summary.json and run.csv are in ros/.",
                  "", "| run | largest relative difference | metric |", "|---|---|---|"]
        lines += [f"| {k} | {v['max_relative_difference']:.1e} | {v['metric']} |"
                  for k, v in rep["backend_vs_offline"].items()]
    lines += ["", "## Runs", ""]
    lines += [f"- `{c['key']}`: {c['what']}" for c in rep["cases"]]
    if rep["sweep"]:
        lines += ["", "## Trapezoid sweep", "",
                  "| motion time s | max tip speed m/s | max required torque N m | max torque cruising N m | "
                  "mean tracking error mm | VLC crossings |", "|---|---|---|---|---|---|"]
        for p in rep["sweep"]:
            lines.append(f"| {p['motion_time_s']:.3f}{' (optimal)' if p['optimal'] else ''} | "
                         f"{p['max_tip_speed_m_s']:.3f} | {p['max_required_torque_nm']:.1f} | "
                         f"{p['max_cruise_torque_nm']:.1f} | "
                         f"{p['mean_tracking_error_mm']:.3f} | {p['vlc_crossings']} |")
    if rep["budget"]:
        lines += ["", "## Error budget of the arm as built", "",
                  budget_markdown(rep["budget"], rep["settings"]["torque_limit"]).rstrip("\n")]
    if rep["learning"]:
        lines += ["", "## Repetitions and learning", "", *learning_table(rep["learning"])]
    lines += ["", "## Figures", ""]
    for f in rep["figures"]:
        lines += [f"![{f['paper']}]({f['file']})", "", f"*{f['file']}* ({f['paper']}): {f['caption']}", ""]
    return "\n".join(lines) + "\n"


def write_report(outcome: Outcome, command: str = "toc-ros experiments",
                 config_file: str | None = None) -> dict:
    """Write results.json and results.md into the outcome's directory; returns the JSON dict."""
    rep = report_dict(outcome, config_file)
    out = Path(outcome.out_dir)
    with open(out / "results.json", "w") as fh:
        json.dump(rep, fh, indent=2, allow_nan=False)
        fh.write("\n")
    (out / "results.md").write_text(markdown(rep, command))
    return rep
