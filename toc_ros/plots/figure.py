"""The one place the plots set up matplotlib (Agg backend, no screen) and write a figure to PNG."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, out, title: str | None = None, dpi: int = 110) -> None:
    """Lay out `fig` (with a suptitle when given), write it to `out` and free it."""
    if title is not None:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
