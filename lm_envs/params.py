"""Physical and simulation parameters (SI units throughout: m, kg, s, rad, N, N*m).

The defaults are the paper's Table 1 (l = 1 m, m0 = 2 kg, tau_max = 1 N*m,
mu = 1/2, m_xi = 8 kg, m_alpha = 4 kg) plus the choices the paper leaves open
(link masses, foot radius, rates, brake force, controller gains), each documented
here and in ``docs/decisions/005-physics-choices.md``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping


@dataclass(frozen=True)
class RobotParams:
    """All parameters of the robots, their physics and their low-level controller.

    Paper (Table 1)
        l: link length [m] (both links).
        m0: mass of R1's sliding base and of R2's sliding platform [kg].
        m_xi, m_alpha: R3's base and platform masses [kg].
        tau_max: joint torque limit [N*m], enforced at every physics substep.
        mu: Coulomb friction coefficient between foot and surface.

    Physics model (the paper's links are massless; Pymunk needs positive masses)
        link_mass: mass of each link [kg]. 0.02 kg keeps the link inertia terms
            below ~3 % of tau_max at the accelerations the controller uses.
        foot_radius: radius r of the foot disc [m]. The contact surface lies one
            foot radius below the shoulder line, so the foot *centre* is on the
            paper's contact line y = 0 exactly when theta2 = -2 theta1. The disc
            turns with link 2 and so rolls: the leaf gains a term r * d(theta1)
            (``RobotModel.leaf_rate``), 0.6 % of the paper's field at theta1 = 1.
        gravity: vertical gravity [m/s^2], default 0: the grooves carry the weight
            of base and platform, and the links' weight is what the paper neglects.
            A non-zero value is compensated in the contact controller (the motors
            of the free phases absorb it).
        physics_hz, control_hz: Pymunk step rate and env step rate; physics_hz
            must be an integer multiple of control_hz.
        iterations: Pymunk solver iterations.
        brake_force: maximum force of a slider brake [N] (finite: a brake can slip).
        stabiliser: R1/R2 only: brake the base/platform whenever the foot is off the
            surface (paper footnote 3). R3 always uses the paper's switch u_d.
        platform_length: length of the sliding platform [m].

    Low-level controller
        u_max: maximum commanded joint rate [rad/s]; actions are scaled by it.
        clearance: foot height kept in FREE [m].
        cone_margin: fraction of the friction cone kept in reserve: the controller
            asks for |f_x| <= (1 - cone_margin) * mu * f_y.
        preload: normal force always pressed in contact [N].
        k_vel: gain of the contact velocity loop [1/s].
        lift_speed: foot speed of lift-off and touch-down [m/s].
        fold_guard: smallest horizontal foot-to-shoulder offset [m] a contact
            stroke may reach. At the fold (theta1 = pi/2, foot under the shoulder)
            the contact normal force has no lever and Pymunk cannot hold the foot:
            crossing it in contact slips by 4-350 mm (docs/decisions/006-mode-semantics-and-guards.md). The
            contact controller brakes so that |offset| stays >= fold_guard.
        edge_guard: smallest distance [rad] of theta1 from 0 and pi in a contact
            stroke. Toward theta1 = 0 or pi the arm lies stretched on the surface:
            the torque cone closes (saturation), the foot slips (6-19 mm in one step
            at theta1 > pi - 0.15 and 0.5-1 rad/s) and past pi the links would pass
            below the surface, out of C_free. The contact controller brakes so that
            theta1 stays inside [edge_guard, pi - edge_guard].
    """

    l: float = 1.0
    m0: float = 2.0
    m_xi: float = 8.0
    m_alpha: float = 4.0
    tau_max: float = 1.0
    mu: float = 0.5

    link_mass: float = 0.02
    foot_radius: float = 0.01
    gravity: float = 0.0
    physics_hz: int = 240
    control_hz: int = 10
    iterations: int = 20
    brake_force: float = 50.0
    stabiliser: bool = True
    platform_length: float = 60.0

    u_max: float = 2.0
    clearance: float = 0.02
    cone_margin: float = 0.2
    preload: float = 0.1
    k_vel: float = 10.0
    lift_speed: float = 0.25
    fold_guard: float = 0.3
    edge_guard: float = 0.3

    def __post_init__(self) -> None:
        def number(name: str) -> float:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"RobotParams.{name} must be a finite number, got {value!r}")
            return float(value)

        positive = ["l", "m0", "m_xi", "m_alpha", "tau_max", "mu", "link_mass",
                    "foot_radius", "brake_force", "platform_length", "u_max",
                    "clearance", "k_vel", "lift_speed", "fold_guard", "edge_guard"]
        for name in positive:
            if not number(name) > 0:
                raise ValueError(f"RobotParams.{name} must be > 0, got {getattr(self, name)!r}")
        if not (0.0 <= number("cone_margin") < 1.0):
            raise ValueError(f"RobotParams.cone_margin must be in [0, 1), got {self.cone_margin!r}")
        if not number("preload") >= 0:
            raise ValueError(f"RobotParams.preload must be >= 0, got {self.preload!r}")
        number("gravity")
        for name in ("physics_hz", "control_hz", "iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"RobotParams.{name} must be a positive int, got {value!r}")
        if not isinstance(self.stabiliser, bool):
            raise ValueError(f"RobotParams.stabiliser must be True or False, got {self.stabiliser!r}")
        if self.physics_hz % self.control_hz:
            raise ValueError(
                f"physics_hz ({self.physics_hz}) must be a multiple of control_hz ({self.control_hz})")
        self._check_geometry()

    def _check_geometry(self) -> None:
        """Cross-field consistency: the guards, radii and lengths must leave the arm
        somewhere to make a contact stroke, reach its clearance and stay on the platform."""
        l = self.l
        if self.edge_guard >= 0.5 * math.pi:
            raise ValueError(f"RobotParams.edge_guard must be < pi/2 (theta1 stays in [edge_guard, "
                             f"pi - edge_guard]), got {self.edge_guard!r}")
        reach = 2.0 * l * math.cos(self.edge_guard)
        if self.fold_guard >= reach:
            raise ValueError(
                f"RobotParams.fold_guard ({self.fold_guard} m) must be < 2 l cos(edge_guard) = {reach:.4g} m "
                f"(l = {l} m): contact strokes live where the foot is between fold_guard and that far from "
                f"the shoulder; scale fold_guard with l (the default 0.3 m is 0.15 l)")
        for name in ("clearance", "foot_radius"):
            if getattr(self, name) >= 0.5 * l:
                raise ValueError(f"RobotParams.{name} ({getattr(self, name)} m) must be < l / 2 = {0.5 * l:.4g} m")
        if self.platform_length <= 4.0 * l:
            raise ValueError(f"RobotParams.platform_length ({self.platform_length} m) must exceed the arm's "
                             f"span 4 l = {4.0 * l:.4g} m")

    @property
    def dt(self) -> float:
        """Physics substep [s]."""
        return 1.0 / self.physics_hz

    @property
    def control_dt(self) -> float:
        """Env step [s]."""
        return 1.0 / self.control_hz

    @property
    def mu_eff(self) -> float:
        """The friction coefficient the controller and the planners allocate with:
        (1 - cone_margin) * mu (the cone's reserve kept)."""
        return (1.0 - self.cone_margin) * self.mu

    @property
    def substeps(self) -> int:
        """Physics substeps per env step."""
        return self.physics_hz // self.control_hz

    @classmethod
    def from_any(cls, value: "RobotParams | Mapping[str, Any] | None") -> "RobotParams":
        """Accept a RobotParams, a dict of overrides, or None (defaults)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, Mapping):
            names = {f.name for f in dataclasses.fields(cls)}
            unknown = sorted(set(value) - names)
            if unknown:
                raise ValueError(f"unknown RobotParams field(s) {unknown}; valid: {sorted(names)}")
            return cls(**dict(value))
        raise ValueError(f"params must be a RobotParams, a dict or None, got {type(value).__name__}")
