"""The Python side of the compiled step's arrays (:mod:`lm_envs._kernel`): a robot
model's parameter row and mode table, a scene's handle row, the controller's state
copied to and from its row, the check of the Chipmunk fields the kernel reads, and
:class:`KernelRows`, the arrays every env (a single env: a batch of one) steps with.

The column constants stay in :mod:`lm_envs._kernel` and :mod:`lm_envs._task_rows`,
next to the compiled code that reads them.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymunk
from pymunk._chipmunk import ffi as _pffi

from lm_envs import _chipmunk
from lm_envs import _kernel as K
from lm_envs import _task_rows as TR
from lm_envs._kernel import (A_BODY_A, A_COUNT, A_SHAPE_A, B_ARBITERS, C_APP1, C_APP2, C_BBRAKED, C_FXF, C_MODE,
                             C_PBRAKED, C_PHASE, C_TDX, H_BASE, H_BBRAKE, H_FOOT, H_LINK1, H_LINK2,
                             H_MOTOR1, H_MOTOR2, H_PBRAKE, H_PLAT, H_SPACE, H_SURF, N_HANDLES, N_PARAMS, P_BRAKE_F,
                             P_CLEAR, P_DT, P_EDGE, P_F_ALPHA, P_FOLD, P_GRAV, P_HAS_BASE, P_HAS_PLAT, P_HOLD, P_HZ,
                             P_INV_TAU2, P_KVEL, P_L, P_LIFT, P_LINK_M, P_MU_EFF, P_PRELOAD, P_R, P_STAB, P_SUBSTEPS,
                             P_TAU, P_UMAX, _read_i4, _read_i8, contact_impulse)
from lm_envs.actions import action_size
from lm_envs.controller import FORCE_FILTER, Phase
from lm_envs.robot import Mode


def params_row(model) -> np.ndarray:
    """The P row of a robot model (its RobotParams and structure)."""
    p = model.params
    row = np.zeros(N_PARAMS)
    row[[P_L, P_R, P_DT, P_HZ, P_TAU]] = p.l, p.foot_radius, p.dt, p.physics_hz, p.tau_max
    row[[P_MU_EFF, P_PRELOAD, P_KVEL, P_GRAV]] = p.mu_eff, p.preload, p.k_vel, p.gravity
    row[[P_FOLD, P_EDGE, P_SUBSTEPS, P_UMAX]] = p.fold_guard, p.edge_guard, p.substeps, p.u_max
    row[[P_CLEAR, P_LIFT, P_BRAKE_F, P_STAB]] = p.clearance, p.lift_speed, p.brake_force, float(p.stabiliser)
    row[P_HOLD] = float(model.holds_in_free)
    row[[P_LINK_M, P_HAS_BASE, P_HAS_PLAT]] = p.link_mass, float(model.has_base), float(model.has_platform)
    row[P_F_ALPHA] = min(1.0, p.dt / FORCE_FILTER)
    row[P_INV_TAU2] = 1.0 / (p.tau_max * p.tau_max)
    return row


def modes_table(model) -> np.ndarray:
    """The M table: per Mode value, (reduced mass, base released, platform released)."""
    table = np.zeros((len(Mode), 3))
    for m in model.contact_modes:
        base, plat = model.released(m)
        table[int(m)] = model.reduced_mass(m), float(base), float(plat)
    return table


def _address(cdata) -> int:
    return int(_pffi.cast("intptr_t", cdata)) if cdata is not None else 0


def handles_row(scene) -> np.ndarray:
    """The H row of a Scene."""
    row = np.zeros(N_HANDLES, dtype=np.int64)
    row[H_SPACE], row[H_LINK1], row[H_LINK2] = _address(scene.c_space), _address(scene.c_link1), _address(scene.c_link2)
    row[H_BASE], row[H_PLAT] = _address(scene.c_base), _address(scene.c_platform)
    row[H_MOTOR1], row[H_MOTOR2] = _address(scene.c_motor1), _address(scene.c_motor2)
    for col, brake in ((H_BBRAKE, scene.base_brake), (H_PBRAKE, scene.platform_brake)):
        row[col] = _address(brake._constraint) if brake is not None else 0
    row[H_FOOT], row[H_SURF] = _address(scene.foot._shape), _address(scene.surface_shape._shape)
    return row


def read_controller(ctl, row: np.ndarray) -> None:
    """Copy a LowLevelController's state (and its scene's brakes) into a C row."""
    row[C_MODE], row[C_PHASE] = int(ctl.mode), int(ctl.phase)
    row[C_TDX] = math.nan if ctl.touchdown_x is None else ctl.touchdown_x
    row[C_APP1], row[C_APP2] = ctl._approach_target
    row[C_FXF] = ctl.fx_filtered
    row[C_BBRAKED], row[C_PBRAKED] = float(ctl.scene.base_braked), float(ctl.scene.platform_braked)


def write_controller(row: np.ndarray, ctl) -> None:
    """Copy a C row back into the LowLevelController and its scene's brake flags."""
    ctl.mode, ctl.phase = Mode(int(row[C_MODE])), Phase(int(row[C_PHASE]))
    ctl.touchdown_x = None if math.isnan(row[C_TDX]) else float(row[C_TDX])
    ctl._approach_target = (float(row[C_APP1]), float(row[C_APP2]))
    ctl.fx_filtered = float(row[C_FXF])
    ctl.scene.base_braked, ctl.scene.platform_braked = bool(row[C_BBRAKED]), bool(row[C_PBRAKED])


_LAYOUT_CHECKED = False


def check_layout() -> None:
    """Verify the offsets this module reads beyond :func:`lm_envs._chipmunk.check_layout`
    (a body's arbiter list, the arbiter fields) on a probe contact, once per process;
    raise RuntimeError naming the mismatch."""
    global _LAYOUT_CHECKED
    if _LAYOUT_CHECKED:
        return
    _chipmunk.check_layout()
    space = pymunk.Space()
    space.gravity = (0.0, -10.0)
    ball = pymunk.Body(1.0, math.inf)
    ball.position = (0.0, 0.99)
    disc = pymunk.Circle(ball, 1.0)
    ground = pymunk.Segment(space.static_body, (-5.0, 0.0), (5.0, 0.0), 0.0)
    disc.friction = ground.friction = 1.0
    space.add(ball, disc, ground)
    space.step(0.01)
    arbs = []
    ball.each_arbiter(lambda a: arbs.append((a._arbiter, a.total_impulse, a.shapes)))
    body = _address(ball._body)
    ok = len(arbs) == 1 and _address(arbs[0][0]) == _read_i8(body + B_ARBITERS)
    if ok:
        arb = _address(arbs[0][0])
        ok = (_read_i8(arb + A_SHAPE_A) in (_address(disc._shape), _address(ground._shape))
              and _read_i8(arb + A_BODY_A) in (body, _address(space.static_body._body))
              and _read_i4(arb + A_COUNT) == _pffi.cast("cpArbiter *", arb).count)
    if ok:
        fx, fy = contact_impulse(body, _address(disc._shape), _address(ground._shape))
        imp, shapes = arbs[0][1], arbs[0][2]
        sign = 1.0 if shapes[0] is disc else -1.0
        ok = (fx, fy) == (sign * imp.x, sign * imp.y) and fy != 0.0
    space.remove(ball, disc, ground)
    _LAYOUT_CHECKED = ok
    if not ok:
        raise RuntimeError(f"lm_envs' compiled step reads Chipmunk's cpBody and cpArbiter fields of pymunk 7.x; this "
                           f"pymunk {pymunk.version} lays them out differently. Install 'pymunk>=7,<8' or report it.")


# Scene.read's keys in the order of the kernel's state row (X_XI ... X_W2)
_STATE_KEYS = ("xi", "xi_dot", "alpha", "alpha_dot", "theta1", "theta2", "theta1_dot", "theta2_dot")


class KernelRows:
    """The arrays of :func:`lm_envs._task_rows.step_rows` for ``n`` robots of one model
    and task: the model's parameter row and mode table, the scenes' handles, the
    controllers' rows, the step's statistics and state, the goals and the task's
    outputs (observation, task numbers). A single env holds one with ``n = 1``; the
    batch holds one with a row per robot.

    Args:
        model: the robots' RobotModel.
        n: the number of robots.
        control: "mode" or "torque".
        obs_format: "flat" or "goal".
        task: the TaskConfig (tolerances, reward weights).
        obs_width: the observation's width (the obstacle features Python appends included).
    """

    def __init__(self, model: Any, n: int, control: str, obs_format: str, task: Any, obs_width: int):
        check_layout()                          # before the kernel reads any Chipmunk struct
        K.tell_if_cold()
        ns = len(model.sliders)
        self.P, self.M = params_row(model), modes_table(model)
        self.H = np.zeros((n, K.N_HANDLES), dtype=np.int64)
        self.C, self.S, self.X = np.zeros((n, K.N_CTL)), np.zeros((n, K.N_STATS)), np.zeros((n, K.N_STATE))
        self.cmd = np.zeros((n, 4))
        self.goal, self.prev = np.zeros((n, ns)), np.zeros(n)
        self.obs = np.zeros((n, obs_width), dtype=np.float32)
        self.ag, self.dg = np.zeros((n, ns), dtype=np.float32), np.zeros((n, ns), dtype=np.float32)
        self.I, self.ok = np.zeros((n, TR.N_INFO)), np.ones(n, dtype=bool)
        self.sliders, self.speeds = TR.slider_columns(model.sliders)
        self.mode_index = np.array([int(m) for m in model.modes], dtype=np.int64)
        self.T = TR.task_row(task, model.params.mu)
        self.mode_control, self.flat, self.own_brakes = control == "mode", obs_format == "flat", model.sets_own_brakes
        self.scene: Any = None                  # (a single env's) the scene whose handles row 0 holds
        self.A, self.active = np.zeros((n, action_size(model, control))), np.ones(n, dtype=bool)
        self.released = TR.release_modes(model)
        self.collision_weight = task.weights.collision_weight

    def step(self, A: np.ndarray, active: np.ndarray, rows: slice | None = None) -> None:
        """One env step of the active robots (among ``rows``: all if None) from their
        action rows ``A`` (float64, checked)."""
        per_row = (self.H, self.C, A, self.cmd, self.S, self.X, active, self.goal, self.prev, self.obs, self.ag,
                   self.dg, self.I, self.ok)
        if rows is not None:                    # a half of a batch (threads=2); no slicing on the single env's path
            per_row = tuple(x[rows] for x in per_row)
        H, C, A, cmd, S, X, active, goal, prev, obs, ag, dg, info, ok = per_row
        TR.step_rows(H, C, self.P, self.M, self.mode_control, A, cmd, S, X, active, self.mode_index, self.own_brakes,
                     goal, prev, self.sliders, self.speeds, self.T, self.released, self.flat, obs, ag, dg, info, ok)

    def step_env(self, scene: Any, ctl: Any, a: np.ndarray, prev_distance: float) -> None:
        """A single env's step (row 0) of ``ctl`` on ``scene`` from a checked action;
        the controller's state is copied in before and out after."""
        if scene is not self.scene:             # the handles of the scene the env holds now, never a dropped one
            self.H[0] = handles_row(scene)
            self.scene = scene
        read_controller(ctl, self.C[0])
        self.A[0] = a
        self.prev[0] = prev_distance
        self.step(self.A, self.active)
        write_controller(self.C[0], ctl)

    def info(self, collision: np.ndarray | None = None, clearance: np.ndarray | None = None,
             rewards: bool = True) -> dict[str, Any]:
        """Every robot's step info (lm_envs._task_rows.batch_info) of copies of the rows
        now; obstacle envs pass ``collision`` and ``clearance``."""
        info = TR.batch_info({"I": self.I.copy(), "S": self.S.copy(), "X": self.X.copy(), "C": self.C}, rewards)
        return info if collision is None else TR.with_obstacles(info, collision, clearance, self.collision_weight)

    def row_info(self, i: int, collision: bool | None = None, clearance: float | None = None,
                 rewards: bool = True) -> dict[str, Any]:
        """Robot i's step info (lm_envs._task_rows.row_info): Python scalars."""
        info = TR.row_info({"I": self.I[i].tolist(), "S": self.S[i].tolist(), "X": self.X[i].tolist(),
                            "C": self.C[i].tolist()}, rewards)
        return info if collision is None else TR.with_obstacles(info, collision, clearance, self.collision_weight)

    def reward(self) -> np.ndarray:
        """The flat format's reward per robot without the collision term (a view)."""
        return self.I[:, TR.I_REWARD]

    def load(self, i: int, scene: Any, ctl: Any, goal: np.ndarray) -> None:
        """Robot i from a scene and its controller (after a reset or set_state): its
        handles, controller row, goal and state, the statistics of no step, and its
        observation and task numbers; ``prev[i]`` becomes its goal distance."""
        self.H[i] = handles_row(scene)
        read_controller(ctl, self.C[i])
        self.goal[i] = goal
        self.S[i] = 0.0
        self.S[i, K.S_SAT] = 1.0               # StepStats(): never saturated
        K.read_state(self.H[i], self.P, self.X[i])
        r = slice(i, i + 1)
        TR.task_rows(self.C[r], self.X[r], self.S[r], self.goal[r], self.prev[r], self.sliders, self.speeds,
                     self.mode_index, self.T, self.mode_control, self.released, self.flat, self.obs[r], self.ag[r],
                     self.dg[r], self.I[r], self.ok[r], self.active[:1])

    def observation(self, i: int | None = None, extra: np.ndarray | None = None) -> Any:
        """A copy of robot i's observation (all robots' if None), with the obstacle
        features ``extra`` in its last columns."""
        r = slice(None) if i is None else i
        obs = self.obs[r].copy()
        if extra is not None:
            obs[..., obs.shape[-1] - extra.shape[-1]:] = extra
        if self.flat:
            return obs
        return {"observation": obs, "achieved_goal": self.ag[r].copy(), "desired_goal": self.dg[r].copy()}

    def state(self, i: int) -> tuple[dict[str, float], tuple[bool, float, float]]:
        """(Scene.read(), Scene.contact()) of robot i now, from its state row (the same
        floats: lm_envs._kernel.read_state)."""
        x = self.X[i].tolist()
        return dict(zip(_STATE_KEYS, x[:8])), (x[K.X_TOUCH] != 0.0, x[K.X_FT], x[K.X_FN])
