# example-robot-data's double pendulum (two revolute joints about x, 0.16 kg and 0.33 kg links),
# for time-optimal planning along a joint path: the smallest serial arm, with the URDF's gravity.
# SI units throughout (rad, N m, rad/s). Each number says where it comes from:
#   [urdf]  the URDF's value
#   [ours]  our choice
# The URDF's <limit> entries are all 0 (no limits given): the torque limits must come from here,
# the joints have no position or speed limit (docs/robots.md).
arm:
  urdf: double_pendulum          # double_pendulum_description/urdf/double_pendulum.urdf
  joint_names: [joint1, joint2]  # [urdf]
  gravity: [0.0, 0.0, -9.81]     # m/s^2 [ours] base upright

path:
  # [ours] joint 1 swings 2 rad while joint 2 waves +-0.6 rad.
  waypoints:
    - [-1.0, 0.5]
    - [-0.5, -0.5]
    - [0.0, 0.2]
    - [0.5, -0.4]
    - [1.0, 0.6]
  check_samples: 50              # [ours] per spline piece

limits:
  # [ours] twice the largest gravity torque of each joint (0.75 and 0.33 N m with both links
  # horizontal), so that the motors can hold the links anywhere and still accelerate them
  torque_max: [1.5, 0.6]         # N m [ours]
  torque_min: [-1.5, -0.6]       # N m [ours]

planner:
  method: ni                     # [ours] phase-plane numerical integration
  grid_points: 1000              # [ours] grid intervals along the path
  sample_period: 0.001           # s [ours] 1 kHz
  friction_aware: false          # [ours]
