"""The robot model shared by the physics, the controller and the planners.

Conventions (paper Sec. 2 with the corrections of ERRATA.md):

* The shoulder lies on the contact line y = 0. ``theta1`` is the absolute angle of
  link 1 from +x, ``theta2`` the angle of link 2 relative to link 1 (wrapped to
  (-pi, pi]). Foot centre: p = (xi + l cos th1 + l cos(th1+th2), l sin th1 + l sin(th1+th2)).
* ``xi`` is the base (shoulder) position, ``alpha`` the platform position; R1 has
  no platform (the ground: alpha = 0), R2 no sliding base (the shoulder: xi = 0).
* delta = xi - alpha is the shoulder position in the surface frame. With the foot
  stuck on the surface (stratum S1, theta2 = -2 theta1 mod 2 pi) the leaf is
  delta = c - 2 l cos th1, so d(delta)/dt = 2 l sin th1 * dth1/dt, and for the
  horizontal force f_x of the surface ON the foot m_red * d2(delta)/dt2 = f_x, where
  m_red = 1 / sum(1/m) over the released sliders (ERRATA: R3's reduced mass is
  m_xi m_alpha / (m_xi + m_alpha), not (m_xi - m_alpha)/2).
* Corrected free space: the foot is above the contact line iff
  sin th1 + sin(th1 + th2) > 0; C_free = {0 < th1 < pi, 0 < 2 th1 + th2 < 2 pi}.
"""
from __future__ import annotations

import math
from numbers import Integral
from dataclasses import dataclass
from enum import IntEnum

from lm_envs.params import RobotParams

TWO_PI = 2.0 * math.pi
RAIL_HALF_LENGTH = 1.0e4      # [m] half length of the grooves the base and the platform slide on


class Mode(IntEnum):
    """Contact modes of the paper's hybrid system (Sec. 3.3 and Corollary 1).

    FREE: foot off the surface, sliders braked, joints follow the command.
    LOCOMOTION: foot on the surface, platform braked, base released.
    MANIPULATION: foot on the platform, base braked, platform released.
    LOCO_MANIP: foot on the platform, both released (m_xi xi + m_alpha alpha conserved).
    """

    FREE = 0
    LOCOMOTION = 1
    MANIPULATION = 2
    LOCO_MANIP = 3


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, TWO_PI)
    if a <= 0.0:
        a += TWO_PI
    return a - math.pi


ROBOT_NAMES = ("R1", "R2", "R3")
# allowed modes (in action-score order) and sliding coordinates (= goal keys) per robot
ROBOT_MODES = {"R1": (Mode.FREE, Mode.LOCOMOTION), "R2": (Mode.FREE, Mode.MANIPULATION),
               "R3": (Mode.FREE, Mode.LOCOMOTION, Mode.MANIPULATION, Mode.LOCO_MANIP)}
ROBOT_SLIDERS = {"R1": ("xi",), "R2": ("alpha",), "R3": ("xi", "alpha")}


def allocate(l: float, mu_eff: float, preload: float, tau_max: float,
             s1: float, c1: float, s12: float, c12: float, fx: float
             ) -> tuple[float, float, float, float, float]:
    """Contact-force allocation inside the torque cone (paper Sec. 5, eq. 95-97).

    Asks for f_y = |f_x| / mu_eff + preload (inside the friction cone with margin,
    mu_eff = (1 - cone_margin) mu), takes tau = -J^T f for the foot Jacobian at
    (th1, th1 + th2) given by its sines and cosines, and scales f down uniformly
    until |tau_i| <= tau_max (saturation keeps the cone ratio). Returns
    (fx, fy, tau1, tau2, scale) with scale <= 1. Plain floats: it runs every substep.
    """
    fy = abs(fx) / mu_eff + preload
    t1 = (l * s1 + l * s12) * fx - (l * c1 + l * c12) * fy
    t2 = l * s12 * fx - l * c12 * fy
    peak = abs(t1) if abs(t1) > abs(t2) else abs(t2)
    if peak > tau_max:
        scale = tau_max / peak
        return fx * scale, fy * scale, t1 * scale, t2 * scale, scale
    return fx, fy, t1, t2, 1.0


# Plain-float forms of the model's hot geometry: RobotModel's methods call them, and
# the batched controller kernel (lm_envs._kernel) compiles the same functions.
def jacobian_of(l: float, th1: float, th2: float) -> tuple[float, float, float, float]:
    """d(foot)/d(th1, th2) as (dx/dth1, dx/dth2, dy/dth1, dy/dth2) for links of length l."""
    s1, c1 = math.sin(th1), math.cos(th1)
    s12, c12 = math.sin(th1 + th2), math.cos(th1 + th2)
    return (-l * s1 - l * s12, -l * s12, l * c1 + l * c12, l * c12)


def contact_torques_of(l: float, th1: float, th2: float, fx: float, fy: float) -> tuple[float, float]:
    """tau = -J^T f for the force (fx, fy) of the surface on the foot."""
    jx1, jx2, jy1, jy2 = jacobian_of(l, th1, th2)
    return -(jx1 * fx + jy1 * fy), -(jx2 * fx + jy2 * fy)


def theta2_at_height_of(l: float, th1: float, height: float) -> float:
    """theta2 putting the foot centre ``height`` above the contact line, on S1's branch."""
    s = max(-1.0, min(1.0, height / l - math.sin(th1)))
    th12 = math.asin(s) if math.cos(th1) >= 0.0 else -math.pi - math.asin(s)
    return wrap_angle(th12 - th1)


def theta2_rate_at_constant_height_of(th1: float, th2: float, th1_dot: float) -> float:
    """theta2_dot holding the foot height while theta1 turns at th1_dot (0 where link 2 is vertical)."""
    c1, c12 = math.cos(th1), math.cos(th1 + th2)
    return -(c1 + c12) / c12 * th1_dot if abs(c12) > 0.2 else 0.0


def max_contact_fx_of(l: float, mu_eff: float, preload: float, tau_max: float, th1: float,
                      sign: float) -> float:
    """Largest |f_x| in direction ``sign`` that :func:`allocate` realises unsaturated on S1 at theta1."""
    th2 = wrap_angle(-2.0 * th1)
    # tau_i(|fx|) = a_i |fx| + b_i, affine in |fx| along the allocation rule
    t1a, t2a = contact_torques_of(l, th1, th2, math.copysign(1.0, sign), 1.0 / mu_eff)
    t1b, t2b = contact_torques_of(l, th1, th2, 0.0, preload)
    best = math.inf
    for a, b in ((t1a, t1b), (t2a, t2b)):
        if a > 1e-12:
            best = min(best, (tau_max - b) / a)
        elif a < -1e-12:
            best = min(best, (tau_max + b) / (-a))
    return max(0.0, best)


@dataclass(frozen=True)
class RobotModel:
    """Geometry, strata, modes and contact mechanics of one of R1, R2, R3."""

    name: str
    params: RobotParams

    def __post_init__(self) -> None:
        if self.name not in ROBOT_NAMES:
            raise ValueError(f"unknown robot {self.name!r}; valid: {list(ROBOT_NAMES)}")

    # ----------------------------------------------------------------- structure
    @property
    def has_base(self) -> bool:
        """True if the shoulder slides (R1, R3)."""
        return self.name != "R2"

    @property
    def has_platform(self) -> bool:
        """True if the contact surface slides (R2, R3)."""
        return self.name != "R1"

    @property
    def sets_own_brakes(self) -> bool:
        """True if the robot sets its sliders' brakes itself (R3: the paper's switch u_d,
        part of its torque-control action); R1 and R2 have one slider, braked or not
        by the contact mode (and the stabiliser)."""
        return self.has_base and self.has_platform

    @property
    def holds_in_free(self) -> bool:
        """True if the sliders are braked while the foot is off its surface: R3 always
        (u_d), R1 and R2 with the stabiliser (the paper's footnote 3)."""
        return self.params.stabiliser or self.sets_own_brakes

    @property
    def modes(self) -> tuple[Mode, ...]:
        """The modes this robot allows, in action-score order."""
        return ROBOT_MODES[self.name]

    @property
    def contact_modes(self) -> tuple[Mode, ...]:
        return tuple(m for m in self.modes if m != Mode.FREE)

    @property
    def sliders(self) -> tuple[str, ...]:
        """Names of the sliding coordinates (also the goal keys)."""
        return ROBOT_SLIDERS[self.name]

    @property
    def base_mass(self) -> float:
        p = self.params
        return {"R1": p.m0, "R2": math.inf, "R3": p.m_xi}[self.name]

    @property
    def platform_mass(self) -> float:
        p = self.params
        return {"R1": math.inf, "R2": p.m0, "R3": p.m_alpha}[self.name]

    def check_mode(self, mode: Mode | int | str) -> Mode:
        """The :class:`Mode` of a Mode, its int value or its name (any case); a mode
        this robot lacks or anything else raises ValueError listing the valid ones."""
        m = None
        if isinstance(mode, str):
            m = Mode.__members__.get(mode.upper())
        elif isinstance(mode, Integral) and not isinstance(mode, bool):
            try:
                m = Mode(int(mode))
            except ValueError:
                m = None
        if m is None or m not in self.modes:
            raise ValueError(
                f"mode {mode!r} is not allowed for {self.name}; valid: {[x.name for x in self.modes]} "
                f"(a lm_envs.Mode, its int value or its name)")
        return m

    # ------------------------------------------------------------- mode semantics
    def released(self, mode: Mode) -> tuple[bool, bool]:
        """(base released, platform released) in a mode; FREE brakes both.

        Only sliders that exist can be released (R1 has no platform, R2 no base).
        """
        base = mode in (Mode.LOCOMOTION, Mode.LOCO_MANIP) and self.has_base
        plat = mode in (Mode.MANIPULATION, Mode.LOCO_MANIP) and self.has_platform
        return base, plat

    def reduced_mass(self, mode: Mode) -> float:
        """m_red with m_red * d2(delta)/dt2 = f_x in a contact mode."""
        base, plat = self.released(mode)
        inv = (1.0 / self.base_mass if base else 0.0) + (1.0 / self.platform_mass if plat else 0.0)
        if inv == 0.0:
            raise ValueError(f"mode {mode.name} releases no slider")
        return 1.0 / inv

    def split(self, mode: Mode) -> tuple[float, float]:
        """(d xi / d delta, d alpha / d delta) along a leaf of a contact mode.

        LOCOMOTION (1, 0); MANIPULATION (0, -1); LOCO_MANIP conserves momentum:
        (m_alpha/M, -m_xi/M) with M = m_xi + m_alpha.
        """
        base, plat = self.released(mode)
        if base and plat:
            mt = self.base_mass + self.platform_mass
            return self.platform_mass / mt, -self.base_mass / mt
        if base:
            return 1.0, 0.0
        if plat:
            return 0.0, -1.0
        raise ValueError(f"mode {mode.name} releases no slider")

    # ------------------------------------------------------------------ geometry
    def foot(self, xi: float, th1: float, th2: float) -> tuple[float, float]:
        """Foot-centre position for shoulder at (xi, 0)."""
        l = self.params.l
        return (xi + l * math.cos(th1) + l * math.cos(th1 + th2),
                l * math.sin(th1) + l * math.sin(th1 + th2))

    def elbow(self, xi: float, th1: float) -> tuple[float, float]:
        l = self.params.l
        return xi + l * math.cos(th1), l * math.sin(th1)

    def jacobian(self, th1: float, th2: float) -> tuple[float, float, float, float]:
        """d(foot)/d(th1, th2) as (dx/dth1, dx/dth2, dy/dth1, dy/dth2)."""
        return jacobian_of(self.params.l, th1, th2)

    def foot_acceleration_bias(self, th1: float, th2: float, w1: float, w2: float) -> tuple[float, float]:
        """J' q': the foot centre's acceleration (x, y) [m/s^2] relative to the
        shoulder at zero joint accelerations (the centripetal terms)."""
        l = self.params.l
        w12 = w1 + w2
        return (-l * math.cos(th1) * w1 * w1 - l * math.cos(th1 + th2) * w12 * w12,
                -l * math.sin(th1) * w1 * w1 - l * math.sin(th1 + th2) * w12 * w12)

    def foot_ik(self, x: float, y: float, behind: bool) -> tuple[float, float]:
        """(theta1, theta2) putting the foot centre at (x, y) from the shoulder on S1's
        elbow branch: the foot ahead of the shoulder (theta1 < pi/2, ``behind`` False)
        or behind it. Points beyond the reach 2 l are taken at the reach."""
        l = self.params.l
        d = min(math.hypot(x, y), 2.0 * l - 1e-9)
        half = math.acos(d / (2.0 * l))
        base = math.atan2(y, x)
        return (base - half, 2.0 * half) if behind else (base + half, -2.0 * half)

    def leaf_s(self, th1: float) -> float:
        """s = -2 l cos(theta1) [m]: the shoulder relative to the contact point on S1,
        the coordinate of the Sec. 5 bounds (accel_bounds)."""
        return -2.0 * self.params.l * math.cos(th1)

    def leaf_s_rate(self, th1: float) -> float:
        """d s / d theta1 = 2 l sin(theta1) on S1 (s: :meth:`leaf_s`)."""
        return 2.0 * self.params.l * math.sin(th1)

    def foot_height(self, th1: float, th2: float) -> float:
        """Height of the foot centre above the contact line (0 on S1)."""
        l = self.params.l
        return l * math.sin(th1) + l * math.sin(th1 + th2)

    def in_free_space(self, th1: float, th2: float) -> bool:
        """Corrected C_free (ERRATA, eq. 2/5): 0 < th1 < pi and 0 < 2 th1 + th2 < 2 pi."""
        th1 = wrap_angle(th1)
        th2 = wrap_angle(th2)
        return 0.0 < th1 < math.pi and 0.0 < 2.0 * th1 + th2 < TWO_PI

    @staticmethod
    def s1_theta2(th1: float) -> float:
        """theta2 on S1 (theta2 = -2 theta1 mod 2 pi), wrapped to (-pi, pi]."""
        return wrap_angle(-2.0 * th1)

    def fold_limits(self) -> tuple[float, float]:
        """theta1 interval (lo, hi) around pi/2 that contact strokes must not enter:
        |2 l cos th1| < fold_guard (the foot nearly under the shoulder)."""
        c = min(1.0, self.params.fold_guard / (2.0 * self.params.l))
        return math.acos(c), math.pi - math.acos(c)

    def contact_theta1_ok(self, th1: float) -> bool:
        """Whether a contact stroke may rest at theta1: inside the edge guard
        [edge_guard, pi - edge_guard] and outside the fold band (fold_limits)."""
        g = self.params.edge_guard
        lo, hi = self.fold_limits()
        return g <= th1 <= math.pi - g and not lo < th1 < hi

    def contact_theta1_intervals(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The two theta1 intervals of :meth:`contact_theta1_ok` (foot ahead, foot behind)."""
        g = self.params.edge_guard
        lo, hi = self.fold_limits()
        return (g, lo), (hi, math.pi - g)

    def slider_limit(self) -> float:
        """Largest |delta| = |xi - alpha| [m] with the foot on its surface for every arm
        configuration: the platform's half length less the arm's reach 2 l (R2, R3);
        the rail's for R1."""
        p = self.params
        half = RAIL_HALF_LENGTH if not self.has_platform else 0.5 * p.platform_length
        return half - 2.0 * p.l

    def position_limit(self) -> float:
        """Largest |xi|, |alpha| [m] that keeps a slider on its rail."""
        return RAIL_HALF_LENGTH - 2.0 * self.params.l

    def theta2_at_height(self, th1: float, height: float) -> float:
        """theta2 that puts the foot centre ``height`` above the contact line at
        theta1, on the branch of S1 (height 0 gives s1_theta2)."""
        return theta2_at_height_of(self.params.l, th1, height)

    def theta2_rate_at_constant_height(self, th1: float, th2: float, th1_dot: float) -> float:
        """theta2_dot that keeps the foot height constant while theta1 turns at th1_dot
        (from d/dt (l sin th1 + l sin(th1 + th2)) = 0); 0 where link 2 is vertical
        (|cos(th1 + th2)| <= 0.2), where theta2 cannot hold the height."""
        return theta2_rate_at_constant_height_of(th1, th2, th1_dot)

    def leaf_rate(self, th1: float) -> float:
        """d(delta)/d(theta1) on S1: 2 l sin th1 + r.

        2 l sin th1 is the paper's field (eq. 28); r (the foot radius) is the disc
        rolling: link 2 turns by -d(th1), so the foot centre rolls r d(th1) forward.
        """
        return 2.0 * self.params.l * math.sin(th1) + self.params.foot_radius

    def delta_change(self, th1_from: float, th1_to: float) -> float:
        """Change of delta along a contact leaf from th1_from to th1_to (exact flow,
        paper eq. 53 with the factor l restored, plus the rolling term)."""
        return (2.0 * self.params.l * (math.cos(th1_from) - math.cos(th1_to))
                + self.params.foot_radius * (th1_to - th1_from))

    # ------------------------------------------------------- contact mechanics
    def contact_torques(self, th1: float, th2: float, fx: float, fy: float) -> tuple[float, float]:
        """Joint torques that hold the force (fx, fy) of the surface on the foot:
        tau = -J^T f (massless links, ERRATA Sec. 5)."""
        return contact_torques_of(self.params.l, th1, th2, fx, fy)

    def allocate_contact_force(self, th1: float, th2: float, fx_wanted: float
                               ) -> tuple[float, float, float, float, float]:
        """The controller's allocation inside the torque cone (see :func:`allocate`)."""
        p = self.params
        return allocate(p.l, p.mu_eff, p.preload, p.tau_max,
                        math.sin(th1), math.cos(th1), math.sin(th1 + th2), math.cos(th1 + th2),
                        fx_wanted)

    def max_contact_fx(self, th1: float, sign: float) -> float:
        """Largest |f_x| in direction ``sign`` that allocate_contact_force realises
        without saturation on S1 at theta1 (a lower bound on what physics allows)."""
        p = self.params
        return max_contact_fx_of(p.l, p.mu_eff, p.preload, p.tau_max, th1, sign)

    def accel_bounds(self, s: float, mass: float) -> tuple[float, float]:
        """Exact friction-cone/torque bounds (u_min, u_max) on d2(delta)/dt2
        (ERRATA Sec. 5, eq. 95-97 solved in closed form).

        s = shoulder position relative to the contact point (= -2 l cos th1),
        S = sqrt(4 l^2 - s^2). For s > 0: u_max = (tau/m) min(3/S, mu/s) and
        u_min = -(tau/m) (2 mu/(s + mu S) if s <= mu S else mu/s); mirrored for s < 0.
        Singular at s = 0 and |s| -> 2 l.
        """
        p = self.params
        l, mu, k = p.l, p.mu, p.tau_max / mass
        if s == 0.0:
            raise ValueError("accel_bounds is singular at s = 0 (foot under the shoulder)")
        if abs(s) >= 2.0 * l:
            raise ValueError(f"accel_bounds needs |s| < 2 l, got s = {s}")

        def pos(sv: float) -> tuple[float, float]:
            big_s = math.sqrt(4.0 * l * l - sv * sv)
            umax = k * min(3.0 / big_s, mu / sv)
            umin = -k * (2.0 * mu / (sv + mu * big_s) if sv <= mu * big_s else mu / sv)
            return umin, umax

        if s > 0:
            return pos(s)
        umin_m, umax_m = pos(-s)
        return -umax_m, -umin_m
