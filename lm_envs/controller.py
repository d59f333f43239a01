"""The low-level controller: realises a contact mode, or raw torques, through the physics.

It runs at every physics substep (``RobotParams.physics_hz``). This module is the
controller's reference, in plain ``math`` on Python floats; ``env.step`` and the
batch run the same statements compiled (:mod:`lm_envs._kernel`), and
``tests/test_vector.py`` checks the two bit for bit through :meth:`LowLevelController.step_command`.

Phases of the mode controller:

* CONTACT: the foot is on the surface. The controller wants d(delta)/dt =
  leaf_rate(th1) * u1, asks for f_x = m_red * k_vel * (wanted - measured), chooses
  f inside the friction cone with margin and the torque box
  (:meth:`RobotModel.allocate_contact_force`) and applies tau = -J^T f. The motors
  are off. A command that would carry theta1 across the fold (pi/2, foot under
  the shoulder, where Pymunk cannot hold the contact) is braked to stop with the
  foot ``fold_guard`` from the shoulder; closer than fold_guard / 2 no traction
  is asked at all (the sliders coast). Any slip of the foot is measured (contact-point speed relative
  to the surface), never corrected away.
* FREE: the motors servo the joint rates to u, projected so that the foot never
  goes below ``clearance`` and theta1 stays inside [edge_guard, pi - edge_guard].
* LIFTOFF / TOUCHDOWN: the motors move the foot vertically (damped least squares
  on the foot Jacobian) up to ``clearance`` / down onto the surface at its current
  horizontal position (clamped so that theta1 lands inside the edge guard);
  touch-down ends when the foot is within CONTACT_GAP. A touch-down that starts
  high above the surface (> APPROACH_HEIGHT) or on the wrong elbow branch first
  servos the joints to the S1-branch configuration at clearance above its point:
  a vertical descent from there would fold the links through the surface.

The brakes follow the mode: FREE, LIFTOFF and TOUCHDOWN brake the sliders (R1/R2
only when ``stabiliser`` is on); contact modes release what ``RobotModel.released``
says. Torques never exceed tau_max: the motors have ``max_force = tau_max`` and
the explicit torques are saturated by the allocation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

from lm_envs.physics import Fast, Scene
from lm_envs.robot import Mode, RobotModel, allocate, wrap_angle

CONTACT_GAP = 2.0e-3          # foot-centre height [m] counted as "on the surface" (stratum S1)
TOUCH_GAP = 2.0e-4            # touch-down completes when the foot centre reaches this height [m]
LOST_CONTACT_GAP = 1.0e-3     # foot-centre height [m] at which CONTACT falls back to TOUCHDOWN
FORCE_FILTER = 0.02           # [s] time constant of the contact-force demand filter
CLEARANCE_GAIN = 5.0          # [1/s] rate at which FREE approaches the clearance height
DLS_DAMPING = 0.05            # [m] damping of the foot-Jacobian inverse
APPROACH_HEIGHT = 0.05        # [m] touch-down from higher first servos to clearance above its point
APPROACH_BRANCH_TOL = 0.1     # [rad] ... as it does when theta2 is this far off the S1 elbow branch
_BRANCH_COS = math.sin(0.5 * APPROACH_BRANCH_TOL)
APPROACH_GAIN = 8.0           # [1/s] joint gain of that approach


class Phase(IntEnum):
    CONTACT = 0
    FREE = 1
    TOUCHDOWN = 2
    LIFTOFF = 3


@dataclass
class StepStats:
    """What happened during one env step (all substeps)."""

    slip: float = 0.0               # contact-point travel relative to the surface [m]
    contact_substeps: int = 0
    saturation: float = 1.0         # smallest allocation scale (1 = never saturated)
    fold_guard: bool = False        # the contact command was limited to stop short of the fold
    edge_guard: bool = False        # ... to stop short of the stretched arm (theta1 near 0 or pi)
    torque: tuple[float, float] = (0.0, 0.0)       # last substep's joint torques [N*m]
    torque_peak: tuple[float, float] = (0.0, 0.0)  # max |tau_i| over the substeps
    effort: float = 0.0             # mean of (tau1^2 + tau2^2) / tau_max^2 over substeps
    extra: dict = field(default_factory=dict)


def brakes_for(model: RobotModel, mode: Mode, phase: Phase) -> tuple[bool, bool]:
    """(base braked, platform braked) for a mode in a controller phase."""
    if phase == Phase.CONTACT and mode != Mode.FREE:
        base_rel, plat_rel = model.released(mode)
        return (model.has_base and not base_rel), (model.has_platform and not plat_rel)
    hold = model.holds_in_free
    return model.has_base and hold, model.has_platform and hold


def slip_substep(stats: StepStats, cl1, cl2, cb, cp, l: float, r: float, s1: float, s12: float,
                 dt: float) -> tuple[float, float]:
    """Account one contact substep's slip in ``stats`` and return the slider
    velocities (vb, vp) [m/s] it read.

    Slip is the horizontal speed of the foot's contact point relative to the
    surface (0 when the disc rolls without slipping): the shoulder velocity vb, the
    arm's foot-centre velocity -l sin(th1) w1 - l sin(th1 + th2) w12, the disc's
    rolling r w12, minus the surface velocity vp; integrated over the substep.
    ``cl1``, ``cl2``, ``cb``, ``cp``: Chipmunk bodies of the links, base, platform."""
    F = Fast
    w1 = F.angular_velocity(cl1)
    w12 = F.angular_velocity(cl2)
    vb = F.velocity(cb).x if cb is not None else 0.0
    vp = F.velocity(cp).x if cp is not None else 0.0
    stats.slip += abs(vb - l * s1 * w1 - l * s12 * w12 + r * w12 - vp) * dt
    stats.contact_substeps += 1
    return vb, vp


# The substeps' arithmetic as functions of floats: the Python controller calls them and
# lm_envs._kernel compiles them from this source (register_jitable), so each is written once.
def guarded_leaf_rate(want: float, off: float, th1: float, c1: float, slip_rate: float, l: float, r: float,
                      fold_guard: float, edge_guard: float, k_vel: float, a_brake: float,
                      a_edge: float) -> tuple[float, bool, bool]:
    """A CONTACT substep's leaf-rate demand ``want`` braked to stop short of the fold
    (heading for it: at ``fold_guard`` from the shoulder) and of the stretched arm (at
    theta1 = edge_guard from 0 or pi), the loop's lag ``slip_rate / k_vel`` off the room;
    ``off`` is the foot's offset from the shoulder. Returns (want, fold guard hit, edge
    guard hit)."""
    if off * want > 0.0:     # heading for the fold: brake to stop at fold_guard
        room = abs(off) - fold_guard - slip_rate / k_vel  # loop lag
        vlim = math.sqrt(2.0 * a_brake * room) if room > 0.0 else 0.0
        if abs(want) > vlim:
            return math.copysign(vlim, want), True, False
    elif off * want < 0.0:   # stretching the arm: brake to stop at theta1 = edge_guard from 0 or pi
        th_e = edge_guard if c1 > 0.0 else math.pi - edge_guard
        room = (abs(2.0 * l * (math.cos(th_e) - c1) + r * (th_e - th1))
                - slip_rate / k_vel)
        if (th1 - th_e) * (th1 - 0.5 * math.pi) >= 0.0:
            room = 0.0       # already at or past the edge
        vlim = math.sqrt(2.0 * a_edge * room) if room > 0.0 else 0.0
        if abs(want) > vlim:
            return math.copysign(vlim, want), False, True
    return want, False, False


def contact_force_demand(want: float, off: float, slip: float, m_red: float, k_vel: float, fx_pos: float,
                         fx_neg: float, fold_guard: float) -> tuple[float, bool]:
    """A CONTACT substep's tangential force demand [N] for the leaf rate ``want``
    (``slip``: the sliders' relative rate now), within what the torque cone gives
    unsaturated at this theta1; none at the fold, where no normal force is to be had
    (coast). Returns (demand, fold guard hit)."""
    if abs(off) < 0.5 * fold_guard:
        return 0.0, True
    fx_w = m_red * k_vel * (want - slip)
    if fx_w > fx_pos:
        fx_w = fx_pos
    elif fx_w < -fx_neg:
        fx_w = -fx_neg
    return fx_w, False


def gravity_torques_of(l: float, m: float, g: float, c1: float, c12: float) -> tuple[float, float]:
    """Joint torques that hold the links' weight (tau = -sum J_com^T m g): link 1's
    centre of mass at l/2 along it, link 2's at l along link 1 + l/2 along link 2."""
    g1 = m * g * (0.5 * l * c1) + m * g * (l * c1 + 0.5 * l * c12)
    g2 = m * g * (0.5 * l * c12)
    return g1, g2


def approach_rates(th1_t: float, th2_t: float, th1: float, th12: float, umax: float) -> tuple[float, float]:
    """A touch-down's joint-space approach: joint rates toward (th1_t, th2_t) [rad], the
    configuration at clearance above the touch-down point, within 2 umax (link 2's
    absolute angle is th12)."""
    a = APPROACH_GAIN * (th1_t - th1)
    b = APPROACH_GAIN * wrap_angle(th2_t - (th12 - th1))
    return max(-2 * umax, min(2 * umax, a)), max(-2 * umax, min(2 * umax, b))


def servo_rates(approach: bool, th1_t: float, th2_t: float, u1: float, u2: float, th1: float, th12: float, h: float,
                jy1: float, jy2: float, umax: float, clearance: float, edge_guard: float) -> tuple[float, float]:
    """The joint rates of a FREE substep (the command (u1, u2) within ``umax``) or, with
    ``approach``, of a far touch-down's joint-space approach to (th1_t, th2_t), kept
    above the clearance height and inside the edge guard (:func:`free_rates`)."""
    if approach:
        a, b = approach_rates(th1_t, th2_t, th1, th12, umax)
    else:
        a = max(-umax, min(umax, u1))
        b = max(-umax, min(umax, u2))
    return free_rates(a, b, th1, h, jy1, jy2, umax, clearance, edge_guard)


def free_rates(a: float, b: float, th1: float, h: float, jy1: float, jy2: float, umax: float, clearance: float,
               edge_guard: float) -> tuple[float, float]:
    """FREE's joint rates from the commanded (a, b): raised to bring the foot (height
    ``h``, vertical Jacobian row (jy1, jy2)) up to the clearance height, theta1 kept
    inside the edge guard, both within 2 umax."""
    vy = jy1 * a + jy2 * b
    vmin = CLEARANCE_GAIN * (clearance - h)
    if vy < vmin:
        corr = (vmin - vy) / (jy1 * jy1 + jy2 * jy2 + 1e-9)
        a += corr * jy1
        b += corr * jy2
    lo = edge_guard - th1          # FREE keeps theta1 where contact strokes live
    hi = math.pi - edge_guard - th1
    a = max(CLEARANCE_GAIN * lo, min(CLEARANCE_GAIN * hi, a))
    a = max(-2 * umax, min(2 * umax, a))
    b = max(-2 * umax, min(2 * umax, b))
    return a, b


def dls_rates(jx1: float, jx2: float, jy1: float, jy2: float, vx: float, vy: float, lam2: float,
              umax: float) -> tuple[float, float]:
    """Joint rates for the foot velocity (vx, vy) by damped least squares,
    qdot = J^T (J J^T + lam^2 I)^-1 v, within ``umax``."""
    a11 = jx1 * jx1 + jx2 * jx2 + lam2
    a12 = jx1 * jy1 + jx2 * jy2
    a22 = jy1 * jy1 + jy2 * jy2 + lam2
    det = a11 * a22 - a12 * a12
    z1 = (a22 * vx - a12 * vy) / det
    z2 = (a11 * vy - a12 * vx) / det
    a = jx1 * z1 + jy1 * z2
    b = jx2 * z1 + jy2 * z2
    return max(-umax, min(umax, a)), max(-umax, min(umax, b))


class _TorqueAccount:
    """Joint torques over the substeps of one env step: last, peaks, summed effort
    (sum of (tau1^2 + tau2^2) / tau_max^2)."""

    __slots__ = ("t1", "t2", "peak1", "peak2", "effort", "inv_tau2")

    def __init__(self, inv_tau2: float) -> None:
        self.t1 = self.t2 = self.peak1 = self.peak2 = self.effort = 0.0
        self.inv_tau2 = inv_tau2

    def add(self, t1: float, t2: float) -> None:
        """Account one substep's torques."""
        self.t1, self.t2 = t1, t2
        if abs(t1) > self.peak1:
            self.peak1 = abs(t1)
        if abs(t2) > self.peak2:
            self.peak2 = abs(t2)
        self.effort += (t1 * t1 + t2 * t2) * self.inv_tau2


class _ModeStep:
    """What a mode-control env step reads once (attribute and property look-ups in
    the substep loop cost more than its arithmetic): parameters and, in a contact
    mode, the braking accelerations and force limits at the step's theta1."""

    def __init__(self, model: RobotModel, mode: Mode, c_link1) -> None:
        p = model.params
        self.l, self.r, self.dt, self.hz = p.l, p.foot_radius, p.dt, p.physics_hz
        self.tau_max, self.inv_tau2 = p.tau_max, 1.0 / (p.tau_max * p.tau_max)
        self.mu_eff, self.preload, self.k_vel = p.mu_eff, p.preload, p.k_vel
        self.f_alpha = min(1.0, p.dt / FORCE_FILTER)
        self.grav, self.link_mass = p.gravity, p.link_mass
        self.fold_guard, self.edge_guard = p.fold_guard, p.edge_guard
        self.substeps, self.u_max = p.substeps, p.u_max
        self.clearance, self.lift_speed = p.clearance, p.lift_speed
        self.lam2 = DLS_DAMPING * DLS_DAMPING
        self.m_red = model.reduced_mass(mode) if mode != Mode.FREE else 0.0
        self.a_brake = self.a_edge = self.fx_pos = self.fx_neg = 0.0
        if mode != Mode.FREE:
            # braking toward the fold or the stretched-arm edge uses at most half of
            # what the torque cone allows
            th1 = Fast.angle(c_link1)
            self.a_brake = 0.5 * model.max_contact_fx(th1, -math.cos(th1)) / self.m_red
            self.a_edge = 0.5 * model.max_contact_fx(th1, math.cos(th1)) / self.m_red
            self.fx_pos = model.max_contact_fx(th1, 1.0)
            self.fx_neg = model.max_contact_fx(th1, -1.0)


class LowLevelController:
    """Runs the substeps of one env step on a :class:`Scene`."""

    def __init__(self, scene: Scene, mode: Mode, phase: Phase, touchdown_x: float | None = None):
        self.scene = scene
        self.model: RobotModel = scene.model
        self.mode = mode
        self.phase = phase
        self.touchdown_x = touchdown_x
        self._approach_target = self._approach_config() if touchdown_x is not None else (0.0, 0.0)
        self.fx_filtered = 0.0
        self._apply_phase_actuation()

    def _apply_phase_actuation(self) -> None:
        sc = self.scene
        on = self.phase != Phase.CONTACT
        f = self.model.params.tau_max if on else 0.0
        sc.motor1.max_force = f
        sc.motor2.max_force = f
        sc.set_brakes(*brakes_for(self.model, self.mode, self.phase))

    def _set_phase(self, phase: Phase) -> None:
        self.fx_filtered = 0.0
        if phase == Phase.TOUCHDOWN:
            l1, l2 = self.scene.link1, self.scene.link2
            l = self.model.params.l
            x = l * math.cos(l1.angle) + l * math.cos(l2.angle)
            # touch down where a contact stroke can start: on S1 theta1 inside the edge
            # guard, and the foot at least fold_guard from the shoulder (at the fold Pymunk
            # cannot hold the contact: landing there slid 5-35 mm per step)
            p = self.model.params
            x_max = 2.0 * l * math.cos(p.edge_guard)
            side = math.copysign(1.0, x if x != 0.0 else math.cos(l1.angle))
            self.touchdown_x = side * max(p.fold_guard, min(x_max, abs(x)))
            self._approach_target = self._approach_config()   # once per touch-down, not per substep
        self.phase = phase
        self._apply_phase_actuation()

    def set_mode(self, mode: Mode) -> None:
        """Switch mode at the start of an env step (lift-off / touch-down as needed)."""
        self.mode = mode
        if mode == Mode.FREE:
            if self.phase in (Phase.CONTACT, Phase.TOUCHDOWN):
                self._set_phase(Phase.LIFTOFF)
            else:
                self._apply_phase_actuation()
        else:
            if self.phase in (Phase.FREE, Phase.LIFTOFF):
                self._set_phase(Phase.TOUCHDOWN)
            else:
                self._apply_phase_actuation()

    def _approach_config(self) -> tuple[float, float]:
        """(theta1, theta2) at clearance above the touch-down point, on the S1 branch."""
        th1_t = math.acos(self.touchdown_x / (2.0 * self.model.params.l))
        return th1_t, self.model.theta2_at_height(th1_t, self.model.params.clearance)

    @staticmethod
    def _touchdown_needs_approach(c1: float, c12: float, h: float) -> bool:
        """Touch-down descends vertically (damped least squares) only from near the
        clearance height on the elbow branch of S1; from anywhere else a vertical
        descent can fold the arm through the surface (theta1 out of (0, pi)).

        The branch test without trigonometry: the foot height fixes sin(theta1 + theta2),
        so link 2 is at one of two angles, RobotModel.theta2_at_height's branch (cos of
        link 2's angle of the sign of cos theta1) or its mirror, APPROACH_BRANCH_TOL
        away exactly when |cos(theta1 + theta2)| > sin(APPROACH_BRANCH_TOL / 2)."""
        if h > APPROACH_HEIGHT:
            return True
        return (c12 < 0.0 if c1 >= 0.0 else c12 > 0.0) and abs(c12) > _BRANCH_COS

    # ---------------------------------------------------------- mode control
    def step_mode(self, mode: Mode, u1: float, u2: float) -> StepStats:
        """One env step in mode control: the substeps run phase by phase (a phase loop
        runs until its phase changes or the step ends)."""
        self.set_mode(mode)
        k = _ModeStep(self.model, mode, self.scene.c_link1)
        stats = StepStats()
        acc = _TorqueAccount(k.inv_tau2)
        n = 0
        while n < k.substeps:
            if self.phase == Phase.CONTACT:
                n = self._contact_substeps(k, u1, n, stats, acc)
            else:
                n = self._servo_substeps(k, u1, u2, n, stats, acc)
        stats.torque = (acc.t1, acc.t2)
        stats.torque_peak = (acc.peak1, acc.peak2)
        stats.effort = acc.effort / k.substeps
        return stats

    def _contact_substeps(self, k: "_ModeStep", u1: float, n: int, stats: StepStats,
                          acc: "_TorqueAccount") -> int:
        """CONTACT substeps from substep n: the leaf-rate command u1 as a contact force
        inside the torque cone, braked short of the fold and of the stretched arm.
        Returns the next substep (the foot leaving the surface hands over to TOUCHDOWN)."""
        sc = self.scene
        F = Fast
        cs, cl1, cl2, cb, cp = sc.c_space, sc.c_link1, sc.c_link2, sc.c_base, sc.c_platform
        l, r, dt, tau_max = k.l, k.r, k.dt, k.tau_max
        fold_guard, edge_guard, k_vel, m_red = k.fold_guard, k.edge_guard, k.k_vel, k.m_red
        add = acc.add
        t1 = t2 = 0.0
        while n < k.substeps:
            th1 = F.angle(cl1)
            th12 = F.angle(cl2)
            s1, c1 = math.sin(th1), math.cos(th1)
            s12, c12 = math.sin(th12), math.cos(th12)
            if l * s1 + l * s12 > LOST_CONTACT_GAP:
                # the foot left the surface: torques would spin a free arm; recover
                self._set_phase(Phase.TOUCHDOWN)
                stats.extra["lost_contact"] = stats.extra.get("lost_contact", 0) + 1
                break
            vb, vp = slip_substep(stats, cl1, cl2, cb, cp, l, r, s1, s12, dt)
            off = l * c1 + l * c12   # foot offset from the shoulder; d(off)/dt = -d(delta)/dt
            want, fold, edge = guarded_leaf_rate((2.0 * l * s1 + r) * u1, off, th1, c1, abs(vb - vp), l, r,
                                                 fold_guard, edge_guard, k_vel, k.a_brake, k.a_edge)
            fx_w, at_fold = contact_force_demand(want, off, vb - vp, m_red, k_vel, k.fx_pos, k.fx_neg, fold_guard)
            stats.fold_guard = stats.fold_guard or fold or at_fold
            stats.edge_guard = stats.edge_guard or edge
            # smooth the demand: steps in torque on a stiff light chain lift the foot
            fx_w = self.fx_filtered = self.fx_filtered + k.f_alpha * (fx_w - self.fx_filtered)
            fx, fy, t1, t2, scale = allocate(l, k.mu_eff, k.preload, tau_max, s1, c1, s12, c12, fx_w)
            if scale < stats.saturation:
                stats.saturation = scale
            if k.grav:
                g1, g2 = gravity_torques_of(l, k.link_mass, k.grav, c1, c12)
                t1 = max(-tau_max, min(tau_max, t1 + g1))
                t2 = max(-tau_max, min(tau_max, t2 + g2))
            F.set_torque(cl1, t1 - t2)
            F.set_torque(cl2, t2)
            F.step(cs, dt)
            n += 1
            add(t1, t2)
        return n

    def _servo_substeps(self, k: "_ModeStep", u1: float, u2: float, n: int, stats: StepStats,
                        acc: "_TorqueAccount") -> int:
        """FREE, LIFTOFF and TOUCHDOWN substeps from substep n: the motors servo joint
        rates (FREE: the command, kept above the clearance and inside the edge guard;
        touch-down from afar: a joint-space approach; lift-off and the final descent:
        a vertical foot velocity by damped least squares). Returns the next substep
        (a completed touch-down hands over to CONTACT in the same substep)."""
        sc = self.scene
        F = Fast
        cs, cl1, cl2, cm1, cm2 = sc.c_space, sc.c_link1, sc.c_link2, sc.c_motor1, sc.c_motor2
        l, dt, hz, u_max, edge_guard = k.l, k.dt, k.hz, k.u_max, k.edge_guard
        clearance, lift_speed, lam2 = k.clearance, k.lift_speed, k.lam2
        add = acc.add
        while n < k.substeps:
            phase = self.phase
            if phase == Phase.CONTACT:
                break
            th1 = F.angle(cl1)
            th12 = F.angle(cl2)
            s1, c1 = math.sin(th1), math.cos(th1)
            s12, c12 = math.sin(th12), math.cos(th12)
            h = l * s1 + l * s12
            jy1 = l * c1 + l * c12
            jy2 = l * c12
            approach = phase == Phase.TOUCHDOWN and self._touchdown_needs_approach(c1, c12, h)
            if phase == Phase.FREE or approach:
                # approach: far above, or on the wrong elbow branch; servo in joint space to
                # the configuration at clearance above the touch-down point first
                a, b = servo_rates(approach, *self._approach_target, u1, u2, th1, th12, h, jy1, jy2, u_max, clearance,
                                   edge_guard)
            else:
                jx1 = -l * s1 - l * s12
                jx2 = -l * s12
                if phase == Phase.LIFTOFF:
                    vx, vy = 0.0, lift_speed
                    if h >= clearance:
                        self._set_phase(Phase.FREE)
                else:  # TOUCHDOWN
                    xr = l * c1 + l * c12
                    vx = 5.0 * (self.touchdown_x - xr)
                    vy = -max(0.05, min(lift_speed, 10.0 * h))
                    if h <= TOUCH_GAP:
                        self._set_phase(Phase.CONTACT)
                        F.set_rate(cm1, 0.0)
                        F.set_rate(cm2, 0.0)
                        break  # same substep, now as CONTACT
                a, b = dls_rates(jx1, jx2, jy1, jy2, vx, vy, lam2, 2.0 * u_max)
            F.set_rate(cm1, -a)
            F.set_rate(cm2, -b)
            F.step(cs, dt)
            t1 = -F.impulse(cm1) * hz
            t2 = -F.impulse(cm2) * hz
            n += 1
            add(t1, t2)
        return n

    def settle(self, seconds: float = 0.1) -> None:
        """Press the foot with the preload, sliders braked, so that a fresh scene
        starts with an established contact (used by reset; not part of an episode)."""
        sc, model = self.scene, self.model
        p = model.params
        sc.set_brakes(model.has_base, model.has_platform)
        sc.motor1.max_force = 0.0
        sc.motor2.max_force = 0.0
        for _ in range(max(1, int(round(seconds * p.physics_hz)))):
            th1 = sc.link1.angle
            th2 = sc.link2.angle - th1
            _, _, t1, t2, _ = model.allocate_contact_force(th1, th2, 0.0)
            sc.link1.torque = t1 - t2
            sc.link2.torque = t2
            sc.space.step(p.dt)
        self._apply_phase_actuation()

    # -------------------------------------------------------- torque control
    def step_command(self, cmd: tuple[float, float, float, float], mode_control: bool) -> StepStats:
        """One step of the compiled kernel's command (``LMRobotEnv._command``): (mode
        value, u1, u2, -) in mode control, else (tau1, tau2, base brake, platform brake)
        with -1 for the controller's own brakes."""
        if mode_control:
            return self.step_mode(Mode(int(cmd[0])), cmd[1], cmd[2])
        own = cmd[2] < 0.0
        return self.step_torque(cmd[0], cmd[1], None if own else cmd[2] > 0.0, None if own else cmd[3] > 0.0)

    def step_torque(self, tau1: float, tau2: float, base_braked: bool | None,
                    platform_braked: bool | None) -> StepStats:
        """Raw torques (clipped to tau_max) held for one env step; no controller.

        R3 sets the brakes explicitly; for R1/R2 (None) the stabiliser brakes the
        slider while the foot is off the surface, if enabled.
        """
        sc, model = self.scene, self.model
        p = model.params
        l, r, dt = p.l, p.foot_radius, p.dt
        tau_max = p.tau_max
        t1 = max(-tau_max, min(tau_max, tau1))
        t2 = max(-tau_max, min(tau_max, tau2))
        sc.motor1.max_force = 0.0
        sc.motor2.max_force = 0.0
        auto = base_braked is None
        if not auto:
            sc.set_brakes(bool(base_braked) and model.has_base, bool(platform_braked) and model.has_platform)
        F = Fast
        cs, cl1, cl2 = sc.c_space, sc.c_link1, sc.c_link2
        cb, cp = sc.c_base, sc.c_platform
        stats = StepStats()
        stab = auto and p.stabiliser
        hb, hp = model.has_base, model.has_platform
        was_touching = None
        for _ in range(p.substeps):
            s1 = math.sin(F.angle(cl1))
            s12 = math.sin(F.angle(cl2))
            touching = l * s1 + l * s12 <= CONTACT_GAP
            if stab and touching is not was_touching:
                sc.set_brakes(hb and not touching, hp and not touching)
                was_touching = touching
            if touching:
                slip_substep(stats, cl1, cl2, cb, cp, l, r, s1, s12, dt)
            F.set_torque(cl1, t1 - t2)
            F.set_torque(cl2, t2)
            F.step(cs, dt)
        stats.torque = (t1, t2)
        stats.torque_peak = (abs(t1), abs(t2))
        stats.effort = (t1 * t1 + t2 * t2) / (tau_max * tau_max)
        return stats
