"""The paper's §5-6 experiments as a report: the set as data, its runner, the report writer.

- `table`: the rows (our number beside the paper's, the expected agreement, a note) and figures;
- `cases`: the runs behind them (plans, closed-loop runs, identification, open loop, sweep);
- `runner.run_experiments`: runs the selected cases step by step with progress on stderr;
- `report.write_report`: results.json and results.md.

Used by `toc-ros experiments` (cli/experiments_cmd.py); docs/experiments.md.
"""

from .cases import CASES, Settings
from .report import write_report
from .runner import run_experiments, select
from .table import FIGURES, ROWS

__all__ = ["CASES", "ROWS", "FIGURES", "Settings", "run_experiments", "select", "write_report"]
