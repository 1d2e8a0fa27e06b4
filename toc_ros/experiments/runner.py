"""Run the experiment set: the selected cases step by step, then the figures; progress on stderr.

Each step prints one line before it starts (step i/n, what runs, time elapsed and an estimate
of the time left) and one after (its result and wall time). The estimate scales each step's
a priori cost by how fast the steps so far ran compared with theirs, so it adapts to a loaded
machine.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..core.config import PLANT_LEVELS
from ..core.errors import InputError
from . import figures as _figures
from .cases import CASES, Context, Results, Settings, Step, case, offline_loop
from .table import FIGURES, ROWS, Figure, Row

FIGURE_COST = 1.5  # s, a priori wall time of one figure


def select(only=None) -> tuple[list, list[Row], list[Figure]]:
    """Cases (with what they need), rows and figures of the set or of the cases in `only`."""
    if only is None:
        keys = {c.key for c in CASES}
    else:
        keys, todo = set(), list(only)
        while todo:
            c = case(todo.pop())
            if c.key not in keys:
                keys.add(c.key)
                todo.extend(c.needs)
    cases = [c for c in CASES if c.key in keys]
    rows = [r for r in ROWS if set(r.needs) <= keys]
    figs = [f for f in FIGURES if set(f.needs) <= keys]
    return cases, rows, figs


@dataclass
class Outcome:
    """What `run_experiments` produced (report.py turns it into files)."""

    context: Context
    cases: list
    rows: list[Row]
    figures: list[Figure]
    out_dir: Path
    backend: str
    wall_time_s: float = 0.0
    load_before: tuple = ()
    load_after: tuple = ()
    step_times: list = field(default_factory=list)  # (label, wall s)


class Progress:
    """Progress lines for a list of steps with a priori costs."""

    def __init__(self, costs: list[float], stream=None):
        self.costs, self.stream = costs, stream or sys.stderr
        self.t0 = time.perf_counter()
        self.done_cost = 0.0

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def start(self, i: int, label: str) -> None:
        el = self.elapsed()
        rate = el / self.done_cost if self.done_cost > 0 else 1.0
        left = rate * sum(self.costs[i:])
        self.stream.write(f"experiments [{i + 1:>2}/{len(self.costs)}] {label}  "
                          f"(elapsed {el:.1f} s, about {left:.0f} s left)\n")
        self.stream.flush()

    def done(self, i: int, detail: str | None, dt: float) -> None:
        self.done_cost += self.costs[i]
        self.stream.write(f"{'':17}{detail + ', ' if detail else ''}{dt:.1f} s\n")
        self.stream.flush()


def run_experiments(model, out_dir, settings: Settings | None = None, only=None,
                    closed_loop: Callable | None = None, backend: str = "offline",
                    stream=None) -> Outcome:
    """Run the set (or the cases in `only` and what they need) and draw its figures into out_dir.

    closed_loop : (model, mode, plant, torque_limit, motion_time, accel) -> cases.LoopRun;
        default `cases.offline_loop`. `backend` names it in the report.
    Returns the Outcome; `report.write_report(outcome)` writes results.json and results.md.
    """
    settings = settings or Settings()
    settings.validate()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plant = settings.plant or model.config.plant.level
    if plant not in PLANT_LEVELS:
        raise InputError(f"experiments.plant: expected ideal, friction or full, got {plant!r}")
    cases, rows, figs = select(only)
    results = Results(path_length=float(model.path.length))
    ctx = Context(model, settings, results, closed_loop or offline_loop, plant)
    overhead = float(getattr(ctx.closed_loop, "overhead_s", 0.0))  # a back end's cost per run
    steps: list[Step] = [replace(st, cost=st.cost + overhead) if c.closed_loop else st
                         for c in cases for st in c.steps(settings)]
    for f in figs:
        steps.append(Step(f"figure {f.file} ({f.paper})", FIGURE_COST,
                          lambda c, f=f: _draw(c, f, out_dir)))
    outcome = Outcome(ctx, cases, rows, figs, out_dir, backend, load_before=os.getloadavg())
    progress = Progress([s.cost for s in steps], stream or sys.stderr)
    for i, st in enumerate(steps):
        progress.start(i, st.label)
        t = time.perf_counter()
        detail = st.run(ctx)
        dt = time.perf_counter() - t
        outcome.step_times.append((st.label, dt))
        progress.done(i, detail, dt)
    outcome.wall_time_s = progress.elapsed()
    outcome.load_after = os.getloadavg()
    return outcome


def _draw(ctx: Context, fig: Figure, out_dir: Path) -> str:
    getattr(_figures, fig.draw)(ctx, str(out_dir / fig.file))
    return f"wrote {out_dir / fig.file}"
