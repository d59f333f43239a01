"""Oracle policies: the planners acting through the envs' own action interface.

``ORACLE_METHODS`` names them (the one list every script and table uses):

* ``"stroke"``: the kinematic stroke planner (Sec. 4, no bracket needed away from
  the fold), executed closed loop with re-planning.
* ``"bracket"``: the paper's Philip Hall / Lie-bracket construction (Sec. 4, corrected).
* ``"feedback"``: the stroke oracle as a state-feedback law
  (:class:`baselines.executor.FeedbackExecutor`): every action a function of the
  observation alone, the expert that behaviour cloning and DAgger imitate.
* ``"geometric"``: the geometric planner of Sec. 3 (:mod:`baselines.geometric`): an
  OMPL path among the obstacle circles reduced to transit and transfer leaves, run by
  the shared executor; for envs with obstacles (and without: then it plans the
  stroke oracle's kind of plan through OMPL).
* ``"dynamic"``: the torque-level oracle of Sec. 5 (:mod:`baselines.dynamic`):
  time-optimal contact strokes and torque-limited swings, for ``control="torque"``
  envs. On a mode-control env it raises: the mode controller's velocity loop, force
  filter and half-cone braking set a stroke's timing, so the time-optimal profile
  can only be flown in torque control (``ORACLE_CONTROL``).

The kinematic and geometric oracles act through contact-mode actions (``control="mode"``).
"""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from baselines.dynamic import DynamicConfig, DynamicExecutor, DynamicPlanner, DynamicReport
from baselines.executor import HOLD_TOLERANCE, SWITCH_TOL, Executor, FeedbackExecutor
from baselines.geometric import GeometricPlanner
from baselines.planner import SIZINGS, KinematicPlanner
from lm_envs.actions import action_size
from lm_envs.task import DEFAULT_TOLERANCE
from lm_envs.obstacles import obstacles_from_fields
from lm_envs.observation import decode_observation, obs_fields, robot_name, state_fields
from lm_envs.params import RobotParams
from lm_envs.robot import ROBOT_NAMES
from lm_envs.robot import RobotModel



ORACLE_METHODS = ("stroke", "bracket", "feedback", "geometric", "dynamic")
ORACLE_CONTROL = {"stroke": "mode", "bracket": "mode", "feedback": "mode", "geometric": "mode", "dynamic": "torque"}
OBSTACLE_KEY_DIGITS = 3   # obstacle coordinates rounded to mm in an oracle's task key (the observation is float32)


def oracle_env_kwargs(method: str) -> dict[str, str]:
    """The env kwargs an oracle needs on a registered id ({} or {"control": "torque"})."""
    if method not in ORACLE_METHODS:
        raise ValueError(f"method={method!r} is not valid; choose one of {list(ORACLE_METHODS)}")
    return {} if ORACLE_CONTROL[method] == "mode" else {"control": ORACLE_CONTROL[method]}


class BatchedOracle:
    """An SB3-style policy: ``predict(obs, state, episode_start, deterministic)``.

    Works from observations alone (via :func:`lm_envs.decode_observation`), for a
    single observation or a batch from any vector env; one executor per batch entry
    (``_executor``, the subclass's). An executor is reset when its episode starts
    (``episode_start``) or its goal moves.

    Args:
        model: the robot model of the env it acts on (its params).
        method: one of ``ORACLE_METHODS``.
        tolerance: the env's success tolerance [m]; the executors hold within 0.4 of it.
    """

    def __init__(self, model: RobotModel, method: str, tolerance: float = DEFAULT_TOLERANCE):
        if method not in ORACLE_METHODS:
            raise ValueError(f"method={method!r} is not valid; choose one of {list(ORACLE_METHODS)}")
        self.model = model
        self.method = method
        # the executors hold (stop correcting) within 0.4 of the task tolerance, at most 8 mm
        self.hold_tolerance = min(HOLD_TOLERANCE, 0.4 * tolerance)
        self.executors: list[Any] = []
        self._goals: list[tuple] = []
        # the observation layout of the env it was made for (make_oracle sets it): with
        # obstacle slots (True), without (False), or either (None: built directly)
        self.obstacles: bool | None = None

    def _check_observation(self, observation: Any) -> None:
        """Observations of another layout than the env's, and non-finite ones, raise."""
        state = observation["observation"] if isinstance(observation, dict) else observation
        try:
            arr = np.asarray(state, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"observation must be numeric, got {type(state).__name__}") from None
        goal_format = isinstance(observation, dict)
        if self.obstacles is not None and arr.ndim >= 1:
            fields = state_fields if goal_format else obs_fields
            want = len(fields(self.model.name, self.obstacles))
            if arr.shape[-1] != want:
                other = len(fields(self.model.name, not self.obstacles))
                what = ("an env with obstacle slots (an -Obstacles-v0 id)" if arr.shape[-1] == other and
                        not self.obstacles else "an env without obstacle slots" if arr.shape[-1] == other else
                        "another env")
                raise ValueError(f"this {self.method} oracle was made for {self.model.name} "
                                 f"{'with' if self.obstacles else 'without'} obstacles ({want} observation fields); "
                                 f"the observation has {arr.shape[-1]}: it comes from {what}; make the oracle for "
                                 f"that env (make_oracle(env))")
        if not np.all(np.isfinite(arr)):
            raise ValueError("observation contains NaN or inf")

    def _executor(self) -> Any:
        raise NotImplementedError

    def _task_key(self, f: dict[str, float]) -> tuple:
        """What identifies a task in decoded fields (a change resets the executor): the goals."""
        return tuple(f[s + "_goal"] for s in self.model.sliders)

    def _new_task(self, executor: Any, f: dict[str, float]) -> None:
        """Hook: a new task starts for ``executor`` (fields ``f`` of its first observation)."""

    def reset(self) -> None:
        for ex in self.executors:
            ex.reset()
        self._goals = [None] * len(self.executors)

    def label(self, observation: Any) -> np.ndarray:
        """The oracle's action in any state, planned afresh from the observation alone
        (a new executor per state, none of the episode's plan): the DAgger label of a
        state the learner visits. Single or batched observations, like ``predict``; it
        does not touch the executors ``predict`` uses."""
        self._check_observation(observation)
        fields = decode_observation(self.model, observation)
        single = np.ndim(fields["theta1"]) == 0
        rows = []
        for i in range(1 if single else len(fields["theta1"])):
            f = {k: float(v if single else v[i]) for k, v in fields.items()}
            executor = self._executor()
            self._new_task(executor, f)
            rows.append(executor.act(f))
        out = np.stack(rows)
        return out[0] if single else out

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        self._check_observation(observation)
        fields = decode_observation(self.model, observation)
        single = np.ndim(fields["theta1"]) == 0
        n = 1 if single else len(fields["theta1"])
        while len(self.executors) < n:
            self.executors.append(self._executor())
            self._goals.append(None)
        starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        actions = []
        for i in range(n):
            f = {k: float(v if single else v[i]) for k, v in fields.items()}
            key = self._task_key(f)
            if starts[i] or key != self._goals[i]:
                self.executors[i].reset()
                self._goals[i] = key
                self._new_task(self.executors[i], f)
            actions.append(self.executors[i].act(f))
        out = np.stack(actions)
        return (out[0] if single else out), state


class OraclePolicy(BatchedOracle):
    """The kinematic oracles (``stroke``, ``bracket``, ``feedback``) through contact-mode
    actions; see :class:`BatchedOracle`. ``sizing``: bracket loop sizing, ``"exact"`` or
    ``"philip_hall"`` (bracket only)."""

    def __init__(self, model: RobotModel, method: str = "stroke", sizing: str = "exact",
                 tolerance: float = DEFAULT_TOLERANCE):
        super().__init__(model, method, tolerance)
        if ORACLE_CONTROL[method] != "mode" or method == "geometric":
            kinematic = [m for m, c in ORACLE_CONTROL.items() if c == "mode" and m != "geometric"]
            raise ValueError(f"OraclePolicy takes the contact-mode oracles {kinematic}; method={method!r} is "
                             f"another class's (make_oracle builds every oracle)")
        if sizing not in SIZINGS:
            raise ValueError(f"sizing={sizing!r} is not valid; choose one of {list(SIZINGS)}")
        self.sizing = sizing
        self.planner = KinematicPlanner(model, "stroke" if method == "feedback" else method, sizing)
        # the feedback law leaves a segment for another within 0.75 of the tolerance, at most 15 mm
        self.switch_tolerance = max(self.hold_tolerance, min(SWITCH_TOL, 0.75 * tolerance))

    @property
    def plan_times(self) -> list[float]:
        return [t for ex in self.executors for t in ex.plan_times]

    def _executor(self) -> Executor:
        if self.method == "feedback":
            return FeedbackExecutor(self.model, self.planner, self.hold_tolerance, self.switch_tolerance)
        return Executor(self.model, self.planner, self.hold_tolerance)


class GeometricOracle(BatchedOracle):
    """The geometric oracle (``method="geometric"``): per batch entry an
    :class:`Executor` (FREE legs at the clearance height) of its own
    :class:`baselines.geometric.GeometricPlanner`, given that env's circles from the
    observation's obstacle slots at each new task; see :class:`BatchedOracle`.
    ``reports`` gives per entry the planning of its current episode."""

    def __init__(self, model: RobotModel, tolerance: float = DEFAULT_TOLERANCE, seed: int = 0):
        super().__init__(model, "geometric", tolerance)
        self.seed = int(seed)

    def _executor(self) -> Executor:
        planner = GeometricPlanner(self.model, seed=self.seed + 1000 * len(self.executors))
        return Executor(self.model, planner, self.hold_tolerance, hold_clearance=True)

    def _task_key(self, f: dict[str, float]) -> tuple:
        circles = obstacles_from_fields(f, f.get("xi", 0.0))
        return super()._task_key(f) + tuple(round(v, OBSTACLE_KEY_DIGITS) for c in circles for v in c)

    def _new_task(self, executor: Executor, f: dict[str, float]) -> None:
        executor.planner.obstacles = tuple(obstacles_from_fields(f, f.get("xi", 0.0)))
        executor.plan_times.clear()
        executor.planner.failures = executor.planner.fallbacks = 0

    @property
    def plan_times(self) -> list[float]:
        return [t for ex in self.executors for t in ex.plan_times]

    @property
    def reports(self) -> list[dict[str, Any]]:
        """Per batch entry: plans made this episode, their times [s], how many found no
        plan and how many reduced the grid path instead of OMPL's."""
        return [{"plans": len(ex.plan_times), "plan_times": list(ex.plan_times),
                 "failures": ex.planner.failures, "fallbacks": ex.planner.fallbacks} for ex in self.executors]


class DynamicOracle(BatchedOracle):
    """The torque-level oracle (``method="dynamic"``): one
    :class:`baselines.dynamic.DynamicExecutor` per batch entry, acting through the
    env's torque actions (R3: with its brake scores); see :class:`BatchedOracle`.
    ``reports`` gives each executor's :class:`baselines.dynamic.DynamicReport` of its
    current episode."""

    def __init__(self, model: RobotModel, tolerance: float = DEFAULT_TOLERANCE, config: DynamicConfig | None = None):
        super().__init__(model, "dynamic", tolerance)
        self.planner = DynamicPlanner(model)
        self.config = config or DynamicConfig()

    def _executor(self) -> DynamicExecutor:
        return DynamicExecutor(self.planner, self.hold_tolerance, self.config)

    @property
    def plan_times(self) -> list[float]:
        return [ex.report.plan_time / ex.report.plans for ex in self.executors if ex.report.plans]

    @property
    def reports(self) -> list[DynamicReport]:
        return [ex.report for ex in self.executors]


def env_obstacles(env: Any) -> bool | None:
    """Whether an env id, env or vector env has obstacle slots in its observation (None: unknown)."""
    if isinstance(env, str):
        name = env.split(":")[-1] if env not in ROBOT_NAMES else f"LMRobot-{env}-v0"
        return (gym.spec(name).kwargs or {}).get("obstacles") is not None
    unwrapped = getattr(env, "unwrapped", None)
    if hasattr(unwrapped, "has_obstacles"):
        return bool(unwrapped.has_obstacles)
    try:
        return bool(env.get_attr("has_obstacles")[0])
    except (AttributeError, ValueError, TypeError):
        return None


def env_facts(env: Any) -> tuple[RobotModel, float, str, tuple]:
    """(robot model, success tolerance, control, single-env action shape) of an env
    id, a Gymnasium env, a Gymnasium vector env (sync, async, or this project's) or an
    SB3 VecEnv. An env id gives its registered kwargs (defaults where it has none)."""
    if isinstance(env, str):
        name = robot_name(env)
        env_id = env.split(":")[-1] if env not in ROBOT_NAMES else f"LMRobot-{env}-v0"
        kwargs = dict(gym.spec(env_id).kwargs or {})
        model = RobotModel(name, RobotParams.from_any(kwargs.get("params")))
        control = kwargs.get("control", "mode")
        shape = (len(model.modes) + 2,) if control == "mode" else None
        return model, float(kwargs.get("tolerance", DEFAULT_TOLERANCE)), control, shape
    unwrapped = getattr(env, "unwrapped", None)
    if isinstance(getattr(unwrapped, "model", None), RobotModel) and not isinstance(unwrapped, gym.vector.VectorEnv):
        return unwrapped.model, float(unwrapped.tolerance), unwrapped.control, env.action_space.shape
    get_attr = getattr(env, "get_attr", None)
    if get_attr is not None:         # Gymnasium VectorEnv or SB3 VecEnv
        try:
            values = [get_attr(k) for k in ("model", "tolerance", "control")]
        except (AttributeError, ValueError):
            values = None
        if values and isinstance(values[0][0], RobotModel):
            space = getattr(env, "single_action_space", None) or getattr(env, "action_space", None)
            return values[0][0], float(values[1][0]), values[2][0], getattr(space, "shape", None)
    raise ValueError(f"cannot tell the LMRobot env of {env!r}: pass an env id, an LMRobot env, a Gymnasium "
                     f"vector env or an SB3 VecEnv of LMRobot envs")


def make_oracle(env: Any, method: str = "stroke", sizing: str = "exact", config: DynamicConfig | None = None
                ) -> BatchedOracle:
    """The oracle ``method`` (one of ``ORACLE_METHODS``) for an env id
    ('LMRobot-R3-v0', 'R3'), an env, a Gymnasium vector env or an SB3 VecEnv: it
    uses that env's ``RobotParams`` and success tolerance (an id: its registered
    kwargs). The kinematic and geometric oracles act through contact-mode actions
    (``control="mode"``; the geometric one reads the circles of an obstacle env from
    its observation), the dynamic one through torques (``control="torque"``),
    always the raw env's action space (not an agent wrapper's). An env id with the
    dynamic oracle is taken in torque control (``oracle_env_kwargs``).
    The oracle checks each observation: one of another layout (with or without the
    obstacle slots of the env it was made for) or with NaN / inf raises ValueError.
    ``config``: the dynamic oracle's :class:`baselines.dynamic.DynamicConfig`."""
    if config is not None and method != "dynamic":
        raise ValueError(f"config is the dynamic oracle's (baselines.dynamic.DynamicConfig), not the {method} oracle's")
    oracle = _make_oracle(env, method, sizing, config)
    oracle.obstacles = env_obstacles(env)
    return oracle


def _make_oracle(env: Any, method: str, sizing: str, config: DynamicConfig | None) -> BatchedOracle:
    if method not in ORACLE_METHODS:
        raise ValueError(f"method={method!r} is not valid; choose one of {list(ORACLE_METHODS)}")
    model, tolerance, control, shape = env_facts(env)
    if method == "dynamic":
        if isinstance(env, str):         # an id: the oracle's env is made with oracle_env_kwargs
            control, shape = "torque", None
        return _dynamic_oracle(model, tolerance, control, shape, config)
    if control != "mode":
        raise ValueError(f"the {method} oracle acts through contact-mode actions: make the env with "
                         f"control='mode' (got control={control!r}), or use method='dynamic' in torque control")
    if shape is not None and tuple(shape) != (len(model.modes) + 2,):
        raise ValueError(f"the oracle acts through the env's own contact-mode actions of shape "
                         f"{(len(model.modes) + 2,)}, but this env takes {tuple(shape)} (an agent wrapper?): "
                         f"give it the unwrapped env or its id")
    if method == "geometric":
        return GeometricOracle(model, tolerance)
    return OraclePolicy(model, method, sizing, tolerance)


def _dynamic_oracle(model: RobotModel, tolerance: float, control: str, shape: Any,
                    config: DynamicConfig | None = None) -> DynamicOracle:
    if control != "torque":
        raise ValueError("the dynamic oracle flies time-optimal torque profiles, which the mode controller's "
                         "velocity loop cannot: make the env with control='torque' (e.g. "
                         "gym.make('LMRobot-R1-v0', control='torque')); on mode control use method='stroke'")
    n_torque = action_size(model, "torque")
    if shape is not None and tuple(shape) != (n_torque,):
        raise ValueError(f"the dynamic oracle acts through the env's own torque actions of shape ({n_torque},), "
                         f"but this env takes {tuple(shape)} (an agent wrapper?): give it the unwrapped env")
    return DynamicOracle(model, tolerance, config)
