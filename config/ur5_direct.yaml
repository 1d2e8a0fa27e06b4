# Universal Robots UR5 (example-robot-data's URDF) driven by direct-drive motors: the UR5's links
# and path, a Dynaserv-type direct-drive motor and driver on each joint as the five-bar has
# (plant.drive: direct), simulated at the full level (motor electrics, current loop, PWM inverter).
# No UR5 is built so: the motors are sized [ours] for the UR5's efforts, and their weight is not
# added to the links. Everything but the plant section is config/ur5.yaml's.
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
  drive: direct                  # [ours] a direct-drive motor and its driver on each joint
  level: full                    # [ours] motor electrics, current loop, PWM inverter
  gear_ratio: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # a direct drive has no gear
  # kg m^2 [ours] rotor and hub at the joint: what the geared UR5's rotors add there
  # (config/ur5.yaml: N^2 J_r), so that the same PD gains fit
  rotor_inertia: [0.20, 0.20, 0.20, 0.061, 0.061, 0.061]
  viscous: [0.5, 0.5, 0.4, 0.1, 0.1, 0.1]      # N m s/rad [ours] bearings only: no gear losses
  coulomb: [1.0, 1.0, 0.8, 0.3, 0.3, 0.3]      # N m [ours]
  coulomb_velocity: 0.005                      # rad/s [ours]
  internal_step: 0.0005                        # s [ours] RK4 step, 2 per control period
  direct_drive:
    # [ours] sized for the efforts: 200 N m peak on the first three joints (the five-bar's motors
    # give 30 N m), 40 N m on the wrists, each a third (wrists 40 %) above the URDF effort
    torque_constant: [10.0, 10.0, 10.0, 5.0, 5.0, 5.0]   # N m/A [ours]
    current_limit: [20.0, 20.0, 20.0, 8.0, 8.0, 8.0]     # A [ours]: K_t x this = the peak torque
    peak_torque: [200.0, 200.0, 200.0, 40.0, 40.0, 40.0]  # N m [ours]
    peak_speed: [4.0, 4.0, 4.0, 4.0, 4.0, 4.0]           # rad/s [ours] above the URDF's 3.15 / 3.2
    resistance: [2.5, 2.5, 2.5, 3.0, 3.0, 3.0]           # ohm per phase [ours]
    inductance: [10.0e-3, 10.0e-3, 10.0e-3, 3.0e-3, 3.0e-3, 3.0e-3]  # H per phase [ours]: L/R 4 ms, 1 ms
    rotor_teeth: [124, 124, 124, 100, 100, 100]          # [ours]
    flux_harmonic: [0.03, 0.03, 0.03, 0.04, 0.04, 0.04]  # [ours] as the five-bar's motors
    current_gain_asymmetry: [0.02, -0.015, 0.01, 0.02, -0.015, 0.01]  # [ours] as the five-bar's
    bus_voltage: 200.0           # V [ours] back-EMF at 3.15 rad/s: 32 V on the big joints
    pwm_frequency: 10000.0       # Hz [ours] as the five-bar's driver
    current_loop_bandwidth: 1000.0  # Hz [ours]
    dead_time: 2.0e-6            # s [ours]
    # [ours] a 22-bit encoder, as direct-drive motors have now (the five-bar's had 655,360 native
    # counts and its host read a tenth: 96 urad per count, which the UR5's PD gains of 3000 N m/rad
    # would turn into a dither of several N m at rest); the host reads every count (1.5 urad)
    counts_per_rev: 4194304
    divider: 1
  as_built:
    # [ours] the arm and drives as built at the full level, of the sizes the five-bar's have
    # (config/dda.yaml plant.model_error, drive_dynamics, friction_structure): the planner and the
    # preshaper use the URDF and the nominal drives
    enabled: true
    link_mass: [0.03, -0.02, 0.04, -0.03, 0.02, -0.02]       # relative, the body each joint moves
    link_com: [0.02, -0.03, 0.03, 0.02, -0.02, 0.03]         # relative, its lever from the joint
    link_inertia: [0.05, -0.04, 0.06, -0.05, 0.04, -0.06]    # relative, about its centre of mass
    torque_constant: [0.01, -0.01, 0.01, -0.01, 0.01, -0.01]  # relative, the motors' true K_t
    computation_delay: 1         # driver loop periods from the encoder sample to the current
    ripple: [1.0, 1.0, 1.0, 0.2, 0.2, 0.2]   # N m: 0.5 % of the peak torque, as the five-bar's
    ripple_cycles: [8, 11, 9, 12, 10, 13]    # periods per revolution

controller:
  # [ours] per joint K_p = J w^2 and K_v = 2 J w at w = 30 rad/s, critically damped, with J the
  # largest M_ii along the default path plus N^2 J_r
  torque_kp: [1800.0, 3000.0, 960.0, 280.0, 280.0, 71.0]   # N m/rad
  torque_kv: [120.0, 200.0, 64.0, 19.0, 19.0, 4.7]         # N m s/rad
  mode: torque                   # [ours] the geared servo takes a torque command
  period: 0.001                  # s [ours] 1 kHz
  derivative_filter: 0.0005      # s [ours] as the five-bar's
  # torque_limit: the plant's torque_limit [ours]
