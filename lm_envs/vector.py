"""Native batched environments: ``gym.make_vec("LMRobot-R3-v0", num_envs=N)``.

:class:`LMRobotVectorEnv` steps N robots with one call of the compiled step
(:func:`lm_envs._task_rows.step_rows`: commands, controller, observation and task
numbers; the single env makes the same call on a batch of one), instead of N Python
env steps. Everything else is the single env's
own code: each robot is an :class:`lm_envs.env.LMRobotEnv` that samples its tasks
(with its own seeded generator), builds and settles its scene on reset, holds its
state for ``call("get_state")`` and renders. The batch is a drop-in for
``SyncVectorEnv`` over ``gym.make`` envs: the same observations, rewards,
terminations, truncations and infos (Gymnasium's ``_key`` masks included), bit
for bit, in all three autoreset modes (``tests/test_vector.py``).
"""
from __future__ import annotations

import weakref
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.error import ClosedEnvironmentError
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space

from lm_envs import _kernel as K
from lm_envs import _rows
from lm_envs.compat import AutoresetMode
from lm_envs.env import LMRobotEnv, action_array
from lm_envs.obstacles import arm_clearance, obstacle_features
from lm_envs.state import check_seed
from lm_envs.task import goal_reward

NUMBA_CACHE = K.CACHE      # whether compiled code can be cached here (agent-side kernels follow it)


def _checked_args(num_envs: Any, max_episode_steps: Any, autoreset_mode: Any, threads: Any) -> AutoresetMode:
    """The batch's own arguments, each refused with the valid choices; returns the autoreset mode."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    if max_episode_steps is not None and (isinstance(max_episode_steps, bool) or
                                          not isinstance(max_episode_steps, (int, np.integer))
                                          or max_episode_steps < 1):
        raise ValueError(f"max_episode_steps must be None or an int >= 1, got {max_episode_steps!r}")
    try:
        mode = AutoresetMode(autoreset_mode)
    except ValueError:
        raise ValueError(f"autoreset_mode={autoreset_mode!r} is not valid; choose one of "
                         f"{[m.value for m in AutoresetMode]}") from None
    if threads not in (1, 2) or isinstance(threads, bool):
        raise ValueError(f"threads must be 1 or 2 (the physics of two halves of the batch at once), got {threads!r}")
    return mode


class LMRobotVectorEnv(VectorEnv):
    """N LMRobot envs of one robot and one set of arguments, stepped as a batch.

    Args:
        num_envs: number of robots N.
        max_episode_steps: truncation after this many steps (``gym.make_vec`` passes
            the registration's); None: never truncate.
        autoreset_mode: Gymnasium's ``AutoresetMode`` (or its value): NEXT_STEP
            (default), SAME_STEP (``final_obs``/``final_info`` in the info) or DISABLED
            (reset finished envs with ``reset(options={"reset_mask": ...})``).
        threads: 1 (default) or 2: step the two halves of the batch on two threads at
            once (the compiled step releases the GIL); the results are the same.
        **env_kwargs: the single env's arguments (``control``, ``obs_format``,
            ``params``, ``obstacles``, ...); ``render_mode="rgb_array"`` renders every
            robot (``render()`` returns their frames), ``"human"`` env 0 in a window.

    ``call``, ``get_attr`` and ``set_attr`` reach the N single envs (e.g.
    ``call("set_goal_range", (0.05, 1.0))`` for a curriculum, ``call("get_state")``).
    """

    env_class: type[LMRobotEnv] = LMRobotEnv

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, threads: int = 1, **env_kwargs: Any):
        self.autoreset_mode = _checked_args(num_envs, max_episode_steps, autoreset_mode, threads)
        K.tell_if_cold()
        _rows.check_layout()
        self._init_args = dict(num_envs=int(num_envs), max_episode_steps=max_episode_steps,
                               autoreset_mode=AutoresetMode(autoreset_mode).value, threads=threads, **env_kwargs)
        self.num_envs = int(num_envs)
        self.threads = threads if num_envs > 1 else 1
        self._pool = ThreadPoolExecutor(1) if self.threads == 2 else None
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        render_mode = env_kwargs.pop("render_mode", None)
        # rgb_array: every robot renders (render() gives Gymnasium's tuple of frames); human: one window, env 0's
        self._envs = [self.env_class(render_mode=render_mode if (i == 0 or render_mode == "rgb_array") else None,
                                     **env_kwargs) for i in range(self.num_envs)]
        for i, env in enumerate(self._envs):
            env._owner = (weakref.ref(self), i)
        e = self._envs[0]
        self.render_mode = render_mode
        self.metadata = dict(e.metadata, autoreset_mode=self.autoreset_mode)
        self.single_observation_space = e.observation_space
        self.single_action_space = e.action_space
        self.observation_space = batch_space(e.observation_space, self.num_envs)
        self.action_space = batch_space(e.action_space, self.num_envs)
        self.model, self.sliders, self.modes = e.model, e.sliders, e.modes
        self.control, self.obs_format, self.has_obstacles = e.control, e.obs_format, e.has_obstacles
        self._alloc(e)

    def _alloc(self, e: LMRobotEnv) -> None:
        """The batch's kernel rows (lm_envs._rows.KernelRows: one row per robot) and counters."""
        n = self.num_envs
        k = self._k = _rows.KernelRows(e.model, n, e.control, e.obs_format, e.task, e._obs_width)
        self._H, self._C, self._S, self._X, self._goal, self._prev_distance = k.H, k.C, k.S, k.X, k.goal, k.prev
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._tsteps = np.zeros(n, dtype=np.int64)      # steps since each robot's reset (truncation)
        self._started = np.zeros(n, dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)
        self._stale = np.zeros(n, dtype=bool)           # robot i's single env lags the arrays
        # the scene whose Chipmunk pointers row i of _H holds (kept alive here) and the
        # env's _version when they were read: any other scene or version reloads the row
        self._scenes: list = [None] * n
        self._versions = [-1] * n
        self._last_infos: dict | None = None

    # ------------------------------------------------------------ sync with the envs
    @property
    def envs(self) -> list[LMRobotEnv]:
        """The N single envs (brought up to date with the batch first). Changing one
        (reset, set_state, step, close) is safe: the batch reloads that robot before
        its next step."""
        self._sync_envs()
        return self._envs

    def _load(self, i: int) -> None:
        """Arrays of robot i from its single env (after a reset, a set_state or a call)."""
        env = self._envs[i]
        self._k.load(i, env._scene, env._ctl, env._goal)
        self._scenes[i], self._versions[i] = env._scene, env._version
        self._prev_distance[i] = env._prev_distance
        self._elapsed[i] = env._elapsed
        self._tsteps[i] = env._episode_steps
        self._started[i] = True
        self._stale[i] = False

    def _refresh(self) -> None:
        """Before a compiled step: reload every robot whose single env changed (another
        scene, or any step, reset, set_state or close since the batch read it), so that
        no row of _H points to a scene the env has dropped; a closed env stops its row."""
        for i, env in enumerate(self._envs):
            if env._scene is not self._scenes[i] or env._version != self._versions[i]:
                if env._scene is None:
                    self._started[i], self._stale[i] = False, False
                    self._scenes[i], self._H[i] = None, 0
                else:
                    self._load(i)

    def _sync_env(self, i: int) -> None:
        """Write robot i's arrays back into its single env (before Python code reads it)."""
        if not self._stale[i]:
            return
        env = self._envs[i]
        self._stale[i] = False
        if env._scene is not self._scenes[i] or env._version != self._versions[i]:
            return                      # the env changed on its own since: the batch reloads it
        _rows.write_controller(self._C[i], env._ctl)
        env._elapsed = int(self._elapsed[i])
        env._episode_steps = int(self._tsteps[i])
        env._prev_distance = float(self._prev_distance[i])
        env._state_now, env._contact = self._k.state(i)
        if self._last_infos is not None:
            env._last_info = self._env_info(self._last_infos, i)

    def _sync_envs(self) -> None:
        """Write the arrays back into every single env that lags them."""
        for i in np.flatnonzero(self._stale):
            self._sync_env(int(i))

    def _check_open(self) -> None:
        if self.closed:
            raise ClosedEnvironmentError(f"this {type(self).__name__} is closed; make a new one with "
                                         f"gym.make_vec(...)")

    @staticmethod
    def _env_info(infos: dict, i: int) -> dict:
        """Robot i's entries of a batch info, as its single env's info dict gives them."""
        out = {}
        for k, v in infos.items():
            if k.startswith("_") or isinstance(v, dict) or not infos["_" + k][i]:
                continue
            x = v[i]
            out[k] = x.item() if isinstance(x, np.generic) else (x.copy() if isinstance(x, np.ndarray) else x)
        return out

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        self._check_open()
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            check_seed(seed)
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple, np.ndarray)):
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed as a list must have num_envs={n} entries, got {len(seeds)}")
            for i, sd in enumerate(seeds):
                check_seed(sd, f"seed[{i}]")
        else:
            raise ValueError(f"seed must be None, an int >= 0 or a list of num_envs={n} such seeds, got {seed!r}")
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {options!r}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,) and mask.any()):
            raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({n},) with at least one "
                             f"True entry, got {mask!r}")
        infos: dict[str, Any] = {}
        obs_list = {}
        self._refresh()
        for i in np.flatnonzero(mask):
            obs_list[i], info = self._envs[i].reset(seed=seeds[i], options=options or None)
            self._load(i)
            infos = self._add_info(infos, info, i)
        self._autoreset[mask] = False
        self._last_infos = None
        return self._batch_obs(obs_list), infos

    def _batch_obs(self, single: dict[int, Any]) -> Any:
        """The batch observation now (the robots in ``single`` were just reset and loaded:
        their rows hold the observation their reset returned)."""
        return self._obs_rows()

    # ------------------------------------------------------------------- step
    def _check_actions(self, actions: Any) -> np.ndarray:
        a = action_array(actions, self.action_space.shape, f"this batch ({self.num_envs} envs, {self.control} control)")
        if not np.all(np.isfinite(a)):
            bad = sorted(set(np.flatnonzero(~np.all(np.isfinite(a), axis=1)).tolist()))
            raise ValueError(f"actions of env(s) {bad} contain NaN or inf")
        return a

    def step(self, actions: Any):
        self._check_open()
        a = self._check_actions(actions)
        self._refresh()
        if not self._started.all():
            raise RuntimeError("call reset() before step()")
        if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise RuntimeError(f"env(s) {np.flatnonzero(self._autoreset).tolist()} finished their episode; with "
                               f"autoreset_mode=DISABLED reset them with reset(options={{'reset_mask': ...}})")
        n = self.num_envs
        resetting = self._autoreset.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(n, bool)
        stepping = ~resetting
        touches = [e._scene.obstacle_contacts for e in self._envs] if self.has_obstacles else None
        self._physics(a, stepping)
        self._elapsed[stepping] += 1
        self._tsteps[stepping] += 1
        self._stale[:] = True
        if not self._k.ok[stepping].all():
            bad = np.flatnonzero(stepping & ~self._k.ok).tolist()
            raise RuntimeError(f"physics diverged in env(s) {bad} (state not finite in float32); please report the "
                               f"seeds and actions")
        obs = self._obs_rows()
        rewards, success, infos = self._step_infos(obs, touches)
        terminated = success & stepping
        truncated = np.zeros(n, dtype=bool)
        if self.max_episode_steps is not None:
            truncated = (self._tsteps >= self.max_episode_steps) & stepping
        rewards[resetting] = 0.0
        self._last_infos = infos
        if resetting.any():
            obs, infos = self._autoreset_rows(infos, resetting)
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            obs, infos = self._same_step_reset(obs, infos, done)
        self._autoreset = done
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminated, truncated, infos

    def _physics(self, a: np.ndarray, stepping: np.ndarray) -> None:
        """One compiled step of every stepping robot (two halves on two threads if asked)."""
        if self._pool is None:
            self._k.step(a, stepping)
            return
        half = self.num_envs // 2
        other = self._pool.submit(self._k.step, a, stepping, slice(half, self.num_envs))
        self._k.step(a, stepping, slice(0, half))
        other.result()

    def _same_step_reset(self, obs: Any, infos: dict, done: np.ndarray) -> tuple[Any, dict]:
        """SAME_STEP autoreset: final_obs / final_info of the finished envs, then their reset."""
        final = {}
        for i in np.flatnonzero(done):
            final_obs = obs[i].copy() if self.obs_format == "flat" else {k: v[i].copy() for k, v in obs.items()}
            final = self._add_info(final, {"final_obs": final_obs, "final_info": self._env_info(infos, i)}, i)
        obs, infos = self._autoreset_rows(infos, done)
        infos.update(final)
        return obs, infos

    def _autoreset_rows(self, infos: dict, rows: np.ndarray) -> tuple[Any, dict]:
        """Reset the envs of ``rows`` (unseeded, as Gymnasium's autoreset): their step info
        entries give way to their reset infos; returns the batch observation and infos."""
        self._mask_out(infos, rows)
        single = {}
        for i in np.flatnonzero(rows):
            single[i], info = self._envs[i].reset()
            self._load(i)
            infos = self._add_info(infos, info, i)
        return self._batch_obs(single), infos

    @staticmethod
    def _mask_out(infos: dict, rows: np.ndarray) -> None:
        """Clear the step entries of ``rows`` (their info comes from a reset instead)."""
        for k in [k for k in infos if not k.startswith("_") and not isinstance(infos[k], dict)]:
            v = infos[k]
            v[rows] = None if v.dtype == object else 0
            mask = infos["_" + k] & ~rows
            if mask.any():
                infos["_" + k] = mask
            else:                       # no env has it any more (as SyncVectorEnv never adds it)
                del infos[k], infos["_" + k]

    # ---------------------------------------------------------- obs and infos
    def _obs_rows(self) -> Any:
        """The batch observation of the rows (a copy), with the obstacle features."""
        extra = None
        if self.has_obstacles:
            extra = np.array([obstacle_features(e.obstacles, x) for e, x in zip(self._envs, self._X[:, K.X_XI])],
                             dtype=np.float32)
        return self._k.observation(None, extra)

    def _step_infos(self, obs: Any, touches: list | None) -> tuple[np.ndarray, np.ndarray, dict]:
        """Rewards, successes and the batch info (with Gymnasium's masks) of the step."""
        collision = clearance = None
        if self.has_obstacles:
            collision = np.array([e._scene.obstacle_contacts > t for e, t in zip(self._envs, touches)])
            clearance = np.array([float(arm_clearance(self.model, x[K.X_XI], x[K.X_TH1], x[K.X_TH2], e.obstacles))
                                  for e, x in zip(self._envs, self._X)])
        info = self._k.info(collision, clearance)
        if self.obs_format == "goal":
            reward = goal_reward(obs["achieved_goal"], obs["desired_goal"])
        else:
            reward = self._k.reward().copy()
            if self.has_obstacles:
                reward = reward + info["reward_collision"]
        infos = {}
        masks = np.ones((len(info), self.num_envs), dtype=bool)       # one allocation for every key's mask
        for (k, v), mask in zip(info.items(), masks):
            infos[k], infos["_" + k] = v, mask
        return reward, info["is_success"], infos

    # --------------------------------------------------- Gymnasium's vector API
    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call ``name`` on every single env (or read it, if not callable).

        All or none: if the call raises in any env, every env is put back as it was
        before the call (its state, RNG and settings) and the error is raised."""
        self._check_open()
        self._sync_envs()
        if not callable(getattr(self._envs[0], name)):
            return tuple(getattr(e, name) for e in self._envs)
        saved = [e.__getstate__() for e in self._envs]
        try:
            out = tuple(getattr(e, name)(*args, **kwargs) for e in self._envs)
        except BaseException:
            for i, (env, st) in enumerate(zip(self._envs, saved)):
                env.__setstate__(st)
                env._owner = (weakref.ref(self), i)
            self._refresh()
            raise
        self._refresh()
        return out

    def get_attr(self, name: str) -> tuple[Any, ...]:
        self._check_open()
        self._sync_envs()
        return tuple(getattr(e, name) for e in self._envs)

    def set_attr(self, name: str, values: Any) -> None:
        """Set ``name`` on every env: one value for all, or a list/tuple of num_envs values."""
        self._check_open()
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr needs one value or num_envs={self.num_envs} values, got {len(values)}")
        self._sync_envs()
        for e, v in zip(self._envs, values):
            setattr(e, name, v)

    def render(self) -> tuple | None:
        """Gymnasium's vector convention: with ``render_mode="rgb_array"`` a tuple of every
        robot's frame (``gym.wrappers.vector.RecordVideo`` tiles them); with ``"human"``
        env 0's window is drawn and None returned."""
        self._check_open()
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array' or 'human'")
            return None
        self._sync_envs()
        if self.render_mode == "human":
            self._envs[0].render()
            return None
        return tuple(e.render() for e in self._envs)

    def bare_physics(self, substeps: int) -> None:
        """Step every robot's Chipmunk space ``substeps`` times from compiled code with
        nothing else (no controller, no observation): the yardstick of the speed tables
        (``lm-envs bench``). It leaves the robots where the physics took them: reset
        before stepping the batch again."""
        self._check_open()
        self._refresh()
        if not self._started.all():
            raise RuntimeError("call reset() before bare_physics()")
        K.bare_physics(self._H, self.model.params.dt, int(substeps))
        self._autoreset[:] = False
        self._started[:] = False           # the arrays no longer describe the scenes

    def close_extras(self, **kwargs: Any) -> None:
        if not hasattr(self, "_envs"):          # a constructor that raised: nothing was built
            return
        for e in self._envs:
            e.close()
        self._scenes = [None] * self.num_envs
        self._H[:] = 0
        self._started[:] = False
        if self._pool is not None:
            self._pool.shutdown()

    # ---------------------------------------------------------------- copies
    def __getstate__(self) -> dict[str, Any]:
        """Pickle / deepcopy: the constructor arguments and each single env's own
        pickled state; the copy builds its own scenes and continues bit for bit."""
        self._check_open()
        self._sync_envs()
        return {"init": dict(self._init_args), "envs": [e.__getstate__() for e in self._envs],
                "started": self._started.copy(), "autoreset": self._autoreset.copy(),
                "spec": getattr(self, "spec", None)}

    def __setstate__(self, saved: dict[str, Any]) -> None:
        self.__init__(**saved["init"])
        self.spec = saved["spec"]
        for i, (env, st) in enumerate(zip(self._envs, saved["envs"])):
            env.__setstate__(st)
            env._owner = (weakref.ref(self), i)
            if saved["started"][i] and env._scene is not None:
                self._load(i)
        self._autoreset[:] = saved["autoreset"]


def _robot_vector_env(robot_cls: type[LMRobotEnv]) -> type[LMRobotVectorEnv]:
    name = robot_cls.__name__.replace("Env", "VectorEnv")
    doc = f"""The batched form of :class:`lm_envs.robots.{robot_cls.__name__}` (see :class:`LMRobotVectorEnv`)."""
    return type(name, (LMRobotVectorEnv,), {"env_class": robot_cls, "__doc__": doc, "__module__": __name__})


from lm_envs.robots import R1Env, R2Env, R3Env  # noqa: E402

R1VectorEnv = _robot_vector_env(R1Env)
R2VectorEnv = _robot_vector_env(R2Env)
R3VectorEnv = _robot_vector_env(R3Env)
