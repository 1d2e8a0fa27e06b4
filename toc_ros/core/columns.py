"""Time series as named columns, written as CSV (one header row, 9 significant digits)."""

from __future__ import annotations

import csv


def write_columns(path, columns: dict, fmt: str = ".9g") -> None:
    """Write equal-length columns {name: sequence} to `path` (each value formatted with `fmt`)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in zip(*columns.values()):
            w.writerow([format(v, fmt) for v in row])
