"""Any serial arm from its URDF, through Pinocchio: dynamics, limits and the planner's coefficients.

`SerialArm.from_urdf(file)` or `SerialArm.from_robot(name)` (a robot of example-robot-data,
`ROBOTS`) builds the rigid-body model of the URDF's chain; `joint_names` picks the joints the arm
moves, the others are locked at zero (the Panda's fingers). Every function takes arrays of
samples: q, q̇, q̈ (m, n) in rad, rad/s, rad/s², torques (m, n) in N m.

The planner's coefficients along a path q(s) (τ = a s̈ + b ṡ² + c) come from three recursive
Newton-Euler calls per grid point, with q̇ = q′ṡ and q̈ = q′s̈ + q″ṡ²:

    c = rnea(q, 0, 0) = g(q),   a = rnea(q, 0, q′) − c = M q′,   b = rnea(q, q′, q″) − c = M q″ + C(q, q′) q′

Effort and velocity limits are the URDF's (`effortLimit`, `velocityLimit`); the position limits
its `lower`/`upper`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError

# example-robot-data robots by name: the URDF under its share/example-robot-data/robots
ROBOTS = {
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
}
# the joints an arm moves by default (the others are locked); None: every joint of the URDF
ROBOT_JOINTS = {"panda": tuple(f"panda_joint{i}" for i in range(1, 8))}


def robots_dir() -> Path:
    """example-robot-data's robots directory (installed as a wheel into this environment)."""
    import sysconfig

    for key in ("purelib", "platlib"):
        d = Path(sysconfig.get_paths()[key]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if d.is_dir():
            return d
    raise ConfigError("arm.urdf: example-robot-data is not installed (pip install example-robot-data); "
                      "give a URDF file instead")


def robot_urdf(name: str) -> Path:
    """The URDF file of example-robot-data's robot `name`."""
    if name not in ROBOTS:
        raise ConfigError(f"arm.urdf: unknown robot {name!r}; expected a URDF file or one of "
                          f"{', '.join(sorted(ROBOTS))}")
    return robots_dir() / ROBOTS[name]


class SerialArm:
    """Rigid-body model of a serial chain (Pinocchio), n joints.

    Attributes: n, joint_names, position_lower / position_upper (n,) rad, effort_limit (n,) N m,
    velocity_limit (n,) rad/s, gravity (3,) m/s² in the base frame.
    """

    def __init__(self, model, source: str):
        import pinocchio as pin

        self._pin = pin
        self.model = model
        self.data = model.createData()
        self.source = source
        if model.nq != model.nv:
            raise ConfigError(f"arm.urdf {source}: joints with nq != nv (continuous or free joints) "
                              "are not serial revolute/prismatic chains")
        self.n = model.nv
        self.joint_names = tuple(model.names[i] for i in range(1, model.njoints))
        self.position_lower = np.array(model.lowerPositionLimit, float)
        self.position_upper = np.array(model.upperPositionLimit, float)
        self.effort_limit = np.array(model.effortLimit, float)
        self.velocity_limit = np.array(model.velocityLimit, float)
        self.gravity = np.array(model.gravity.linear, float)
        self._pool = pin.ModelPool(model, 1)  # one data for the batched RNEA (`_rnea`), one thread
        last = model.njoints - 1
        bodies = [f.name for f in model.frames if f.parentJoint == last and f.type == pin.FrameType.BODY]
        self.tool_frame = bodies[-1] if bodies else None  # the tool point: `use_tool_frame`

    @classmethod
    def from_urdf(cls, urdf, joint_names=None, gravity=None) -> SerialArm:
        """From a URDF file; `joint_names` (default: all) are the joints moved, the rest locked at
        0; `gravity` (3,) m/s² replaces the default (0, 0, −9.81)."""
        import pinocchio as pin

        path = Path(urdf)
        if not path.is_file():
            raise ConfigError(f"arm.urdf: no file {str(path)!r}")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ConfigError(f"arm.urdf {path}: not a URDF Pinocchio can read ({exc})") from None
        if joint_names is not None:
            names = [model.names[i] for i in range(1, model.njoints)]
            unknown = [j for j in joint_names if j not in names]
            if unknown:
                raise ConfigError(f"arm.joint_names: {unknown} not in the URDF {path.name} (its joints: "
                                  f"{', '.join(names)})")
            lock = [model.getJointId(j) for j in names if j not in joint_names]
            if lock:
                model = pin.buildReducedModel(model, lock, pin.neutral(model))
        if gravity is not None:
            g = np.asarray(gravity, float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise ConfigError(f"arm.gravity: expected 3 finite numbers (m/s^2), got {gravity!r}")
            model.gravity.linear = g
        arm = cls(model, str(path))
        if joint_names is not None and tuple(joint_names) != arm.joint_names:
            raise ConfigError(f"arm.joint_names: expected them in the URDF's chain order {arm.joint_names}, "
                              f"got {tuple(joint_names)}")
        return arm

    @classmethod
    def from_robot(cls, name: str, joint_names=None, gravity=None) -> SerialArm:
        """example-robot-data's robot `name` (`ROBOTS`), with its default joints (`ROBOT_JOINTS`)."""
        return cls.from_urdf(robot_urdf(name), joint_names or ROBOT_JOINTS.get(name), gravity)

    # ------------------------------------------------------------------ per sample

    def _rows(self, x, name: str) -> np.ndarray:
        a = np.asarray(x, float)
        a2 = np.atleast_2d(a)
        if a2.shape[-1] != self.n or a2.ndim != 2:
            raise ConfigError(f"serial arm: {name}: expected samples of {self.n} joints, got shape {a.shape}")
        return a2

    def _rnea(self, q, qd, qdd) -> np.ndarray:
        """RNEA on m samples (m, n) at once (pinocchio's batched form, in one thread)."""
        return self._pin.rneaInParallel(1, self._pool, q.T, qd.T, qdd.T).T

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + g(q), (m, n) N m (RNEA)."""
        q, qd, qdd = (self._rows(x, n) for x, n in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
        return self._rnea(*np.broadcast_arrays(q, qd, qdd))

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) (m, n, n) kg m² (CRBA, which fills the upper triangle: symmetrised)."""
        out = []
        for row in self._rows(q, "q"):
            m = self._pin.crba(self.model, self.data, row)
            out.append(np.triu(m) + np.triu(m, 1).T)
        return np.array(out)

    def gravity_torque(self, q) -> np.ndarray:
        """g(q) (m, n) N m."""
        f = self._pin.computeGeneralizedGravity
        return np.array([f(self.model, self.data, row) for row in self._rows(q, "q")])

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """q̈ (m, n) rad/s² under torques τ (ABA)."""
        q, qd, tau = (self._rows(x, n) for x, n in ((q, "q"), (qd, "qd"), (tau, "tau")))
        aba, data = self._pin.aba, self.data
        return np.array([aba(self.model, data, a, b, c) for a, b, c in zip(q, qd, tau)])

    def path_coefficients(self, theta, dtheta, ddtheta):
        """a, b, c (m, n) of τ = a s̈ + b ṡ² + c along a path with q = theta, q′ = dtheta and
        q″ = ddtheta at each sample (three RNEA calls each, module docstring)."""
        q, d1, d2 = (self._rows(x, n) for x, n in
                     ((theta, "theta"), (dtheta, "dtheta"), (ddtheta, "ddtheta")))
        zero = np.zeros_like(q)
        c = self._rnea(q, zero, zero)
        return self._rnea(q, zero, d1) - c, self._rnea(q, d1, d2) - c, c

    def use_tool_frame(self, name: str) -> None:
        """Take the origin of the URDF frame `name` as the tool point (ConfigError naming
        arm.tool_frame and the frames there are, when the URDF has none of that name)."""
        names = [f.name for f in self.model.frames]
        if name not in names:
            raise ConfigError(f"arm.tool_frame: no frame {name!r} in {Path(self.source).name} (its frames: "
                              f"{', '.join(names[1:])})")
        self.tool_frame = name

    def tool_positions(self, q) -> np.ndarray:
        """Position (m, 3) m of the tool point (the origin of `tool_frame`) in the base frame."""
        if self.tool_frame is None:
            raise ConfigError(f"arm.tool_frame: {Path(self.source).name} has no body on its last joint; "
                              "name the tool's frame")
        pin, model, data = self._pin, self.model, self.data
        frame = model.getFrameId(self.tool_frame)
        out = []
        for row in self._rows(q, "q"):
            pin.framesForwardKinematics(model, data, row)
            out.append(data.oMf[frame].translation.copy())
        return np.array(out)

    def kinetic_energy(self, q, qd) -> np.ndarray:
        """½ q̇ᵀ M q̇ (m,) J."""
        m = self.mass_matrix(q)
        qd = self._rows(qd, "qd")
        return 0.5 * np.einsum("ki,kij,kj->k", qd, m, qd)

    def potential_energy(self, q) -> np.ndarray:
        """Gravity's potential energy (m,) J (zero at the base)."""
        f = self._pin.computePotentialEnergy
        return np.array([f(self.model, self.data, row) for row in self._rows(q, "q")])
