"""The teachers' datasets (agents.datasets): Minari loads each, the env comes back from
the recorded spec, and the recorded actions replayed from the recorded seeds give the
recorded observations bit for bit."""
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
minari = pytest.importorskip("minari")


@pytest.fixture
def minari_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


def test_datasets_load_recover_their_env_and_replay_bit_for_bit(minari_dir):
    from agents.datasets import DatasetSpec, dataset_info, record

    specs = [DatasetSpec("LMRobot-R1-v0", "dynamic", "expert", episodes=2, max_episode_steps=200),
             DatasetSpec("LMRobot-R2-Obstacles-v0", "geometric", "medium", episodes=2, max_episode_steps=60),
             DatasetSpec("LMRobot-R3-v0", quality="random", control="torque", episodes=2, max_episode_steps=30)]
    for spec in specs:
        record(spec, log=None)
        ds = minari.load_dataset(spec.dataset_id)
        info = dataset_info(ds)
        assert ds.total_episodes == 2 and info["method"] == spec.method and info["quality"] == spec.quality
        assert info["seeds"] == [spec.seed0, spec.seed0 + 1] and spec.seed0 >= 1_000_000   # not an evaluation set
        assert info["lm_envs_version"] == lm_envs.__version__ and "commit" in info
        env = ds.recover_environment()
        assert env.spec.kwargs == gym.make(spec.env_id, **spec.env_kwargs()).spec.kwargs
        assert env.spec.kwargs["control"] == spec.control
        for k, ep in enumerate(ds.iterate_episodes()):
            obs, _ = env.reset(seed=spec.seed0 + k)
            assert np.array_equal(obs, ep.observations[0])
            for t, a in enumerate(ep.actions):
                obs, *_ = env.step(a)
                assert np.array_equal(obs, ep.observations[t + 1]), (spec.dataset_id, k, t)
    expert = minari.load_dataset(specs[0].dataset_id)
    assert all(ep.terminations[-1] for ep in expert.iterate_episodes())     # the expert reaches its goals


def test_the_whole_set_builds_from_one_command(minari_dir):
    from agents.datasets import dataset_set

    env = dict(os.environ, PYTHONPATH=ROOT, MINARI_DATASETS_PATH=str(minari_dir))
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "collect_demos.py"), "--all", "--episodes", "1",
           "--max-steps", "8"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    ids = {s.dataset_id for s in dataset_set()}
    assert len(ids) == 27 and "lm_envs/R3/dynamic-expert-v0" in ids and "lm_envs/R2-Obstacles/geometric-expert-v0" in ids
    assert set(minari.list_local_datasets()) == ids
    again = subprocess.run(cmd + ["--skip-existing"], capture_output=True, text=True, timeout=300, env=env)
    assert again.returncode == 0 and again.stdout.count("exists, kept") == 27


def test_bad_dataset_specs_raise():
    from agents.datasets import DatasetSpec

    with pytest.raises(ValueError, match="quality"):
        DatasetSpec("LMRobot-R1-v0", quality="good")
    with pytest.raises(ValueError, match="torque control"):
        DatasetSpec("LMRobot-R1-v0", "dynamic", control="mode")
    with pytest.raises(ValueError, match="method"):
        DatasetSpec("LMRobot-R1-v0", "plan")


def test_transitions_are_aligned_with_the_env_replay(minari_dir):
    """Row t of episode k: the observation at t, the action taken there, the observation
    after it, as the env replays them; an episode's last observation never starts a row."""
    from agents.datasets import DatasetSpec, record, transitions

    spec = DatasetSpec("LMRobot-R2-v0", "feedback", "medium", episodes=3, max_episode_steps=25)
    record(spec, log=None)
    ds = minari.load_dataset(spec.dataset_id)
    t = transitions(ds)
    env = ds.recover_environment()
    row = 0
    for k, ep in enumerate(ds.iterate_episodes()):
        obs, _ = env.reset(seed=spec.seed0 + k)
        for a in ep.actions:
            assert np.array_equal(t["observations"][row], obs) and np.array_equal(t["actions"][row], a)
            obs, r, term, trunc, _ = env.step(a)
            assert np.array_equal(t["next_observations"][row], obs) and t["rewards"][row] == r
            assert t["terminals"][row] == term and t["timeouts"][row] == trunc
            row += 1
        assert t["terminals"][row - 1] or t["timeouts"][row - 1]
    assert row == len(t["observations"]) == ds.total_steps


def test_d3rlpy_gets_the_recorded_episodes(minari_dir):
    d3rlpy = pytest.importorskip("d3rlpy")
    from agents.datasets import DatasetSpec, record, to_d3rlpy

    spec = DatasetSpec("LMRobot-R1-v0", "feedback", "expert", episodes=3, max_episode_steps=60)
    record(spec, log=None)
    ds = minari.load_dataset(spec.dataset_id)
    mdp = to_d3rlpy(ds)
    assert isinstance(mdp, d3rlpy.dataset.ReplayBuffer) and len(mdp.episodes) == 3
    for ep, rec in zip(mdp.episodes, ds.iterate_episodes()):
        assert np.array_equal(ep.observations, np.asarray(rec.observations)[:-1])
        assert np.array_equal(ep.actions, rec.actions)


@pytest.mark.parametrize("algo", ["bc", "iql"])
def test_offline_agents_train_on_a_dataset_save_as_data_and_evaluate(minari_dir, tmp_path, algo):
    """d3rlpy trains on a recorded dataset in the agent's parametrisation; the actor is
    saved in the saved-agent format (its actions equal d3rlpy's predict), loads without
    pickles and runs through the evaluation like every agent."""
    pytest.importorskip("d3rlpy")
    from agents.datasets import DatasetSpec, record
    from agents.evaluation import run_episodes
    from agents.offline import OfflineConfig, offline_run_dir, train_offline
    from agents.policies import load_policy, make_agent_env

    spec = DatasetSpec("LMRobot-R1-v0", "feedback", "expert", episodes=3, max_episode_steps=60)
    record(spec, log=None)
    cfg = OfflineConfig(algo=algo, dataset_id=spec.dataset_id, steps=50, hidden=(32, 32))
    out = offline_run_dir(str(tmp_path / "runs"), cfg)
    summary = train_offline(cfg, out, log=None)
    assert summary["export_max_error"] < 1e-4 and summary["transitions"] == minari.load_dataset(spec.dataset_id).total_steps
    agent = load_policy(out)
    assert agent.algo == algo and agent.meta["dataset"] == spec.dataset_id and agent.env_wrapper
    assert agent.clip is None                       # d3rlpy's scaler does not clip: neither does the export
    assert not agent.stochastic                     # a TD3 actor: no sampled rows in the evaluation
    eps = run_episodes(lambda: make_agent_env("LMRobot-R1-v0", agent, max_episode_steps=20), agent, algo, n_tasks=2)
    assert len(eps) == 2 and all(np.isfinite(e.distance) for e in eps)
    with pytest.raises(ValueError, match="algo"):
        OfflineConfig(algo="dqn", dataset_id=spec.dataset_id)
    for bad in (0, -1.0, float("nan"), True, "10"):
        with pytest.raises(ValueError, match="obs_clip"):
            OfflineConfig(algo=algo, dataset_id=spec.dataset_id, obs_clip=bad)
    if algo == "bc":                                # obs_clip goes into the saved agent, and clips there
        clipped = offline_run_dir(str(tmp_path / "clipped"), cfg)
        train_offline(OfflineConfig(**{**cfg.__dict__, "obs_clip": 0.5}), clipped, log=None)
        c = load_policy(clipped)
        assert c.clip == 0.5 and c.meta["obs_clip"] == 0.5
        std = np.sqrt(np.asarray(c.obs_rms.var))
        one, two = ((np.asarray(c.obs_rms.mean) + k * std)[None].astype(np.float32) for k in (1.0, 2.0))
        assert np.array_equal(c.predict(one)[0], c.predict(two)[0])              # both clipped to +0.5 std
        assert not np.array_equal(agent.predict(one)[0], agent.predict(two)[0])  # unclipped: they differ
