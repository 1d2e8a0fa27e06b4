"""Topic names and QoS profiles of the node graph (docs/ros.md has the table).

Names are relative, so that a namespace or a remapping moves the whole graph; only `/clock`
and `/diagnostics` are absolute, as ROS expects.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

PLANNED = "planned_trajectory"
PATH = "path"
REFERENCE = "reference_trajectory"
JOINT_STATES = "joint_states"
JOINT_COMMANDS = "joint_commands"
PLANT_STATE = "plant_state"
CONTROLLER_STATE = "controller_state"
TRACKING_ERROR = "tracking_error"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"

# a late or restarted subscriber gets the last plan
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# the lock-step pair: one message in flight per step, a few for slack
LOOP = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# the evaluator's inputs: deep enough that a busy evaluator loses nothing (10 s at 1 kHz)
RECORD = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                    history=HistoryPolicy.KEEP_LAST)
# /clock: reliable depth 1 on the publisher matches rclpy's best-effort time source too
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
STATUS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# path: what a client sends (volatile: a restarted planner does not plan an old path again)
PATH_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
