"""The SB3 side of the batched env (agents.vec): batched agent wrappers, the VecEnv
adapter and make_train_env, against SB3's DummyVecEnv over gym.make envs."""
import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

from agents.config import load_hyperparams, wrapper_fn
from agents.vec import make_train_env


@pytest.mark.parametrize("env_id", ["LMRobot-R1-v0", "LMRobot-R3-v0", "LMRobot-R2-Obstacles-v0"])
def test_train_env_gives_the_episodes_of_dummy_vec_env_with_the_agent_wrappers(env_id):
    """Same observations, rewards, dones, terminal observations, truncation flags and
    Monitor returns as the ppo.yml wrappers on DummyVecEnv, through auto-resets."""
    hp = load_hyperparams(env_id)
    ours = make_train_env(env_id, 3, seed=7, normalize=False, max_episode_steps=25)
    ref = VecMonitor(make_vec_env(env_id, n_envs=3, seed=7, vec_env_cls=DummyVecEnv,
                                  env_kwargs={"max_episode_steps": 25}, wrapper_class=wrapper_fn(hp["env_wrapper"])))
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    assert np.array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(60):
        a = rng.uniform(-1, 1, size=(3,) + ours.action_space.shape).astype(np.float32)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(a), ref.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        for x, y in zip(i1, i2):
            if "terminal_observation" in y:
                ends += 1
                assert np.array_equal(x["terminal_observation"], y["terminal_observation"])
                assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
                assert (x["episode"]["r"], x["episode"]["l"]) == (y["episode"]["r"], y["episode"]["l"])
    assert ends >= 6


def test_oracle_labels_through_the_batched_wrappers_reach_the_goal():
    """evaluate_policy on the adapter: a policy acting through the agent interface (the
    stroke oracle's actions mapped back with the single wrappers' agent_action)
    succeeds, so the batched action path is the wrappers' inverse."""
    from agents.wrappers import AgentInterface
    from baselines import make_oracle

    env_id = "LMRobot-R1-v0"
    hp = load_hyperparams(env_id)
    env = make_train_env(env_id, 2, seed=3, normalize=False)
    iface = AgentInterface(env_id, hp["env_wrapper"])
    oracle = make_oracle(env_id, "stroke")
    raw = env.venv

    class Expert:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            inner = raw.raw_observation
            actions, _ = oracle.predict(inner, episode_start=episode_start)
            return np.stack([iface.agent_action(o, a) for o, a in zip(inner, actions)]), None

    successes = []
    evaluate_policy(Expert(), env, n_eval_episodes=4,
                    callback=lambda loc, glob: successes.append(loc["info"].get("is_success"))
                    if loc["done"] else None)
    assert len(successes) >= 4 and np.mean(successes) >= 0.75


def test_ppo_trains_on_the_train_env_and_the_curriculum_reaches_the_batch():
    env = make_train_env("LMRobot-R2-v0", 4, seed=0)
    assert isinstance(env, VecNormalize)
    env.env_method("set_goal_range", (0.05, 0.5))
    assert env.get_attr("goal_range") == [(0.05, 0.5)] * 4
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512)
    assert model.num_timesteps >= 512
    mean, _ = evaluate_policy(model, env, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean)


def test_a_wrapper_outside_the_allow_list_is_named_and_never_imported():
    """env_wrapper names resolve only to this project's wrappers (agents.config.wrapper_classes)."""
    hp = dict(load_hyperparams("LMRobot-R1-v0"))
    hp["env_wrapper"] = [{"gymnasium.wrappers.ClipAction": {}}]
    with pytest.raises(ValueError, match="ClipAction.*not one of this project's classes.*ContactCommand"):
        make_train_env("LMRobot-R1-v0", 2, 0, hp)


def test_ppo_learns_the_same_weights_on_both_backends():
    """Two PPO updates (VecNormalize on top) on the native train env and on DummyVecEnv
    with the ppo.yml wrappers end with identical weights: same observations to the last
    bit, in the same memory order (VecNormalize's float32 means depend on it)."""
    import torch

    env_id = "LMRobot-R3-v0"
    hp = load_hyperparams(env_id)

    def weights(env):
        model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
        model.learn(512)
        return torch.cat([p.detach().flatten() for p in model.policy.parameters()])

    ours = make_train_env(env_id, 8, 0, hp, max_episode_steps=40)
    ref = VecNormalize(make_vec_env(env_id, n_envs=8, seed=0, vec_env_cls=DummyVecEnv,
                                    env_kwargs={"max_episode_steps": 40}, wrapper_class=wrapper_fn(hp["env_wrapper"])),
                       gamma=hp["kwargs"]["gamma"])
    assert torch.equal(weights(ours), weights(ref))
