"""Exceptions of the toc_ros core; each message names the field or place and the reason."""


class TocError(Exception):
    """Base class of every toc_ros error (catch this in front ends)."""


class ConfigError(TocError, ValueError):
    """A configuration field is missing, of the wrong type, or out of range."""


class KinematicsError(TocError, ValueError):
    """A tip position is out of reach, or the closed chain is at a singular configuration."""


class PathError(TocError, ValueError):
    """A path leaves the workspace, crosses a singularity, or is otherwise unusable."""


class PlanningError(TocError, RuntimeError):
    """The planner failed: infeasible limits, a profile that stalls, an uncovered stretch."""


class InputError(TocError, ValueError):
    """A run-time input (command, message, array) has the wrong shape or non-finite values."""
