"""`--ros`: the closed-loop cases through the ROS node graph in lock-step.

Needs a programmatic lock-step run of the node graph (issue 6); until the graph offers one,
asking for it is a clear error rather than a silent fall-back to the offline runner.
"""

from __future__ import annotations

from ..core.errors import TocError


class RosUnavailable(TocError, RuntimeError):
    """The ROS back end of the experiments cannot run here."""


def ros_closed_loop():
    raise RosUnavailable("--ros: the node graph does not yet offer a programmatic lock-step run "
                         "(toc_ros/nodes, issue 6); run without --ros for the offline runner")
