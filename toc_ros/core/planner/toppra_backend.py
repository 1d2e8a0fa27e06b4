"""toppra as the second planning method: the same model, path, grid and limits.

toppra (Pham & Pham 2018, reachability analysis) takes the dynamics as an inverse-dynamics
callable through `toppra.constraint.JointTorqueConstraint`, for any number of joints n. Joint
velocity limits |θ̇_i| <= v_i enter as `JointVelocityConstraint` (a bound on ṡ² at each node:
x <= min_i (v_i / |f′_i|)²) and joint acceleration limits |θ̈_i| <= α_i as
`JointAccelerationConstraint` (f′ u + f″ x per node), with the torque constraint's collocation
discretisation: every limit is enforced at node k on the state (x_k, u_k). Its constraints are linear in
(s̈, ṡ²) per grid point, so it cannot express viscous friction d ṡ (planning with it is an
error here); a Coulomb friction with equal offsets in both directions maps onto its
`fs_coef`.

toppra's discrete solution is a chain of constant-acceleration pieces x_k+1 = x_k + 2 h u_k
with the limits enforced at node k only; it is sampled here exactly as it is (s̈ = u_k on
each piece), not through toppra's spline output. Imported lazily: the core does not need
toppra unless this method is asked for.
"""

from __future__ import annotations

import logging

import numpy as np

from ..errors import InputError, PlanningError
from .bounds import joint_limit


def _check_friction(friction):
    """fs_coef for toppra, or InputError if the friction model cannot be expressed."""
    if friction is None:
        return None
    slopes = np.concatenate([np.ravel(friction.slope_pos), np.ravel(friction.slope_neg)])
    if np.any(slopes != 0.0):
        i = int(np.argmax(np.abs(slopes) > 0)) % len(np.ravel(friction.slope_pos))
        raise InputError(
            f"planner.method 'toppra' cannot plan with viscous friction (slope on joint {i + 1}): its "
            "torque constraints are linear in (s̈, ṡ²) and the viscous term slope·θ̇ = slope·f′·ṡ is "
            "not; use method 'ni' for friction-aware planning")
    if not np.allclose(friction.offset_pos, -np.asarray(friction.offset_neg)):
        raise InputError("planner.method 'toppra' can only take Coulomb friction with equal offsets in "
                         "both directions (its fs_coef); use method 'ni'")
    return np.asarray(friction.offset_pos, float)


def solve_toppra(model, grid, tmin, tmax, friction=None, velocity_max=None, acceleration_max=None):
    """Run TOPPRA on the grid nodes; return (x at the nodes, constant-u pieces).

    tmin, tmax : (n,) N m, the torque limits; velocity_max : (n,) rad/s (or m/s for a
    prismatic joint) and acceleration_max : (n,) rad/s², symmetric limits |θ̇_i| <= v_i and
    |θ̈_i| <= α_i, or None (inf on a joint: no limit there)."""
    fs = _check_friction(friction)
    n = grid.theta.shape[1]
    vmax = joint_limit(velocity_max, "velocity_max", n)
    amax = joint_limit(acceleration_max, "acceleration_max", n)
    import toppra
    import toppra.algorithm
    import toppra.constraint

    logging.getLogger("toppra").setLevel(logging.WARNING)

    class GridPath(toppra.interpolator.AbstractGeometricPath):
        """The model's path for toppra: the cached grid at the grid nodes, else the path."""

        def __call__(self, ss, order=0):
            ss = np.asarray(ss, float)
            if ss.shape == grid.s.shape and np.array_equal(ss, grid.s):
                return (grid.theta, grid.dtheta, grid.ddtheta)[order]
            ps = model.path.sample(np.atleast_1d(ss))
            out = (ps.theta, ps.dtheta, ps.ddtheta)[order]
            return out if ss.ndim else out[0]

        @property
        def dof(self):
            return grid.theta.shape[1]

        @property
        def path_interval(self):
            return np.array([0.0, grid.length])

    class TorqueConstraint(toppra.constraint.JointTorqueConstraint):
        """JointTorqueConstraint evaluating the inverse dynamics on all grid points at once
        (toppra calls it once per point; the model is vectorised)."""

        def compute_constraint_params(self, path, gridpoints):
            p, ps, pss = path.eval(gridpoints), path.evald(gridpoints), path.evaldd(gridpoints)
            zero = np.zeros_like(p)
            c = self.inv_dyn(p, zero, zero)
            a = self.inv_dyn(p, zero, ps) - c
            b = self.inv_dyn(p, ps, pss) - c
            c = c + self.fs_coef * np.sign(ps)
            dof = p.shape[1]
            F = np.vstack([np.eye(dof), -np.eye(dof)])
            g = np.concatenate([self.tau_lim[:, 1], -self.tau_lim[:, 0]])
            return a, b, c, F, g, None, None

    inv_dyn = model.arm.inverse_dynamics
    constraints = [TorqueConstraint(inv_dyn, np.column_stack([tmin, tmax]),
                                    fs if fs is not None else np.zeros(n))]
    if vmax is not None:
        # a joint without a limit gets one no motion reaches (toppra's solvers take finite bounds)
        v = np.where(np.isfinite(vmax), vmax, 1e150)
        constraints.append(toppra.constraint.JointVelocityConstraint(np.column_stack([-v, v])))
    if amax is not None:
        a = np.where(np.isfinite(amax), amax, 1e150)
        constraints.append(toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-a, a]), discretization_scheme=toppra.constraint.DiscretizationType.Collocation))
    algo = toppra.algorithm.TOPPRA(constraints, GridPath(), gridpoints=grid.s, solver_wrapper="seidel")
    sdd, sd, _ = algo.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        raise PlanningError(f"toppra found no feasible parameterisation on {grid.n_intervals} grid "
                            f"intervals (return code {algo.problem_data.return_code})")
    x = np.maximum(np.asarray(sd, float) ** 2, 0.0)
    x[0] = x[-1] = 0.0
    u = (x[1:] - x[:-1]) / (2.0 * grid.h)
    cols = [grid.s[:-1], grid.h, x[:-1], x[1:], u, u]
    return x, cols
