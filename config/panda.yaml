# Franka Emika Panda (example-robot-data's URDF, the 7 arm joints; the fingers locked at 0) for
# time-optimal planning along a joint path. SI units throughout (rad, N m, rad/s). Each number
# says where it comes from:
#   [urdf]  the URDF's value (its <limit effort velocity lower upper>), repeated here to be seen
#   [ours]  our choice
# A value given here replaces the URDF's; a limit left out is taken from the URDF
# (docs/robots.md). The plant, controller and preshaper sections set up the offline closed loop
# (`toc-ros simulate --robot NAME`, docs/robots.md "Simulating a serial arm").
arm:
  urdf: panda                    # example-robot-data's panda_description/urdf/panda.urdf
  joint_names: [panda_joint1, panda_joint2, panda_joint3, panda_joint4,
                panda_joint5, panda_joint6, panda_joint7]   # [urdf] the arm's joints, chain order
  gravity: [0.0, 0.0, -9.81]     # m/s^2 [ours] base mounted upright
  tool_frame: panda_hand_tcp     # [urdf] the tool point, for the tool's errors (the default)

path:
  # [ours] a sweep of the base by 1.6 rad about the ready pose (0, -0.785, 0, -2.356, 0, 1.571,
  # 0.785), the arm reaching out on the way. The Panda's ranges are tight ([urdf] joint 2
  # +-1.7628, joint 4 -3.0718..-0.0698, joint 6 -0.0175..3.7525 rad): every joint stays more
  # than 0.6 rad inside its limits.
  waypoints:
    - [-0.8, -0.5, 0.0, -2.4, 0.0, 1.9, 0.785]
    - [-0.4, -0.2, 0.2, -2.0, 0.2, 1.8, 0.5]
    - [0.0, 0.0, 0.0, -1.8, 0.0, 1.8, 0.785]
    - [0.4, -0.2, -0.2, -2.0, -0.2, 1.8, 1.0]
    - [0.8, -0.5, 0.0, -2.4, 0.0, 1.9, 0.785]
  check_samples: 50              # [ours] per spline piece, against the joint limits

limits:
  torque_max: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]        # N m [urdf] effort
  torque_min: [-87.0, -87.0, -87.0, -87.0, -12.0, -12.0, -12.0]  # N m [urdf] -effort
  velocity_max: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]  # rad/s [urdf] velocity
  # acceleration_max: none [ours] (the URDF has no acceleration limit)

planner:
  method: ni                     # [ours] phase-plane numerical integration (toppra: cross-check)
  grid_points: 1000              # [ours] grid intervals along the path
  sample_period: 0.001           # s [ours] 1 kHz
  friction_aware: false          # [ours] no friction section: the URDF gives none

plant:
  # [ours] a Panda-like geared servo per joint (not the maker's data): harmonic drives of ratio 100
  gear_ratio: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
  # kg m^2 [ours] motor-side rotor inertia; the joint sees N^2 J_r = 0.15 and 0.05 kg m^2 more
  rotor_inertia: [1.5e-5, 1.5e-5, 1.5e-5, 1.5e-5, 0.5e-5, 0.5e-5, 0.5e-5]
  viscous: [2.0, 2.0, 2.0, 2.0, 0.5, 0.5, 0.5]  # N m s/rad [ours] at the joint, gear losses
  coulomb: [2.5, 2.5, 2.5, 2.5, 0.6, 0.6, 0.6]  # N m [ours] at the joint, about 3 % of the effort
  coulomb_velocity: 0.005                       # rad/s [ours] the Coulomb friction's rise
  # N m [ours] the drives' peak at the joint: a third above the URDF effort the planner plans
  # with, so that the feedback, the friction and the rotors' torque fit on top
  torque_limit: [116.0, 116.0, 116.0, 116.0, 16.0, 16.0, 16.0]
  encoder_counts: 131072                        # [ours] 17-bit motor encoder
  internal_step: 0.0005                         # s [ours] RK4 step, 2 per control period

controller:
  # [ours] per joint K_p = J w^2 and K_v = 2 J w at w = 30 rad/s, critically damped, with J the
  # largest M_ii along the default path plus N^2 J_r
  torque_kp: [1450.0, 2330.0, 1420.0, 1040.0, 79.0, 94.0, 51.0]   # N m/rad
  torque_kv: [97.0, 156.0, 94.0, 69.0, 5.2, 6.3, 3.4]             # N m s/rad
  mode: torque                   # [ours] the geared servo takes a torque command
  period: 0.001                  # s [ours] 1 kHz
  derivative_filter: 0.0005      # s [ours] as the five-bar's
  # torque_limit: the plant's torque_limit [ours]
