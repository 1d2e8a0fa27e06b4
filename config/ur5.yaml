# Universal Robots UR5 (example-robot-data's URDF) for time-optimal planning along a joint path.
# SI units throughout (rad, N m, rad/s). Each number says where it comes from:
#   [urdf]  the URDF's value (its <limit effort velocity lower upper>), repeated here to be seen
#   [ours]  our choice
# A value given here replaces the URDF's; a limit left out is taken from the URDF
# (docs/robots.md). The plant, controller and preshaper sections set up the offline closed loop
# (`toc-ros simulate --robot NAME`, docs/robots.md "Simulating a serial arm").
arm:
  urdf: ur5                      # example-robot-data's ur_description/urdf/ur5_robot.urdf
  joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint,
                wrist_1_joint, wrist_2_joint, wrist_3_joint]   # [urdf] all six, chain order
  gravity: [0.0, 0.0, -9.81]     # m/s^2 [ours] base mounted upright
  tool_frame: tool0              # [urdf] the tool point, for the tool's errors (the default)

path:
  # [ours] a pick-and-place sweep: the base turns 2.4 rad while the shoulder and elbow lift the
  # tool and lower it again, wrist 3 turns the tool and back. Every joint stays more than 1.1 rad
  # inside its limits ([urdf] +-2 pi, the elbow +-pi).
  waypoints:
    - [-1.2, -1.9, 1.9, -1.6, -1.57, 0.0]
    - [-0.6, -1.5, 1.5, -1.6, -1.57, 0.4]
    - [0.0, -1.2, 1.2, -1.5, -1.57, 0.8]
    - [0.6, -1.5, 1.6, -1.7, -1.57, 0.4]
    - [1.2, -1.9, 2.0, -1.7, -1.57, 0.0]
  check_samples: 50              # [ours] per spline piece, against the joint limits

limits:
  torque_max: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]    # N m [urdf] effort
  torque_min: [-150.0, -150.0, -150.0, -28.0, -28.0, -28.0]  # N m [urdf] -effort
  velocity_max: [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]        # rad/s [urdf] velocity
  # acceleration_max: none [ours] (the URDF has no acceleration limit)

planner:
  method: ni                     # [ours] phase-plane numerical integration (toppra: cross-check)
  grid_points: 1000              # [ours] grid intervals along the path
  sample_period: 0.001           # s [ours] 1 kHz
  friction_aware: false          # [ours] no friction section: the URDF gives none

plant:
  # [ours] a UR5-like geared servo per joint (not the maker's data): harmonic drives of ratio 101
  gear_ratio: [101.0, 101.0, 101.0, 101.0, 101.0, 101.0]
  # kg m^2 [ours] motor-side rotor inertia of the size of a 150 N m and a 28 N m UR joint's motor;
  # the joint sees N^2 J_r = 0.20 and 0.061 kg m^2 more
  rotor_inertia: [2.0e-5, 2.0e-5, 2.0e-5, 0.6e-5, 0.6e-5, 0.6e-5]
  viscous: [3.0, 3.0, 2.0, 0.8, 0.8, 0.8]      # N m s/rad [ours] at the joint, gear losses
  coulomb: [4.0, 4.0, 3.0, 1.0, 1.0, 1.0]      # N m [ours] at the joint, a few % of the effort
  coulomb_velocity: 0.005                      # rad/s [ours] the Coulomb friction's rise
  # N m [ours] the drives' peak at the joint: a third (wrists: 40 %) above the URDF effort the
  # planner plans with, so that the feedback, the friction and the rotors' torque fit on top
  torque_limit: [200.0, 200.0, 200.0, 40.0, 40.0, 40.0]
  encoder_counts: 131072                       # [ours] 17-bit motor encoder: 4.7e-7 rad at the joint
  internal_step: 0.0005                        # s [ours] RK4 step, 2 per control period

controller:
  # [ours] per joint K_p = J w^2 and K_v = 2 J w at w = 30 rad/s, critically damped, with J the
  # largest M_ii along the default path plus N^2 J_r
  torque_kp: [1800.0, 3000.0, 960.0, 280.0, 280.0, 71.0]   # N m/rad
  torque_kv: [120.0, 200.0, 64.0, 19.0, 19.0, 4.7]         # N m s/rad
  mode: torque                   # [ours] the geared servo takes a torque command
  period: 0.001                  # s [ours] 1 kHz
  derivative_filter: 0.0005      # s [ours] as the five-bar's
  # torque_limit: the plant's torque_limit [ours]
