"""The compiled env step, for every env: action rows -> the controller's commands ->
its substeps (:func:`lm_envs._kernel.step_batch`) -> the task's numbers (observation,
success, distance, reward terms), one call for a whole batch. A single env is a batch
of one (:class:`lm_envs._rows.KernelRows`); the batch (:class:`lm_envs.vector.
LMRobotVectorEnv`) calls the same function on its N rows.

The task's rules are :mod:`lm_envs.task`'s functions of floats, compiled here from
their own source (numba's ``register_jitable``), so each is written once.
:data:`STEP_INFO` lists the info's entries and where each comes from:
:func:`batch_info` reads them for a batch, :func:`row_info` for one robot.

Array columns (float64 unless said):

* ``T`` (the task row): tolerance [m], velocity tolerance [m/s], the friction
  coefficient, the reward weights (progress, success, slip, effort);
* ``I`` (per robot): success, distance [m], friction margin, stratum (0: S0, 1: S1),
  info["mode"] (a Mode value), slip event, the reward terms (progress, success, slip, effort) and the reward without the
  collision term (added in Python: collisions are counted by Pymunk's callbacks);
* ``obs`` (float32): the observation without the obstacle features (Python appends
  them); ``ag`` and ``dg`` (float32): the goal format's achieved and desired goals.
"""
from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numba.extending import register_jitable

from lm_envs import _kernel as K
from lm_envs._jit import CACHE
from lm_envs.controller import CONTACT_GAP, Phase
from lm_envs.robot import Mode
from lm_envs.task import SLIP_EVENT, collision_term, dense_reward, distance, friction_margin, is_success, reward_terms

_JIT = dict(cache=CACHE)
for _f in (distance, is_success, reward_terms, dense_reward, friction_margin):
    register_jitable(_f)

T_TOL, T_VTOL, T_MU, T_W = 0, 1, 2, 3          # T_W: the first of the four reward weights
N_TASK = 7
(I_SUCCESS, I_DIST, I_MARGIN, I_STRATUM, I_MODE, I_SLIP_EVENT, I_R_PROGRESS, I_R_SUCCESS, I_R_SLIP, I_R_EFFORT,
 I_REWARD) = range(11)
N_INFO = 11
FLOAT32_MAX = float(np.finfo(np.float32).max)   # the observation's dtype: a state beyond it is a divergence
_MODE_FREE = int(Mode.FREE)


@numba.njit(**_JIT)
def encode_command(a, mode_control, mode_index, u_max, tau_max, own_brakes, cmd):
    """The kernel's command of one checked action row: (mode value, u1, u2) in mode
    control, the argmax of the mode scores (the first on ties); (tau1, tau2, base
    brake, platform brake; -1: the controller's own brakes) in torque control."""
    if mode_control:
        k = mode_index.shape[0]
        best = 0
        for j in range(1, k):
            if a[j] > a[best]:
                best = j
        cmd[0] = mode_index[best]
        cmd[1] = u_max * min(1.0, max(-1.0, a[k]))
        cmd[2] = u_max * min(1.0, max(-1.0, a[k + 1]))
        cmd[3] = 0.0
        return
    cmd[0] = tau_max * min(1.0, max(-1.0, a[0]))
    cmd[1] = tau_max * min(1.0, max(-1.0, a[1]))
    if own_brakes:
        cmd[2] = 1.0 if a[2] > 0 else 0.0
        cmd[3] = 1.0 if a[3] > 0 else 0.0
    else:
        cmd[2] = -1.0
        cmd[3] = -1.0


@numba.njit(**_JIT)
def _finite(x):
    """Every state value within float32's range (NaN fails both comparisons)."""
    for v in x:
        if not -FLOAT32_MAX < v < FLOAT32_MAX:
            return False
    return True


@numba.njit(**_JIT)
def observe(x, mode, goal, sliders, speeds, mode_index, flat, obs, ag, dg):
    """One robot's observation of its state row ``x`` (without obstacle features):
    slider positions and speeds, joint angles and rates, foot height, contact, the
    mode's one-hot, and (flat format) the goal and goal minus position."""
    ns = sliders.shape[0]
    j = 0
    for q in sliders:
        obs[j] = x[q]
        j += 1
    for q in speeds:
        obs[j] = x[q]
        j += 1
    for q in (K.X_TH1, K.X_TH2, K.X_W1, K.X_W2, K.X_H, K.X_TOUCH):
        obs[j] = x[q]
        j += 1
    for m in mode_index:
        obs[j] = 1.0 if mode == m else 0.0
        j += 1
    for n in range(ns):
        ag[n] = x[sliders[n]]
        dg[n] = goal[n]
    if flat:
        for n in range(ns):
            obs[j + n] = goal[n]
            obs[j + ns + n] = goal[n] - x[sliders[n]]


@numba.njit(**_JIT)
def _info_mode(c, touching, mode_control, released):
    """info["mode"]: the controller's mode (mode control), or the contact mode the
    physics realises (torque control): ``released`` by 2 * (base released) + (platform
    released), FREE with the foot off the surface (:func:`release_modes`)."""
    if mode_control:
        return c[K.C_MODE]
    if not touching:
        return float(_MODE_FREE)
    return float(released[2 * (1 if c[K.C_BBRAKED] == 0.0 else 0) + (1 if c[K.C_PBRAKED] == 0.0 else 0)])


@numba.njit(**_JIT)
def score(x, s, c, goal, prev_distance, sliders, speeds, T, mode_control, released, out):
    """One robot's task numbers after a step (the I row); returns the goal distance."""
    ns = sliders.shape[0]
    err = np.empty(ns)
    vel = np.empty(ns)
    for n in range(ns):
        err[n] = goal[n] - x[sliders[n]]
        vel[n] = x[speeds[n]]
    dist = distance(err)
    ok = is_success(err, vel, T[T_TOL], T[T_VTOL])
    touching = x[K.X_TOUCH] != 0.0
    progress, bonus, slip, effort = reward_terms(T[T_W:], prev_distance, dist, ok, s[K.S_SLIP], s[K.S_EFFORT])
    out[I_SUCCESS] = 1.0 if ok else 0.0
    out[I_DIST] = dist
    out[I_MARGIN] = friction_margin(touching, x[K.X_FT], x[K.X_FN], T[T_MU])
    out[I_STRATUM] = 1.0 if (touching or x[K.X_H] <= CONTACT_GAP) else 0.0
    out[I_MODE] = _info_mode(c, touching, mode_control, released)
    out[I_SLIP_EVENT] = 1.0 if s[K.S_SLIP] > SLIP_EVENT else 0.0
    out[I_R_PROGRESS], out[I_R_SUCCESS], out[I_R_SLIP], out[I_R_EFFORT] = progress, bonus, slip, effort
    out[I_REWARD] = dense_reward(progress, bonus, slip, effort)
    return dist


@numba.njit(nogil=True, **_JIT)
def task_rows(C, X, S, goal, prev_distance, sliders, speeds, mode_index, T, mode_control, released, flat, obs, ag, dg,
              info, ok, active):
    """Observation and task numbers of every active robot from its state and statistics
    rows; ``prev_distance[i]`` becomes robot i's goal distance. ``ok[i]`` is False where
    robot i's state left float32's range (its other outputs are then not written)."""
    for i in range(X.shape[0]):
        if not active[i]:
            continue
        ok[i] = _finite(X[i])
        if ok[i]:
            observe(X[i], C[i, K.C_MODE], goal[i], sliders, speeds, mode_index, flat, obs[i], ag[i], dg[i])
            prev_distance[i] = score(X[i], S[i], C[i], goal[i], prev_distance[i], sliders, speeds, T, mode_control,
                                     released, info[i])


@numba.njit(nogil=True, **_JIT)
def step_rows(H, C, P, M, mode_control, A, cmd, S, X, active, mode_index, own_brakes, goal, prev_distance,
              sliders, speeds, T, released, flat, obs, ag, dg, info, ok):
    """One env step of every active robot from its action row (checked: finite, of the
    action space's size): commands, the controller's substeps, then :func:`task_rows`.
    Runs without the GIL (two threads can step two halves of a batch)."""
    for i in range(A.shape[0]):
        if active[i]:
            encode_command(A[i], mode_control, mode_index, P[K.P_UMAX], P[K.P_TAU], own_brakes, cmd[i])
    K.step_batch(H, C, P, M, mode_control, cmd, S, X, active)
    task_rows(C, X, S, goal, prev_distance, sliders, speeds, mode_index, T, mode_control, released, flat, obs, ag, dg,
              info, ok, active)


def task_row(task: Any, mu: float) -> np.ndarray:
    """The T row of a TaskConfig and a friction coefficient."""
    w = task.weights
    return np.array([task.tolerance, task.velocity_tolerance, mu, w.progress_weight, w.success_bonus,
                     w.slip_weight, w.effort_weight])


def slider_columns(sliders: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The X columns of the sliders' positions and speeds."""
    pos = {"xi": K.X_XI, "alpha": K.X_ALPHA}
    vel = {"xi": K.X_XI_DOT, "alpha": K.X_ALPHA_DOT}
    return np.array([pos[s] for s in sliders], dtype=np.int64), np.array([vel[s] for s in sliders], dtype=np.int64)


_PHASES = tuple(p.name for p in sorted(Phase))
_STRATA = ("S0", "S1")
_MODES = tuple(Mode)

# The step info: (key, rows, column, kind) in the info's order; rows "I" (task numbers),
# "S" (statistics), "X" (state) or "C" (controller); kind "f" a float, "b" a flag
# (!= 0), "2" two floats from the column on, or a tuple of names indexed by the value.
STEP_INFO = (
    ("is_success", "I", I_SUCCESS, "b"), ("distance", "I", I_DIST, "f"), ("mode", "I", I_MODE, _MODES),
    ("phase", "C", K.C_PHASE, _PHASES), ("stratum", "I", I_STRATUM, _STRATA), ("contact", "X", K.X_TOUCH, "b"),
    ("contact_force", "X", K.X_FT, "2"), ("friction_margin", "I", I_MARGIN, "f"), ("slip", "S", K.S_SLIP, "f"),
    ("slip_event", "I", I_SLIP_EVENT, "b"), ("saturation", "S", K.S_SAT, "f"), ("fold_guard", "S", K.S_FOLD, "b"),
    ("edge_guard", "S", K.S_EDGE, "b"), ("torque", "S", K.S_T1, "2"), ("torque_peak", "S", K.S_PK1, "2"),
    ("effort", "S", K.S_EFFORT, "f"),
)
REWARD_INFO = (("reward_progress", "I", I_R_PROGRESS, "f"), ("reward_success", "I", I_R_SUCCESS, "f"),
               ("reward_slip", "I", I_R_SLIP, "f"), ("reward_effort", "I", I_R_EFFORT, "f"))


def release_modes(model: Any) -> np.ndarray:
    """Torque control's info["mode"] in contact (Mode values), by 2 * (base released) +
    (platform released): the contact mode whose released sliders (RobotModel.released)
    are the unbraked ones (a slider the robot lacks counts as released: it never
    brakes); with no match FREE (R3 with both brakes on: no slider can move), else the
    robot's mode."""
    by_release = {(rb or not model.has_base, rp or not model.has_platform): m
                  for m in model.contact_modes for rb, rp in [model.released(m)]}
    other = Mode.FREE if model.sets_own_brakes else model.contact_modes[0]
    return np.array([int(by_release.get((rb, rp), other)) for rb in (False, True) for rp in (False, True)],
                    dtype=np.int64)


_NAMES = {names: np.array(names, dtype=object) for names in (_PHASES, _STRATA, _MODES)}


def _column(rows: np.ndarray, col: int, kind: Any) -> np.ndarray:
    if kind == "f":
        return rows[:, col]
    if kind == "b":
        return rows[:, col] != 0.0
    if kind == "2":
        return rows[:, col:col + 2]
    return _NAMES[kind][rows[:, col].astype(np.int64)]


def _entry(row: list, col: int, kind: Any) -> Any:
    if kind == "f":
        return row[col]
    if kind == "b":
        return row[col] != 0.0
    if kind == "2":
        return np.array(row[col:col + 2])
    return kind[int(row[col])]


def _fields(rewards: bool) -> tuple:
    return STEP_INFO + REWARD_INFO if rewards else STEP_INFO


def batch_info(rows: dict[str, np.ndarray], rewards: bool = True) -> dict[str, Any]:
    """Every robot's step info (without Gymnasium's masks) from its rows ``{"I", "S",
    "X", "C"}`` (views of them: pass copies where the info outlives the step);
    ``rewards=False`` leaves out the reward terms (a reset's info)."""
    return {key: _column(rows[src], col, kind) for key, src, col, kind in _fields(rewards)}


def row_info(rows: dict[str, list], rewards: bool = True) -> dict[str, Any]:
    """One robot's step info from its rows as lists: Python scalars, and arrays of
    its own (as :func:`batch_info` gives it for that robot)."""
    return {key: _entry(rows[src], col, kind) for key, src, col, kind in _fields(rewards)}


def with_obstacles(info: dict[str, Any], collision: Any, clearance: Any, weight: float) -> dict[str, Any]:
    """An obstacle env's info: ``collision`` and ``obstacle_clearance`` after the
    statistics of :data:`STEP_INFO`, the collision term after the reward terms."""
    keys = list(info)
    cut = len(STEP_INFO)
    out = {k: info[k] for k in keys[:cut]}
    out["collision"], out["obstacle_clearance"] = collision, clearance
    out.update((k, info[k]) for k in keys[cut:])
    if len(keys) > cut:
        out["reward_collision"] = collision_term(weight, collision)
    return out
