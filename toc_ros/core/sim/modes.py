"""The simulate modes: which preshaper stages each one runs (paper §6.1, §6.2, §6.3).

A module of its own, importing nothing, so that `scripts/launch.sh` writes the params file of
a mode without loading the simulator (numba, scipy and the plant: about a second of CPU).
"""

MODES = {
    "pd": dict(friction_compensation=False, feedforward=False, invert_controller=False),
    "preshape": dict(friction_compensation=False, feedforward=True, invert_controller=True),
    "preshape-friction": dict(friction_compensation=True, feedforward=True, invert_controller=True),
    "trapezoid": dict(friction_compensation=False, feedforward=False, invert_controller=False),
}
