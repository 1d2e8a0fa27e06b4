"""The simulated arm as built: motors, driver (current loop, PWM, velocity servo), encoders, joint
friction and the arm's integration, one control period per step."""
