"""Gymnasium environments LMRobot-R1/R2/R3-v0 (one base class, one class per robot)."""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lm_envs.actions import action_size, encode_mode_action
from lm_envs.controller import LowLevelController, Phase, brakes_for
from lm_envs.obstacles import (MAX_OBSTACLES, OBSTACLE_FIELDS, ObstacleLayout, arm_clearance,
                               check_obstacles, obstacle_features)
from lm_envs.observation import obs_fields, state_fields
from lm_envs.params import RobotParams
from lm_envs.physics import Scene
from lm_envs.robot import Mode, RobotModel
from lm_envs.state import check_seed, check_start, check_state, finite
from lm_envs.task import (COLLISION_WEIGHT, DEFAULT_GOAL_RANGE, DEFAULT_START_RANGE, DEFAULT_THETA1_RANGE,
                          DEFAULT_TOLERANCE, DEFAULT_VELOCITY_TOLERANCE, EFFORT_WEIGHT, PROGRESS_WEIGHT, SLIP_WEIGHT,
                          SUCCESS_BONUS, TASK_KWARGS, TaskConfig, finite_pair, goal_reward)

CONTROLS = ("mode", "torque")
OBS_FORMATS = ("flat", "goal")
RENDER_MODES = ("rgb_array", "human")

VALID_KWARGS = ("control", "obs_format", "params", "render_mode", "obstacles") + TASK_KWARGS
RESET_OPTIONS = ("start", "goal", "obstacles")


def _check_choices(control: str, obs_format: str, render_mode: str | None) -> None:
    """The env's choices, each refused with the valid ones."""
    if control not in CONTROLS:
        raise ValueError(f"control={control!r} is not valid; choose one of {list(CONTROLS)}")
    if obs_format not in OBS_FORMATS:
        raise ValueError(f"obs_format={obs_format!r} is not valid; choose one of {list(OBS_FORMATS)}")
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode={render_mode!r} is not valid; choose None or one of {list(RENDER_MODES)}")


def _obstacle_setting(obstacles: Any) -> tuple[ObstacleLayout | None, tuple | None]:
    """(random layout, fixed circles) of the ``obstacles`` kwarg; (None, None) for None."""
    if obstacles is None:
        return None, None
    if isinstance(obstacles, str):
        if obstacles != "random":
            raise ValueError(f"obstacles={obstacles!r} is not valid; choose None, 'random', an ObstacleLayout "
                             f"or a list of (x, y, r) circles [m]")
        return ObstacleLayout(), None
    if isinstance(obstacles, ObstacleLayout):
        return obstacles, None
    if isinstance(obstacles, Mapping):
        try:
            return ObstacleLayout(**{k: tuple(v) if isinstance(v, list) else v for k, v in obstacles.items()}), None
        except TypeError as e:
            raise ValueError(f"obstacles={obstacles!r}: a dict gives ObstacleLayout fields "
                             f"(count, radius, along, tries): {e}") from None
    return None, check_obstacles(obstacles)


def action_array(action: Any, shape: tuple[int, ...], who: str) -> np.ndarray:
    """An action (or a batch of them) as float64 of ``shape``; non-numeric input and a
    wrong shape raise ValueError naming ``who`` and the expected shape."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be numeric with shape {shape}, got {action!r}") from None
    if a.shape != shape:
        raise ValueError(f"action has shape {a.shape}; {who} expects {shape}")
    return a


class LMRobotEnv(gym.Env):
    """Shared implementation; use :class:`R1Env`, :class:`R2Env`, :class:`R3Env`.

    See the robot classes for the full documentation.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10}
    robot: str = ""

    def __init__(
        self,
        control: str = "mode",
        obs_format: str = "flat",
        params: RobotParams | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        goal_range: Sequence[float] = DEFAULT_GOAL_RANGE,
        start_range: float = DEFAULT_START_RANGE,
        theta1_range: Sequence[float] = DEFAULT_THETA1_RANGE,
        tolerance: float = DEFAULT_TOLERANCE,
        velocity_tolerance: float = DEFAULT_VELOCITY_TOLERANCE,
        progress_weight: float = PROGRESS_WEIGHT,
        success_bonus: float = SUCCESS_BONUS,
        slip_weight: float = SLIP_WEIGHT,
        effort_weight: float = EFFORT_WEIGHT,
        obstacles: Any = None,
        collision_weight: float = COLLISION_WEIGHT,
        **unknown: Any,
    ):
        if unknown:
            raise ValueError(f"unknown argument(s) {sorted(unknown)} for {type(self).__name__}; valid: "
                             f"{sorted(VALID_KWARGS)}")
        _check_choices(control, obs_format, render_mode)
        task = TaskConfig.from_kwargs(
            goal_range=goal_range, start_range=start_range, theta1_range=theta1_range, tolerance=tolerance,
            velocity_tolerance=velocity_tolerance, progress_weight=progress_weight, success_bonus=success_bonus,
            slip_weight=slip_weight, effort_weight=effort_weight, collision_weight=collision_weight)
        self._set_robot(params, obstacles)
        self.control = control
        self.obs_format = obs_format
        self.render_mode = render_mode
        self._set_task(task, theta1_range)
        self._init_kwargs = dict(**task.as_kwargs(), control=control, obs_format=obs_format, params=self.params,
                                 render_mode=render_mode, obstacles=self._layout or self._fixed_obstacles)
        self.metadata = dict(self.metadata, render_fps=self.params.control_hz)
        self._set_spaces()
        self._reset_fields()

    def _set_robot(self, params: Any, obstacles: Any) -> None:
        """The robot's parameters and model, the obstacle setting and torque control's mode table."""
        self.params = RobotParams.from_any(params)
        self.model = RobotModel(self.robot, self.params)
        self._layout, self._fixed_obstacles = _obstacle_setting(obstacles)
        self.has_obstacles = obstacles is not None
        self.obstacles: tuple = ()

    def _set_task(self, task: TaskConfig, theta1_range: Any) -> None:
        """The task's ranges, tolerances and reward weights (``theta1_range`` as given, for the message)."""
        self.task = task
        self.theta1_range = task.theta1_range
        if not self._theta1_parts():
            (a, b), (c, d) = self.model.contact_theta1_intervals()
            raise ValueError(f"theta1_range={theta1_range!r} leaves no start angle: starts lie in [{a:.4f}, {b:.4f}] "
                             f"or [{c:.4f}, {d:.4f}] rad (edge guard and fold band of the params)")
        self.start_range = task.start_range
        self.set_goal_range(task.goal_range)
        self._weights = task.weights
        self.reward_weights = task.weights.as_dict()
        self.tolerance = task.tolerance
        self.velocity_tolerance = task.velocity_tolerance

    def _set_spaces(self) -> None:
        """The action and observation spaces of the control and observation format."""
        m = self.model
        self.modes = m.modes
        self.sliders = m.sliders
        self.action_space = spaces.Box(-1.0, 1.0, shape=(action_size(m, self.control),), dtype=np.float32)
        n_obst = len(OBSTACLE_FIELDS) * MAX_OBSTACLES if self.has_obstacles else 0
        self.max_obstacles = MAX_OBSTACLES if self.has_obstacles else 0
        flat_n = len(obs_fields(self.robot)) + n_obst
        if self.obs_format == "flat":
            self.observation_space = spaces.Box(-np.inf, np.inf, shape=(flat_n,), dtype=np.float32)
            self._obs_width = flat_n
        else:
            k = len(self.sliders)
            self.observation_space = spaces.Dict({
                "observation": spaces.Box(-np.inf, np.inf, shape=(len(state_fields(self.robot)) + n_obst,),
                                          dtype=np.float32),
                "achieved_goal": spaces.Box(-np.inf, np.inf, shape=(k,), dtype=np.float32),
                "desired_goal": spaces.Box(-np.inf, np.inf, shape=(k,), dtype=np.float32),
            })
            self._obs_width = self.observation_space["observation"].shape[0]
        if self.obs_format == "goal":
            self.compute_reward = self._goal_reward

    def _reset_fields(self) -> None:
        """No scene yet: the episode's fields before the first reset."""
        self._scene: Scene | None = None
        self._ctl: LowLevelController | None = None
        self._goal = np.zeros(len(self.sliders))
        self._goal_list = [0.0] * len(self.sliders)
        self._renderer = None
        self._last_info: dict[str, Any] = {}
        self._contact = (False, 0.0, 0.0)
        self._elapsed = 0
        self._episode_steps = 0         # steps since the last reset (truncation; set_state keeps it)
        self._version = 0               # bumped by every change of scene or controller (the batch reloads)
        self._owner: tuple | None = None  # (weakref to an LMRobotVectorEnv, index) of a batch holding this env
        self._krows: Any = None         # this robot's lm_envs._rows.KernelRows (made at the first reset)
        self._state_now: dict[str, float] = {}
        self._prev_distance = 0.0

    def _pull(self) -> None:
        """Bring this env up to date with the batch that steps it (if any) before Python reads it."""
        if self._owner is not None:
            batch = self._owner[0]()
            if batch is not None:
                batch._sync_env(self._owner[1])

    def set_goal_range(self, goal_range: Sequence[float]) -> None:
        """Range (low, high) [m] of the sampled goal displacement |goal - start| per
        slider, from the next reset on (e.g. for a curriculum; default (0.05, 2.0))."""
        lo, hi = finite_pair(goal_range, "goal_range")
        if lo < 0:
            raise ValueError(f"goal_range must be non-negative magnitudes, got {goal_range!r}")
        self._check_reach(self.start_range, hi)
        self.goal_range = (lo, hi)

    def _check_reach(self, start_range: float, goal_max: float) -> None:
        """Every sampled start and goal keeps the sliders on their rails and the foot on
        the platform (R2, R3); otherwise the ranges raise, naming the largest valid ones."""
        m = self.model
        k = 2.0 if (m.has_base and m.has_platform) else 1.0   # R3: delta = xi - alpha spans both ranges
        room = m.slider_limit() if m.has_platform else m.position_limit()
        if k * (start_range + goal_max) > room or start_range + goal_max > m.position_limit():
            raise ValueError(
                f"start_range={start_range} m with goal distances up to {goal_max} m can put the foot beside the "
                f"platform or a slider off its rail: {self.robot} needs "
                f"{'2 * ' if k == 2.0 else ''}(start_range + goal_range[1]) <= {room:.6g} m")

    # ================================================================ actions
    def encode_action(self, mode: Mode | int | str, u: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
        """(mode, u [rad/s]) -> action vector of the mode-control Box.

        The chosen mode gets score +1, the others -1; u is divided by u_max and
        clipped to [-1, 1]. In contact modes only u[0] matters (theta1 rate).
        """
        if self.control != "mode":
            raise ValueError("encode_action is for control='mode'; in control='torque' the action "
                             "is the torques / tau_max (R3: plus base and platform brake scores)")
        return encode_mode_action(self.model, mode, u)

    def decode_action(self, action: Any) -> tuple[Mode, np.ndarray]:
        """Action vector -> (Mode, u [rad/s]) for control='mode'."""
        if self.control != "mode":
            raise ValueError("decode_action is for control='mode'")
        from lm_envs._task_rows import encode_command      # the step's own encoding (numba: loaded lazily)
        k = self._rows()
        cmd = np.zeros(4)
        encode_command(self._check_action(action), True, k.mode_index, self.params.u_max, self.params.tau_max,
                       False, cmd)
        return Mode(int(cmd[0])), cmd[1:3].copy()

    def _check_action(self, action: Any) -> np.ndarray:
        """Validated action as float64 (NaN/inf and wrong shapes raise)."""
        a = action_array(action, self.action_space.shape,
                         f"{self.spec.id if self.spec else self.robot} ({self.control} control)")
        if not np.isfinite(a).all():
            raise ValueError(f"action contains NaN or inf: {a!r}")
        return a

    # ================================================================== reset
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._pull()
        check_seed(seed)
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict with keys from {list(RESET_OPTIONS)} or None, got {options!r}")
        super().reset(seed=seed)
        start, goal, circles = self._task(options)
        th1 = start["theta1"]
        state = {
            "xi": start.get("xi", 0.0), "alpha": start.get("alpha", 0.0),
            "theta1": th1, "theta2": self.model.s1_theta2(th1),
            "mode": int(self.model.contact_modes[0]), "phase": int(Phase.CONTACT),
            "goal": goal, "elapsed_steps": 0, "obstacles": circles,
        }
        self._build(state)
        self._ctl.settle()
        k = self._load_rows()
        if not self._contact[0]:
            raise RuntimeError(f"reset left the foot off its surface (start {start}); please report the seed")
        self._elapsed = 0
        self._episode_steps = 0
        info = k.row_info(0, rewards=False)
        self._last_info = info
        return self._observation(k), info

    def _task(self, options: dict[str, Any] | None) -> tuple[dict[str, float], dict[str, float], tuple]:
        rng = self.np_random
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: {list(RESET_OPTIONS)}")
        user_circles = None
        if options.get("obstacles") is not None:
            if not self.has_obstacles:
                raise ValueError("options['obstacles'] needs an env made with obstacles (e.g. obstacles=[] or "
                                 "'random', or an -Obstacles-v0 id): the observation has no obstacle slots")
            user_circles = check_obstacles(options["obstacles"], "options['obstacles']")
        valid_start = self.sliders + ("theta1",)
        user_start = self._check_option(options.get("start"), "start", valid_start)
        user_goal = self._check_option(options.get("goal"), "goal", self.sliders)
        start = {s: float(rng.uniform(-self.start_range, self.start_range)) for s in self.sliders}
        start["theta1"] = self._sample_theta1(rng)
        disp = {s: float(rng.uniform(*self.goal_range)) * (1.0 if rng.random() < 0.5 else -1.0)
                for s in self.sliders}
        start.update(user_start)
        # sliders without a user goal keep the sampled displacement from the start
        goal = {s: start[s] + disp[s] for s in self.sliders}
        goal.update(user_goal)
        check_start(self.model, start, goal)
        return start, goal, self._task_obstacles(user_circles, start, goal)

    def _task_obstacles(self, user: tuple | None, start: dict[str, float], goal: dict[str, float]) -> tuple:
        """This episode's circles: the reset option's, the fixed ones, or a random
        layout (ObstacleLayout.sample); a circle overlapping the arm at the start raises."""
        if user is not None:
            circles = user
        elif self._layout is not None:
            return self._layout.sample(self.model, self.np_random, start, goal)
        else:
            circles = self._fixed_obstacles or ()
        th1 = start["theta1"]
        if circles and float(arm_clearance(self.model, start.get("xi", 0.0), th1,
                                           self.model.s1_theta2(th1), circles)) <= 0.0:
            raise ValueError(f"obstacles {list(circles)} overlap the robot at its start {start}: move the circles "
                             f"or the start")
        return circles

    def _theta1_parts(self) -> list[tuple[float, float]]:
        """theta1_range cut to where a contact stroke may rest (RobotModel.contact_theta1_intervals)."""
        lo, hi = self.theta1_range
        return [(max(lo, a), min(hi, b)) for a, b in self.model.contact_theta1_intervals() if min(hi, b) > max(lo, a)]

    def _sample_theta1(self, rng: np.random.Generator) -> float:
        """Uniform on theta1_range inside the edge guard and outside the fold band."""
        parts = self._theta1_parts()
        total = sum(b - a for a, b in parts)
        x = float(rng.uniform(0.0, total))
        for a, b in parts:
            if x <= b - a:
                return a + x
            x -= b - a
        return parts[-1][1]

    def _check_option(self, value: Any, name: str, valid: Sequence[str]) -> dict[str, float]:
        if value is None:
            return {}
        if not isinstance(value, Mapping):
            raise ValueError(f"options[{name!r}] must be a dict with keys from {list(valid)}, got {value!r}")
        out = {}
        for k, v in value.items():
            if k not in valid:
                raise ValueError(f"options[{name!r}] key {k!r} is not valid for {self.robot}; valid: {list(valid)}")
            fv = finite(v, f"options[{name!r}][{k!r}]")
            out[k] = fv
        return out

    def _build(self, state: dict[str, Any]) -> None:
        """Build the scene and controller of ``state`` aside, then swap them in: if the
        build or the restore of its ``physics`` raises, the env keeps its old scene."""
        mode = self.model.check_mode(state["mode"])
        phase = Phase(int(state.get("phase", Phase.CONTACT)))
        braked = brakes_for(self.model, mode, phase)
        build_state = dict(state)
        build_state["base_braked"], build_state["platform_braked"] = braked
        obstacles = tuple(state.get("obstacles", ()))
        scene = Scene(self.model, build_state, obstacles)
        try:
            ctl = LowLevelController(scene, mode, phase, state.get("touchdown_x"))
            if "physics" in state:
                scene.restore(state["physics"])
                ctl.fx_filtered = float(state["physics"]["fx_filtered"])
        except BaseException:
            scene.dispose()
            raise
        self._version += 1
        if self._scene is not None:
            self._scene.dispose()
        self._scene, self._ctl, self.obstacles = scene, ctl, obstacles
        self._goal = np.array([float(state["goal"][s]) for s in self.sliders])
        self._goal_list = [float(v) for v in self._goal]

    # =================================================================== step
    def step(self, action: Any):
        self._pull()
        if self._scene is None:
            raise RuntimeError("call reset() before step()")
        a = self._check_action(action)
        self._version += 1
        touches = self._scene.obstacle_contacts
        k = self._krows
        k.step_env(self._scene, self._ctl, a, self._prev_distance)
        self._elapsed += 1
        self._episode_steps += 1
        self._check_finite(k)
        self._state_now, self._contact = k.state(0)
        self._prev_distance = float(k.prev[0])
        obs = self._observation(k)
        info, reward = self._step_info(k, touches, obs)
        self._last_info = info
        if self.render_mode == "human":
            self.render()
        return obs, reward, info["is_success"], False, info

    def _step_info(self, k: Any, touches: int, obs: Any) -> tuple[dict[str, Any], float]:
        """The step's info and reward from the kernel rows (lm_envs._task_rows)."""
        collision = clearance = None
        if self.has_obstacles:
            collision, clearance = self._scene.obstacle_contacts > touches, self._clearance()
        info = k.row_info(0, collision, clearance)
        if self.obs_format == "goal":
            return info, float(goal_reward(obs["achieved_goal"], obs["desired_goal"]))
        reward = k.reward()[0]
        return info, float(reward + info["reward_collision"] if self.has_obstacles else reward)

    def _rows(self) -> Any:
        """This env's kernel rows (lm_envs._rows.KernelRows, a batch of one)."""
        if self._krows is None:
            from lm_envs._rows import KernelRows     # numba starts at the first reset, not at import
            self._krows = KernelRows(self.model, 1, self.control, self.obs_format, self.task, self._obs_width)
        return self._krows

    def _load_rows(self) -> Any:
        """The kernel rows from the scene and controller now (after a reset or set_state):
        the state, contact, goal distance and observation the next step starts from."""
        k = self._rows()
        k.load(0, self._scene, self._ctl, self._goal)
        k.scene = self._scene
        self._check_finite(k)
        self._state_now, self._contact = k.state(0)
        self._prev_distance = float(k.prev[0])
        return k

    def _check_finite(self, k: Any) -> None:
        if not k.ok[0]:
            raise RuntimeError(f"physics diverged (state {k.state(0)[0]} is not finite in float32); please report "
                               f"the seed and actions")

    def _observation(self, k: Any) -> Any:
        """The observation of the kernel rows' state, with the obstacle features."""
        extra = None
        if self.has_obstacles:
            extra = np.array(obstacle_features(self.obstacles, self._state_now["xi"]), dtype=np.float32)
        return k.observation(0, extra)

    def _goal_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> np.ndarray | float:
        """``compute_reward`` (bound only for obs_format="goal", as SB3 detects goal envs
        by that attribute). Goal-format reward: minus the Euclidean goal distance [m]; vectorised over
        leading axes (HER relabelling). Slip and effort penalties are not included
        (they do not depend on the goal)."""
        return goal_reward(achieved_goal, desired_goal)

    # ======================================================== obs and info
    def _clearance(self) -> float:
        """Smallest robot-obstacle distance [m] now (lm_envs.obstacles.arm_clearance)."""
        s = self._state_now
        return float(arm_clearance(self.model, s["xi"], s["theta1"], s["theta2"], self.obstacles))

    # ================================================================= state
    def get_state(self) -> dict[str, Any]:
        """Positions, velocities, mode, phase, goal and brake anchors (named fields)."""
        self._pull()
        if self._scene is None:
            raise RuntimeError("call reset() before get_state()")
        s = dict(self._scene.read())
        if not self.model.has_base:
            s.pop("xi"), s.pop("xi_dot")
        if not self.model.has_platform:
            s.pop("alpha"), s.pop("alpha_dot")
        s.update(mode=self._ctl.mode, phase=int(self._ctl.phase), touchdown_x=self._ctl.touchdown_x,
                 goal={k: float(v) for k, v in zip(self.sliders, self._goal)},
                 brake_anchors=self._scene.brake_anchors(), elapsed_steps=self._elapsed)
        if self.has_obstacles:
            s["obstacles"] = [list(c) for c in self.obstacles]
        s["physics"] = dict(self._scene.snapshot(), fx_filtered=self._ctl.fx_filtered,
                            params=dataclasses.asdict(self.params))
        return s

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Set the env to a state of :meth:`get_state`: the next steps are those the
        original env took from there, bit for bit (the ``physics`` entry carries the
        exact bodies and Chipmunk's solver caches). A state without ``physics`` is
        rebuilt from its named fields with cold solver caches (see :mod:`lm_envs.state`).

        The whole state is validated first: a bad field raises ``ValueError`` naming it,
        and the env is left as it was.

        Truncation (``TimeLimit``, and ``gym.make_vec``'s own) counts the steps since the
        last ``reset()``, as Gymnasium's ``TimeLimit`` does: ``set_state`` restores
        ``elapsed_steps`` (what ``get_state`` reports) but not that count.
        """
        self._pull()
        checked = check_state(self.model, state, {p.name: int(p) for p in Phase}, self.has_obstacles)
        self._build(checked)
        self._elapsed = checked["elapsed_steps"]
        self._load_rows()

    # ============================================================== pickling
    def __getstate__(self) -> dict[str, Any]:
        """Pickle / deepcopy support (Ray, vector-env back-ends and tree search ship
        envs): the constructor arguments, the current goal range, the RNG and
        :meth:`get_state`; the copy continues the original bit for bit."""
        self._pull()
        return {"init": dict(self._init_kwargs), "goal_range": self.goal_range,
                "np_random": self.np_random.bit_generator.state if self._np_random is not None else None,
                "np_random_seed": self._np_random_seed,
                "state": self.get_state() if self._scene is not None else None,
                "episode_steps": self._episode_steps, "last_info": self._last_info, "spec": self.spec}

    def __setstate__(self, saved: dict[str, Any]) -> None:
        self.__init__(**saved["init"])
        self.spec = saved["spec"]
        self.set_goal_range(saved["goal_range"])
        if saved["np_random"] is not None:
            rng = np.random.Generator(np.random.PCG64())
            rng.bit_generator.state = saved["np_random"]
            self._np_random, self._np_random_seed = rng, saved["np_random_seed"]
        if saved["state"] is not None:
            self.set_state(saved["state"])
            self._last_info = saved["last_info"]
            self._episode_steps = int(saved.get("episode_steps", self._elapsed))

    # ================================================================ render
    def render(self):
        self._pull()
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array' or 'human'")
            return None
        if self._scene is None:
            raise RuntimeError("call reset() before render()")
        from lm_envs.rendering import Renderer
        if self._renderer is None:
            self._renderer = Renderer(self.model, self.render_mode)
        mode = self._last_info.get("mode", self._ctl.mode) if self._last_info else self._ctl.mode
        return self._renderer.draw(self._scene.read(), dict(zip(self.sliders, self._goal)),
                                   mode, self._last_info, self.params.control_hz, self.obstacles)

    def close(self) -> None:
        self._version += 1
        if self._scene is not None:
            self._scene.dispose()
            self._scene = None
            self._ctl = None
        self._krows = None              # and its handles of the dropped scene
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
