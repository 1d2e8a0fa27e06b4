# Default configuration: the UCLA Direct Drive Arm (Shiller, Chang & Wong 1996) as reconstructed.
# SI units throughout. Each number says where it comes from:
#   [paper]  stated in the paper
#   [ours]   our reconstruction (the paper does not give it); calibrated where noted
arm:
  base_separation: 0.20          # m [ours] distance between the two motor axes
  links:                         # proximal 1, proximal 2, distal 1, distal 2 [ours]
    - {length: 0.40, mass: 5.4, com: 0.16, inertia: 0.082}
    - {length: 0.40, mass: 5.4, com: 0.16, inertia: 0.082}
    - {length: 0.50, mass: 3.3, com: 0.22, inertia: 0.068}
    - {length: 0.50, mass: 3.3, com: 0.22, inertia: 0.068}
  rotor_inertia: [0.082, 0.082]  # kg m^2 [ours] direct-drive rotor + hub
  payload_mass: 1.36             # kg [ours] tool at the tip
  # Masses and inertias calibrated [ours]: scaled together (x2.72 from a first guess) so that
  # the time-optimal motion along the default path at +-10 N m takes 1.17 s as in the paper.
  gravity: [0.0, 0.0]            # m/s^2 [paper] the arm moves in the horizontal plane
  assembly_mode: elbow_out       # [ours]
  working_mode: [1, -1]          # [ours] elbow 1 counter-clockwise, elbow 2 clockwise of base->tip
  joint_names: [joint1, joint2]

path:
  # Tip trace in the horizontal plane (paper Fig 12: 1.1 m long; the exact curve is not given).
  # [ours] a gentle S across the workspace, joined by a C2 spline; total length 1.100 m.
  waypoints:
    - [-0.5359, 0.4568]
    - [-0.2160, 0.5635]
    - [0.1040, 0.5421]
    - [0.3173, 0.4781]
    - [0.5306, 0.4995]
  min_singularity_margin: 0.15   # rad [ours]
  check_samples: 2001

limits:
  torque_max: [10.0, 10.0]       # N m [paper] planning limits of the main experiment
  torque_min: [-10.0, -10.0]     # N m [paper]

friction:                        # [paper] eq. 19-20, T_f = offset + slope * dtheta
  motors:
    - positive: {offset: 1.6, slope: 2.208}
      negative: {offset: -1.3, slope: 1.94}
    - positive: {offset: 1.4, slope: 3.0}
      negative: {offset: -2.0, slope: 2.718}

controller:                      # host PC position loop (paper Fig 4)
  mode: velocity                 # [paper] velocity servo mode; torque mode avoided for safety
  period: 0.001                  # s [paper] 1 ms sampling
  kp: [150.0, 150.0]             # 1/s [ours] position gain K_p (see docs/control.md for the sweep)
  kv: [0.2, 0.2]                 # - [ours] derivative gain K_v
  command_limit: [15.08, 15.08]  # rad/s [paper] driver velocity rating 2.4 rev/s
  torque_kp: [3000.0, 3000.0]    # N m/rad [ours] torque-mode variant
  torque_kv: [60.0, 60.0]        # N m s/rad [ours]
  torque_limit: [30.0, 30.0]     # N m [paper] motor peak torque rating
  derivative_filter: 0.0         # s [ours] 0: plain backward difference of sampled errors

preshaper:                       # trajectory preshaping stages (paper §3); [ours] switches
  friction_compensation: true    # eq. 21, with the friction section above
  feedforward: true              # eq. 15
  invert_controller: true        # eq. 13-14, 16 on the discrete PD
  velocity_estimate: difference  # [ours] use the driver's own velocity estimate on the nominal
  torque_hold: interval          # [ours] hold the interval-mean torque (switches between samples)

runner:
  settle_time: 0.3               # s [ours] simulated after the motion ends
