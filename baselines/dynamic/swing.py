"""Arm motion in the air: the closed-form arm prediction (:func:`predict_arm`), the
torques of a foot acceleration or step, and :class:`SwingPath`, a FREE swing's path,
time scaling and tracking."""
from __future__ import annotations

import math

import numpy as np

from baselines.dynamic.config import (
    HOVER,
    HOVER_HOLD,
    NEWTON_ITERATIONS,
    PREDICT_RATE_LIMIT,
    PREDICT_SUBSTEPS,
    SWING_HEIGHT,
    SWING_POINTS,
    SWING_PRESS,
    SWING_TORQUE,
    SWING_TRUST,
    TOUCH_SPEED,
)
from baselines.dynamic.leaf import _side
from baselines.dynamics import arm_dynamics, arm_terms
from lm_envs.robot import RobotModel, wrap_angle


def arm_accel(model: RobotModel, th1: float, th2: float, w1: float, w2: float,
              tau1: float, tau2: float) -> tuple[float, float]:
    """(theta1'', theta2'') of the arm with its shoulder held under joint torques."""
    m11, m12, m22, h1, h2 = arm_terms(model, th1, th2, w1, w2)
    r1, r2 = tau1 - h1, tau2 - h2
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


def predict_arm(model: RobotModel, x: tuple[float, float, float, float], tau: tuple[float, float],
                dt: float, n: int = PREDICT_SUBSTEPS) -> tuple[float, float, float, float]:
    """The arm's state (theta1, theta2, w1, w2) after ``dt`` under constant torques
    (classical Runge-Kutta, n steps; inf once a rate passes PREDICT_RATE_LIMIT)."""
    h = dt / n
    a, b, c, d = x
    t1, t2 = tau
    for _ in range(n):
        k1a, k1b = arm_accel(model, a, b, c, d, t1, t2)
        c2, d2 = c + 0.5 * h * k1a, d + 0.5 * h * k1b
        k2a, k2b = arm_accel(model, a + 0.5 * h * c, b + 0.5 * h * d, c2, d2, t1, t2)
        c3, d3 = c + 0.5 * h * k2a, d + 0.5 * h * k2b
        k3a, k3b = arm_accel(model, a + 0.5 * h * c2, b + 0.5 * h * d2, c3, d3, t1, t2)
        c4, d4 = c + h * k3a, d + h * k3b
        k4a, k4b = arm_accel(model, a + h * c3, b + h * d3, c4, d4, t1, t2)
        a += h * (c + 2.0 * c2 + 2.0 * c3 + c4) / 6.0
        b += h * (d + 2.0 * d2 + 2.0 * d3 + d4) / 6.0
        c += h * (k1a + 2.0 * k2a + 2.0 * k3a + k4a) / 6.0
        d += h * (k1b + 2.0 * k2b + 2.0 * k3b + k4b) / 6.0
        if abs(c) > PREDICT_RATE_LIMIT or abs(d) > PREDICT_RATE_LIMIT:
            return math.inf, math.inf, math.inf, math.inf
    return a, b, c, d


def foot_accel_torques(model: RobotModel, x: tuple[float, float, float, float], ax: float,
                       ay: float) -> tuple[float, float]:
    """Computed torques for a foot acceleration (ax, ay) [m/s^2] relative to the
    shoulder (taken as unaccelerated) at the arm state x = (theta1, theta2, w1, w2):
    q'' = J^-1 ((ax, ay) - J' q'), tau = M q'' + h, clipped to tau_max."""
    th1, th2, w1, w2 = x
    jx1, jx2, jy1, jy2 = model.jacobian(th1, th2)
    cx, cy = model.foot_acceleration_bias(th1, th2, w1, w2)
    bx, by = ax - cx, ay - cy
    det = jx1 * jy2 - jx2 * jy1
    qdd = np.array([(jy2 * bx - jx2 * by) / det, (jx1 * by - jy1 * bx) / det])
    big_m, h = arm_dynamics(model, th1, th2, w1, w2)
    tau = big_m @ qdd + h
    t_max = model.params.tau_max
    return float(np.clip(tau[0], -t_max, t_max)), float(np.clip(tau[1], -t_max, t_max))


def foot_step_torques(model: RobotModel, x: tuple[float, float, float, float], dx: float, dy: float,
                      dt: float) -> tuple[float, float]:
    """Constant torques that move the free arm's foot by (dx, dy) [m] in ``dt`` [s]
    relative to the shoulder (taken as unaccelerated): Newton on :func:`predict_arm`
    from the computed torques of that mean acceleration (after a fast lift-off the
    rates change too much within a step for computed torques alone)."""
    jx1, jx2, jy1, jy2 = model.jacobian(x[0], x[1])
    fx0, fy0 = model.foot(0.0, x[0], x[1])
    vx, vy = jx1 * x[2] + jx2 * x[3], jy1 * x[2] + jy2 * x[3]
    goal = np.array([fx0 + dx, fy0 + dy])
    t_max = model.params.tau_max

    def residual(tau: np.ndarray) -> np.ndarray:
        x1 = predict_arm(model, x, (float(tau[0]), float(tau[1])), dt)
        if not math.isfinite(x1[0]):
            raise FloatingPointError
        return np.array(model.foot(0.0, x1[0], x1[1])) - goal

    tau = np.array(foot_accel_torques(model, x, 2.0 * (dx - vx * dt) / (dt * dt), 2.0 * (dy - vy * dt) / (dt * dt)))
    try:
        r = residual(tau)
        for _ in range(NEWTON_ITERATIONS + 1):
            jac = np.empty((2, 2))
            for i in range(2):
                d = np.zeros(2)
                d[i] = 1e-4
                jac[:, i] = (residual(tau + d) - r) / 1e-4
            tau_new = np.clip(tau - np.linalg.solve(jac, r), -t_max, t_max)
            r_new = residual(tau_new)
            if float(r_new @ r_new) >= float(r @ r):
                break
            tau, r = tau_new, r_new
    except (FloatingPointError, ValueError, OverflowError, np.linalg.LinAlgError):
        pass                          # keep the last iterate
    return float(tau[0]), float(tau[1])


class SwingPath:
    """A FREE swing of the foot from theta1 = th_a (on S1 or near it) to the S1 point
    of th_b on the same side: one smooth foot path (vertical lift-off and touch-down,
    SWING_HEIGHT at its middle, pressing SWING_PRESS at its end); q(sigma)
    by inverse kinematics on the elbow branch of S1, sigma(t) a bang-bang profile of
    duration ``duration`` whose feed-forward torques stay within SWING_TORQUE tau_max."""

    def __init__(self, model: RobotModel, th_a: float, th2_a: float, th_b: float, points: int = SWING_POINTS):
        p = model.params
        self.model = model
        xa, ya = model.foot(0.0, th_a, th2_a)
        ya = max(0.0, ya)
        xb = -model.leaf_s(th_b)
        self.side = _side(model, th_b)
        sig = np.linspace(0.0, 1.0, points)
        # one smooth path: the height a bump (4 H sigma (1 - sigma)) that starts and ends
        # vertically, the horizontal move a quintic smoothstep (flat at both ends: within
        # the last 2 mm above the surface the foot moves ~1e-5 of the swing sideways)
        xs = xa + (xb - xa) * (sig ** 3 * (10.0 - 15.0 * sig + 6.0 * sig * sig))
        ys = ya * (1.0 - sig) + 4.0 * SWING_HEIGHT * sig * (1.0 - sig) + HOVER * sig ** 4
        self.xb = xb
        self.q = np.array([self._ik(x, y) for x, y in zip(xs, ys)])
        self.q[:, 1] = np.unwrap(self.q[:, 1])
        self.q[:, 0] = np.unwrap(self.q[:, 0])
        self.q[0] = (th_a, th2_a + 2 * math.pi * round((self.q[0, 1] - th2_a) / (2 * math.pi)))
        ds = sig[1] - sig[0]
        self.dq = np.gradient(self.q, ds, axis=0)
        self.ddq = np.gradient(self.dq, ds, axis=0)
        self.sig = sig
        self.duration = self._duration(p.tau_max * SWING_TORQUE, points)

    def _ik(self, x: float, y: float) -> tuple[float, float]:
        return self.model.foot_ik(x, y, behind=self.side == 1)

    def _duration(self, tau_lim: float, points: int) -> float:
        """Shortest bang-bang duration whose feed-forward torques stay within tau_lim
        (the inertial and velocity terms scale with 1 / duration^2)."""
        # unit-duration profile: sigma'' = +-4, sigma'^2 = 8 sigma (accel half), 8 (1 - sigma) (decel)
        worst, hold = 0.0, 0.0
        for k in range(0, points, max(1, points // 30)):
            sg = self.sig[k]
            sdd = 4.0 if sg < 0.5 else -4.0
            sd = math.sqrt(8.0 * min(sg, 1.0 - sg))
            th1, th2 = self.q[k]
            a1 = self.dq[k, 0] * sdd + self.ddq[k, 0] * sd * sd
            a2 = self.dq[k, 1] * sdd + self.ddq[k, 1] * sd * sd
            m11, m12, m22, h1, h2 = arm_terms(self.model, th1, th2, self.dq[k, 0] * sd, self.dq[k, 1] * sd)
            _, _, _, g1, g2 = arm_terms(self.model, th1, th2, 0.0, 0.0)
            worst = max(worst, abs(m11 * a1 + m12 * a2 + h1 - g1), abs(m12 * a1 + m22 * a2 + h2 - g2))
            hold = max(hold, abs(g1), abs(g2))
        room = tau_lim - hold
        if room <= 0:
            raise ValueError("the links' weight leaves no torque for a swing")
        return math.sqrt(worst / room)

    @property
    def touchdown_time(self) -> float:
        """[s] of the hold at HOVER (the tracking settles) and the vertical descent that
        follow the path."""
        return HOVER_HOLD + (HOVER + SWING_PRESS) / TOUCH_SPEED

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q_dot, q_ddot) at time t from the swing's start: the time-scaled path,
        then the vertical descent (held at its end)."""
        big_t = self.duration
        if t > big_t:
            return self._descent(t - big_t)
        tt = max(t, 0.0) / big_t
        if tt < 0.5:
            sg, sd, sdd = 2.0 * tt * tt, 4.0 * tt, 4.0
        else:
            sg, sd, sdd = 1.0 - 2.0 * (1.0 - tt) ** 2, 4.0 * (1.0 - tt), -4.0
        sd, sdd = sd / big_t, sdd / (big_t * big_t)
        q = np.array([np.interp(sg, self.sig, self.q[:, i]) for i in range(2)])
        dq = np.array([np.interp(sg, self.sig, self.dq[:, i]) for i in range(2)])
        ddq = np.array([np.interp(sg, self.sig, self.ddq[:, i]) for i in range(2)])
        return q, dq * sd, dq * sdd + ddq * sd * sd

    def _descent(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        y = max(HOVER - TOUCH_SPEED * max(t - HOVER_HOLD, 0.0), -SWING_PRESS)
        q = self._near_end(self._ik(self.xb, y))
        if y <= -SWING_PRESS:
            return q, np.zeros(2), np.zeros(2)
        q2 = self._near_end(self._ik(self.xb, y - 1e-4))
        return q, (q2 - q) / 1e-4 * TOUCH_SPEED, np.zeros(2)

    def _near_end(self, q: tuple[float, float]) -> np.ndarray:
        """Angles equal to ``q`` modulo 2 pi, nearest the path's end (below the
        contact line atan2 jumps by 2 pi)."""
        end = self.q[-1]
        return np.array([end[0] + wrap_angle(q[0] - end[0]), end[1] + wrap_angle(q[1] - end[1])])

    def torques(self, t: float, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[float, float]:
        """The step's torques: the torques of this step and the next whose predicted
        motion (:func:`predict_arm`) stays closest to the reference's states at t + dt
        and t + 2 dt (Gauss-Newton least squares from the computed-torque guess,
        velocities weighted by dt); this step's are applied."""
        model, t_max = self.model, self.model.params.tau_max
        x0 = (float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))
        q1, qd1, _ = self.reference(t + dt)
        q2, qd2, _ = self.reference(t + 2.0 * dt)
        goal = np.array([q1[0], q1[1], dt * qd1[0], dt * qd1[1], q2[0], q2[1], dt * qd2[0], dt * qd2[1]])
        z = np.clip(np.array(self._guess(t, x0, dt) + self._guess(t + dt, x0, dt)), -t_max, t_max)

        def residual(zz: np.ndarray) -> np.ndarray:
            x1 = predict_arm(model, x0, (zz[0], zz[1]), dt)
            x2 = predict_arm(model, x1, (zz[2], zz[3]), dt)
            if not all(math.isfinite(v) for v in x2):
                raise FloatingPointError
            r = np.array([x1[0], x1[1], dt * x1[2], dt * x1[3], x2[0], x2[1], dt * x2[2], dt * x2[3]]) - goal
            for i in (0, 1, 4, 5):
                r[i] = wrap_angle(r[i])
            return r

        try:
            r = residual(z)
        except (FloatingPointError, ValueError, OverflowError):
            return tuple(float(v) for v in np.clip(z[:2], -t_max, t_max))
        for _ in range(NEWTON_ITERATIONS):
            try:
                jac = np.empty((8, 4))
                for i in range(4):
                    dz = np.zeros(4)
                    dz[i] = 1e-5
                    jac[:, i] = (residual(z + dz) - r) / 1e-5
                step = np.linalg.lstsq(jac, r, rcond=None)[0]
                norm = float(np.max(np.abs(step)))
                if norm > SWING_TRUST * t_max:       # a trust region: the guess is near
                    step *= SWING_TRUST * t_max / norm
                z_new = np.clip(z - step, -t_max, t_max)
                r_new = residual(z_new)
            except (FloatingPointError, ValueError, OverflowError, np.linalg.LinAlgError):
                break                 # the prediction left its range: keep the last iterate
            if float(r_new @ r_new) >= float(r @ r):
                break                 # no improvement: keep the last iterate
            z, r = z_new, r_new
        return float(z[0]), float(z[1])

    def _guess(self, t: float, x0: tuple, dt: float) -> tuple[float, float]:
        """Computed torque of the reference's mean acceleration over [t, t + dt]."""
        _, qd_r, _ = self.reference(t)
        _, qd_n, _ = self.reference(t + dt)
        a = (qd_n - qd_r) / dt
        big_m, h = arm_dynamics(self.model, x0[0], x0[1], x0[2], x0[3])
        tau = big_m @ a + h
        return float(tau[0]), float(tau[1])
