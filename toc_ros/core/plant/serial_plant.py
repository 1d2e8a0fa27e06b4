"""The simulated plant of a serial arm: the rigid body (Pinocchio) and a geared or direct drive per joint.

Each joint's drive is a geared servo commanded in torque: the drive delivers the commanded joint
torque, clipped at its `torque_limit`, held over the control period. Its motor turns N times as
fast as the joint (`gear_ratio` N); the rotor's inertia J_r appears at the joint as N² J_r added
to the joint's diagonal of the mass matrix (Pinocchio's `armature`, which ABA, CRBA and RNEA
include). The gear's friction acts at the joint,

    F_j(q̇) = b_j q̇_j + F_c,j tanh(q̇_j / v_c)          (`viscous` b, `coulomb` F_c, `coulomb_velocity` v_c)

smooth through zero speed (the Coulomb part reaches 76 % of F_c at v_c), so the equations of
motion stay an ODE without sticking events; a joint that friction holds against a load creeps at
a speed below v_c. The arm then moves by

    (M(q) + diag(N² J_r)) q̈ + C(q, q̇) q̇ + g(q) = τ − F(q̇)

integrated by the classical fourth-order Runge-Kutta method at `internal_step` (default 0.5 ms:
two steps per 1 ms control period, each four ABA calls). RK4 rather than a first-order
symplectic scheme: its energy error is O(h⁴) (on the UR5 swinging freely for 1 s, 56 J, about
1.4e-9 J at 0.5 ms; the test bounds it by 1e-9 of the energy), and halving the step changes the
motion by less than 1e-9 rad, far below the encoders' 5e-7 rad (both tested). The ABA calls are
most of a step's cost, so the step is the longest that keeps that: the stiffest term, the
Coulomb friction's slope F_c / v_c on the smallest joint inertia, gives λ h = 1.3 (the UR5's
wrist 3), inside RK4's stable range (2.8).

The encoder on each motor has `encoder_counts` counts per motor turn, so the joint reads
quantised steps of 2π / (counts N) (centred, as the five-bar's `encoder.quantise`); the reported
velocity is the difference of two readings over the period.

Each joint has a holding brake, closed from `reset` until the first command: `step(None)` (no
command has come: the drive is not enabled yet) holds the arm where it is, at rest, while time
runs. A real-time loop starts its plant before its controller's first command; an arm under
gravity held by zero torque would fall meanwhile, a braked one waits as the real arm does. Once
a command has come, `step(None)` holds the last one (the brakes stay open).

Levels: ``ideal`` (no friction) and ``friction`` (the friction above). Both share the drive's
torque limit, the reflected rotor inertia and the encoders.

A direct drive instead (`plant.drive: direct`, `direct_drive.DirectDrives`): on each joint the
five-bar's driver, current drive, motor and encoder, gear ratio 1 (the rotor's inertia at the
joint). The driver limits the torque command and turns it into the motor's torque (K_t i at the
``ideal`` and ``friction`` levels; at ``full`` through the current loop, the PWM inverter and the
motor's electrics, in steps of the PWM period, each RK4 step holding the mean of those inside
it); the friction above acts at ``friction`` and ``full``; the encoders are the five-bar's (the
host's divided counts, the driver's velocity estimate from the native counts). At ``full`` the
arm and drives as built (`plant.as_built`): the bodies' masses, centres of mass and inertias off
by their errors (`built_links`), the motors' true torque constants, the driver's computation
delay and a friction ripple against the motion (its work counted as friction, not the motors').

`SerialPlant` offers what the offline loop (`sim.runner.run_closed_loop`) and the plant node use
of the five-bar's `Plant`: `period`, `level`, `mode`, `reset(theta) -> Measurement`,
`step(command) -> Measurement`, `new_trial`, `t`, `measurement()`, `refused`, `limited`, and its
`Measurement` (arrays of shape (n,)).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import ConfigError, InputError
from ..robot_config import level_refusal
from .direct_drive import DirectDrives
from .plant import Measurement

# rows of the integrator's work array: the state, the RK4 sums, the stage's point and torque, the
# drive torque held, the friction (viscous, Coulomb, v_c; zeros at the ideal level), the position
# at the step's start and the drive torque's work on each joint
Q, V, ACC, VEL, QS, VS, TAU_S, TAU, VISCOUS, COULOMB, VC, START, WORK = range(13)


class SerialPlant:
    """The plant of a serial arm's n joints (module docstring).

    Parameters
    ----------
    arm : SerialArm
        The rigid body (its Pinocchio model is copied; the copy carries the rotors' inertia).
    config : SerialPlantConfig
        Drive, friction, encoder and integration settings, one value per joint where a list
        (`torque_limit` filled in: `model.serial_model.resolve_sim_sections`).
    period : float
        Control period, s: the command is held this long per `step`; a whole number of
        `config.internal_step`.
    level : "ideal" or "friction", optional
        Default "friction".
    """

    def __init__(self, arm, config, period: float, level: str = "friction"):
        import pinocchio as pin

        refused = level_refusal("plant.level", level, config.drive)
        if refused:
            raise ConfigError(refused)
        if not (np.isfinite(period) and period > 0):
            raise ConfigError(f"controller.period: expected a positive time in s, got {period!r}")
        n = arm.n
        values = {}
        for key in ("gear_ratio", "rotor_inertia", "viscous", "coulomb", "torque_limit"):
            v = getattr(config, key)
            if v is None or len(v) != n:
                raise ConfigError(f"plant.{key}: expected {n} values (one per joint: "
                                  f"{', '.join(arm.joint_names)}), got {v!r}")
            values[key] = np.array(v, float)
        substeps = period / config.internal_step
        if abs(substeps - round(substeps)) > 1e-9 * substeps or round(substeps) < 1:
            raise ConfigError(f"plant.internal_step: expected the control period {period:g} s to be a whole "
                              f"number of internal steps, got {config.internal_step:g} s")
        self._pin = pin
        self.arm = arm
        self.config = config
        self.level = level
        self.mode = "torque"
        self.n = n
        self.period = float(period)
        self.substeps = int(round(substeps))
        self.h = self.period / self.substeps
        self.gear_ratio = values["gear_ratio"]
        self.reflected_inertia = values["gear_ratio"] ** 2 * values["rotor_inertia"]  # kg m², at the joint
        self.viscous = values["viscous"]
        self.coulomb = values["coulomb"]
        self.coulomb_velocity = float(config.coulomb_velocity)
        self.torque_limit = values["torque_limit"]
        self.friction = level != "ideal"
        self.encoder_step = 2.0 * math.pi / (config.encoder_counts * self.gear_ratio)  # rad at the joint
        self.drives = None if config.drive == "geared" else \
            DirectDrives(config.direct_drive, self.period, self.substeps, level, config.as_built)
        # the command's clip: the geared servo's limit; a direct drive's driver limits it itself
        self.hold_limit = self.torque_limit if self.drives is None else np.full(n, np.inf)
        self.model = arm.model.copy()
        self.model.armature = self.reflected_inertia.copy()
        if self.drives is not None and self.drives.as_built is not None:
            built_links(self.model, self.drives.as_built)
        self.data = self.model.createData()
        self._work = np.zeros((13, n))  # `rk4_stage`'s rows; the stage's point and torque as views
        if self.friction:
            self._work[VISCOUS], self._work[COULOMB], self._work[VC] = self.viscous, self.coulomb, \
                self.coulomb_velocity
        self._point = self._work[QS], self._work[VS], self._work[TAU_S]
        self._started = False

    @classmethod
    def from_model(cls, model, level: str = "friction", config=None) -> SerialPlant:
        """The plant of a `SerialModel` from its config's `plant` section (or `config`, a
        SerialPlantConfig) at its controller period."""
        cfg = model.config
        plant = config if config is not None else cfg.plant
        if plant is None:
            raise ConfigError("plant: the serial-arm config has no plant section (gear_ratio, rotor_inertia, "
                              "viscous, coulomb per joint; docs/robots.md)")
        if cfg.controller is None:
            raise ConfigError("controller: the serial-arm config has no controller section (torque_kp, "
                              "torque_kv per joint; docs/robots.md)")
        return cls(model.arm, plant, cfg.controller.period, level)

    # ------------------------------------------------------------------ public

    def reset(self, theta, theta_dot=None) -> Measurement:
        """Place the arm at θ (rad) moving at θ̇ (rad/s, default at rest), time 0."""
        self.q = self._vector(theta, "theta")
        self.v = np.zeros(self.n) if theta_dot is None else self._vector(theta_dot, "theta_dot")
        self.time = 0.0
        self.steps = 0
        self.command = np.zeros(self.n)
        self.torque = np.zeros(self.n)
        self.saturated = np.zeros(self.n, bool)
        self.limited_periods = np.zeros(self.n, int)
        self.refused_commands = 0
        self.motor_work = 0.0
        self.braked = True  # until the first command
        self.acc = np.zeros(self.n)
        if self.drives is None:
            before = read_encoders(self.q - self.v * self.period, self.encoder_step, self.q, 1.0)[0]
            self.position, self.velocity = read_encoders(self.q, self.encoder_step, before, self.period)
        else:
            self.position, self.velocity = self.drives.reset(self.q, self.v)
        self._started = True
        return self._measurement()

    def warm_up(self, theta) -> None:
        """One period at rest from θ (rad), then forgotten (`reset` must follow): the compiled
        integrator (numba) is loaded, so that a real-time loop's first step takes no longer than
        the others (loading it takes a tenth of a second or more)."""
        self.reset(theta)
        self.step(np.zeros(self.n))
        self._started = False

    def step(self, command) -> Measurement:
        """Advance one control period holding `command` (joint torques, N m, one per joint),
        each clipped at its torque limit. A command with a non-finite value is refused: the last
        valid command is held and `refused` counts it. None: no command (before the first one
        the brakes hold the arm; after it the last command is held)."""
        if not self._started:
            raise InputError("plant.step: call reset(theta) first")
        if command is None:
            if self.braked:
                return self._braked_step()
            command = self.command
        self.braked = False
        try:
            c = np.asarray(command, float)  # (held by copying it: `hold_command`)
        except (TypeError, ValueError):
            raise InputError(f"plant.step: command: expected {self.n} numbers, got {command!r}") from None
        if c.shape != (self.n,):
            raise InputError(f"plant.step: command: expected {self.n} numbers (one per joint), got "
                             f"{command!r}")
        tau, self.saturated, limited, accepted = hold_command(c, self.command, self.hold_limit,
                                                              self.limited_periods)
        self.refused_commands += not accepted
        if self.drives is None:
            self.motor_work += self._integrate(tau)
            self.limited_periods = limited
        else:
            torques, tau, self.saturated, clipped = self.drives.period(self.command, self.q, self.v, self.acc)
            start, start_v = self.q, self.v
            if self.drives.rippled:
                # the ripple acts against the motion, held over the period from its start
                # (friction: its work r Δq is not the motors')
                ripple = self.drives.ripple_torque(self.q, self.v)
                self.motor_work += self._integrate(torques - ripple) + float(ripple @ (self.q - start))
            else:
                self.motor_work += self._integrate(torques)
            self.acc = (self.v - start_v) / self.period  # the next period's prediction of the rotors' path
            self.limited_periods = self.limited_periods + clipped
        self.torque = tau
        self._count_period()
        if not math.isfinite(self.motor_work + self.v.sum()):
            raise InputError(f"plant.step: the arm's state is no longer finite at t = {self.time:.4f} s "
                             "(the torques or the internal step are too large)")
        return self._measurement()

    def _braked_step(self) -> Measurement:
        """One period with the brakes closed: the arm stays at rest where it is, no drive torque."""
        self.v = np.zeros(self.n)
        self.torque = np.zeros(self.n)
        self.saturated = np.zeros(self.n, bool)
        self._count_period()
        return self._measurement()

    def _count_period(self) -> None:
        """The period is over: its count and time, and the encoders read (velocity: the
        difference of two readings over the period)."""
        self.steps += 1
        self.time = self.steps * self.period
        if self.drives is None:
            self.position, self.velocity = read_encoders(self.q, self.encoder_step, self.position,
                                                         self.period)
        else:
            self.position, self.velocity = self.drives.read(self.q)

    def acceleration(self, q, v, tau) -> np.ndarray:
        """q̈ (n,) rad/s² under the drive torques τ (n,) N m, the friction included at the
        `friction` level (ABA with the rotors' inertia)."""
        if self.friction:
            tau = tau - (self.viscous * v + self.coulomb * np.tanh(v / self.coulomb_velocity))
        return self._pin.aba(self.model, self.data, q, v, tau)

    def _integrate(self, torques) -> float:
        """The period's RK4 steps of length h (s) from the state (q, v), in place, under the drive
        torques `torques`: (n,) N m held over the period, or one row per step ((steps, n)). The
        accelerations from Pinocchio's ABA, the stages' arithmetic and the friction in the compiled
        `rk4_stage`. Returns the drive torques' work, Σ τ_i·Δq_i (J; exact for torques held over
        each step)."""
        aba, model, data, w, h = self._pin.aba, self.model, self.data, self._work, self.h
        qs, vs, tau_s = self._point
        w[Q], w[V], w[WORK] = self.q, self.v, 0.0
        held = torques.ndim == 1
        for i in range(self.substeps):
            if i == 0 or not held:
                w[TAU] = torques if held else torques[i]
                rk4_stage(0, h, w, w[TAU])
            for stage in range(1, 5):
                rk4_stage(stage, h, w, aba(model, data, qs, vs, tau_s))
        self.q, self.v = w[Q].copy(), w[V].copy()
        return w[WORK].sum()

    def new_trial(self, trial: int, payload_factor: float = 1.0) -> None:
        """Repetition `trial` of a motion from here on: nothing changes (the serial plant has no
        trial-to-trial drift and no payload change; as the five-bar's levels below `full`)."""
        if payload_factor != 1.0:
            raise InputError(f"plant.new_trial: payload_factor: the serial plant has no payload change, got "
                             f"{payload_factor!r}")

    def mechanical_energy(self) -> float:
        """Mechanical energy now (J): ½ q̇ᵀ (M + diag(N² J_r)) q̇ (Pinocchio's kinetic energy
        includes the armature) plus gravity's potential energy."""
        pin = self._pin
        return float(pin.computeKineticEnergy(self.model, self.data, self.q, self.v)
                     + pin.computePotentialEnergy(self.model, self.data, self.q))

    def measurement(self) -> Measurement:
        """The measurement of the present state (what the last reset or step returned)."""
        if not self._started:
            raise InputError("plant.measurement: call reset(theta) first")
        return self._measurement()

    @property
    def t(self) -> float:
        """Time since reset (s)."""
        return self.time

    @property
    def refused(self) -> int:
        """Non-finite commands refused since reset."""
        return self.refused_commands

    @property
    def limited(self) -> list[int]:
        """Per joint, the periods since reset in which the torque limit clipped the command."""
        return self.limited_periods.tolist()

    # ------------------------------------------------------------------ internals

    def _vector(self, v, name) -> np.ndarray:
        a = np.asarray(v, float)
        if a.shape != (self.n,) or not np.all(np.isfinite(a)):
            raise InputError(f"plant.reset: {name}: expected {self.n} finite numbers (one per joint), "
                             f"got {v!r}")
        return a.copy()

    def _measurement(self) -> Measurement:
        # every array is a fresh one per step, never written afterwards: shared, not copied
        return Measurement(self.time, self.position, self.velocity, self.torque, self.q, self.v,
                           self.saturated, self.refused_commands, self.limited_periods)


@njit(cache=True)
def rk4_stage(stage, h, w, a):
    """One stage of a classical Runge-Kutta step of length h (s), in place on the rows of `w`
    (`Q`, `V`, ... `VC`: the state, the stages' sums and point, the torques, the friction).

    Stage 0 starts the step: the first point (qs, vs) = (q, v). Stages 1-4 take the acceleration
    `a` at the stage's point (qs, vs), add the slopes (vs, a) with the weights 1, 2, 2, 1 to the
    sums, and place the next point (at h/2, h/2, h from q, v); stage 4 ends the step, (q, v) +=
    h/6 (sums), adds the held torque's work τ Δq to `WORK`, and starts the next step from there
    (with the same τ; a new τ needs stage 0 again). Each point's torque is τ − F(vs), the friction
    b vs + F_c tanh(vs / v_c) (none where v_c = 0).
    """
    for j in range(w.shape[1]):
        if stage == 0:
            w[ACC, j] = w[VEL, j] = 0.0
            w[QS, j], w[VS, j], w[START, j] = w[Q, j], w[V, j], w[Q, j]
        else:
            weight = 2.0 if stage == 2 or stage == 3 else 1.0
            w[ACC, j] += weight * a[j]
            w[VEL, j] += weight * w[VS, j]
            if stage == 4:
                w[Q, j] += h / 6.0 * w[VEL, j]
                w[V, j] += h / 6.0 * w[ACC, j]
                w[WORK, j] += w[TAU, j] * (w[Q, j] - w[START, j])
                w[ACC, j] = w[VEL, j] = 0.0
                w[QS, j], w[VS, j], w[START, j] = w[Q, j], w[V, j], w[Q, j]
            else:
                step = h if stage == 3 else 0.5 * h
                w[QS, j] = w[Q, j] + step * w[VS, j]
                w[VS, j] = w[V, j] + step * a[j]
        f = 0.0
        if w[VC, j] > 0.0:
            f = w[VISCOUS, j] * w[VS, j] + w[COULOMB, j] * math.tanh(w[VS, j] / w[VC, j])
        w[TAU_S, j] = w[TAU, j] - f


def built_links(model, as_built) -> None:
    """The bodies of a Pinocchio `model` as built, in place: each moving joint's body's mass, centre
    of mass (its lever from the joint) and rotational inertia about it times (1 + the error)."""
    import pinocchio as pin

    n = model.njoints - 1
    zero = (0.0,) * n
    for j, em, ec, ei in zip(range(1, n + 1), as_built.link_mass or zero, as_built.link_com or zero,
                             as_built.link_inertia or zero):
        body = model.inertias[j]
        model.inertias[j] = pin.Inertia(body.mass * (1.0 + em), body.lever * (1.0 + ec),
                                        body.inertia * (1.0 + ei))


@njit(cache=True)
def hold_command(command, held, limit, limited):
    """The drive torques of one period (fresh arrays): `command` (n,) N m becomes the `held`
    command (in place) if all of it is finite, else the last one stays; each joint's torque is
    the held command clipped at ±`limit`. Returns the torques, the joints the limit clipped, the
    periods so far in which it clipped (`limited` + those), and whether `command` was accepted.
    """
    accepted = True
    for j in range(command.size):
        if not math.isfinite(command[j]):
            accepted = False
    if accepted:
        held[:] = command
    tau = np.minimum(np.maximum(held, -limit), limit)
    saturated = tau != held
    return tau, saturated, limited + saturated, accepted


@njit(cache=True)
def read_encoders(q, step, previous, period):
    """The encoders' reading of joint angles q (n,) rad, quantised to `step` rad (centred), and
    the velocity (rad/s): the difference from the `previous` reading over the `period` (s)."""
    position = np.floor(q / step + 0.5) * step
    return position, (position - previous) / period
