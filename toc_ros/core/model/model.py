"""The model bundle most jobs start from: config, arm and path built and checked together."""

from __future__ import annotations

from dataclasses import dataclass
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
