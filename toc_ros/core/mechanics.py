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
"""

from __future__ import annotations

import logging

from .arm import FiveBarArm
from .arm_scalar import ScalarArm
from .joint_friction import JointFriction

log = logging.getLogger(__name__)

_PREDICTION_TOL = 1e-6  # rad: re-evaluate the end snapshot when the prediction was off by more


class ArmIntegrator:
    """Mechanical state of the two joints and its integration.

    Parameters
    ----------
    arm : FiveBarArm
    friction : JointFriction or None
        True joint friction; None or all-zero: frictionless (no stick/slip).

    Attributes
    ----------
    theta, theta_dot : list of float
        Joint angles (rad) and rates (rad/s).
    direction : list of int
        +1/−1 while a joint moves, 0 while it sticks.
    motor_work, friction_work : float
        ∫ τ_motor·θ̇ dt and ∫ T_f·θ̇ dt since reset (J), for energy checks.
    """

    def __init__(self, arm: FiveBarArm, friction: JointFriction | None = None):
        self.fast = ScalarArm(arm)
        self.friction = None if friction is None or friction.is_zero else friction

    def reset(self, theta, theta_dot) -> None:
        self.theta = [float(theta[0]), float(theta[1])]
        self.theta_dot = [float(theta_dot[0]), float(theta_dot[1])]
        # +1/-1 moving, 0 at rest; without friction no joint is ever held
        self.direction = [(w > 0) - (w < 0) for w in self.theta_dot] if self.friction else [1, 1]
        self.accel = [0.0, 0.0]
        self.motor_work = 0.0
        self.friction_work = 0.0
        self._s0 = self.fast.terms(*self.theta)

    # ------------------------------------------------------------------ stick/slip

    def _side(self, j: int, torque: float) -> int:
        """Direction joint j breaks away in under the holding torque `torque`; 0: it holds."""
        fr = self.friction
        return 1 if torque > fr.breakaway_pos[j] else (-1 if torque < -fr.breakaway_neg[j] else 0)

    def _break_check(self, F1, F2, w1, w2, m11, m12, m22) -> None:
        """Directions for the step: joints at rest (direction 0) break away or stay.

        F: applied torques without friction (N m); w: joint rates; M's entries.
        """
        kin = self.friction.kinetic
        d = self.direction
        d1, d2 = d
        if d1 == 0 and d2 == 0:
            n1, n2 = self._side(0, F1), self._side(1, F2)
            if n1 and not n2:  # joint 1 slides: does the reaction still hold joint 2?
                n2 = self._side(1, F2 - m12 * (F1 - kin(0, 0.0, n1)) / m11)
            elif n2 and not n1:
                n1 = self._side(0, F1 - m12 * (F2 - kin(1, 0.0, n2)) / m22)
            d[0], d[1] = n1, n2
        elif d1 == 0:
            d[0] = self._side(0, F1 - m12 * (F2 - kin(1, w2, d2)) / m22)
        elif d2 == 0:
            d[1] = self._side(1, F2 - m12 * (F1 - kin(0, w1, d1)) / m11)

    # ------------------------------------------------------------------ integration

    def advance(self, torques, period: float) -> None:
        """Advance one control period.

        Parameters
        ----------
        torques : sequence of (τ1, τ2)
            Motor torque (N m) held over each of the n internal steps.
        period : float
            Control period T (s); the internal step is T / n.
        """
        n = len(torques)
        h = period / n
        th1, th2 = self.theta
        w1, w2 = self.theta_dot
        a1, a2 = self.accel
        pred1 = th1 + period * (w1 + 0.5 * period * a1)
        pred2 = th2 + period * (w2 + 0.5 * period * a2)
        s0 = self._s0
        s1 = self.fast.terms(pred1, pred2)
        ds = [b - a for a, b in zip(s0, s1)]
        fr = self.friction
        d = self.direction
        kin = fr.kinetic if fr is not None else None
        motor_work = friction_work = 0.0
        for k in range(n):
            lam = (k + 0.5) / n
            m11, m12, m22 = s0[0] + lam * ds[0], s0[1] + lam * ds[1], s0[2] + lam * ds[2]
            p1, p2 = s0[3] + lam * ds[3], s0[4] + lam * ds[4]
            q1, q2 = s0[5] + lam * ds[5], s0[6] + lam * ds[6]
            r1, r2 = s0[7] + lam * ds[7], s0[8] + lam * ds[8]
            g1, g2 = s0[9] + lam * ds[9], s0[10] + lam * ds[10]
            det = m11 * m22 - m12 * m12
            t1, t2 = torques[k]
            F1 = t1 - g1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
            F2 = t2 - g2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
            if fr is None:
                b1 = (m22 * F1 - m12 * F2) / det
                b2 = (m11 * F2 - m12 * F1) / det
                v1, v2 = w1 + 0.5 * h * b1, w2 + 0.5 * h * b2
                F1 = t1 - g1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2)
                F2 = t2 - g2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2)
                a1 = (m22 * F1 - m12 * F2) / det
                a2 = (m11 * F2 - m12 * F1) / det
                n1, n2 = w1 + h * a1, w2 + h * a2
                motor_work += h * (t1 * v1 + t2 * v2)
                th1 += 0.5 * h * (w1 + n1)
                th2 += 0.5 * h * (w2 + n2)
                w1, w2 = n1, n2
                continue
            # with friction: the step in segments, split where a joint stops, so that a joint
            # whose velocity reverses through zero does not lose the rest of the step
            rest = h
            held1 = held2 = False  # broke away but moved the wrong way: held for this step
            for seg in range(4):
                if (d[0] == 0 and not held1) or (d[1] == 0 and not held2):
                    self._break_check(F1, F2, w1, w2, m11, m12, m22)
                    if held1:
                        d[0] = 0
                    if held2:
                        d[1] = 0
                d1, d2 = d
                b1, b2, _, _ = _accel(F1, F2, kin, w1, w2, d1, d2, m11, m12, m22, det)
                hs, stop1, stop2 = rest, False, False
                for redo in (False, True):
                    v1, v2 = w1 + 0.5 * hs * b1, w2 + 0.5 * hs * b2
                    G1 = t1 - g1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2)
                    G2 = t2 - g2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2)
                    a1, a2, fr1, fr2 = _accel(G1, G2, kin, v1, v2, d1, d2, m11, m12, m22, det)
                    n1, n2 = w1 + hs * a1, w2 + hs * a2
                    f1, f2 = _stop_fraction(w1, n1, d1), _stop_fraction(w2, n2, d2)
                    if redo:  # the segment now ends at the first stop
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
                F1 = t1 - g1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
                F2 = t2 - g2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
        self.theta = [th1, th2]
        self.theta_dot = [w1, w2]
        self.accel = [a1, a2]
        self.motor_work += motor_work
        self.friction_work += friction_work
        if abs(th1 - pred1) > _PREDICTION_TOL or abs(th2 - pred2) > _PREDICTION_TOL:
            s1 = self.fast.terms(th1, th2)
        self._s0 = s1


def _stop_fraction(w: float, n: float, d: int) -> float:
    """Fraction of a step at which a joint moving in direction d (velocity w -> n) stops;
    1.0 if it does not (velocity linear in time over the step)."""
    if not d or d * n > 0.0:
        return 1.0
    return w / (w - n) if w != n else 0.0


def _accel(F1, F2, kin, w1, w2, d1, d2, m11, m12, m22, det):
    """Joint accelerations for applied forces F (friction excluded) with modes d (0: held),
    and the kinetic friction torques of the moving joints (0 for held ones)."""
    f1 = kin(0, w1, d1) if d1 else 0.0
    f2 = kin(1, w2, d2) if d2 else 0.0
    if d1 and d2:
        F1 -= f1
        F2 -= f2
        return (m22 * F1 - m12 * F2) / det, (m11 * F2 - m12 * F1) / det, f1, f2
    if d1:
        return (F1 - f1) / m11, 0.0, f1, 0.0
    if d2:
        return 0.0, (F2 - f2) / m22, 0.0, f2
    return 0.0, 0.0, 0.0, 0.0
