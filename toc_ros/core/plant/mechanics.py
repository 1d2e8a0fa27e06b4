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
from math import exp

from ..model.arm import FiveBarArm
from ..model.arm_scalar import ScalarArm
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
    fast_paths : bool
        Take the inlined steps for the common friction cases (both joints moving, one or
        both held) where they apply; False: every step with friction through the general
        `_segments` (same results; the tests compare the two).
    """

    fast_paths = True

    def __init__(self, arm: FiveBarArm, friction: JointFriction | None = None):
        self.fast = ScalarArm(arm)
        self.friction = None if friction is None or friction.is_zero else friction
        # per joint, the kinetic friction's `kinetic_terms` indexed by direction d = 1, -1 (index -1
        # is the last entry); d = 0 (held) has none
        fr = self.friction
        self._kin = tuple(((0.0, 0.0, 0.0, 1.0), fr.kinetic_terms(j, 1), fr.kinetic_terms(j, -1))
                          for j in range(2)) if fr else ((), ())
        self._stribeck = bool(fr) and any(t[1] for k in self._kin for t in k[1:])
        # per joint, the band of torques stiction holds at rest: [−S⁻, S⁺] (see `_side`)
        self._bands = tuple((-fr.breakaway_neg[j], fr.breakaway_pos[j]) for j in range(2)) \
            if fr else ((), ())
        self._lams = {}  # internal steps per period -> the steps' midpoints (fractions of a period)

    def reset(self, theta, theta_dot) -> None:
        self.theta = [float(theta[0]), float(theta[1])]
        self.theta_dot = [float(theta_dot[0]), float(theta_dot[1])]
        # +1/-1 moving, 0 at rest; without friction no joint is ever held
        self.direction = [(w > 0) - (w < 0) for w in self.theta_dot] if self.friction else [1, 1]
        self.accel = [0.0, 0.0]
        self.motor_work = 0.0
        self.friction_work = 0.0
        self._s0 = self.fast.terms(*self.theta)
        self._s0_at = tuple(self.theta)  # where the start snapshot was evaluated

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
        hh = 0.5 * h
        th1, th2 = self.theta
        w1, w2 = self.theta_dot
        a1, a2 = self.accel
        pred1 = th1 + period * (w1 + 0.5 * period * a1)
        pred2 = th2 + period * (w2 + 0.5 * period * a2)
        s0 = self._s0
        s1_at = (pred1, pred2)
        s1 = s0 if s1_at == self._s0_at else self.fast.terms(pred1, pred2)  # same point (at rest)
        # the snapshot terms and their change over the period, as locals (hot loop below)
        (M11, M12, M22, P1, P2, Q1, Q2, R1, R2, G1, G2) = s0
        (dM11, dM12, dM22, dP1, dP2, dQ1, dQ2, dR1, dR2, dG1, dG2) = [b - a for a, b in zip(s0, s1)]
        fr = self.friction
        d = self.direction
        kin1, kin2 = self._kin
        band1, band2 = self._bands
        stribeck = self._stribeck
        gravity = self.fast.has_gravity
        fast_paths = self.fast_paths
        motor_work = friction_work = 0.0
        if fr is not None:
            d1, d2 = d
            k1, k2 = kin1[d1], kin2[d2]  # friction a + b exp(-(v/ks)²) + kv v per direction
            ka1, kb1, kv1, ks1 = k1
            ka2, kb2, kv2, ks2 = k2
        lams = self._lams.get(n) or self._lams.setdefault(n, tuple((k + 0.5) / n for k in range(n)))
        for lam, (t1, t2) in zip(lams, torques):  # lam: the step's midpoint, fraction of T
            m11, m12, m22 = M11 + lam * dM11, M12 + lam * dM12, M22 + lam * dM22
            p1, p2 = P1 + lam * dP1, P2 + lam * dP2
            q1, q2 = Q1 + lam * dQ1, Q2 + lam * dQ2
            r1, r2 = R1 + lam * dR1, R2 + lam * dR2
            det = m11 * m22 - m12 * m12
            if gravity:  # motor minus gravity torque
                tg1, tg2 = t1 - (G1 + lam * dG1), t2 - (G2 + lam * dG2)
            else:  # g is exactly 0.0 (`ScalarArm.terms`), and t - 0.0 is t
                tg1, tg2 = t1, t2
            F1 = tg1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
            F2 = tg2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
            if fr is None:
                b1 = (m22 * F1 - m12 * F2) / det
                b2 = (m11 * F2 - m12 * F1) / det
                v1, v2 = w1 + hh * b1, w2 + hh * b2
                F1 = tg1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2)
                F2 = tg2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2)
                a1 = (m22 * F1 - m12 * F2) / det
                a2 = (m11 * F2 - m12 * F1) / det
                n1, n2 = w1 + h * a1, w2 + h * a2
                motor_work += h * (t1 * v1 + t2 * v2)
                th1 += hh * (w1 + n1)
                th2 += hh * (w2 + n2)
                w1, w2 = n1, n2
                continue
            # With friction: three fast paths, each the arithmetic of `_segments` for its case
            # when no joint starts or stops within the step; otherwise `_segments` does the
            # step from the same inputs (and alone changes the directions d1, d2).
            if d1 and d2 and fast_paths:  # both moving (the usual case)
                if stribeck:
                    z1, z2 = w1 / ks1, w2 / ks2
                    E1 = F1 - (ka1 + kb1 * exp(-z1 * z1) + kv1 * w1)
                    E2 = F2 - (ka2 + kb2 * exp(-z2 * z2) + kv2 * w2)
                else:
                    E1, E2 = F1 - (ka1 + kv1 * w1), F2 - (ka2 + kv2 * w2)
                b1 = (m22 * E1 - m12 * E2) / det
                b2 = (m11 * E2 - m12 * E1) / det
                v1, v2 = w1 + hh * b1, w2 + hh * b2
                if stribeck:
                    z1, z2 = v1 / ks1, v2 / ks2
                    fr1 = ka1 + kb1 * exp(-z1 * z1) + kv1 * v1
                    fr2 = ka2 + kb2 * exp(-z2 * z2) + kv2 * v2
                else:
                    fr1, fr2 = ka1 + kv1 * v1, ka2 + kv2 * v2
                E1 = tg1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2) - fr1
                E2 = tg2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2) - fr2
                b1 = (m22 * E1 - m12 * E2) / det
                b2 = (m11 * E2 - m12 * E1) / det
                n1, n2 = w1 + h * b1, w2 + h * b2
                if (n1 > 0.0 if d1 > 0 else n1 < 0.0) and (n2 > 0.0 if d2 > 0 else n2 < 0.0):
                    a1, a2 = b1, b2
                    motor_work += h * (t1 * v1 + t2 * v2)
                    friction_work += h * (fr1 * v1 + fr2 * v2)
                    th1 += hh * (w1 + n1)
                    th2 += hh * (w2 + n2)
                    w1, w2 = n1, n2
                    continue
            elif not fast_paths:
                pass
            elif d1 or d2:  # one held (at rest), the other moving
                if d2 and w1 == 0.0:
                    out = _held_step(F1, F2, m12, m22, r2, tg2, w2, d2, k2, band1, stribeck, h)
                    if out is not None:
                        v2, n2, a2, fr2 = out
                        motor_work += h * (t2 * v2)
                        friction_work += h * (fr2 * v2)
                        th2 += hh * (w2 + n2)
                        w1, w2, a1 = 0.0, n2, 0.0
                        continue
                elif d1 and w2 == 0.0:
                    out = _held_step(F2, F1, m12, m11, p1, tg1, w1, d1, k1, band2, stribeck, h)
                    if out is not None:
                        v1, n1, a1, fr1 = out
                        motor_work += h * (t1 * v1)
                        friction_work += h * (fr1 * v1)
                        th1 += hh * (w1 + n1)
                        w1, w2, a2 = n1, 0.0, 0.0
                        continue
            elif w1 == 0.0 and w2 == 0.0 and band1[0] <= F1 <= band1[1] and band2[0] <= F2 <= band2[1]:
                # both at rest and held there by stiction
                w1 = w2 = a1 = a2 = 0.0
                continue
            th1, th2, w1, w2, a1, a2, motor_work, friction_work = self._segments(
                (th1, th2, w1, w2, a1, a2, motor_work, friction_work), (t1, t2), (F1, F2),
                (m11, m12, m22, p1, p2, q1, q2, r1, r2, tg1, tg2, det), h)
            d1, d2 = d
            k1, k2 = kin1[d1], kin2[d2]  # friction a + b exp(-(v/ks)²) + kv v per direction
            ka1, kb1, kv1, ks1 = k1
            ka2, kb2, kv2, ks2 = k2
        self.theta = [th1, th2]
        self.theta_dot = [w1, w2]
        self.accel = [a1, a2]
        self.motor_work += motor_work
        self.friction_work += friction_work
        if abs(th1 - pred1) > _PREDICTION_TOL or abs(th2 - pred2) > _PREDICTION_TOL:
            s1, s1_at = self.fast.terms(th1, th2), (th1, th2)
        self._s0, self._s0_at = s1, s1_at

    def _segments(self, state, tau, F, terms, h):
        """One internal step with friction in segments, split where a joint stops, so that a
        joint whose velocity reverses through zero does not lose the rest of the step.

        state: (θ1, θ2, θ̇1, θ̇2, θ̈1, θ̈2, motor work, friction work) at the step's start,
        returned at its end; tau: motor torques; F: applied torques without friction at the
        start; terms: the dynamics terms at the step's midpoint (motor minus gravity torques
        in place of g) and det M.
        """
        th1, th2, w1, w2, a1, a2, motor_work, friction_work = state
        t1, t2 = tau
        F1, F2 = F
        m11, m12, m22, p1, p2, q1, q2, r1, r2, tg1, tg2, det = terms
        kin = self.friction.kinetic
        d = self.direction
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
                G1 = tg1 - (p1 * v1 * v1 + q1 * v1 * v2 + r1 * v2 * v2)
                G2 = tg2 - (p2 * v1 * v1 + q2 * v1 * v2 + r2 * v2 * v2)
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
            F1 = tg1 - (p1 * w1 * w1 + q1 * w1 * w2 + r1 * w2 * w2)
            F2 = tg2 - (p2 * w1 * w1 + q2 * w1 * w2 + r2 * w2 * w2)
        return th1, th2, w1, w2, a1, a2, motor_work, friction_work


def _held_step(F_h, F_m, m12, m_mm, c_m, tg_m, w_m, d_m, kin_m, band_h, stribeck, h):
    """`_segments` with the held joint h at rest (velocity 0) and joint m moving in direction
    d_m, when h stays held and m does not stop within the step (else None).

    F: applied torques without friction; m12, m_mm: M's coupling and m's diagonal entry;
    c_m: m's own velocity-squared term on its row (the others vanish with θ̇_h = 0); tg_m:
    motor minus gravity torque of m; kin_m: m's `kinetic_terms`; band_h: h's stiction band.
    Returns m's midpoint and end velocity, its acceleration and its friction torque.
    """
    ka, kb, kv, ks = kin_m
    if stribeck:
        z = w_m / ks
        E = F_m - (ka + kb * exp(-z * z) + kv * w_m)
    else:
        E = F_m - (ka + kv * w_m)
    if not band_h[0] <= F_h - m12 * E / m_mm <= band_h[1]:  # the reaction breaks h away
        return None
    v = w_m + 0.5 * h * (E / m_mm)
    if stribeck:
        z = v / ks
        f = ka + kb * exp(-z * z) + kv * v
    else:
        f = ka + kv * v
    a = (tg_m - c_m * v * v - f) / m_mm
    n = w_m + h * a
    return (v, n, a, f) if (n > 0.0 if d_m > 0 else n < 0.0) else None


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
