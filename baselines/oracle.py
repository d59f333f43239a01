"""Oracle policies: the planners acting through the envs' own action interface."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from baselines.executor import HOLD_TOLERANCE, SWITCH_TOL, Executor, FeedbackExecutor
from baselines.planner import METHODS, SIZINGS, KinematicPlanner
from lm_envs.observation import decode_observation, robot_name
from lm_envs.params import RobotParams
from lm_envs.robot import RobotModel

DEFAULT_TOLERANCE = 0.02   # [m] the envs' default success tolerance (LMRobotEnv tolerance)


class OraclePolicy:
    """An SB3-style policy: ``predict(obs, state, episode_start, deterministic)``.

    Works from observations alone (via :func:`lm_envs.decode_observation`), for a
    single observation or a batch from any VecEnv; one executor per batch entry.
    Plans are re-made when an episode starts (``episode_start``) or the goal moves.
    ``markov=True`` (stroke method only) runs :class:`FeedbackExecutor` instead: a
    function of the current observation alone, the expert for behaviour cloning.
    """

    def __init__(self, model: RobotModel, method: str = "stroke", sizing: str = "exact", markov: bool = False,
                 tolerance: float = 0.02):
        if markov and method != "stroke":
            raise ValueError(f"markov=True is the stroke oracle as a feedback law; got method={method!r} "
                             f"(valid with markov: ['stroke'])")
        self.model = model
        self.method = method
        self.sizing = sizing
        self.markov = bool(markov)
        self.planner = KinematicPlanner(model, method, sizing)
        # the executors hold (stop correcting) within 0.4 of the task tolerance, at most 8 mm;
        # the feedback law leaves a segment for another within 0.75 of it, at most 15 mm
        self.hold_tolerance = min(HOLD_TOLERANCE, 0.4 * tolerance)
        self.switch_tolerance = max(self.hold_tolerance, min(SWITCH_TOL, 0.75 * tolerance))
        self.executors: list[Executor] = []
        self._goals: list[tuple] = []

    def reset(self) -> None:
        for ex in self.executors:
            ex.reset()
        self._goals = [None] * len(self.executors)

    @property
    def plan_times(self) -> list[float]:
        return [t for ex in self.executors for t in ex.plan_times]

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        fields = decode_observation(self.model, observation)
        single = np.ndim(fields["theta1"]) == 0
        n = 1 if single else len(fields["theta1"])
        while len(self.executors) < n:
            if self.markov:
                ex = FeedbackExecutor(self.model, self.planner, self.hold_tolerance, self.switch_tolerance)
            else:
                ex = Executor(self.model, self.planner, self.hold_tolerance)
            self.executors.append(ex)
            self._goals.append(None)
        starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        actions = []
        for i in range(n):
            f = {k: float(v if single else v[i]) for k, v in fields.items()}
            goal = tuple(f[s + "_goal"] for s in self.model.sliders)
            if starts[i] or goal != self._goals[i]:
                self.executors[i].reset()
                self._goals[i] = goal
            actions.append(self.executors[i].act(f))
        out = np.stack(actions)
        return (out[0] if single else out), state


def make_oracle(env_id_or_env: Any, method: str = "stroke", sizing: str = "exact",
                markov: bool = False) -> OraclePolicy:
    """The oracle for an env id ('LMRobot-R3-v0', 'R3') or an env (its params and its
    success tolerance are used; an env id means the defaults).

    ``markov=True``: the stroke oracle as a state-feedback law (no plan memory; see
    :class:`baselines.executor.FeedbackExecutor`), the expert that behaviour cloning
    and DAgger imitate."""
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not valid; choose one of {list(METHODS)}")
    if sizing not in SIZINGS:
        raise ValueError(f"sizing={sizing!r} is not valid; choose one of {list(SIZINGS)}")
    robot = robot_name(env_id_or_env)
    params = RobotParams()
    tolerance = DEFAULT_TOLERANCE
    unwrapped = getattr(env_id_or_env, "unwrapped", None)
    if unwrapped is not None and hasattr(unwrapped, "params"):
        params = unwrapped.params
        tolerance = float(getattr(unwrapped, "tolerance", DEFAULT_TOLERANCE))
        if getattr(unwrapped, "control", "mode") != "mode":
            raise ValueError("oracles act through contact-mode actions: make the env with control='mode'")
    elif isinstance(env_id_or_env, gym.vector.VectorEnv):
        params = env_id_or_env.get_attr("params")[0]
        tolerance = float(env_id_or_env.get_attr("tolerance")[0])
    return OraclePolicy(RobotModel(robot, params), method, sizing, markov, tolerance)
