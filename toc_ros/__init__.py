"""toc_ros: time-optimal control of robot arms along specified paths (Shiller, Chang & Wong 1996)."""

__version__ = "0.1.0"
