# Default configuration: the UCLA Direct Drive Arm (Shiller, Chang & Wong 1996) as reconstructed.
# SI units throughout. Each number says where it comes from:
#   [paper]  stated in the paper
#   [ours]   our reconstruction (the paper does not give it); calibrated where noted
arm:
  base_separation: 0.20          # m [ours] distance between the two motor axes
  links:                         # proximal 1, proximal 2, distal 1, distal 2 [ours]
    - {length: 0.40, mass: 3.36, com: 0.16, inertia: 0.0510}
    - {length: 0.40, mass: 3.36, com: 0.16, inertia: 0.0510}
    - {length: 0.50, mass: 2.05, com: 0.22, inertia: 0.0423}
    - {length: 0.50, mass: 2.05, com: 0.22, inertia: 0.0423}
  rotor_inertia: [0.0510, 0.0510]  # kg m^2 [ours] direct-drive rotor + hub
  payload_mass: 0.846            # kg [ours] tool at the tip
  # Masses and inertias calibrated [ours]: scaled together (x1.69 from a first guess) so that
  # the time-optimal motion along the default path at +-10 N m takes 1.17 s as in the paper.
  gravity: [0.0, 0.0]            # m/s^2 [paper] the arm moves in the horizontal plane
  assembly_mode: elbow_out       # [ours]
  working_mode: [1, -1]          # [ours] elbow 1 counter-clockwise, elbow 2 clockwise of base->tip
  joint_names: [joint1, joint2]
  # Range of each motor angle a trajectory may ask for [ours]: 6.2 rad, just under one turn, so
  # that no angle is reachable twice, centred on the middle of the default path (theta1
  # 1.38..3.52, theta2 -0.28..1.44 rad), which lies more than 2 rad inside each end. The
  # nodes refuse a trajectory with a point outside it.
  joint_min: [-0.65, -2.5]       # rad [ours]
  joint_max: [5.55, 3.7]         # rad [ours]

path:
  # Tip trace in the horizontal plane (paper Fig 12: 1.1 m long; the exact curve is not given).
  # [ours] a U-shaped seam dipping towards the motors (tightest bend, radius 4.3 cm, near its
  # bottom; 0.28 rad from the nearest singularity), joined by a C2 spline; total length
  # 1.100 m. Chosen, with the mass scale above, to reproduce the paper's figures at +-10 N m:
  # optimal time 1.170 s (paper 1.17), peak tip speed 1.82 m/s (1.8), mean 0.94 m/s (~1),
  # largest tip acceleration 8.4 m/s^2 (8.0), and an equivalent trapezoid (1.17 s, 8 m/s^2)
  # that crosses the velocity limit curve twice and needs 100 N m on joint 1 (> 90).
  waypoints:
    - [-0.3208, 0.5632]
    - [-0.1014, 0.1891]
    - [-0.0765, 0.1621]
    - [0.0655, 0.2144]
    - [0.4725, 0.4448]
  min_singularity_margin: 0.15   # rad [ours]
  check_samples: 2001

limits:
  torque_max: [10.0, 10.0]       # N m [paper] planning limits of the main experiment
  torque_min: [-10.0, -10.0]     # N m [paper]

planner:
  method: ni                     # [paper] phase-plane numerical integration (toppra: cross-check)
  grid_points: 1000              # [ours] grid intervals along the path
  sample_period: 0.001           # s [paper] 1 kHz, the host loop's rate
  friction_aware: false          # [paper] the paper plans the rigid body only

friction:                        # [paper] eq. 19-20, T_f = offset + slope * dtheta
  motors:
    - positive: {offset: 1.6, slope: 2.208}
      negative: {offset: -1.3, slope: 1.94}
    - positive: {offset: 1.4, slope: 3.0}
      negative: {offset: -2.0, slope: 2.718}

controller:                      # host PC position loop (paper Fig 4)
  mode: velocity                 # [paper] velocity servo mode; torque mode avoided for safety
  period: 0.001                  # s [paper] 1 ms sampling
  # K_p, K_v [ours]: omega = 130 rad/s, zeta = 0.8 on the driver's velocity loop, the highest
  # well-damped bandwidth of `toc-ros tune-gains` on the full plant: at 140 rad/s the base
  # frame's mode makes the step overshoot over 5 %, at 160 rad/s the loop rings in a limit cycle
  # (the paper: "the highest bandwidth that does not excite the structural resonance modes")
  kp: [201.0, 202.9]             # 1/s [ours] position gain K_p
  kv: [1.97, 2.00]               # - [ours] derivative gain K_v
  command_limit: [15.08, 15.08]  # rad/s [paper] driver velocity rating 2.4 rev/s
  torque_kp: [12063.0, 12175.0]  # N m/rad [ours] torque mode: J omega^2, same omega and zeta
  torque_kv: [148.5, 149.8]      # N m s/rad [ours] torque mode: 2 zeta omega J
  torque_limit: [30.0, 30.0]     # N m [paper] motor peak torque rating
  derivative_filter: 0.0005      # s [ours] first-order filter on the sampled derivative

preshaper:                       # trajectory preshaping stages (paper §3); [ours] switches
  friction_compensation: true    # eq. 21, with the friction section above
  feedforward: true              # eq. 15
  invert_controller: true        # eq. 13-14, 16 on the discrete PD
  velocity_estimate: difference  # [ours] use the driver's own velocity estimate on the nominal
  torque_hold: interval          # [ours] hold the interval-mean torque (switches between samples)

learning:                        # iterative learning of the reference over repetitions (docs/control.md)
  gain: 0.5                      # [ours] half the last error per repetition: averages the friction drift
  q_cutoff: 40.0                 # Hz [ours] above the closed loop's bandwidth (~20 Hz), below the base mode's
  q_order: 2                     # [ours] Butterworth, run forward and backward
  start_ramp: 0.01               # s [ours] the correction rises from 0 (the initial offset is not learned)
  repetitions: 5                 # [ours]

runner:
  settle_time: 0.3               # s [ours] simulated after the motion ends

motor:                           # Yokogawa DYNASERV direct-drive motors (paper eq. 17-18)
  torque_constant: [5.0, 5.0]    # N m/A [ours] K_t; in SI also the back-EMF constant K_b (V s/rad)
  resistance: [3.0, 3.0]         # ohm [ours] per phase
  inductance: [0.003, 0.003]     # H [ours] per phase; L/R = 1 ms
  rotor_teeth: [100, 100]        # [ours] N: electrical angle N theta
  flux_harmonic: [0.03, 0.04]    # [ours] fifth-harmonic share of the flux (ripple at 6 N theta)
  peak_torque: [30.0, 30.0]      # N m [paper] rated peak torque
  peak_speed: [15.0796, 15.0796] # rad/s [paper] 2.4 rev/s

driver:                          # Dynaserv driver (paper Fig 4)
  velocity_loop_gain: [12.0, 12.0]     # A s/rad [ours] K_va: i = K_va (E_dc - K_fv dtheta_est)
  velocity_feedback_gain: [0.5, 0.5]   # [ours] K_fv
  velocity_filter: 0.0           # s [ours] 0: plain count difference over the loop period
  loop_period: 0.001             # s [paper] driver's internal sampling 1 kHz
  current_limit: [6.0, 6.0]      # A [ours] = peak torque / K_t
  bus_voltage: 200.0             # V [ours]
  pwm_frequency: 10000.0         # Hz [ours] PWM carrier and current-loop sampling
  pwm: averaged                  # [ours] averaged over each PWM period (or: switching)
  current_loop_bandwidth: 1000.0 # Hz [ours] PI current loop
  dead_time: 2.0e-6              # s [ours] inverter dead time (voltage modulation error)
  current_gain_asymmetry: [0.02, -0.015]  # [ours] gain 1 +- a by current direction

encoder:
  counts_per_rev: 655360         # [paper] native counts (driver's velocity estimate)
  divider: 10                    # [paper] 65,536 counts/rev to the host

plant:                           # simulated plant (docs/plant.md)
  level: full                    # [ours] ideal | friction | full
  mode: velocity                 # [paper] velocity servo mode
  substeps: 1                    # [ours] full level: integration steps per PWM period
  friction_substeps: 10          # [ours] friction level: integration steps per control period
  friction:                      # [ours] true joint friction of the full level, magnitudes
    # (N m, N m s/rad; the sign follows the motion). Coulomb and viscous calibrated so that
    # `toc-ros identify-friction` on the arm as built returns eq. 19-20 within 2 % (the lines
    # absorb the driver's direction asymmetry and the model error); break-away = Coulomb + ~0.4 N m.
    - positive: {breakaway: 2.029, coulomb: 1.652, viscous: 2.167}
      negative: {breakaway: 1.687, coulomb: 1.287, viscous: 1.75}
      stribeck_velocity: 0.05    # rad/s [ours]
    - positive: {breakaway: 1.574, coulomb: 1.224, viscous: 3.094}
      negative: {breakaway: 2.605, coulomb: 2.179, viscous: 2.536}
      stribeck_velocity: 0.05    # rad/s [ours]
  seed: 0                        # [ours] draws the trial-to-trial part (friction drift); --seed
  # The arm as built (full level): what the nominal model, which the planner and the preshaper
  # use, leaves out. Each block switches off with `enabled: false` (docs/plant.md).
  model_error:                   # [paper] "identified" model: the real arm differs from it
    enabled: true
    # [ours] relative errors of a careful identification (a few per cent each); lengths are
    # measured, not identified, and carry none
    link_mass: [0.03, -0.02, 0.04, -0.03]
    link_com: [0.02, -0.03, 0.03, 0.02]
    link_inertia: [0.05, -0.04, 0.06, -0.05]
    rotor_inertia: [0.02, -0.02]
    payload_mass: 0.05
    torque_constant: [0.0, 0.0]
    velocity_loop_gain: [0.0, 0.0]
    # [ours] the drivers' velocity feedback gains as set on their trimmers differ from the
    # settings the preshaper uses (eq. 15) by +-8 % (such settings are known to about +-10 %);
    # set with the preshaping rows (pf10_track, pf10_geom, reduction) in view
    velocity_feedback_gain: [0.08, -0.08]
  drive_dynamics:                # [paper] "the remaining unmodeled motor dynamics" (Fig 20)
    enabled: true
    # [ours] the driver applies the current it computes from a 1 kHz encoder sample one
    # sample later (a sampled loop that computes, then writes its output at the next tick)
    computation_delay: 1         # driver loop periods
  base:                          # [paper] the base frame's structural modes bound the PD gains
    enabled: true
    # [ours] lowest torsional mode of a welded steel frame carrying the motors: modal inertia
    # and frequency chosen so that the mode, not the encoder, bounds `toc-ros tune-gains`
    inertia: 3.0                 # kg m^2
    frequency: 40.0              # Hz
    damping_ratio: 0.02          # [ours] welded steel: 0.01-0.05
  friction_structure:            # [paper] eq. 19-20 only approximate the friction
    enabled: true                # off: Coulomb + viscous, break-away = Coulomb (no Stribeck dip)
    ripple: [0.15, 0.12]         # N m [ours] position-dependent friction (bearings, seals)
    ripple_cycles: [8, 11]       # [ours] ripple periods per revolution
    drift: 0.02                  # [ours] trial-to-trial spread of the friction (1 sigma), temperature
    drift_correlation: 0.9       # [ours] between consecutive repetitions (temperature drifts slowly)

trajectory:                      # trajectory messages the nodes accept
  max_points: 600000             # [ours] 10 minutes at 1 kHz; longer messages are refused unread
