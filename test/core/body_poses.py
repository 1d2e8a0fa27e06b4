"""The five-bar's bodies from its kinematics alone, for the tests' independent dynamics (a
Lagrangian built from these poses shares nothing with the arm's own mass matrix)."""

import numpy as np


def body_poses(arm, theta):
    """COM positions (..., 5, 2: the four links and the tip's payload) and link angles (..., 4)
    of the five-bar at θ (..., 2)."""
    st = arm.state(theta)
    u = lambda a: np.stack([np.cos(a), np.sin(a)], axis=-1)  # noqa: E731
    lc = arm.lc
    com = np.stack([arm.base1 + lc[0] * u(theta[..., 0]), arm.base2 + lc[1] * u(theta[..., 1]),
                    st.elbow1 + lc[2] * u(st.phi1), st.elbow2 + lc[3] * u(st.phi2), st.tip], axis=-2)
    ang = np.stack([theta[..., 0], theta[..., 1], st.phi1, st.phi2], axis=-1)
    return com, ang
