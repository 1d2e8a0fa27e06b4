"""How close to the paper we expect a number to be, and the check."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerance:
    """Expected agreement with the paper's figure.

    kind:
      "abs"    |ours − paper| <= value
      "rel"    |ours − paper| <= value |paper|
      "factor" paper / value <= ours <= paper · value (closed-loop errors of a reconstruction)
      "above"  ours > paper (the paper gives a bound, e.g. "> 90 N m")
      "below"  ours < paper (e.g. "closes most of the gap": a ratio below 0.5)
      "none"   no number to compare (the paper gives none, or only words)
    """

    kind: str
    value: float = 0.0

    def check(self, ours: float, paper: float | None) -> bool | None:
        """True within, False outside, None when there is nothing to compare."""
        if self.kind == "none" or paper is None or ours is None or not math.isfinite(ours):
            return None
        if self.kind == "abs":
            return abs(ours - paper) <= self.value * (1 + 1e-12)
        if self.kind == "rel":
            return abs(ours - paper) <= self.value * abs(paper) * (1 + 1e-12)
        if self.kind == "factor":
            return paper > 0 and ours > 0 and paper / self.value <= ours <= paper * self.value
        if self.kind == "above":
            return ours > paper
        if self.kind == "below":
            return ours < paper
        raise ValueError(f"tolerance kind {self.kind!r}")

    def text(self, unit: str = "") -> str:
        """Human form, e.g. "±0.02 s", "±10 %", "×÷2", "> bound"."""
        u = f" {unit}" if unit else ""
        return {"abs": f"±{self.value:g}{u}", "rel": f"±{100 * self.value:g} %",
                "factor": f"×÷{self.value:g}", "above": "above the bound",
                "below": "below the bound", "none": "–"}[self.kind]


def abs_(value: float) -> Tolerance:
    return Tolerance("abs", value)


def rel(value: float) -> Tolerance:
    return Tolerance("rel", value)


def factor(value: float) -> Tolerance:
    return Tolerance("factor", value)


ABOVE = Tolerance("above")
BELOW = Tolerance("below")
NONE = Tolerance("none")
