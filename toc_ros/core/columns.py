"""Time series as named columns, written as CSV (one header row, 9 significant digits)."""

from __future__ import annotations

import csv


def write_columns(path, columns: dict) -> None:
    """Write equal-length columns {name: sequence} to `path`."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in zip(*columns.values()):
            w.writerow([f"{v:.9g}" for v in row])
