"""The learned agents on the native batched env: batched agent wrappers, an SB3
``VecEnv`` adapter and :func:`make_train_env`.

``agents.wrappers`` defines the agent interface per env (``ContactCommand``,
``MirrorSymmetry``, ``RelativeObservation``, listed in ``ppo.yml``). Here each has a
batched form that applies the same mapping to all N rows with array arithmetic, on
top of :class:`lm_envs.vector.LMRobotVectorEnv`; :class:`SB3VecEnv` makes the result
an SB3 ``VecEnv`` (SB3's auto-reset: ``terminal_observation`` in the info, done =
terminated or truncated, ``TimeLimit.truncated``). ``tests/test_vec.py`` checks the
batched wrappers against the single ones and the whole stack against SB3's
``DummyVecEnv`` over ``gym.make`` envs.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from lm_envs.compat import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

from agents import wrappers as W
from agents import _kernel
from lm_envs.robot import Mode


class _Layer:
    """One batched agent wrapper: obs -> obs shown outward, action -> inner action."""

    single: W.gym.Wrapper

    def observation(self, obs: np.ndarray) -> np.ndarray:
        return obs

    def action(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        return action


class BatchContactCommand(_Layer):
    """:class:`agents.wrappers.ContactCommand` on (N, .) arrays: the same mapping, compiled
    (:func:`agents._kernel.contact_command`), so every row equals the single wrapper's."""

    def __init__(self, single: W.ContactCommand):
        self.single = s = single
        self.model, self._k = s.model, len(s.modes)
        self._free = np.array([m == Mode.FREE for m in s.modes])
        self._imode = np.array(s._i_mode, dtype=np.int64)

    def action(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        s, k, p = self.single, self._k, self.model.params
        a = np.asarray(action, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != k + 1 or not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be (N, {k + 1}) finite numbers (mode scores, then u), got shape {a.shape}")
        out = np.empty((len(a), k + 2), dtype=np.float32)
        _kernel.contact_command(np.asarray(obs, dtype=np.float64), a, self._imode, self._free, s._i_theta1,
                                s._i_theta2, s.hysteresis, s.contact_speed, p.l, p.foot_radius, p.clearance,
                                s._u_max, out)
        return out


class BatchMirrorSymmetry(_Layer):
    """:class:`agents.wrappers.MirrorSymmetry` on (N, .) arrays."""

    def __init__(self, single: W.MirrorSymmetry):
        self.single = single

    def _mirrored(self, obs: np.ndarray) -> np.ndarray:
        return np.sum(np.asarray(obs, dtype=np.float64)[:, self.single._errors], axis=1) < 0.0

    def observation(self, obs: np.ndarray) -> np.ndarray:
        s = self.single
        o = np.asarray(obs, dtype=np.float32)
        m = self._mirrored(o)
        out = np.where(m[:, None], o * s._sign, o)
        out[m, s._i_theta1] = np.float32(math.pi) - o[m, s._i_theta1]
        fix = m & (out[:, s._i_theta2] <= -math.pi)
        out[fix, s._i_theta2] = np.float32(math.pi)
        return out

    def action(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        a = np.array(action, dtype=np.float32)
        m = self._mirrored(obs)
        cmd = self.single._cmd
        a[np.ix_(m, cmd)] = -a[np.ix_(m, cmd)]
        return a


class BatchRelativeObservation(_Layer):
    """:class:`agents.wrappers.RelativeObservation` (its mapping already acts on batches)."""

    def __init__(self, single: W.RelativeObservation):
        self.single = single

    def observation(self, obs: np.ndarray) -> np.ndarray:
        return self.single.observation(obs)


BATCHED = {W.ContactCommand: BatchContactCommand, W.MirrorSymmetry: BatchMirrorSymmetry,
           W.RelativeObservation: BatchRelativeObservation}


def batch_layers(env_id: str, env_wrapper: list, env_kwargs: dict | None = None) -> tuple[list[_Layer], gym.Env]:
    """The batched forms of an ``env_wrapper`` stack (innermost first), and the single
    wrapped env they were built from (its spaces are the agent's)."""
    from agents.config import wrapper_fn

    raw = gym.make(env_id, **(env_kwargs or {}))
    env = wrapper_fn(env_wrapper)(raw) if env_wrapper else raw
    layers, e = [], env
    while e is not raw:
        cls = BATCHED.get(type(e))
        if cls is None:
            raise ValueError(f"the batched training env supports the wrappers {[c.__name__ for c in BATCHED]}, not "
                             f"{type(e).__name__} (in env_wrapper {env_wrapper}); train with env_backend='dummy'")
        layers.append(cls(e))
        e = e.env
    return layers[::-1], env


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a SAME_STEP :class:`lm_envs.vector.LMRobotVectorEnv`,
    with batched agent wrappers.

    Args:
        venv: the batched env (``autoreset_mode=SAME_STEP``).
        layers: batched agent wrappers, innermost first (:func:`batch_layers`).
        observation_space, action_space: the agent's (single-env) spaces.
        info_keys: the env info keys copied into SB3's per-env info dicts
            (``is_success`` is what Monitor, EvalCallback and the curriculum read).
    """

    def __init__(self, venv: Any, layers: Sequence[_Layer], observation_space: spaces.Space,
                 action_space: spaces.Space, info_keys: Sequence[str] = ("is_success",)):
        if venv.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ValueError("SB3VecEnv needs a batched env with autoreset_mode=SAME_STEP (SB3's auto-reset)")
        self.venv, self.layers, self.info_keys = venv, list(layers), tuple(info_keys)
        super().__init__(venv.num_envs, observation_space, action_space)
        self._seed: int | None = None
        self._inner: list[np.ndarray] = []      # what each layer saw from inside at the last observation
        self._raw: np.ndarray | None = None
        self._actions: np.ndarray | None = None

    @property
    def raw_observation(self) -> np.ndarray:
        """The batch's last raw (env) observation."""
        return self._raw

    def _view(self, raw: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """(agent observation, observation each layer sees from inside) of raw observations.
        The agent's is C-ordered like DummyVecEnv's buffer (column indexing gives another
        memory order, and VecNormalize's float32 means depend on it in the last bit)."""
        inner, o = [], raw
        for layer in self.layers:
            inner.append(o)
            o = layer.observation(o)
        return np.ascontiguousarray(o), inner

    def reset(self) -> np.ndarray:
        raw, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        obs, self._inner = self._view(raw)
        self._raw = raw
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        a = np.asarray(self._actions)
        for layer, o in zip(reversed(self.layers), reversed(self._inner)):
            a = layer.action(o, a)
        raw, rewards, term, trunc, info = self.venv.step(a)
        obs, self._inner = self._view(raw)
        self._raw = raw
        dones = term | trunc
        infos = [{k: info[k][i] for k in self.info_keys if k in info and info["_" + k][i]}
                 for i in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            final = info["final_info"]
            infos[i] = {k: final[k][i].item() if isinstance(final[k][i], np.generic) else final[k][i]
                        for k in self.info_keys if k in final and final["_" + k][i]}
            infos[i]["terminal_observation"] = self._view(info["final_obs"][i][None, :])[0][0]
            infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [self.venv.get_attr(attr_name)[i] for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        values = list(self.venv.get_attr(attr_name))
        for i in self._get_indices(indices):
            values[i] = value
        self.venv.set_attr(attr_name, values)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list:
        out = self.venv.call(method_name, *method_args, **method_kwargs)
        return [out[i] for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [any(isinstance(layer.single, wrapper_class) for layer in self.layers)
                for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


def make_train_env(env_id: str, n_envs: int, seed: int | None = 0, hyperparams: dict | None = None,
                   env_kwargs: dict | None = None, max_episode_steps: int | None = None,
                   normalize: bool | None = None, threads: int = 1) -> VecEnv:
    """The SB3 VecEnv that ``scripts/train_ppo.py`` trains on: the native batched env
    of ``env_id`` with the ``ppo.yml`` agent wrappers, Monitor statistics
    (``VecMonitor``) and, if the hyperparameters say ``normalize``, ``VecNormalize``.

    Args:
        env_id: a registered LMRobot id.
        n_envs: number of envs in the batch.
        seed: seed of the first reset (env i gets seed + i, as SB3's ``make_vec_env``).
        hyperparams: an entry of ``agents.config.load_hyperparams`` (None: the id's
            entry of the default ``ppo.yml``).
        env_kwargs: the envs' arguments (e.g. ``control``, ``params``).
        max_episode_steps: episode limit (None: ``agents.config.episode_limit``).
        normalize: override the hyperparameters' ``normalize``.
        threads: 1 or 2 threads stepping the batch's physics (``LMRobotVectorEnv``).
    """
    from agents.config import episode_limit, load_hyperparams

    hp = hyperparams if hyperparams is not None else load_hyperparams(env_id)
    kwargs = dict(env_kwargs or {})
    limit = max_episode_steps or episode_limit(env_id)
    layers, single = batch_layers(env_id, hp.get("env_wrapper") or [], kwargs)
    venv = gym.make_vec(env_id, n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, max_episode_steps=limit, threads=threads, **kwargs)
    env: VecEnv = VecMonitor(SB3VecEnv(venv, layers, single.observation_space, single.action_space))
    env.seed(seed)
    if hp.get("normalize") if normalize is None else normalize:
        env = VecNormalize(env, gamma=hp.get("kwargs", {}).get("gamma", 0.99))
    return env
