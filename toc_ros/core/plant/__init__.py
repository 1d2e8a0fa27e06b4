"""The simulated arm as built: motors, driver (current loop, PWM, velocity servo), encoders, joint
friction and the arm's integration, one control period per step."""

from ..kernel_cache import install as install_kernel_cache

install_kernel_cache()  # before the plant's modules define their kernels
