"""Chipmunk's solver caches, read and written for exact state snapshots.

A Chipmunk step depends on more than the bodies' positions and velocities:
position integration adds the contact solver's pseudo-velocities (``v_bias``,
``w_bias``) of the previous step, the solver warm-starts from the previous step's accumulated impulses (``jAcc`` of
every constraint, ``jnAcc``/``jtAcc`` of every contact), scaled by
``dt / prev_dt`` (``cpSpace.curr_dt``), and a contact pair's arbiter stays cached
for ``collisionPersistence`` steps after the shapes separate. A scene rebuilt
from positions and velocities alone starts cold and its rollout drifts from the
original within a few steps (Bullet's saveState, DART's state vector and ALE's
cloneState met the same cause; Rapier serialises its contact caches).

Pymunk declares ``cpArbiter`` and ``cpContact`` to cffi but keeps ``cpSpace`` and
the constraint structs opaque. This module declares the leading fields of
those structs exactly as Chipmunk (Munk2D, pymunk 7.x: ``chipmunk_structs.h``)
lays them out and lets cffi compute the offsets for this platform's ABI.
:func:`check_layout` verifies every offset once, on a probe space, against
pymunk's public getters (anchor, rate, impulse, current time step) and raises
a clear error if a pymunk build differs; ``tests/test_env_api.py`` checks the
continuation it makes possible bit for bit.
"""
from __future__ import annotations

import math

import cffi
import pymunk
from pymunk._chipmunk import ffi as _pffi

_ffi = cffi.FFI()
_ffi.cdef("""
typedef struct { double x, y; } Vect;
typedef struct { double a, b, c, d; } Mat2x2;
typedef struct {
    void *klass; void *space; void *a; void *b; void *next_a; void *next_b;
    double maxForce; double errorBias; double maxBias;
    unsigned char collideBodies;
    void *preSolve; void *postSolve; void *userData;
} Constraint;
typedef struct { Constraint constraint; Vect anchorA, anchorB; Vect r1, r2; Mat2x2 k; Vect jAcc; Vect bias; } PivotJoint;
typedef struct { Constraint constraint; Vect grv_n, grv_a, grv_b; Vect anchorB; Vect grv_tn; double clamp;
                 Vect r1, r2; Mat2x2 k; Vect jAcc; Vect bias; } GrooveJoint;
typedef struct { Constraint constraint; double rate; double iSum; double jAcc; } SimpleMotor;
typedef struct {
    void *velocity_func; void *position_func;
    double m, m_inv, i, i_inv; Vect cog; Vect p, v, f; double a, w, t;
    double transform[6]; void *userData;
    Vect v_bias; double w_bias;
    void *space; void *shapeList; void *arbiterList; void *constraintList;
} Body;
typedef struct {
    int iterations; Vect gravity; double damping; double idleSpeedThreshold; double sleepTimeThreshold;
    double collisionSlop; double collisionBias; unsigned int collisionPersistence;
    void *userData; unsigned int stamp; double curr_dt;
} SpaceHead;
""")

_STRUCTS = {pymunk.PivotJoint: "PivotJoint *", pymunk.GrooveJoint: "GrooveJoint *",
            pymunk.SimpleMotor: "SimpleMotor *"}
_checked = False


def _cast(kind: str, handle) -> object:
    return _ffi.cast(kind, int(_pffi.cast("uintptr_t", handle)))


def space_head(space: pymunk.Space):
    """The leading fields of ``cpSpace`` (stamp, curr_dt, collisionPersistence)."""
    return _cast("SpaceHead *", space._space)


def body_struct(body: pymunk.Body):
    """The ``cpBody`` of a body (for its pseudo-velocities v_bias, w_bias)."""
    return _cast("Body *", body._body)


def get_bias(body: pymunk.Body) -> tuple[float, float, float]:
    b = body_struct(body)
    return b.v_bias.x, b.v_bias.y, b.w_bias


def set_bias(body: pymunk.Body, value) -> None:
    b = body_struct(body)
    b.v_bias.x, b.v_bias.y, b.w_bias = value


def constraint_struct(constraint: pymunk.Constraint):
    """The Chipmunk struct of a PivotJoint, GrooveJoint or SimpleMotor."""
    return _cast(_STRUCTS[type(constraint)], constraint._constraint)


def get_jacc(constraint: pymunk.Constraint) -> tuple[float, ...]:
    """The constraint's accumulated impulse (its warm-start value)."""
    j = constraint_struct(constraint).jAcc
    return (j,) if isinstance(j, float) else (j.x, j.y)


def set_jacc(constraint: pymunk.Constraint, value) -> None:
    s = constraint_struct(constraint)
    if isinstance(s.jAcc, float):
        s.jAcc = value[0]
    else:
        s.jAcc.x, s.jAcc.y = value


def check_layout() -> None:
    """Verify the declared layouts against pymunk's getters, once per process.

    Raises RuntimeError naming the mismatch (an unsupported pymunk build)."""
    global _checked
    if _checked:
        return
    space = pymunk.Space()
    a = pymunk.Body(1.0, 1.0)
    b = pymunk.Body(2.0, 3.0)
    b.position = (1.0, 0.5)
    pivot = pymunk.PivotJoint(a, b, (0.25, -0.125), (0.375, 0.0625))
    groove = pymunk.GrooveJoint(space.static_body, a, (-3.0, 0.0), (3.0, 0.0), (0.0, 0.0))
    motor = pymunk.SimpleMotor(a, b, 1.75)
    a.velocity = (0.3, -0.2)
    b.angular_velocity = -0.7
    space.gravity = (0.1, -2.0)
    space.add(a, b, pivot, groove, motor)
    for dt in (0.0123, 0.0071):
        space.step(dt)
    problems = []
    bs = body_struct(b)
    b.force, b.torque = (0.5, -0.25), 0.125
    if not (bs.m == b.mass and bs.i == b.moment and (bs.p.x, bs.p.y) == tuple(b.position)
            and (bs.v.x, bs.v.y) == tuple(b.velocity) and (bs.f.x, bs.f.y) == tuple(b.force)
            and bs.a == b.angle and bs.w == b.angular_velocity and bs.t == b.torque):
        problems.append("cpBody")
    head = space_head(space)
    if not (head.iterations == space.iterations and head.curr_dt == space.current_time_step == 0.0071
            and head.damping == space.damping and head.collisionSlop == space.collision_slop
            and head.collisionPersistence == space.collision_persistence):
        problems.append("cpSpace")
    ps = constraint_struct(pivot)
    if (ps.anchorA.x, ps.anchorA.y) != tuple(pivot.anchor_a) or not math.isclose(
            math.hypot(ps.jAcc.x, ps.jAcc.y), pivot.impulse, rel_tol=0, abs_tol=0) or pivot.impulse == 0:
        problems.append("cpPivotJoint")
    gs = constraint_struct(groove)
    if (gs.anchorB.x, gs.anchorB.y) != tuple(groove.anchor_b) or math.hypot(gs.jAcc.x, gs.jAcc.y) != groove.impulse \
            or groove.impulse == 0:
        problems.append("cpGrooveJoint")
    ms = constraint_struct(motor)
    if ms.rate != motor.rate or abs(ms.jAcc) != motor.impulse or motor.impulse == 0:
        problems.append("cpSimpleMotor")
    for c in (pivot, groove, motor):
        space.remove(c)
    space.remove(a, b)
    if problems:
        raise RuntimeError(
            f"exact state snapshots need Chipmunk's struct layout of pymunk 7.x; this pymunk "
            f"{pymunk.version} differs in {problems}. Install 'pymunk>=7,<8' (pyproject.toml) or report it.")
    _checked = True
