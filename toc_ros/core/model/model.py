"""The model bundle most jobs start from: config, arm and path built and checked together."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..config import Config, load_config
from .arm import FiveBarArm
from .path import TipPath


@dataclass(frozen=True)
class Model:
    config: Config
    arm: FiveBarArm
    path: TipPath


def build_model(config: Config) -> Model:
    arm = FiveBarArm(config.arm)
    return Model(config, arm, TipPath(config.path, arm))


def load_model(config_file: str | Path | None = None) -> Model:
    """Load the YAML config (default: packaged) and build the arm and path."""
    return build_model(load_config(config_file))


def reversed_model(model: Model) -> Model:
    """The same arm along the path traversed backwards (waypoints in reverse order: the same
    curve, since the natural spline through reversed chord-length knots is the mirror image),
    for the motion that returns the arm to the path's start."""
    path = replace(model.config.path, waypoints=tuple(reversed(model.config.path.waypoints)))
    return build_model(replace(model.config, path=path))
