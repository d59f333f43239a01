"""The low-level controller of :mod:`lm_envs.controller`, compiled: every env's step.

:class:`lm_envs.vector.LMRobotVectorEnv` steps N robots per env step with one call
of :func:`step_batch`, and :class:`lm_envs.env.LMRobotEnv` steps its one robot with
the same call on a batch of one: a numba-compiled loop that, for each robot, runs the
controller's substeps and calls Chipmunk's ``cpSpaceStep`` on that robot's own
space directly, with no Python in between. It is the same controller as
:mod:`lm_envs.controller`, statement for statement (same expressions in the same
order, ``math`` functions from the same C library, no fast-math):
``tests/test_vector.py`` checks the two bit for bit on all robots and both controls.

How the compiled code reaches Chipmunk:

* functions that take and return scalars (``cpSpaceStep``, ``cpBodySetTorque``,
  ``cpSimpleMotorSetRate``, ``cpConstraintGetImpulse``,
  ``cpConstraintSetMaxForce``) are called through ``ctypes`` pointers to the
  same C entry points Pymunk calls;
* fields without such accessors (a body's angle, velocity and position; a
  brake's anchor; the contact arbiters of link 2) are loaded and stored at the
  offsets of :mod:`lm_envs._chipmunk`, whose layouts are verified against
  Pymunk's getters (:func:`lm_envs._rows.check_layout`; the Python side of the
  arrays, rows packed and copied, is :mod:`lm_envs._rows`).

Per robot, the controller's state (mode, phase, touch-down point, the force
filter, the brakes) lives in a row of float arrays (``C_*`` columns) that the
vector env copies to and from the robot's :class:`LowLevelController` whenever
Python code needs it (reset, ``call``, rendering).
"""
from __future__ import annotations

import math

import numpy as np

try:
    import numba
    import llvmlite.binding as llvm
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic, overload, register_jitable
except ImportError as e:  # pragma: no cover - numba is a dependency of lm_envs
    raise ImportError("the batched env (gym.make_vec) needs numba: pip install 'numba>=0.60'") from e
from pymunk._chipmunk import ffi as _pffi
from pymunk._chipmunk import lib as _cp

from lm_envs import _chipmunk
from lm_envs.controller import (APPROACH_HEIGHT, CONTACT_GAP, DLS_DAMPING, LOST_CONTACT_GAP,
                                TOUCH_GAP, _BRANCH_COS, Phase, approach_rates, contact_force_demand, dls_rates, free_rates,
                                gravity_torques_of, guarded_leaf_rate, servo_rates)
from lm_envs.robot import (Mode, allocate, contact_torques_of, jacobian_of, max_contact_fx_of, theta2_at_height_of,
                           theta2_rate_at_constant_height_of, wrap_angle)

from lm_envs import _jit  # noqa: E402
from lm_envs._jit import CACHE, CompileNotice  # noqa: E402,F401

_JIT = dict(cache=CACHE)


@overload(math.fmod)
def _fmod(x, y):
    """math.fmod in compiled code (numba lacks it): np.fmod, exact like C's fmod."""
    return lambda x, y: np.fmod(x, y)


# the model's plain-float geometry and the controller's substep arithmetic, compiled from
# their own source where the kernel calls them
for _f in (allocate, wrap_angle, jacobian_of, contact_torques_of, theta2_at_height_of, max_contact_fx_of,
           theta2_rate_at_constant_height_of, guarded_leaf_rate, contact_force_demand, gravity_torques_of,
           approach_rates, free_rates, servo_rates, dls_rates):
    register_jitable(_f)
_allocate, _wrap, _max_fx, _theta2_at_height = allocate, wrap_angle, max_contact_fx_of, theta2_at_height_of

# ----------------------------------------------------------- raw memory access
_PTR = {"f8": ir.DoubleType(), "i8": ir.IntType(64), "i4": ir.IntType(32)}


def _loader(kind: str, nbtype):
    @intrinsic
    def load(typingctx, addr):
        def codegen(context, builder, signature, args):
            return builder.load(builder.inttoptr(args[0], _PTR[kind].as_pointer()))
        return nbtype(types.int64), codegen
    return load


_load_f8 = _loader("f8", types.float64)
_load_i8 = _loader("i8", types.int64)
_load_i4 = _loader("i4", types.int32)


@intrinsic
def _store_f8(typingctx, addr, value):
    def codegen(context, builder, signature, args):
        builder.store(args[1], builder.inttoptr(args[0], _PTR["f8"].as_pointer()))
        return context.get_dummy_value()
    return types.void(types.int64, types.float64), codegen


def _c_function(name: str, signature):
    """A Chipmunk entry point callable from compiled code: Pymunk's own C function,
    bound by name (pointers are passed as int64, as the ABI passes them)."""
    llvm.add_symbol(name, int(_pffi.cast("uintptr_t", _pffi.addressof(_cp, name))))
    return types.ExternalFunction(name, signature)


_space_step = _c_function("cpSpaceStep", types.void(types.int64, types.float64))
_set_torque = _c_function("cpBodySetTorque", types.void(types.int64, types.float64))
_set_rate = _c_function("cpSimpleMotorSetRate", types.void(types.int64, types.float64))
_impulse = _c_function("cpConstraintGetImpulse", types.float64(types.int64))
_set_max_force = _c_function("cpConstraintSetMaxForce", types.void(types.int64, types.float64))

_off = _chipmunk._ffi.offsetof
B_P, B_V, B_A, B_W = _off("Body", "p"), _off("Body", "v"), _off("Body", "a"), _off("Body", "w")
B_ARBITERS = _off("Body", "arbiterList")
PIVOT_ANCHOR_A = _off("PivotJoint", "anchorA")
A_SHAPE_A, A_SHAPE_B = _pffi.offsetof("cpArbiter", "a"), _pffi.offsetof("cpArbiter", "b")
A_BODY_A = _pffi.offsetof("cpArbiter", "body_a")
A_NEXT_A, A_NEXT_B = _pffi.offsetof("cpArbiter", "thread_a"), _pffi.offsetof("cpArbiter", "thread_b")
A_COUNT, A_CONTACTS, A_N = (_pffi.offsetof("cpArbiter", f) for f in ("count", "contacts", "n"))
CONTACT_SIZE = _pffi.sizeof("struct cpContact")
C_JN, C_JT = _pffi.offsetof("struct cpContact", "jnAcc"), _pffi.offsetof("struct cpContact", "jtAcc")

# ------------------------------------------------------------- array columns
# H (int64 handles): Chipmunk pointers of a robot's scene (0 where it has none)
H_SPACE, H_LINK1, H_LINK2, H_BASE, H_PLAT, H_MOTOR1, H_MOTOR2, H_BBRAKE, H_PBRAKE, H_FOOT, H_SURF = range(11)
N_HANDLES = 11
# C (float64): the controller's state
C_MODE, C_PHASE, C_TDX, C_APP1, C_APP2, C_FXF, C_BBRAKED, C_PBRAKED = range(8)
N_CTL = 8
# P (float64): parameters shared by the batch
(P_L, P_R, P_DT, P_HZ, P_TAU, P_MU_EFF, P_PRELOAD, P_KVEL, P_GRAV, P_FOLD, P_EDGE, P_SUBSTEPS, P_UMAX,
 P_CLEAR, P_LIFT, P_BRAKE_F, P_STAB, P_HOLD, P_LINK_M, P_HAS_BASE, P_HAS_PLAT, P_F_ALPHA, P_INV_TAU2) = range(23)
N_PARAMS = 23
# M (float64, one row per Mode value): reduced mass, base released, platform released
M_RED, M_BASE_REL, M_PLAT_REL = range(3)
# S (float64): the step's statistics (lm_envs.controller.StepStats)
(S_SLIP, S_CSUB, S_SAT, S_FOLD, S_EDGE, S_T1, S_T2, S_PK1, S_PK2, S_EFFORT, S_LOST) = range(11)
N_STATS = 11
# X (float64): the state after the step (Scene.read, foot height, Scene.contact)
(X_XI, X_XI_DOT, X_ALPHA, X_ALPHA_DOT, X_TH1, X_TH2, X_W1, X_W2, X_H, X_TOUCH, X_FT, X_FN) = range(12)
N_STATE = 12

_CONTACT, _FREE, _TOUCHDOWN, _LIFTOFF = int(Phase.CONTACT), int(Phase.FREE), int(Phase.TOUCHDOWN), int(Phase.LIFTOFF)
_MODE_FREE = int(Mode.FREE)


@numba.njit(**_JIT)
def _read_i8(addr):
    return _load_i8(addr)


@numba.njit(**_JIT)
def _read_i4(addr):
    return _load_i4(addr)


@numba.njit(**_JIT)
def contact_impulse(body, foot, surface):
    """(x, y) impulse of the surface on the foot over the last substep, summed over the
    foot-surface arbiters of ``body`` (as Scene.contact sums arbiter.total_impulse)."""
    ix = 0.0
    iy = 0.0
    arb = _load_i8(body + B_ARBITERS)
    while arb != 0:
        a = _load_i8(arb + A_SHAPE_A)
        b = _load_i8(arb + A_SHAPE_B)
        if (a == foot and b == surface) or (a == surface and b == foot):
            nx = _load_f8(arb + A_N)
            ny = _load_f8(arb + A_N + 8)
            sx = 0.0
            sy = 0.0
            con = _load_i8(arb + A_CONTACTS)
            for i in range(_load_i4(arb + A_COUNT)):
                jn = _load_f8(con + i * CONTACT_SIZE + C_JN)
                jt = _load_f8(con + i * CONTACT_SIZE + C_JT)
                sx = sx + (nx * jn - ny * jt)
                sy = sy + (nx * jt + ny * jn)
            # cpArbiterTotalImpulse is -sum in the arbiter's (a, b) order: the impulse on a
            if a == foot:
                ix += -sx
                iy += -sy
            else:
                ix += sx
                iy += sy
        if _load_i8(arb + A_BODY_A) == body:
            arb = _load_i8(arb + A_NEXT_A)
        else:
            arb = _load_i8(arb + A_NEXT_B)
    return ix, iy


# ------------------------------------------------------------ brakes and phases
@numba.njit(**_JIT)
def _set_brakes(h, c, P, base_braked, platform_braked):
    """Scene.set_brakes without explicit anchors: a newly engaged brake holds where its slider is."""
    for col, body_col, flag_col, braked in ((H_BBRAKE, H_BASE, C_BBRAKED, base_braked),
                                            (H_PBRAKE, H_PLAT, C_PBRAKED, platform_braked)):
        brake = h[col]
        if brake == 0:
            c[flag_col] = 0.0
            continue
        if braked and c[flag_col] == 0.0:
            body = h[body_col]
            _store_f8(brake + PIVOT_ANCHOR_A, _load_f8(body + B_P))
            _store_f8(brake + PIVOT_ANCHOR_A + 8, _load_f8(body + B_P + 8))
        _set_max_force(brake, P[P_BRAKE_F] if braked else 0.0)
        c[flag_col] = 1.0 if braked else 0.0


@numba.njit(**_JIT)
def _apply_phase_actuation(h, c, P, M):
    """LowLevelController._apply_phase_actuation: motors on outside CONTACT, brakes per brakes_for."""
    phase = int(c[C_PHASE])
    mode = int(c[C_MODE])
    f = P[P_TAU] if phase != _CONTACT else 0.0
    _set_max_force(h[H_MOTOR1], f)
    _set_max_force(h[H_MOTOR2], f)
    has_base, has_plat = P[P_HAS_BASE] != 0.0, P[P_HAS_PLAT] != 0.0
    if phase == _CONTACT and mode != _MODE_FREE:
        bb = has_base and not M[mode, M_BASE_REL] != 0.0
        pb = has_plat and not M[mode, M_PLAT_REL] != 0.0
    else:
        hold = P[P_HOLD] != 0.0
        bb = has_base and hold
        pb = has_plat and hold
    _set_brakes(h, c, P, bb, pb)


@numba.njit(**_JIT)
def _set_phase(h, c, P, M, phase):
    """LowLevelController._set_phase (a touch-down picks its point and approach configuration)."""
    c[C_FXF] = 0.0
    if phase == _TOUCHDOWN:
        l = P[P_L]
        a1 = _load_f8(h[H_LINK1] + B_A)
        x = l * math.cos(a1) + l * math.cos(_load_f8(h[H_LINK2] + B_A))
        x_max = 2.0 * l * math.cos(P[P_EDGE])
        side = math.copysign(1.0, x if x != 0.0 else math.cos(a1))
        tdx = side * max(P[P_FOLD], min(x_max, abs(x)))
        c[C_TDX] = tdx
        th1_t = math.acos(tdx / (2.0 * l))
        c[C_APP1] = th1_t
        c[C_APP2] = _theta2_at_height(l, th1_t, P[P_CLEAR])
    c[C_PHASE] = phase
    _apply_phase_actuation(h, c, P, M)


@numba.njit(**_JIT)
def _set_mode(h, c, P, M, mode):
    """LowLevelController.set_mode."""
    c[C_MODE] = mode
    phase = int(c[C_PHASE])
    if mode == _MODE_FREE:
        if phase == _CONTACT or phase == _TOUCHDOWN:
            _set_phase(h, c, P, M, _LIFTOFF)
        else:
            _apply_phase_actuation(h, c, P, M)
    else:
        if phase == _FREE or phase == _LIFTOFF:
            _set_phase(h, c, P, M, _TOUCHDOWN)
        else:
            _apply_phase_actuation(h, c, P, M)


# ------------------------------------------------------------------ substeps
@numba.njit(**_JIT)
def _slip(h, s, l, r, s1, s12, dt):
    """controller.slip_substep: account the substep's contact-point slip; return (vb, vp)."""
    w1 = _load_f8(h[H_LINK1] + B_W)
    w12 = _load_f8(h[H_LINK2] + B_W)
    vb = _load_f8(h[H_BASE] + B_V) if h[H_BASE] != 0 else 0.0
    vp = _load_f8(h[H_PLAT] + B_V) if h[H_PLAT] != 0 else 0.0
    s[S_SLIP] += abs(vb - l * s1 * w1 - l * s12 * w12 + r * w12 - vp) * dt
    s[S_CSUB] += 1.0
    return vb, vp


@numba.njit(**_JIT)
def _account(s, t1, t2, inv_tau2):
    """controller._TorqueAccount.add."""
    s[S_T1] = t1
    s[S_T2] = t2
    if abs(t1) > s[S_PK1]:
        s[S_PK1] = abs(t1)
    if abs(t2) > s[S_PK2]:
        s[S_PK2] = abs(t2)
    s[S_EFFORT] += (t1 * t1 + t2 * t2) * inv_tau2


@numba.njit(**_JIT)
def _contact_substeps(h, c, P, M, k, u1, n, s):
    """LowLevelController._contact_substeps (k: the step's m_red, a_brake, a_edge, fx_pos, fx_neg)."""
    l, r, dt, tau_max = P[P_L], P[P_R], P[P_DT], P[P_TAU]
    fold_guard, edge_guard, k_vel = P[P_FOLD], P[P_EDGE], P[P_KVEL]
    m_red, a_brake, a_edge, fx_pos, fx_neg = k[0], k[1], k[2], k[3], k[4]
    substeps = int(P[P_SUBSTEPS])
    f_alpha, mu_eff, preload = P[P_F_ALPHA], P[P_MU_EFF], P[P_PRELOAD]
    cl1, cl2 = h[H_LINK1], h[H_LINK2]
    while n < substeps:
        th1 = _load_f8(cl1 + B_A)
        th12 = _load_f8(cl2 + B_A)
        s1, c1 = math.sin(th1), math.cos(th1)
        s12, c12 = math.sin(th12), math.cos(th12)
        if l * s1 + l * s12 > LOST_CONTACT_GAP:
            _set_phase(h, c, P, M, _TOUCHDOWN)
            s[S_LOST] += 1.0
            break
        vb, vp = _slip(h, s, l, r, s1, s12, dt)
        off = l * c1 + l * c12
        want, fold, edge = guarded_leaf_rate((2.0 * l * s1 + r) * u1, off, th1, c1, abs(vb - vp), l, r, fold_guard,
                                             edge_guard, k_vel, a_brake, a_edge)
        fx_w, at_fold = contact_force_demand(want, off, vb - vp, m_red, k_vel, fx_pos, fx_neg, fold_guard)
        if fold or at_fold:
            s[S_FOLD] = 1.0
        if edge:
            s[S_EDGE] = 1.0
        fx_w = c[C_FXF] + f_alpha * (fx_w - c[C_FXF])
        c[C_FXF] = fx_w
        fx, fy, t1, t2, scale = _allocate(l, mu_eff, preload, tau_max, s1, c1, s12, c12, fx_w)
        if scale < s[S_SAT]:
            s[S_SAT] = scale
        if P[P_GRAV]:
            g1, g2 = gravity_torques_of(l, P[P_LINK_M], P[P_GRAV], c1, c12)
            t1 = max(-tau_max, min(tau_max, t1 + g1))
            t2 = max(-tau_max, min(tau_max, t2 + g2))
        _set_torque(cl1, t1 - t2)
        _set_torque(cl2, t2)
        _space_step(h[H_SPACE], dt)
        n += 1
        _account(s, t1, t2, P[P_INV_TAU2])
    return n


@numba.njit(**_JIT)
def _needs_approach(c1, c12, h):
    """LowLevelController._touchdown_needs_approach."""
    if h > APPROACH_HEIGHT:
        return True
    return (c12 < 0.0 if c1 >= 0.0 else c12 > 0.0) and abs(c12) > _BRANCH_COS


@numba.njit(**_JIT)
def _servo_substeps(h, c, P, M, u1, u2, n, s):
    """LowLevelController._servo_substeps."""
    l, dt, hz, u_max, edge_guard = P[P_L], P[P_DT], P[P_HZ], P[P_UMAX], P[P_EDGE]
    clearance, lift_speed = P[P_CLEAR], P[P_LIFT]
    lam2 = DLS_DAMPING * DLS_DAMPING
    substeps = int(P[P_SUBSTEPS])
    cl1, cl2, cm1, cm2 = h[H_LINK1], h[H_LINK2], h[H_MOTOR1], h[H_MOTOR2]
    while n < substeps:
        phase = int(c[C_PHASE])
        if phase == _CONTACT:
            break
        th1 = _load_f8(cl1 + B_A)
        th12 = _load_f8(cl2 + B_A)
        s1, c1 = math.sin(th1), math.cos(th1)
        s12, c12 = math.sin(th12), math.cos(th12)
        hh = l * s1 + l * s12
        jy1 = l * c1 + l * c12
        jy2 = l * c12
        approach = phase == _TOUCHDOWN and _needs_approach(c1, c12, hh)
        if phase == _FREE or approach:
            a, b = servo_rates(approach, c[C_APP1], c[C_APP2], u1, u2, th1, th12, hh, jy1, jy2, u_max, clearance,
                               edge_guard)
        else:
            jx1 = -l * s1 - l * s12
            jx2 = -l * s12
            if phase == _LIFTOFF:
                vx, vy = 0.0, lift_speed
                if hh >= clearance:
                    _set_phase(h, c, P, M, _FREE)
            else:
                xr = l * c1 + l * c12
                vx = 5.0 * (c[C_TDX] - xr)
                vy = -max(0.05, min(lift_speed, 10.0 * hh))
                if hh <= TOUCH_GAP:
                    _set_phase(h, c, P, M, _CONTACT)
                    _set_rate(cm1, 0.0)
                    _set_rate(cm2, 0.0)
                    break
            a, b = dls_rates(jx1, jx2, jy1, jy2, vx, vy, lam2, 2.0 * u_max)
        _set_rate(cm1, -a)
        _set_rate(cm2, -b)
        _space_step(h[H_SPACE], dt)
        t1 = -_impulse(cm1) * hz
        t2 = -_impulse(cm2) * hz
        n += 1
        _account(s, t1, t2, P[P_INV_TAU2])
    return n


@numba.njit(**_JIT)
def _step_mode(h, c, P, M, mode, u1, u2, s):
    """LowLevelController.step_mode for one robot."""
    _set_mode(h, c, P, M, mode)
    k = np.zeros(5)
    if mode != _MODE_FREE:
        l, mu_eff, preload, tau_max = P[P_L], P[P_MU_EFF], P[P_PRELOAD], P[P_TAU]
        th1 = _load_f8(h[H_LINK1] + B_A)
        m_red = M[mode, M_RED]
        k[0] = m_red
        k[1] = 0.5 * _max_fx(l, mu_eff, preload, tau_max, th1, -math.cos(th1)) / m_red
        k[2] = 0.5 * _max_fx(l, mu_eff, preload, tau_max, th1, math.cos(th1)) / m_red
        k[3] = _max_fx(l, mu_eff, preload, tau_max, th1, 1.0)
        k[4] = _max_fx(l, mu_eff, preload, tau_max, th1, -1.0)
    substeps = int(P[P_SUBSTEPS])
    n = 0
    while n < substeps:
        if int(c[C_PHASE]) == _CONTACT:
            n = _contact_substeps(h, c, P, M, k, u1, n, s)
        else:
            n = _servo_substeps(h, c, P, M, u1, u2, n, s)
    s[S_EFFORT] = s[S_EFFORT] / substeps


@numba.njit(**_JIT)
def _torque_substeps(h, c, P, tau1, tau2, base_cmd, plat_cmd, s):
    """LowLevelController.step_torque: raw torques held for the step (base_cmd < 0: the
    R1/R2 stabiliser decides the brakes; else R3's brake commands 0/1)."""
    l, r, dt, tau_max = P[P_L], P[P_R], P[P_DT], P[P_TAU]
    t1 = max(-tau_max, min(tau_max, tau1))
    t2 = max(-tau_max, min(tau_max, tau2))
    _set_max_force(h[H_MOTOR1], 0.0)
    _set_max_force(h[H_MOTOR2], 0.0)
    auto = base_cmd < 0.0
    has_base, has_plat = P[P_HAS_BASE] != 0.0, P[P_HAS_PLAT] != 0.0
    if not auto:
        _set_brakes(h, c, P, base_cmd > 0.0 and has_base, plat_cmd > 0.0 and has_plat)
    cl1, cl2 = h[H_LINK1], h[H_LINK2]
    stab = auto and P[P_STAB] != 0.0
    was = -1
    for _ in range(int(P[P_SUBSTEPS])):
        s1 = math.sin(_load_f8(cl1 + B_A))
        s12 = math.sin(_load_f8(cl2 + B_A))
        touching = l * s1 + l * s12 <= CONTACT_GAP
        t = 1 if touching else 0
        if stab and t != was:
            _set_brakes(h, c, P, has_base and not touching, has_plat and not touching)
            was = t
        if touching:
            _slip(h, s, l, r, s1, s12, dt)
        _set_torque(cl1, t1 - t2)
        _set_torque(cl2, t2)
        _space_step(h[H_SPACE], dt)
    s[S_T1], s[S_T2] = t1, t2
    s[S_PK1], s[S_PK2] = abs(t1), abs(t2)
    s[S_EFFORT] = (t1 * t1 + t2 * t2) / (tau_max * tau_max)


@numba.njit(**_JIT)
def read_state(h, P, x):
    """Scene.read, the foot height and Scene.contact into an X row."""
    l = P[P_L]
    a1 = _load_f8(h[H_LINK1] + B_A)
    a2 = _load_f8(h[H_LINK2] + B_A)
    x[X_XI] = _load_f8(h[H_BASE] + B_P) if h[H_BASE] != 0 else 0.0
    x[X_XI_DOT] = _load_f8(h[H_BASE] + B_V) if h[H_BASE] != 0 else 0.0
    x[X_ALPHA] = _load_f8(h[H_PLAT] + B_P) if h[H_PLAT] != 0 else 0.0
    x[X_ALPHA_DOT] = _load_f8(h[H_PLAT] + B_V) if h[H_PLAT] != 0 else 0.0
    th1 = _wrap(a1)
    th2 = _wrap(a2 - a1)
    w1 = _load_f8(h[H_LINK1] + B_W)
    x[X_TH1], x[X_TH2] = th1, th2
    x[X_W1], x[X_W2] = w1, _load_f8(h[H_LINK2] + B_W) - w1
    x[X_H] = l * math.sin(th1) + l * math.sin(th1 + th2)
    ix, iy = contact_impulse(h[H_LINK2], h[H_FOOT], h[H_SURF])
    touching = False
    arb = _load_i8(h[H_LINK2] + B_ARBITERS)
    foot, surf = h[H_FOOT], h[H_SURF]
    while arb != 0:
        a = _load_i8(arb + A_SHAPE_A)
        b = _load_i8(arb + A_SHAPE_B)
        if (a == foot and b == surf) or (a == surf and b == foot):
            touching = True
        arb = _load_i8(arb + A_NEXT_A) if _load_i8(arb + A_BODY_A) == h[H_LINK2] else _load_i8(arb + A_NEXT_B)
    inv_dt = P[P_HZ]
    x[X_TOUCH] = 1.0 if touching else 0.0
    x[X_FT] = 0.0 + ix * inv_dt if touching else 0.0
    x[X_FN] = 0.0 + iy * inv_dt if touching else 0.0


@numba.njit(nogil=True, **_JIT)
def step_batch(H, C, P, M, mode_control, cmd, S, X, active):
    """One env step of every active robot: mode control (cmd rows: mode, u1, u2) or
    torque control (cmd rows: tau1, tau2, base brake, platform brake; brake -1 = the
    stabiliser decides); statistics into S, the state after the step into X.

    Runs without the GIL, so that two threads can step two halves of a batch at once
    (Pymunk's Python collision callbacks take the GIL when they fire)."""
    for i in range(H.shape[0]):
        if not active[i]:
            continue
        s = S[i]
        s[:] = 0.0
        s[S_SAT] = 1.0
        if mode_control:
            _step_mode(H[i], C[i], P, M, int(cmd[i, 0]), cmd[i, 1], cmd[i, 2], s)
        else:
            _torque_substeps(H[i], C[i], P, cmd[i, 0], cmd[i, 1], cmd[i, 2], cmd[i, 3], s)
        read_state(H[i], P, X[i])


@numba.njit(**_JIT)
def bare_physics(H, dt, n):
    """Step every robot's space n times with no controller (the benchmark's physics-only cost)."""
    for i in range(H.shape[0]):
        for _ in range(n):
            _space_step(H[i, H_SPACE], dt)


def tell_if_cold() -> None:
    """The one notice of a cold compile of :func:`step_batch` (lm_envs._jit)."""
    _jit.tell_if_cold(step_batch)
