"""The recorder node writes an MCAP file that the mcap reader decodes back to what was sent.

Every message must arrive: the states go through queues that cannot overflow (the test's
publisher keeps all of them until the recorder acknowledges them; the recorder's own queue
holds 10,000), and the recorder is stopped only once it has acknowledged all of them and
had time to take them from its queue, so the count in the file is exact.
"""

from __future__ import annotations

import signal

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from toc_ros.core.model.model import load_model
from toc_ros.core.planner import plan
from toc_ros.nodes import topics
from toc_ros.nodes.convert import joint_state, trajectory_to_msg

N_STATES = 300
# reliable, as the loop's joint_states, with a history that holds every state until acknowledged
ALL_STATES = QoSProfile(depth=N_STATES, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


def test_recorder_round_trip(graph, probe, tmp_path):
    traj = plan(load_model(), grid_points=300).trajectory
    out = tmp_path / "run.mcap"
    # the plan is latched before the recorder exists: transient local must still deliver it
    planned = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)
    planned.publish(trajectory_to_msg(traj))
    states = probe.publisher(JointState, topics.JOINT_STATES, ALL_STATES)
    graph.start("recorder", ros_args=["-p", f"output:={out}"])
    probe.spin_until(lambda: states.get_subscription_count() >= 1 and planned.get_subscription_count() >= 1,
                     timeout=30, what="the recorder to subscribe")
    names = list(traj.joint_names)
    for k in range(N_STATES):
        states.publish(joint_state(names, k * 1_000_000, position=traj.theta[k], velocity=traj.theta_dot[k]))
    # every state is in the recorder's queue once acknowledged; its loop takes what is queued
    # each time it wakes (at least every 20 ms): 0.5 s leaves it 25 of those before the stop
    assert states.wait_for_all_acked(Duration(seconds=30)), "states not acknowledged by the recorder"
    probe.spin_for(0.5)
    assert graph.stop("recorder", sig=signal.SIGINT) == 0

    counts, decoded_plan, positions = {}, None, []
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, _, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic.endswith(topics.PLANNED):
                assert schema.name == "trajectory_msgs/msg/JointTrajectory"
                decoded_plan = msg
            if channel.topic.endswith(topics.JOINT_STATES):
                positions.append(list(msg.position))
    assert counts[f"/{topics.PLANNED}"] == 1
    assert counts[f"/{topics.JOINT_STATES}"] == N_STATES
    assert list(decoded_plan.joint_names) == names
    assert len(decoded_plan.points) == len(traj)
    got = np.array([p.positions for p in decoded_plan.points])
    assert np.array_equal(got, traj.theta)  # float64 through CDR: bit for bit
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in decoded_plan.points])
    assert np.max(np.abs(t - traj.t)) < 1e-9
    assert np.array_equal(np.array(positions), traj.theta[:N_STATES])


PROFILE_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
                "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def test_each_channel_carries_the_qos_its_publishers_offered(graph, probe, tmp_path):
    """rosbag2's `offered_qos_profiles`: what `ros2 bag play` offers again on replay."""
    out = tmp_path / "qos.mcap"
    planned = probe.publisher(JointTrajectory, topics.PLANNED, topics.LATCHED)  # reliable, transient local
    planned.publish(trajectory_to_msg(plan(load_model(), grid_points=300).trajectory))
    lossy = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
    states = probe.publisher(JointState, topics.JOINT_STATES, lossy)
    graph.start("recorder", ros_args=["-p", f"output:={out}"])
    probe.spin_until(lambda: states.get_subscription_count() >= 1 and planned.get_subscription_count() >= 1,
                     timeout=30, what="the recorder to subscribe")
    states.publish(joint_state(["joint1", "joint2"], 0, position=[0.0, 0.0], velocity=[0.0, 0.0]))
    # the latched plan acknowledged is in the recorder's queue; its loop takes what is queued each
    # time it wakes (at least every 20 ms)
    assert planned.wait_for_all_acked(Duration(seconds=30)), "plan not acknowledged by the recorder"
    probe.spin_for(0.5)
    assert graph.stop("recorder", sig=signal.SIGINT) == 0

    with open(out, "rb") as f:
        channels = {c.topic: c for c in make_reader(f).get_summary().channels.values()}
    expected = {f"/{topics.PLANNED}": ("reliable", "transient_local"),
                f"/{topics.JOINT_STATES}": ("best_effort", "volatile")}
    for topic, (reliability, durability) in expected.items():
        profiles = yaml.safe_load(channels[topic].metadata["offered_qos_profiles"])
        assert isinstance(profiles, list) and len(profiles) == 1, profiles  # one publisher each
        (p,) = profiles
        assert list(p) == PROFILE_KEYS
        assert (p["reliability"], p["durability"]) == (reliability, durability)
        assert p["history"] in ("keep_last", "keep_all", "system_default", "unknown")
        assert p["liveliness"] in ("automatic", "manual_by_topic", "system_default", "unknown")
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            assert sorted(p[key]) == ["nsec", "sec"] and 0 <= p[key]["nsec"] < 1_000_000_000, p[key]
        assert p["avoid_ros_namespace_conventions"] is False


def test_a_batch_period_out_of_range_is_refused_in_one_line(graph, tmp_path):
    p = graph.start("recorder", ros_args=["-p", f"output:={tmp_path / 'x.mcap'}", "-p", "batch_period:=0.5"])
    assert p.wait(timeout=60) == 2
    lines = [line for line in graph.log("recorder").splitlines() if line.strip()]
    assert len(lines) == 1 and "batch_period: expected 0 to 0.1 s, got 0.5" in lines[0], lines
