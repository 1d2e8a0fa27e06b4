"""The arm's rigid-body motion under motor and friction torques, with a stick/slip switch.

    M(θ) θ̈ + h(θ, θ̇) + G(θ) = τ_motor − T_f

One call advances one control period in n equal internal steps h = T/n, the motor torque
held constant over each step. Each step is an explicit midpoint (RK2) step. M, h and G come
from `ScalarArm` snapshots at the start of the period and at the predicted end, linearly
interpolated to each step's midpoint (the arm's terms change by O(|θ̇| T) over a period).

Stick/slip (no chattering at zero speed): a joint at rest stays at rest while the torque
needed to hold it there lies within its break-away band [−S⁻, S⁺]; otherwise it breaks
away in the direction of that torque. A moving joint keeps its direction through the step;
if its velocity would change sign, the step is split there: the joint stops at the zero
crossing, its break-away is checked at once, and the rest of the step runs in the new mode
(a stop only at the step's end would make the method first order). With one joint at rest
the other moves against the inertia M_ii (the held joint's row gives its stiction).

The integration is the compiled kernel `advance` (numba), composed of `arm_terms` (the
arm's terms), `free_step` (the frictionless midpoint step), `friction_step` (the step in
segments with stick/slip), `break_away`, `accelerations` and `stop_fraction`, with the
friction law of `joint_friction`; the state lives in a float64 array (`MECH_*` indices) and
the joints' directions in an int64 array.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import KinematicsError
from ..model.arm import FiveBarArm
from ..model.arm_scalar import OK, TERMS, ScalarArm, arm_terms, check_terms
from .joint_friction import JointFriction, breakaway_side, kinetic_friction

PREDICTION_TOL = 1e-6  # rad: re-evaluate the end snapshot when the prediction was off by more
# the mechanical state array: angles, rates, accelerations, motor and friction work, the arm's
# terms at the period's start (TERMS floats) and where they were evaluated
TH1, TH2, W1, W2, A1, A2, MOTOR_WORK, FRICTION_WORK = range(8)
S0 = 8
S0_AT = S0 + TERMS
MECH_STATE = S0_AT + 2


class ArmIntegrator:
    """Mechanical state of the two joints and its integration.

    Parameters
    ----------
    arm : FiveBarArm
    friction : JointFriction or None
        True joint friction; None or all-zero: frictionless (no stick/slip).

    Attributes
    ----------
    state : ndarray (MECH_STATE,)
        θ, θ̇, θ̈, the work terms and the start snapshot of the arm's terms.
    directions : ndarray (2,) of int64
        +1/−1 while a joint moves, 0 while it sticks.
    theta, theta_dot, accel, direction, motor_work, friction_work
        Views of those as floats and lists (rad, rad/s, rad/s², ±1/0, J: ∫ τ_motor·θ̇ dt and
        ∫ T_f·θ̇ dt since reset, for energy checks).
    """

    def __init__(self, arm: FiveBarArm, friction: JointFriction | None = None):
        self.fast = ScalarArm(arm)
        self.friction = None if friction is None or friction.is_zero else friction
        self.friction_params = self.friction.params if self.friction else np.zeros((2, 7))
        self.state = np.zeros(MECH_STATE)
        self.directions = np.ones(2, dtype=np.int64)

    def reset(self, theta, theta_dot) -> None:
        x = self.state
        x[:] = 0.0
        x[TH1], x[TH2] = float(theta[0]), float(theta[1])
        x[W1], x[W2] = float(theta_dot[0]), float(theta_dot[1])
        # +1/-1 moving, 0 at rest; without friction no joint is ever held
        self.directions[:] = [(w > 0) - (w < 0) for w in x[W1:W2 + 1].tolist()] if self.friction else [1, 1]
        check_terms(arm_terms(self.fast.params, x[TH1], x[TH2], x[S0:S0_AT]), x[TH1], x[TH2])
        x[S0_AT], x[S0_AT + 1] = x[TH1], x[TH2]

    @property
    def theta(self) -> list[float]:
        return self.state[TH1:TH2 + 1].tolist()

    @property
    def theta_dot(self) -> list[float]:
        return self.state[W1:W2 + 1].tolist()

    @property
    def accel(self) -> list[float]:
        return self.state[A1:A2 + 1].tolist()

    @property
    def direction(self) -> list[int]:
        return self.directions.tolist()

    @property
    def motor_work(self) -> float:
        return float(self.state[MOTOR_WORK])

    @property
    def friction_work(self) -> float:
        return float(self.state[FRICTION_WORK])

    def advance(self, torques, period: float) -> None:
        """Advance one control period.

        Parameters
        ----------
        torques : sequence of (τ1, τ2)
            Motor torque (N m) held over each of the n internal steps.
        period : float
            Control period T (s); the internal step is T / n.
        """
        tq = np.ascontiguousarray(torques, dtype=float).reshape(-1, 2)
        status = advance(self.state, self.directions, tq, float(period), self.fast.params,
                         self.friction_params, self.friction is not None)
        raise_kinematics(status, self.state)


def raise_kinematics(status: int, state: np.ndarray) -> None:
    """The KinematicsError of an `advance` status other than OK (at the period's end point
    or its prediction)."""
    if status != OK:
        check_terms(status, float(state[TH1]), float(state[TH2]))
        raise KinematicsError(f"plant: arm terms failed at theta=[{state[TH1]}, {state[TH2]}] rad")


@njit(cache=True)
def stop_fraction(w, n, d):
    """Fraction of a step at which a joint moving in direction d (velocity w -> n) stops;
    1.0 if it does not (velocity linear in time over the step)."""
    if d == 0 or d * n > 0.0:
        return 1.0
    return w / (w - n) if w != n else 0.0


@njit(cache=True)
def accelerations(F1, F2, fr, w1, w2, d1, d2, m11, m12, m22, det):
    """Joint accelerations for applied forces F (friction excluded) with modes d (0: held),
    and the kinetic friction torques of the moving joints (0 for held ones); fr: the
    friction's parameter rows."""
    f1 = kinetic_friction(fr[0], w1, d1) if d1 != 0 else 0.0
    f2 = kinetic_friction(fr[1], w2, d2) if d2 != 0 else 0.0
    if d1 != 0 and d2 != 0:
        F1 -= f1
        F2 -= f2
        return (m22 * F1 - m12 * F2) / det, (m11 * F2 - m12 * F1) / det, f1, f2
    if d1 != 0:
        return (F1 - f1) / m11, 0.0, f1, 0.0
    if d2 != 0:
        return 0.0, (F2 - f2) / m22, 0.0, f2
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True)
def break_away(F1, F2, w1, w2, d1, d2, m11, m12, m22, fr):
    """Directions for a step: joints at rest (direction 0) break away or stay.

    F: applied torques without friction (N m); w: joint rates; d: directions; M's entries;
    fr: the friction's parameter rows. A joint at rest breaks away when the torque needed to
    hold it (with the other joint sliding, its reaction included) leaves its band.
    """
    if d1 == 0 and d2 == 0:
        n1, n2 = breakaway_side(fr[0], F1), breakaway_side(fr[1], F2)
        if n1 != 0 and n2 == 0:  # joint 1 slides: does the reaction still hold joint 2?
            n2 = breakaway_side(fr[1], F2 - m12 * (F1 - kinetic_friction(fr[0], 0.0, n1)) / m11)
        elif n2 != 0 and n1 == 0:
            n1 = breakaway_side(fr[0], F1 - m12 * (F2 - kinetic_friction(fr[1], 0.0, n2)) / m22)
        return n1, n2
    if d1 == 0:
        return breakaway_side(fr[0], F1 - m12 * (F2 - kinetic_friction(fr[1], w2, d2)) / m22), d2
    if d2 == 0:
        return d1, breakaway_side(fr[1], F2 - m12 * (F1 - kinetic_friction(fr[0], w1, d1)) / m11)
    return d1, d2


@njit(cache=True)
def free_step(th1, th2, w1, w2, motor_work, t1, t2, tg1, tg2, m11, m12, m22, p1, p2, q1, q2, r1, r2,
              det, h):
    """One explicit midpoint step of h s without friction: motor torques t, motor minus
    gravity torques tg, the arm's terms at the step's midpoint. Returns the angles, rates,
    accelerations and the motor work sum at its end."""
    hh = 0.5 * h
    F1 = tg1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
    F2 = tg2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
    b1 = (m22 * F1 - m12 * F2) / det
    b2 = (m11 * F2 - m12 * F1) / det
    v1, v2 = w1 + hh * b1, w2 + hh * b2
    F1 = tg1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2)
    F2 = tg2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2)
    a1 = (m22 * F1 - m12 * F2) / det
    a2 = (m11 * F2 - m12 * F1) / det
    n1, n2 = w1 + h * a1, w2 + h * a2
    return th1 + hh * (w1 + n1), th2 + hh * (w2 + n2), n1, n2, a1, a2, motor_work + h * (t1 * v1 + t2 * v2)


@njit(cache=True)
def friction_step(th1, th2, w1, w2, a1, a2, motor_work, friction_work, t1, t2, tg1, tg2,
                  m11, m12, m22, p1, p2, q1, q2, r1, r2, det, h, fr, d):
    """One internal step of h s with friction in segments, split where a joint stops, so that
    a joint whose velocity reverses through zero does not lose the rest of the step.

    From the angles, rates, accelerations and the work sums at the step's start, with motor
    torques t, motor minus gravity torques tg and the arm's terms at the step's midpoint; fr:
    the friction's parameter rows; d: the directions (updated). Returns those at its end.
    """
    F1 = tg1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
    F2 = tg2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
    rest = h
    held1 = held2 = False  # broke away but moved the wrong way: held for this step
    for seg in range(4):
        if (d[0] == 0 and not held1) or (d[1] == 0 and not held2):
            d[0], d[1] = break_away(F1, F2, w1, w2, d[0], d[1], m11, m12, m22, fr)
            if held1:
                d[0] = 0
            if held2:
                d[1] = 0
        d1, d2 = d[0], d[1]
        b1, b2, _, _ = accelerations(F1, F2, fr, w1, w2, d1, d2, m11, m12, m22, det)
        hs, stop1, stop2 = rest, False, False
        v1 = v2 = n1 = n2 = fr1 = fr2 = 0.0
        for redo in range(2):
            v1, v2 = w1 + 0.5 * hs * b1, w2 + 0.5 * hs * b2
            G1 = tg1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2)
            G2 = tg2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2)
            a1, a2, fr1, fr2 = accelerations(G1, G2, fr, v1, v2, d1, d2, m11, m12, m22, det)
            n1, n2 = w1 + hs * a1, w2 + hs * a2
            f1, f2 = stop_fraction(w1, n1, d1), stop_fraction(w2, n2, d2)
            if redo == 1:  # the segment now ends at the first stop
                stop1, stop2 = stop1 or f1 < 1.0, stop2 or f2 < 1.0
                break
            lam = min(f1, f2)
            if lam >= 1.0:
                break
            if seg == 3:  # segments used up (never seen): stop at the step's end
                stop1, stop2 = f1 < 1.0, f2 < 1.0
                break
            stop1, stop2 = f1 == lam, f2 == lam
            hs = lam * rest
            if hs <= 0.0:  # broke away and at once moved the wrong way: hold it
                v1, v2, n1, n2, fr1, fr2 = w1, w2, w1, w2, 0.0, 0.0
                break
        motor_work += hs * (t1 * v1 + t2 * v2)
        friction_work += hs * (fr1 * v1 + fr2 * v2)
        th1 += 0.5 * hs * (w1 + n1)
        th2 += 0.5 * hs * (w2 + n2)
        if stop1:
            n1, d[0], held1 = 0.0, 0, held1 or hs <= 0.0
        if stop2:
            n2, d[1], held2 = 0.0, 0, held2 or hs <= 0.0
        w1, w2 = n1, n2
        rest -= hs
        if not (stop1 or stop2) or rest <= 1e-12 * h:
            break
        F1 = tg1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
        F2 = tg2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
    return th1, th2, w1, w2, a1, a2, motor_work, friction_work


@njit(cache=True)
def advance(x, d, torques, period, arm, fr, friction):
    """Advance the mechanical state x (`MECH_*` indices) and directions d over one control
    period T = `period`, in n = len(torques) internal steps with the motor torques
    torques[k] held over step k; arm: `ScalarArm.params`; fr: the friction's parameter rows;
    friction: False for the frictionless arm.

    The arm's terms are interpolated linearly between the start snapshot and one at the
    predicted end θ0 + T θ̇0 + T² θ̈0 / 2 (re-evaluated at the true end when the prediction
    was off by more than PREDICTION_TOL). Returns OK, or the `arm_terms` status where the arm
    cannot be evaluated.
    """
    n = torques.shape[0]
    h = period / n
    th1, th2, w1, w2, a1, a2 = x[TH1], x[TH2], x[W1], x[W2], x[A1], x[A2]
    pred1 = th1 + period * (w1 + 0.5 * period * a1)
    pred2 = th2 + period * (w2 + 0.5 * period * a2)
    s0 = x[S0:S0_AT]
    s1 = np.empty(TERMS)
    if pred1 == x[S0_AT] and pred2 == x[S0_AT + 1]:  # same point (at rest)
        s1[:] = s0
    else:
        status = arm_terms(arm, pred1, pred2, s1)
        if status != OK:
            return status
    ds = s1 - s0  # the terms' change over the period
    motor_work = friction_work = 0.0
    for k in range(n):
        lam = (k + 0.5) / n  # the step's midpoint, fraction of T
        m11, m12, m22 = s0[0] + lam * ds[0], s0[1] + lam * ds[1], s0[2] + lam * ds[2]
        p1, p2 = s0[3] + lam * ds[3], s0[4] + lam * ds[4]
        q1, q2 = s0[5] + lam * ds[5], s0[6] + lam * ds[6]
        r1, r2 = s0[7] + lam * ds[7], s0[8] + lam * ds[8]
        det = m11 * m22 - m12 * m12
        t1, t2 = torques[k, 0], torques[k, 1]
        tg1, tg2 = t1 - (s0[9] + lam * ds[9]), t2 - (s0[10] + lam * ds[10])  # motor minus gravity
        if friction:
            th1, th2, w1, w2, a1, a2, motor_work, friction_work = friction_step(
                th1, th2, w1, w2, a1, a2, motor_work, friction_work, t1, t2, tg1, tg2,
                m11, m12, m22, p1, p2, q1, q2, r1, r2, det, h, fr, d)
        else:
            th1, th2, w1, w2, a1, a2, motor_work = free_step(
                th1, th2, w1, w2, motor_work, t1, t2, tg1, tg2, m11, m12, m22, p1, p2, q1, q2, r1, r2, det, h)
    x[TH1], x[TH2], x[W1], x[W2], x[A1], x[A2] = th1, th2, w1, w2, a1, a2
    x[MOTOR_WORK] += motor_work
    x[FRICTION_WORK] += friction_work
    if abs(th1 - pred1) > PREDICTION_TOL or abs(th2 - pred2) > PREDICTION_TOL:
        status = arm_terms(arm, th1, th2, s1)
        if status != OK:
            return status
        pred1, pred2 = th1, th2
    x[S0:S0_AT] = s1
    x[S0_AT], x[S0_AT + 1] = pred1, pred2
    return OK
