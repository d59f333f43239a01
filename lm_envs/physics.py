"""One Pymunk builder for R1, R2 and R3.

Bodies (all dynamic bodies have infinite moment where they may not rotate):

* base: the shoulder, a dynamic body of mass m0 (R1) or m_xi (R3) on a
  frictionless horizontal groove at y = 0; R2's shoulder is the static body.
* link1, link2: thin rods of mass ``link_mass`` and length l joined by pivots;
  the foot is a disc of radius ``foot_radius`` at the end of link 2. Only the foot
  has a collision shape (the paper ignores self-collision).
* surface: R1 the static ground, R2/R3 a dynamic platform of mass m0 / m_alpha on
  a frictionless groove. Its top lies at y = -foot_radius so that the foot centre
  is on the contact line y = 0 exactly on S1. Foot friction mu, surface friction 1
  (Pymunk multiplies them), no restitution.
* brakes: a PivotJoint from the static body to each slider with a finite
  ``max_force`` (``brake_force`` when engaged, 0 when released).
* motors: SimpleMotor per joint, used only by the velocity-servo phases
  (free motion, lift-off, touch-down) with ``max_force = tau_max``; disabled
  (max_force 0) in contact, where the controller applies explicit torques.

A scene is always built fresh from a state dict; the same state gives a
bit-identical rollout (Pymunk copies are not used). :meth:`Scene.snapshot` and
:meth:`Scene.restore` carry everything the next substep depends on beyond that
dict: the bodies' exact floats, the brakes, and Chipmunk's solver caches
(constraint and contact impulses, the previous time step, contact pairs that are
still cached after a separation; see :mod:`lm_envs._chipmunk`). A restored scene
continues the snapshotted one bit for bit.
"""
from __future__ import annotations

import math
from typing import Any

import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _cp

from lm_envs import _chipmunk
from lm_envs.obstacles import LINK_RADIUS
from lm_envs.params import RobotParams
from lm_envs.robot import RAIL_HALF_LENGTH, RobotModel, wrap_angle

FOOT_CATEGORY = 0b01
SURFACE_CATEGORY = 0b10
LINK_CATEGORY = 0b100         # link segments: only built with obstacles, collide with nothing else
OBSTACLE_CATEGORY = 0b1000
OBSTACLE_TYPE = 1             # collision type of the obstacle circles (their contact counter)
GROOVE_HALF_LENGTH = RAIL_HALF_LENGTH
PLATFORM_THICKNESS = 0.1
COLLISION_SLOP = 1e-4         # [m] Chipmunk's allowed penetration: contacts shallower get no push-out bias
COLLISION_PERSISTENCE = 3     # substeps Chipmunk keeps a separated pair's arbiter cached (its default)
MAX_CONTACTS = 2              # contact points per arbiter (Chipmunk's CP_MAX_CONTACTS_PER_ARBITER)
BROAD_PHASE_CELL = 2.0        # [m] spatial-hash cell of scenes with obstacles (links are 1 m) ...
BROAD_PHASE_BUCKETS = 101     # ... and its buckets, cleared every substep: more cost more. Against the
                              # tree: 0.98 (R1) / 0.93 (R3) of its torque-control steps/s (measured)
ARBITER_NORMAL = 1            # Chipmunk's CP_ARBITER_STATE_NORMAL (FIRST_COLLISION is 0)


class Fast:
    """Chipmunk's C entry points, as Pymunk itself calls them, for the substep loop.

    Pymunk's Python wrappers (``Space.step`` bookkeeping for deferred adds and
    post-step callbacks, attribute guards) cost more than the physics of this
    small scene. The substep loop uses none of that bookkeeping, so it calls the
    same C functions directly; ``tests/test_physics.py`` checks that this is
    bit-identical to the public API. Pinned to pymunk >= 7, < 8.
    """

    step = _cp.cpSpaceStep
    angle = _cp.cpBodyGetAngle
    angular_velocity = _cp.cpBodyGetAngularVelocity
    velocity = _cp.cpBodyGetVelocity
    set_torque = _cp.cpBodySetTorque
    set_rate = _cp.cpSimpleMotorSetRate
    impulse = _cp.cpConstraintGetImpulse


def _pair_key(names: dict, a: Any, b: Any) -> tuple[str, str] | None:
    """Order-independent name of a contact pair of named shapes (None otherwise)."""
    if a not in names or b not in names:
        return None
    return tuple(sorted((names[a], names[b])))


def _track_separation(store: dict, names: dict) -> Any:
    """A separate callback that keeps the last separated arbiter of each named pair:
    Chipmunk caches it for collisionPersistence substeps, and a touch within them
    reuses its impulses (so a snapshot must carry it)."""
    def separate(arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        key = _pair_key(names, *arbiter.shapes)
        if key is not None:
            store[key] = arbiter._arbiter
    return separate


def _replay_cache(cached: dict, names: dict, stamp0: int, persistence: int, space: pymunk.Space) -> Any:
    """The pre-solve callback that makes a restored scene's new arbiters what the
    snapshotted scene's cache would have given them (cpArbiterUpdate and
    cpSpaceArbiterSetFilter): substep j after the snapshot finds a pair's arbiter
    still cached iff age + j - 1 < persistence; then matching contacts (same hash)
    take its impulses, and it counts as a continuing contact (NORMAL) iff it was
    used in the last substep (age 0) and j = 1. Removes itself once every pair
    is done or expired."""
    def pre_solve(arbiter: pymunk.Arbiter, sp: pymunk.Space, data: Any) -> None:
        arb = arbiter._arbiter
        j = int(_chipmunk.space_head(sp).stamp) - stamp0
        entry = cached.pop(_pair_key(names, *arbiter.shapes), None)
        if entry is not None:
            age, state, contacts = entry
            if age + j - 1 < persistence:
                for i in range(arb.count):
                    con = arb.contacts[i]
                    for h, jn, jt in contacts:
                        if int(con.hash) == h:
                            con.jnAcc, con.jtAcc = jn, jt
                if age == 0 and j == 1:
                    arb.state = ARBITER_NORMAL
        expired = [k for k, (age, _, _) in cached.items() if age + j >= persistence]
        for k in expired:
            cached.pop(k)
        if not cached:
            sp.on_collision(None, None, pre_solve=pymunk.empty_callback)
    return pre_solve


def constraint_sizes(model: RobotModel) -> dict[str, int]:
    """The constraints a scene of ``model`` has, by name, with the size of their
    accumulated impulse (2 for pivots and grooves, 1 for motors): the keys and
    lengths of ``Scene.snapshot()["impulses"]``."""
    out = {"base_groove": 2} if model.has_base else {}
    out.update(shoulder=2, elbow=2, motor1=1, motor2=1)
    if model.has_platform:
        out["platform_groove"] = 2
    out.update({name: 2 for name in brake_names(model)})
    return out


def brake_names(model: RobotModel) -> tuple[str, ...]:
    """The brakes of a scene of ``model`` (``Scene.snapshot()["brakes"]``'s keys)."""
    return (("base_brake",) if model.has_base else ()) + (("platform_brake",) if model.has_platform else ())


def rail_heights(model: RobotModel) -> dict[str, float]:
    """The groove height [m] of each slider body (the y its groove and brake hold)."""
    out = {"base": 0.0} if model.has_base else {}
    if model.has_platform:
        out["platform"] = -model.params.foot_radius - 0.5 * PLATFORM_THICKNESS
    return out


def contact_pairs(n_obstacles: int) -> set[tuple[str, str]]:
    """The shape pairs that can touch in a scene with ``n_obstacles`` circles (sorted
    name pairs, as ``Scene.snapshot()["arbiters"]`` names them)."""
    pairs = {("foot", "surface")}
    for i in range(n_obstacles):
        pairs |= {tuple(sorted((shape, f"obstacle{i}"))) for shape in ("foot", "link1", "link2")}
    return pairs


class Scene:
    """A Pymunk space holding one robot, built from a state dictionary.

    ``obstacles``: static circles (x, y, r) [m] (validated by
    :func:`lm_envs.obstacles.check_obstacles`). With any, the links get collision
    segments of radius ``LINK_RADIUS`` and the foot collides with the circles too;
    ``obstacle_contacts`` counts the substeps with a robot-obstacle contact. Without
    obstacles the scene is exactly the obstacle-free one (no extra shapes).
    """

    def __init__(self, model: RobotModel, state: dict[str, Any], obstacles: tuple = ()):
        # the order of the bodies, shapes and constraints added is part of the rollout:
        # Chipmunk solves them in that order, so the steps below keep it
        self.model = model
        self.space = space = self._new_space(model.params, bool(obstacles))
        xi = float(state.get("xi", 0.0)) if model.has_base else 0.0
        alpha = float(state.get("alpha", 0.0)) if model.has_platform else 0.0
        xi_dot = float(state.get("xi_dot", 0.0)) if model.has_base else 0.0
        alpha_dot = float(state.get("alpha_dot", 0.0)) if model.has_platform else 0.0
        self._add_base(xi, xi_dot)
        self._add_links(xi, xi_dot, state)
        self._add_motors()
        shape = self._add_surface(alpha, alpha_dot)
        self._add_brakes()
        self.shape_names = {self.foot: "foot", shape: "surface"}
        self.obstacles = tuple(obstacles)
        self.obstacle_contacts = 0
        if self.obstacles:
            self._add_obstacles(model.params.l)
        # contact pairs that separated but that Chipmunk still caches (see snapshot)
        self._separated: dict[tuple[str, str], Any] = {}
        self._pending: dict[tuple[str, str], tuple] = {}     # restored pairs not yet touched again (restore)
        self._pending_stamp = 0
        space.on_collision(None, None, separate=_track_separation(self._separated, self.shape_names))
        anchors = state.get("brake_anchors") or {}
        self.set_brakes(bool(state.get("base_braked", False)),
                        bool(state.get("platform_braked", False)), anchors)
        # raw handles for the substep loop (see Fast)
        self.c_space = space._space
        self.c_link1, self.c_link2 = self.link1._body, self.link2._body
        self.c_base = self.base._body if model.has_base else None
        self.c_platform = self.platform._body if self.platform is not None else None
        self.c_motor1, self.c_motor2 = self.motor1._constraint, self.motor2._constraint

    @staticmethod
    def _new_space(p: RobotParams, obstacles: bool) -> pymunk.Space:
        space = pymunk.Space()
        space.iterations = p.iterations
        space.gravity = (0.0, -p.gravity)
        space.collision_slop = COLLISION_SLOP
        space.collision_persistence = COLLISION_PERSISTENCE
        space.damping = 1.0
        if obstacles:
            # with circles two contact pairs can touch in one substep, and Chipmunk solves
            # them in its broad phase's order: a spatial hash's order is a function of the
            # shapes' positions, a bounding-box tree's of its whole history, so only the
            # hash lets a rebuilt scene (set_state, copies) continue bit for bit
            space.use_spatial_hash(BROAD_PHASE_CELL, BROAD_PHASE_BUCKETS)
        return space

    def _add_base(self, xi: float, xi_dot: float) -> None:
        """The base (shoulder) on its groove, or the static body (R2's fixed shoulder)."""
        space, static = self.space, self.space.static_body
        if self.model.has_base:
            base = pymunk.Body(self.model.base_mass, math.inf)
            base.position = (xi, 0.0)
            base.velocity = (xi_dot, 0.0)
            groove = pymunk.GrooveJoint(static, base, (-GROOVE_HALF_LENGTH, 0.0),
                                        (GROOVE_HALF_LENGTH, 0.0), (0.0, 0.0))
            space.add(base, groove)
            self.constraints = {"base_groove": groove}
        else:
            base = static
            self.constraints = {}
        self.base = base

    def _add_links(self, xi: float, xi_dot: float, state: dict[str, Any]) -> None:
        """The two links (uniform rods) at the state's angles and rates, their pivots and the foot."""
        p = self.model.params
        l, r = p.l, p.foot_radius
        th1, th2 = float(state["theta1"]), float(state["theta2"])
        w1 = float(state.get("theta1_dot", 0.0))
        w12 = w1 + float(state.get("theta2_dot", 0.0))
        m = p.link_mass
        inertia = m * l * l / 12.0
        link1 = pymunk.Body(m, inertia)
        link2 = pymunk.Body(m, inertia)
        c1, s1 = math.cos(th1), math.sin(th1)
        c12, s12 = math.cos(th1 + th2), math.sin(th1 + th2)
        link1.position = (xi + 0.5 * l * c1, 0.5 * l * s1)
        link1.angle = th1
        link1.velocity = (xi_dot - 0.5 * l * s1 * w1, 0.5 * l * c1 * w1)
        link1.angular_velocity = w1
        ex, ey = xi + l * c1, l * s1
        evx, evy = xi_dot - l * s1 * w1, l * c1 * w1
        link2.position = (ex + 0.5 * l * c12, ey + 0.5 * l * s12)
        link2.angle = th1 + th2
        link2.velocity = (evx - 0.5 * l * s12 * w12, evy + 0.5 * l * c12 * w12)
        link2.angular_velocity = w12
        shoulder = pymunk.PivotJoint(self.base, link1, (0.0, 0.0), (-0.5 * l, 0.0))
        elbow = pymunk.PivotJoint(link1, link2, (0.5 * l, 0.0), (-0.5 * l, 0.0))
        foot = pymunk.Circle(link2, r, (0.5 * l, 0.0))
        foot.friction = p.mu
        foot.elasticity = 0.0
        foot.filter = pymunk.ShapeFilter(categories=FOOT_CATEGORY, mask=SURFACE_CATEGORY)
        self.space.add(link1, link2, shoulder, elbow, foot)
        self.link1, self.link2, self.foot = link1, link2, foot
        self.constraints.update(shoulder=shoulder, elbow=elbow)

    def _add_motors(self) -> None:
        """The joints' velocity servos of the free phases (off: max_force 0)."""
        self.motor1 = pymunk.SimpleMotor(self.base, self.link1, 0.0)
        self.motor2 = pymunk.SimpleMotor(self.link1, self.link2, 0.0)
        for mot in (self.motor1, self.motor2):
            mot.max_force = 0.0
            self.space.add(mot)
        self.constraints.update(motor1=self.motor1, motor2=self.motor2)

    def _add_surface(self, alpha: float, alpha_dot: float) -> Any:
        """The contact surface: the platform on its groove (R2, R3) or the ground (R1)."""
        p, space, static = self.model.params, self.space, self.space.static_body
        if self.model.has_platform:
            plat = pymunk.Body(self.model.platform_mass, math.inf)
            yc = rail_heights(self.model)["platform"]
            plat.position = (alpha, yc)
            plat.velocity = (alpha_dot, 0.0)
            shape = pymunk.Poly.create_box(plat, (p.platform_length, PLATFORM_THICKNESS))
            groove = pymunk.GrooveJoint(static, plat, (-GROOVE_HALF_LENGTH, yc),
                                        (GROOVE_HALF_LENGTH, yc), (0.0, 0.0))
            space.add(plat, shape, groove)
            self.platform = plat
            self.constraints["platform_groove"] = groove
        else:
            r = p.foot_radius
            shape = pymunk.Segment(static, (-GROOVE_HALF_LENGTH, -r), (GROOVE_HALF_LENGTH, -r), 0.0)
            space.add(shape)
            self.platform = None
        shape.friction = 1.0
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=SURFACE_CATEGORY, mask=FOOT_CATEGORY)
        self.surface_shape = shape
        return shape

    def _add_brakes(self) -> None:
        model = self.model
        self.base_brake = self._make_brake(self.base) if model.has_base else None
        self.platform_brake = self._make_brake(self.platform) if model.has_platform else None
        for name, brake in (("base_brake", self.base_brake), ("platform_brake", self.platform_brake)):
            if brake is not None:
                self.constraints[name] = brake
        self.bodies = {name: body for name, body in (("base", self.base if model.has_base else None),
                                                     ("link1", self.link1), ("link2", self.link2),
                                                     ("platform", self.platform))
                       if body is not None}

    def _add_obstacles(self, l: float) -> None:
        """Static obstacle circles, collision segments on the links, and the contact counter."""
        space = self.space
        mask = FOOT_CATEGORY | LINK_CATEGORY
        for i, (x, y, r) in enumerate(self.obstacles):
            c = pymunk.Circle(space.static_body, r, (x, y))
            c.friction, c.elasticity, c.collision_type = 0.0, 0.0, OBSTACLE_TYPE
            c.filter = pymunk.ShapeFilter(categories=OBSTACLE_CATEGORY, mask=mask)
            space.add(c)
            self.shape_names[c] = f"obstacle{i}"
        for name, body in (("link1", self.link1), ("link2", self.link2)):
            seg = pymunk.Segment(body, (-0.5 * l, 0.0), (0.5 * l, 0.0), LINK_RADIUS)
            seg.friction, seg.elasticity = 0.0, 0.0
            seg.filter = pymunk.ShapeFilter(categories=LINK_CATEGORY, mask=OBSTACLE_CATEGORY)
            space.add(seg)
            self.shape_names[seg] = name
        self.foot.filter = pymunk.ShapeFilter(categories=FOOT_CATEGORY, mask=SURFACE_CATEGORY | OBSTACLE_CATEGORY)

        def touched(arbiter: pymunk.Arbiter, sp: pymunk.Space, data: Any) -> None:
            self.obstacle_contacts += 1
        space.on_collision(OBSTACLE_TYPE, None, pre_solve=touched)

    def dispose(self) -> None:
        """Unlink every body, shape and constraint at the C level, the static body too.

        Pymunk's space finaliser (``spacefree``) lists what is still in the C space
        through Python callbacks, with the space locked, then removes each item.
        Python code there can start a GC pass whose finalisers touch the same space:
        freeing a body of a locked space aborts Chipmunk (``!space->locked``, seen
        once in ~10^4 resets), and freeing a listed body before its removal leaves
        a dangling pointer whose removal segfaults in cpSpaceRemoveBody (seen once in
        PPO training, after ``space.bodies`` was already emptied here: the static
        body, which Pymunk adds at the C level only, was still in the space).
        Leaving the C space empty gives ``spacefree`` nothing to iterate, so no
        Python code runs inside it. Called by the env before it drops a scene.
        """
        space = self.space
        space.on_collision(None, None, pre_solve=pymunk.empty_callback, separate=pymunk.empty_callback)
        if self.obstacles:
            space.on_collision(OBSTACLE_TYPE, None, pre_solve=pymunk.empty_callback)
        space.remove(*space.constraints)
        space.remove(*space.shapes)
        space.remove(*space.bodies)
        static = space.static_body._body
        if _cp.cpBodyGetSpace(static) != _ffi.NULL:
            _cp.cpSpaceRemoveBody(space._space, static)

    # --------------------------------------------------------------- snapshots
    def _pair(self, arb) -> tuple[str, str] | None:
        return _pair_key(self.shape_names, pymunk.Shape._from_cp_shape(arb.a), pymunk.Shape._from_cp_shape(arb.b))

    def snapshot(self) -> dict[str, Any]:
        """Everything the next substep depends on beyond the named state, as plain
        floats and ints: bodies (x, y, angle, vx, vy, w and the contact solver's
        pseudo-velocities v_bias, w_bias), constraint impulses,
        motor rates, brakes (engaged, anchor), Chipmunk's previous time step and
        the contact pairs it caches (age in substeps, state, per-contact impulses)."""
        _chipmunk.check_layout()
        head = _chipmunk.space_head(self.space)
        arbiters = {}
        live = []
        self.link2.each_arbiter(lambda arb: live.append(arb._arbiter))
        if self.obstacles:
            self.link1.each_arbiter(lambda arb: live.append(arb._arbiter))
        candidates = live + [a for a in self._separated.values()]
        for arb in candidates:
            age = head.stamp - arb.stamp
            pair = self._pair(arb)
            if pair is None or age >= head.collisionPersistence or pair in arbiters:
                continue
            contacts = [(int(arb.contacts[i].hash), arb.contacts[i].jnAcc, arb.contacts[i].jtAcc)
                        for i in range(arb.count)]
            arbiters[pair] = {"age": int(age), "state": int(arb.state), "contacts": contacts}
        # pairs a restore handed over that have not touched again since (still cached in
        # the scene the snapshot came from): aged by the substeps stepped since the restore
        for pair, (age, st, contacts) in self._pending.items():
            age_now = age + int(head.stamp) - self._pending_stamp
            if pair not in arbiters and age_now < head.collisionPersistence:
                arbiters[pair] = {"age": int(age_now), "state": int(st), "contacts": list(contacts)}
        return {
            "bodies": {k: (b.position.x, b.position.y, b.angle, b.velocity.x, b.velocity.y, b.angular_velocity)
                       + _chipmunk.get_bias(b) for k, b in self.bodies.items()},
            "impulses": {k: _chipmunk.get_jacc(c) for k, c in self.constraints.items()},
            "motor_rates": (self.motor1.rate, self.motor2.rate),
            "brakes": {k: (bool(getattr(self, k + "d")), tuple(getattr(self, k).anchor_a))
                       for k in ("base_brake", "platform_brake") if getattr(self, k) is not None},
            "dt": head.curr_dt,
            "arbiters": [(a, b, v["age"], v["state"], v["contacts"]) for (a, b), v in arbiters.items()],
        }

    def restore(self, snap: dict[str, Any]) -> None:
        """Overwrite this (fresh) scene with a :meth:`snapshot` of a scene of the same
        robot and parameters, so that it continues that scene bit for bit."""
        _chipmunk.check_layout()
        for k, (x, y, a, vx, vy, w, bx, by, bw) in snap["bodies"].items():
            body = self.bodies[k]
            body.angle = a
            body.position = (x, y)
            body.velocity = (vx, vy)
            body.angular_velocity = w
            _chipmunk.set_bias(body, (bx, by, bw))
        for k, j in snap["impulses"].items():
            _chipmunk.set_jacc(self.constraints[k], j)
        self.motor1.rate, self.motor2.rate = snap["motor_rates"]
        for k, (engaged, anchor) in snap["brakes"].items():
            brake = getattr(self, k)
            brake.anchor_a = anchor
            brake.max_force = self.model.params.brake_force if engaged else 0.0
            setattr(self, k + "d", bool(engaged))
        head = _chipmunk.space_head(self.space)
        head.curr_dt = snap["dt"]
        cached = {tuple(sorted((a, b))): (age, state, contacts) for a, b, age, state, contacts in snap["arbiters"]}
        self._pending, self._pending_stamp = cached, int(head.stamp)
        if cached:
            # a fresh space has no arbiters: the first collision of each pair recreates
            # one, and this one-shot pre-solve gives it what Chipmunk's cache would have
            self.space.on_collision(None, None, pre_solve=_replay_cache(
                cached, self.shape_names, head.stamp, int(head.collisionPersistence), self.space))

    # ------------------------------------------------------------------ brakes
    def _make_brake(self, body: pymunk.Body) -> pymunk.PivotJoint:
        brake = pymunk.PivotJoint(self.space.static_body, body, tuple(body.position), (0.0, 0.0))
        brake.max_force = 0.0
        self.space.add(brake)
        return brake

    def set_brakes(self, base_braked: bool, platform_braked: bool,
                   anchors: dict[str, float] | None = None) -> None:
        """Engage/release the brakes; a newly engaged brake holds the current position."""
        anchors = anchors or {}
        f = self.model.params.brake_force
        for brake, body, braked, key, attr in (
                (self.base_brake, self.base, base_braked, "xi", "base_braked"),
                (self.platform_brake, self.platform, platform_braked, "alpha", "platform_braked")):
            if brake is None:
                setattr(self, attr, False)
                continue
            was = getattr(self, attr, None)
            if braked and (was is not True or key in anchors):
                x = anchors.get(key, body.position.x)
                brake.anchor_a = (x, body.position.y)
            brake.max_force = f if braked else 0.0
            setattr(self, attr, braked)

    def brake_anchors(self) -> dict[str, float]:
        out = {}
        if self.base_brake is not None and self.base_braked:
            out["xi"] = float(self.base_brake.anchor_a.x)
        if self.platform_brake is not None and self.platform_braked:
            out["alpha"] = float(self.platform_brake.anchor_a.x)
        return out

    # ------------------------------------------------------------------- state
    def read(self) -> dict[str, float]:
        """Positions and velocities with the paper's names."""
        l1, l2 = self.link1, self.link2
        th1 = l1.angle
        out = {
            "xi": self.base.position.x if self.model.has_base else 0.0,
            "xi_dot": self.base.velocity.x if self.model.has_base else 0.0,
            "alpha": self.platform.position.x if self.platform is not None else 0.0,
            "alpha_dot": self.platform.velocity.x if self.platform is not None else 0.0,
            "theta1": wrap_angle(th1),
            "theta2": wrap_angle(l2.angle - th1),
            "theta1_dot": l1.angular_velocity,
            "theta2_dot": l2.angular_velocity - l1.angular_velocity,
        }
        return out

    def contact(self) -> tuple[bool, float, float]:
        """(touching, f_t, f_n): the force of the surface ON the foot from the last
        substep's contact impulses, in the surface's tangent/normal frame (+y up)."""
        fx = fy = 0.0
        touching = False
        inv_dt = float(self.model.params.physics_hz)
        foot, surface = self.foot, self.surface_shape

        def visit(arb: pymunk.Arbiter) -> None:
            nonlocal fx, fy, touching
            a, b = arb.shapes
            if foot not in (a, b) or surface not in (a, b):
                return
            touching = True
            imp = arb.total_impulse
            sign = 1.0 if a is foot else -1.0
            fx += sign * imp.x * inv_dt
            fy += sign * imp.y * inv_dt

        self.link2.each_arbiter(visit)
        return touching, fx, fy
