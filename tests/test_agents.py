"""Agents pipeline: statistics against rliable and known values, smoke training,
Minari demonstrations, behaviour cloning."""
import csv
import json
import os
import shutil
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401
from agents.evaluation import iqm, stratified_bootstrap_ci

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_iqm_known_values():
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)          # mean of 3, 4, 5, 6
    assert iqm(np.array([0.0, 0.0, 1.0, 1.0])) == pytest.approx(0.5)
    x = np.random.default_rng(0).normal(size=1000)
    from scipy.stats import trim_mean
    assert iqm(x) == pytest.approx(trim_mean(x, 0.25))


def test_oracle_normalised_score():
    """(rate - random) / (oracle - random): 0 at random, 1 at the oracle, linear between."""
    from agents.evaluation import oracle_normalised

    np.testing.assert_allclose(oracle_normalised([0.2, 0.6, 1.0], oracle=1.0, random=0.2), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(oracle_normalised(np.array([[0.45], [0.9]]), oracle=0.9), [[0.5], [1.0]])
    with pytest.raises(ValueError, match="above the random"):
        oracle_normalised([0.5], oracle=0.3, random=0.3)


def test_episodes_record_the_goal_direction():
    """Episode.goal_direction is the sign of the task's initial slider error (both signs occur)."""
    import gymnasium as gym

    from agents.evaluation import RandomPolicy, run_episodes, task_seed
    from lm_envs.observation import decode_observation

    eps = run_episodes(lambda: gym.make("LMRobot-R1-v0", max_episode_steps=2),
                       RandomPolicy(gym.make("LMRobot-R1-v0").action_space), "random", 8)
    env = gym.make("LMRobot-R1-v0")
    for k, e in enumerate(eps):
        obs, _ = env.reset(seed=task_seed(0, k))
        assert e.goal_direction == (1 if decode_observation("R1", obs)["xi_error"] >= 0 else -1)
    assert {e.goal_direction for e in eps} == {1, -1}


def test_bootstrap_matches_rliable():
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(1)
    scores = rng.beta(5, 2, size=(10, 3))                      # 10 runs x 3 tasks
    point, lo, hi = stratified_bootstrap_ci(scores, reps=4000, seed=0)
    assert point == pytest.approx(metrics.aggregate_iqm(scores))
    est, ci = rly.get_interval_estimates({"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=4000)
    assert lo == pytest.approx(ci["x"][0, 0], abs=0.015)
    assert hi == pytest.approx(ci["x"][1, 0], abs=0.015)
    assert lo < point < hi


def test_smoke_training_loads_and_evaluates(tmp_path, monkeypatch):
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    cmd = [sys.executable, os.path.join(ROOT, "scripts", "train_ppo.py"), "--env", "LMRobot-R1-v0",
           "--timesteps", "2048", "--n-envs", "2", "--out", str(tmp_path), "--eval-freq", "1024",
           "--eval-episodes", "1", "--max-episode-steps", "100"]
    res = subprocess.run(cmd + ["--hyperparams", "n_epochs:2", "target_kl:2e-2"], capture_output=True,
                         text=True, timeout=600, env=dict(os.environ, PYTHONPATH=ROOT))
    assert res.returncode == 0, res.stderr[-2000:]
    run = tmp_path / "LMRobot-R1-v0" / "ppo" / "seed0"
    for f in ("model.zip", "vecnormalize.pkl", "progress.csv", "eval/evaluations.npz", "agent.json"):
        assert (run / f).exists(), f
    import json
    saved = json.loads((run / "hyperparams.json").read_text())["ppo"]
    assert saved["n_epochs"] == 2 and saved["target_kl"] == 0.02        # --hyperparams overrides, recorded
    assert "curriculum/goal_max" in (run / "progress.csv").read_text().splitlines()[0]   # ppo.yml's callback
    model = PPO.load(run / "model.zip", device="cpu")
    assert model.num_timesteps >= 2048
    # the agent acts through its recorded env wrappers (agent.json), e.g. on R1 3 action numbers
    from agents.config import load_hyperparams
    from agents.policies import make_agent_env, read_agent_json
    meta = read_agent_json(str(run))
    assert meta["env_wrapper"] == load_hyperparams("LMRobot-R1-v0")["env_wrapper"]
    assert meta["algo"] == "ppo" and meta["format_version"] == 2 and meta["lm_envs_version"] == lm_envs.__version__
    assert meta["timesteps"] == model.num_timesteps and (run / "policy.safetensors").exists()
    env = make_agent_env("LMRobot-R1-v0", str(run), max_episode_steps=50)
    assert model.action_space == env.action_space and model.observation_space == env.observation_space
    mean, _ = evaluate_policy(model, env, n_eval_episodes=2)
    assert np.isfinite(mean)
    from agents.commands.evaluate import main as evaluate_main        # evaluate.py's command, in this process
    monkeypatch.setattr(sys, "argv", ["evaluate.py", "--env", "LMRobot-R1-v0", "--tasks", "2", "--max-steps", "60",
                                      "--out", str(tmp_path / "eval"), "--policies", "oracle:stroke", f"ppo:{run}"])
    evaluate_main()
    table = (tmp_path / "eval" / "results.md").read_text()
    assert "| ppo | 1 |" in table and "oracle-normalised IQM [95 % CI]" in table and "goal direction −" in table
    # --resume continues the run: more steps, and the learning curve is extended, not restarted
    before = np.load(run / "eval" / "evaluations.npz")["timesteps"]
    assert json.loads((run / "curriculum.json").read_text()) == {"goal_max": 0.5}
    (run / "curriculum.json").write_text('{"goal_max": 1.25}')     # the resumed run continues at its level
    res = subprocess.run(cmd[:4] + ["--timesteps", "1024"] + cmd[6:] + ["--resume"], capture_output=True,
                         text=True, timeout=600, env=dict(os.environ, PYTHONPATH=ROOT))
    assert res.returncode == 0, res.stderr[-2000:]
    resumed = PPO.load(run / "model.zip", device="cpu")
    assert resumed.num_timesteps >= model.num_timesteps + 1024 and resumed.n_epochs == 2
    after = np.load(run / "eval" / "evaluations.npz")["timesteps"]
    assert len(after) > len(before) and np.array_equal(after[:len(before)], before)
    assert np.all(np.diff(after) > 0)
    import csv
    with open(run / "progress.csv", newline="") as fh:
        levels = [float(r["curriculum/goal_max"]) for r in csv.DictReader(fh) if r["curriculum/goal_max"]]
    assert levels[0] == 0.5 and levels[-1] >= 1.25
    from agents.train import saved_curriculum
    (run / "curriculum.json").unlink()                            # runs saved before the file: progress.csv
    assert saved_curriculum(str(run)) == {"goal_max": levels[-1]}


def test_interrupted_training_saves_a_usable_model(tmp_path):
    """SIGTERM (and Ctrl-C) mid-run: train_ppo.py saves model and normalisation, exits 0."""
    import signal
    import time

    from stable_baselines3 import PPO

    cmd = [sys.executable, os.path.join(ROOT, "scripts", "train_ppo.py"), "--env", "LMRobot-R1-v0",
           "--timesteps", "10000000", "--n-envs", "2", "--out", str(tmp_path), "--eval-freq", "1000000",
           "--max-episode-steps", "100"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=ROOT))
    run = tmp_path / "LMRobot-R1-v0" / "ppo" / "seed0"
    deadline = time.time() + 300
    while not (run / "progress.csv").exists() or (run / "progress.csv").stat().st_size == 0:
        assert proc.poll() is None and time.time() < deadline, proc.stderr.read()[-2000:]
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    assert "interrupted" in out
    model = PPO.load(run / "model.zip", device="cpu")
    assert 0 < model.num_timesteps < 10_000_000 and (run / "vecnormalize.pkl").exists()


def test_best_success_saves_each_new_best_evaluation_and_the_later_of_equals():
    """keep_best's callback: a save at every evaluation whose success rate is at least
    the best so far (a resumed run starts from its earlier best), none below it."""
    from types import SimpleNamespace

    from agents.callbacks import BestSuccess

    saved = []
    cb = BestSuccess(lambda model, steps, success: saved.append((steps, success)), best=0.5)
    cb.parent, cb.model = SimpleNamespace(evaluations_successes=[]), None
    for steps, successes in ((100, [0.0, 0.0]), (200, [1.0, 0.0]), (300, [1.0, 1.0]), (400, [1.0, 0.0]),
                             (500, [1.0, 1.0])):
        cb.parent.evaluations_successes.append(successes)
        cb.num_timesteps = steps
        assert cb._on_step()
    assert saved == [(200, 0.5), (300, 1.0), (500, 1.0)] and cb.best == 1.0


def test_keep_best_makes_the_best_evaluation_the_saved_agent(tmp_path):
    """TrainConfig.keep_best: the run directory's agent is best_success/'s (the policy
    of the last evaluation with the highest success, recorded as ``selected``), while
    model.zip keeps the last state for --resume."""
    from stable_baselines3 import PPO

    from agents.policies import load_policy
    from agents.train import TrainConfig, train

    train(TrainConfig(env_id="LMRobot-R1-v0", timesteps=1536, n_envs=2, out=str(tmp_path), eval_freq=512,
                      eval_episodes=2, max_episode_steps=40, no_curriculum=True, keep_best=True, progress_bar=False))
    run = tmp_path / "LMRobot-R1-v0" / "ppo" / "seed0"
    ev = np.load(run / "eval" / "evaluations.npz")
    rates = ev["successes"].mean(axis=1)
    last_best = len(rates) - 1 - int(np.argmax(rates[::-1]))
    meta = json.loads((run / "best_success" / "agent.json").read_text())
    assert len(rates) == 3 and meta["selected"] == {"timesteps": int(ev["timesteps"][last_best]),
                                                   "eval_success": float(rates[last_best]), "eval_episodes": 2}
    for name in ("agent.json", "policy.safetensors", "obs_rms.npz"):
        assert (run / name).read_bytes() == (run / "best_success" / name).read_bytes()
    assert load_policy(str(run)).meta["selected"] == meta["selected"]
    assert PPO.load(run / "model.zip", device="cpu").num_timesteps == 1536


def test_a_signal_whose_interrupt_was_swallowed_still_stops_training(tmp_path):
    """A SIGTERM landing inside a cffi callback (Pymunk's collision callbacks) has its
    KeyboardInterrupt printed and dropped; train() stops at the next env step all the
    same and saves a usable model. Simulated by what the handler leaves behind."""
    from stable_baselines3.common.callbacks import BaseCallback

    from agents import train as T

    class Swallowed(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 512:
                T._STOP.set()             # _interrupt ran, its exception went nowhere
            return True

    cfg = T.TrainConfig(env_id="LMRobot-R1-v0", timesteps=100_000, n_envs=2, out=str(tmp_path),
                        eval_freq=10**6, max_episode_steps=100, overrides={"n_steps": 256, "n_epochs": 1})
    res = T.train(cfg, callbacks=[Swallowed()])
    assert res.interrupted and 512 <= res.model.num_timesteps < 100_000
    assert (tmp_path / "LMRobot-R1-v0" / "ppo" / "seed0" / "model.zip").exists()


@pytest.fixture
def demos(tmp_path, monkeypatch):
    pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    from agents.demos import collect
    return collect("LMRobot-R1-v0", "stroke", 12, seed0=0)


def test_demos_roundtrip_through_minari(demos):
    import minari
    from baselines import make_oracle

    ds = minari.load_dataset("lm_envs/R1/stroke-expert-v0")
    assert ds.total_episodes == 12
    ep = next(ds.iterate_episodes(episode_indices=[0]))
    # the stored episode is the oracle's episode on reset(seed=0), step for step
    env = gym.make("LMRobot-R1-v0")
    oracle = make_oracle(env, "stroke")
    obs, _ = env.reset(seed=0)
    assert np.allclose(ep.observations[0], obs)
    for t in range(len(ep.actions)):
        a, _ = oracle.predict(obs)
        assert np.allclose(ep.actions[t], a)
        obs, *_ = env.step(a)
    assert bool(ep.terminations[-1])


def test_feedback_demos_roundtrip_under_their_own_id(tmp_path, monkeypatch):
    """The feedback oracle (the BC expert) is recorded under lm_envs/<robot>/feedback-expert-v0."""
    import minari

    from agents.demos import collect, default_dataset_id
    from baselines import make_oracle

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    assert default_dataset_id("LMRobot-R3-v0") == "lm_envs/R3/feedback-expert-v0"
    with pytest.raises(ValueError, match="method='plan' is not valid"):
        default_dataset_id("LMRobot-R3-v0", "plan")
    collect("LMRobot-R3-v0", "feedback", 2, seed0=4, log=None)
    ds = minari.load_dataset("lm_envs/R3/feedback-expert-v0")
    assert ds.total_episodes == 2 and "feedback" in ds.storage.metadata["algorithm_name"]
    ep = next(ds.iterate_episodes(episode_indices=[1]))
    env, oracle = gym.make("LMRobot-R3-v0"), make_oracle("R3", "feedback")
    obs, _ = env.reset(seed=5)
    for t in range(len(ep.actions)):
        a, _ = oracle.predict(obs)
        assert np.allclose(ep.actions[t], a)
        obs, *_ = env.step(a)
    assert bool(ep.terminations[-1])


def test_bc_imitates_the_oracle(demos):
    from agents.bc import behaviour_clone
    from agents.demos import load_pairs
    from agents.evaluation import RandomPolicy
    from agents.policies import NormalisedPolicy

    obs, act = load_pairs("lm_envs/R1/stroke-expert-v0")
    env = gym.make("LMRobot-R1-v0")
    res = behaviour_clone(obs, act, env.observation_space, env.action_space, epochs=60, seed=0, log_every=0)
    assert res.losses[-1] < res.losses[0]
    bc = NormalisedPolicy(res.policy, res.obs_rms)
    rnd = RandomPolicy(env.action_space, seed=0)
    pred = np.stack([bc.predict(o)[0] for o in obs])
    rand = np.stack([rnd.predict(o)[0] for o in obs])
    # the cloned policy picks the oracle's mode and command far better than chance
    mode_bc = np.mean(np.argmax(pred[:, :2], 1) == np.argmax(act[:, :2], 1))
    mode_rand = np.mean(np.argmax(rand[:, :2], 1) == np.argmax(act[:, :2], 1))
    assert mode_bc > 0.9 > mode_rand + 0.3
    assert np.mean((pred[:, 2:] - act[:, 2:]) ** 2) < 0.5 * np.mean((rand[:, 2:] - act[:, 2:]) ** 2)


def test_dagger_labels_every_visited_state_with_the_oracle(demos):
    """beta = 1: the DAgger rollouts are the oracle's own episodes on the DAgger task
    seeds, labelled with its actions; the aggregate grows by exactly those pairs."""
    from agents.bc import dagger
    from agents.demos import load_pairs
    from baselines import make_oracle

    obs, act = load_pairs("lm_envs/R1/stroke-expert-v0")

    def make_env():
        return gym.make("LMRobot-R1-v0", max_episode_steps=150)

    res = dagger(make_env, make_oracle("R1"), obs, act, iterations=1, episodes=3, beta=1.0, epochs=2,
                 refit_epochs=2, seed0=777, log=None)
    from agents.demos import oracle_pairs
    ref_obs, ref_act = oracle_pairs("LMRobot-R1-v0", "stroke", 3, seed0=777, max_episode_steps=150)
    assert len(res.observations) == len(obs) + len(ref_obs)
    assert np.allclose(res.observations[len(obs):], ref_obs)
    assert np.allclose(res.actions[len(obs):], ref_act)
    assert res.history == [{"iteration": 1, "beta": 1.0, "pairs": len(res.observations), "rollout_success": 1.0}]
    with pytest.raises(ValueError, match="beta"):
        dagger(make_env, make_oracle("R1"), obs, act, beta=1.5)


@pytest.mark.parametrize("env_id,method", [("LMRobot-R1-v0", "dynamic"), ("LMRobot-R1-Obstacles-v0", "geometric")])
def test_dagger_relabels_the_learners_states_with_the_dynamic_and_geometric_oracles(env_id, method):
    """beta = 0: the learner drives; each visited state is labelled by the oracle planned
    afresh from it (oracle.label), the aggregate grows by those pairs, one refit runs."""
    from agents.bc import dagger
    from agents.demos import oracle_pairs
    from baselines import make_oracle, oracle_env_kwargs

    obs, act = oracle_pairs(env_id, method, 1, seed0=5, max_episode_steps=6)
    oracle = make_oracle(env_id, method)

    def make_env():
        return gym.make(env_id, max_episode_steps=5, **oracle_env_kwargs(method))

    res = dagger(make_env, oracle, obs, act, iterations=1, episodes=1, beta=0.0, epochs=1, refit_epochs=1,
                 seed0=901, log=None, replan=True)
    new_obs, new_act = res.observations[len(obs):], res.actions[len(obs):]
    assert len(new_obs) == 5 and res.history[0]["pairs"] == len(obs) + 5
    for o, a in zip(new_obs, new_act):           # the labels are the oracle's fresh plans from those states
        assert np.array_equal(a, np.asarray(oracle.label(o.astype(np.float32)), dtype=np.float32))
    assert not np.array_equal(new_obs[0], obs[0])   # a task of the DAgger seeds, not a demonstration's


@pytest.mark.slow
def test_dagger_policy_beats_random_in_closed_loop(tmp_path, monkeypatch):
    """The README's BC recipe (200 demos of the feedback oracle, BC, 4 DAgger rounds, in
    PPO's agent interface) on R1 solves nearly every task of a task set it was not
    trained on (the README's clone: 100/100); random solves none."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    from agents.bc import dagger
    from agents.config import load_hyperparams, wrapper_fn
    from agents.demos import collect, load_pairs
    from agents.evaluation import RandomPolicy, run_episodes
    from agents.policies import NormalisedPolicy
    from agents.wrappers import AgentInterface
    from baselines import make_oracle

    collect("LMRobot-R1-v0", "feedback", 200)
    obs, act = load_pairs("lm_envs/R1/feedback-expert-v0")

    def make_env():
        return gym.make("LMRobot-R1-v0", max_episode_steps=400)

    hp = load_hyperparams("LMRobot-R1-v0")
    iface = AgentInterface("LMRobot-R1-v0", hp["env_wrapper"])
    res = dagger(make_env, make_oracle("R1", "feedback"), obs, act, epochs=150, refit_epochs=50, log=None,
                 policy_kwargs=hp["kwargs"]["policy_kwargs"], interface=iface)
    learner = NormalisedPolicy(res.result.policy, res.result.obs_rms)

    def make_agent_env():
        return wrapper_fn(hp["env_wrapper"])(make_env())

    bc = run_episodes(make_agent_env, learner, "bc", n_tasks=20)
    rnd = run_episodes(make_env, RandomPolicy(make_env().action_space, seed=0), "random", n_tasks=20)
    assert sum(e.success for e in bc) >= 18 > 0 == sum(e.success for e in rnd)
    assert np.median([e.distance for e in bc]) < 0.1 * np.median([e.distance for e in rnd])


def test_warm_start_keeps_the_cloned_actor_during_critic_warmup(demos, tmp_path):
    """--bc-warmstart: PPO starts from the cloned actor, keeps its input statistics
    fixed, and trains only the value function during the critic warm-up; --resume
    keeps the run's options and continues its CSV log."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.bc import behaviour_clone, save_bc
    from agents.config import load_hyperparams
    from agents.demos import load_pairs
    from agents.policies import load_policy, make_agent_env
    from agents.wrappers import AgentInterface

    obs, act = load_pairs("lm_envs/R1/stroke-expert-v0")
    hp = load_hyperparams("LMRobot-R1-v0")
    iface = AgentInterface("LMRobot-R1-v0", hp["env_wrapper"])      # clone in PPO's parametrisation
    res = behaviour_clone(*iface.pairs(obs, act), iface.observation_space, iface.action_space,
                          hp["kwargs"]["policy_kwargs"], epochs=5, log_every=0)
    bc_dir = str(tmp_path / "bc")
    save_bc(res, bc_dir, "LMRobot-R1-v0", hp["env_wrapper"])
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "train_ppo.py"), "--env", "LMRobot-R1-v0",
           "--timesteps", "4096", "--n-envs", "2", "--out", str(tmp_path), "--eval-freq", "100000",
           "--max-episode-steps", "100", "--bc-warmstart", bc_dir, "--critic-warmup", "100000",
           "--no-curriculum", "--tag", "ppo_bc"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=dict(os.environ, PYTHONPATH=ROOT))
    assert out.returncode == 0, out.stderr[-2000:]
    # a clone of another interface (here: the raw env) is refused with the reason
    raw_dir = str(tmp_path / "raw")
    save_bc(res, raw_dir, "LMRobot-R1-v0", [])
    from agents.train import TrainConfig, train                       # the same run, in this process
    with pytest.raises(ValueError, match="env_wrapper"):
        train(TrainConfig(env_id="LMRobot-R1-v0", timesteps=4096, n_envs=2, out=str(tmp_path), eval_freq=100000,
                          max_episode_steps=100, bc_warmstart=raw_dir, critic_warmup=100000, no_curriculum=True,
                          tag="bad", progress_bar=False))
    run = tmp_path / "LMRobot-R1-v0" / "ppo_bc" / "seed0"
    assert "curriculum/goal_max" not in (run / "progress.csv").read_text().splitlines()[0]
    ppo = PPO.load(run / "model.zip", device="cpu").policy.state_dict()
    bc = load_policy(bc_dir).policy.state_dict()
    actor = [k for k in bc if k.startswith(("mlp_extractor.policy_net", "action_net", "log_std"))]
    critic = [k for k in bc if k.startswith(("mlp_extractor.value_net", "value_net"))]
    assert actor and critic
    assert all(torch.equal(ppo[k], bc[k]) for k in actor)
    assert any(not torch.equal(ppo[k], bc[k]) for k in critic)
    norm = VecNormalize.load(str(run / "vecnormalize.pkl"), DummyVecEnv([lambda: make_agent_env("LMRobot-R1-v0", str(run))]))
    assert np.array_equal(norm.obs_rms.mean, res.obs_rms.mean)
    assert json.loads((run / "hyperparams.json").read_text())["bc_warmstart"] == bc_dir
    resumed = subprocess.run([*cmd[:4], "--timesteps", "2048", "--n-envs", "2", "--out", str(tmp_path),
                              "--eval-freq", "100000", "--max-episode-steps", "100", "--tag", "ppo_bc", "--resume"],
                             capture_output=True, text=True, timeout=600, env=dict(os.environ, PYTHONPATH=ROOT))
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    rows = list(csv.DictReader((run / "progress.csv").open()))
    steps = [int(float(r["time/total_timesteps"])) for r in rows]
    assert "curriculum/goal_max" not in rows[0]
    assert steps == sorted(steps) and steps[0] <= 4096 < steps[-1], steps


def test_demo_runs_the_shipped_agent():
    """`make demo`'s agent: the shipped R3 agent loads as what it is (PPO, with its
    provenance) and acts through its recorded interface."""
    from agents.evaluation import run_episodes
    from agents.policies import load_policy, make_agent_env

    path = os.path.join(ROOT, "agents", "pretrained", "LMRobot-R3-v0")
    agent = load_policy(path)
    assert agent.algo == "ppo" and agent.env_id == "LMRobot-R3-v0" and agent.meta["timesteps"] > 10 ** 6
    assert len(agent.meta["commit"]) == 40
    env = make_agent_env("LMRobot-R3-v0", agent)       # through the agent's recorded interface
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))
    # it is a real R3 agent: it solves 99 of the 100 default tasks, all of tasks 0-4
    eps = run_episodes(lambda: make_agent_env("LMRobot-R3-v0", agent, max_episode_steps=800), agent, "shipped", 5)
    assert sum(e.success for e in eps) >= 4
    # the demo's table (the dynamic and stroke oracles next to this agent): the installed
    # wheel's `lm-envs demo` (tests/test_packaging.py)


def test_demo_names_a_copied_agent_an_agent(tmp_path):
    """The demo's label says "shipped agent" only for a directory of agents/pretrained:
    a copy of one elsewhere (a user's own run) is labelled "agent"."""
    import shutil

    from agents.commands.demo import _agent_kind

    shipped = os.path.join(ROOT, "agents", "pretrained", "LMRobot-R1-v0")
    copy = shutil.copytree(shipped, tmp_path / "LMRobot-R1-v0")
    assert _agent_kind(shipped) == "shipped agent"
    assert _agent_kind(str(copy)) == "agent"
    assert _agent_kind(os.path.join(ROOT, "agents", "pretrained", "..", "pretrained", "LMRobot-R1-v0")) == "shipped agent"


def test_every_shipped_agent_loads_by_name_and_solves_tasks_in_its_control():
    """One agent per robot and family: its name is its env id (+ "-torque"), it acts in
    the control it was trained in, and it is a real agent (a random policy solves none
    of these tasks; the weakest, the obstacle agents, solve 56-69 % of the default tasks)."""
    from agents.evaluation import run_episodes
    from agents.policies import load_policy, make_agent_env
    from agents.pretrained import names

    assert {"LMRobot-R1-v0", "LMRobot-R2-v0", "LMRobot-R3-v0", "LMRobot-R1-v0-torque",
            "LMRobot-R1-Obstacles-v0"} <= set(names())
    for name in names():
        agent = load_policy(name)
        control = (agent.meta.get("env_kwargs") or {}).get("control", "mode")
        assert name == agent.env_id + ("" if control == "mode" else f"-{control}"), name
        assert len(agent.meta["commit"]) == 40 and agent.meta.get("source")
        if agent.env_id == "LMRobot-R3-v0":
            continue                                   # its tasks: test_demo_runs_the_shipped_agent
        eps = run_episodes(lambda: make_agent_env(agent.env_id, agent), agent, name, 10)
        assert sum(e.success for e in eps) >= 3, (name, [e.success for e in eps])


def test_export_keeps_what_decides_the_actions(tmp_path):
    """Re-exporting a saved agent keeps every recorded field, among them an offline
    agent's obs_clip null (the default clip of 10 would change its actions)."""
    import json

    from agents.policies import load_policy

    src = str(tmp_path / "offline")               # an agent saved as the offline trainer saves one: obs_clip null
    shutil.copytree(os.path.join(ROOT, "agents", "pretrained", "LMRobot-R1-v0-torque"), src)
    meta = json.load(open(os.path.join(src, "agent.json")))
    json.dump({**meta, "obs_clip": None}, open(os.path.join(src, "agent.json"), "w"))
    out = tmp_path / "copy"
    res = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "export_policy.py"), src, str(out)],
                         capture_output=True, text=True, timeout=300, env=dict(os.environ, PYTHONPATH=ROOT))
    assert res.returncode == 0, res.stderr[-2000:]
    a, b = (json.load(open(os.path.join(d, "agent.json"))) for d in (src, out))
    assert b["obs_clip"] is None and {k: v for k, v in a.items() if k != "policy"} == {
        k: v for k, v in b.items() if k != "policy"}
    obs = np.random.default_rng(0).normal(0, 50, (64, 12)).astype(np.float32)   # far outside the data
    np.testing.assert_array_equal(load_policy(src).predict(obs)[0], load_policy(str(out)).predict(obs)[0])


def _cli_error(monkeypatch, capsys, main, argv: list[str]) -> str:
    """A command line's refusal, run in this process: it exits with an error before any
    work; returns what it wrote to stderr."""
    monkeypatch.setattr(sys, "argv", argv)
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code not in (0, None)
    return capsys.readouterr().err


def test_evaluate_pools_clone_seeds_from_a_glob(demos, tmp_path, monkeypatch, capsys):
    """evaluate.py bc:<glob>: each matching saved clone is one training seed of one
    row, labelled by its algo; a bad spec fails before any episode runs."""
    from agents.bc import behaviour_clone, save_bc
    from agents.config import load_hyperparams
    from agents.demos import load_pairs
    from agents.wrappers import AgentInterface

    obs, act = load_pairs("lm_envs/R1/stroke-expert-v0")
    hp = load_hyperparams("LMRobot-R1-v0")
    iface = AgentInterface("LMRobot-R1-v0", hp["env_wrapper"])
    for seed in (0, 1):
        res = behaviour_clone(*iface.pairs(obs, act), iface.observation_space, iface.action_space,
                              hp["kwargs"]["policy_kwargs"], epochs=1, seed=seed, log_every=0)
        save_bc(res, str(tmp_path / "clones" / f"s{seed}"), "LMRobot-R1-v0", hp["env_wrapper"])
    out = tmp_path / "eval"
    script = os.path.join(ROOT, "scripts", "evaluate.py")
    res = subprocess.run([sys.executable, script, "--env", "LMRobot-R1-v0", "--tasks", "2", "--max-steps", "20",
                          "--out", str(out), "--policies", f"bc:{tmp_path}/clones/*"], capture_output=True, text=True,
                         timeout=600, env=dict(os.environ, PYTHONPATH=ROOT))
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"| bc:{tmp_path}/clones | 2 |" in (out / "results.md").read_text()
    names = {line.split(",")[0] for line in (out / "episodes.csv").read_text().splitlines()[1:]}
    assert names == {f"bc:{tmp_path}/clones/s0", f"bc:{tmp_path}/clones/s1"}
    from agents.commands.evaluate import main
    for spec, message in ((f"ppo:{tmp_path}/clones/s0", "holds a bc agent"), ("oracle:plan", "unknown oracle"),
                          ("agent:/nonexistent/*", "matches")):      # the same command, in this process
        err = _cli_error(monkeypatch, capsys, main, ["evaluate.py", "--env", "LMRobot-R1-v0", "--tasks", "1",
                                                     "--out", str(tmp_path / "bad"), "--policies", "oracle:stroke", spec])
        assert message in err and "oracle:stroke: 1 tasks" not in err
    assert not (tmp_path / "bad").exists()


def test_trace_episode_prints_the_agent_next_to_the_oracle_label():
    """scripts/trace_episode.py runs one agent episode with the feedback oracle's label
    in the agent's interface; a spec that is not one trained agent is refused."""
    script = os.path.join(ROOT, "scripts", "trace_episode.py")
    agent = "agent:" + os.path.join(ROOT, "agents", "pretrained", "LMRobot-R3-v0")
    out = subprocess.run([sys.executable, script, "--env", "LMRobot-R3-v0", "--policy", agent, "--task", "0",
                          "--every", "100"], capture_output=True, text=True, timeout=600,
                         env=dict(os.environ, PYTHONPATH=ROOT))
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [line for line in out.stdout.splitlines() if line.startswith("t=")]
    assert rows and all("oracle=[" in r and "xi_error=" in r and "alpha_error=" in r for r in rows)
    assert "end after" in out.stdout and "success=True" in out.stdout     # the shipped agent solves task 0
    bad = subprocess.run([sys.executable, script, "--env", "LMRobot-R3-v0", "--policy", "random"],
                         capture_output=True, text=True, timeout=600, env=dict(os.environ, PYTHONPATH=ROOT))
    assert bad.returncode != 0 and "one learned agent" in bad.stderr


def test_relative_table_matches_tasks_by_seed(tmp_path):
    """agents.report.read_episodes + relative_table: rows matched by task seed, the
    first row per (policy, seed) kept (deterministic before sampled), ratios only on
    tasks both solve, groups pooled over ':seedK'."""
    from agents.evaluation import Episode
    from agents.report import read_episodes, relative_table, write_csv

    def ep(policy, seed, ok, t):
        return Episode(policy, seed, ok, 0.0, t, int(t * 10), 1, 0, 0.5, 1.0, 1)

    ref = [ep("oracle:dynamic", s, True, t) for s, t in ((0, 2.0), (1, 4.0), (2, 5.0))]
    groups = {"ppo": [[ep("ppo:seed0", 0, True, 3.0), ep("ppo:seed0", 1, True, 2.0), ep("ppo:seed0", 2, False, 9.0)],
                      [ep("ppo:seed1", 0, True, 4.0), ep("ppo:seed1", 1, False, 9.0), ep("ppo:seed1", 2, True, 5.0)]],
              "sampled": [[ep("ppo:seed0", 0, True, 99.0)]]}          # same name, later rows: ignored
    path = tmp_path / "episodes.csv"
    write_csv(groups, str(path))
    read = read_episodes(str(path))
    assert sorted(read) == ["ppo:seed0", "ppo:seed1"] and read["ppo:seed0"][0].time == 3.0
    table = relative_table(ref, read)
    row = next(line for line in table.splitlines() if line.startswith("| ppo |"))
    # ratios 3/2, 2/4 (seed0) and 4/2, 5/5 (seed1): mean 1.25; time over successes 3.5
    assert row == "| ppo | 6 | 66.7 % | 3.5 | 1.25 | 0.00 | 1.0 |"
    per_seed = relative_table(ref, read, per_seed=True).splitlines()
    # seed0: 3/2, 2/4 -> 1.00 over its 2 successes (time 2.5); seed1: 4/2, 5/5 -> 1.50 (time 4.5)
    assert "| ppo:seed0 | 3 | 66.7 % | 2.5 | 1.00 | 0.00 | 1.0 |" in per_seed
    assert "| ppo:seed1 | 3 | 66.7 % | 4.5 | 1.50 | 0.00 | 1.0 |" in per_seed


def test_resume_keeps_saved_options_unless_asked_otherwise(tmp_path):
    """A resumed run restores its saved run options; an option given with a non-default
    value (resuming with no_curriculum=True) wins over the saved one."""
    import json

    from agents.train import TrainConfig, _restore_options

    cfg = TrainConfig(out=str(tmp_path), env_id="LMRobot-R1-v0")
    import os
    os.makedirs(cfg.run_dir)
    with open(os.path.join(cfg.run_dir, "hyperparams.json"), "w") as fh:
        json.dump({"no_curriculum": False, "warmstart_std": 0.3, "env_backend": "dummy"}, fh)
    kept = _restore_options(cfg)
    assert (kept.no_curriculum, kept.warmstart_std, kept.env_backend) == (False, 0.3, "dummy")
    asked = _restore_options(TrainConfig(out=str(tmp_path), env_id="LMRobot-R1-v0", no_curriculum=True))
    assert asked.no_curriculum is True and asked.warmstart_std == 0.3


def test_guided_ppo_fits_the_oracle_labels_of_its_mean_action_states(tmp_path):
    """GuidedPPO labels the states of its own mean-action episodes with the oracle (in
    the agent's parametrisation), keeps them, and fits its mean action to them; the
    guidance is saved with the run's options and a resumed run keeps it."""
    import csv

    import gymnasium as gym

    from agents.guidance import GUIDE_SEED0, GuidanceConfig, GuidedPPO
    from agents.train import TrainConfig, train
    from agents.wrappers import AgentInterface
    from baselines import make_oracle

    cfg = TrainConfig(env_id="LMRobot-R1-v0", timesteps=2048, n_envs=2, out=str(tmp_path), eval_freq=100_000,
                      max_episode_steps=60, progress_bar=False, overrides={"n_steps": 256, "n_epochs": 1},
                      guidance={"oracle": "feedback", "every": 256, "episodes": 1, "steps": 40})
    res = train(cfg)
    model = res.model
    assert isinstance(model, GuidedPPO) and isinstance(model.guidance, GuidanceConfig)
    assert model._rounds >= 4 and len(model.labels) == model._rounds * 60
    # the first pair: the agent's view of the first label episode's first state and the oracle's action there
    env = gym.make("LMRobot-R1-v0")
    obs, _ = env.reset(seed=GUIDE_SEED0)
    ui = AgentInterface("LMRobot-R1-v0", model.labeller.interface.spec)
    label = make_oracle(env, "feedback").label(obs)
    assert np.allclose(model.labels.obs[0], ui.observation(obs)) and np.allclose(model.labels.act[0],
                                                                                 ui.agent_action(obs, label))
    with open(os.path.join(res.run_dir, "progress.csv"), newline="") as fh:
        losses = [float(r["guidance/label_loss"]) for r in csv.DictReader(fh) if r.get("guidance/label_loss")]
    assert len(losses) >= 3 and losses[-1] < 0.5 * losses[0]
    saved = json.loads(open(os.path.join(res.run_dir, "hyperparams.json")).read())["guidance"]
    assert saved == model.guidance.as_dict()
    # stall_steps: only the states a policy has held still for that many steps are labelled
    from agents.guidance import OracleLabeller
    lab = OracleLabeller("LMRobot-R1-v0", model.labeller.interface.spec, {}, 30, "feedback")
    every, _, _ = lab.collect(lambda o: np.zeros(3, np.float32), [GUIDE_SEED0])
    stalls, _, _ = lab.collect(lambda o: np.zeros(3, np.float32), [GUIDE_SEED0], stall_steps=5)
    assert len(every) == 30 and 0 < len(stalls) <= 25 and np.allclose(stalls, every[-len(stalls):])
    with pytest.raises(ValueError, match="stall_steps"):
        GuidanceConfig(stall_steps=-1)
    with pytest.raises(ValueError, match="valid"):
        TrainConfig(guidance={"oracle": "feedback", "coeff": 1.0})
    with pytest.raises(ValueError, match="oracle"):
        GuidanceConfig(oracle="teleport")


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_runs_save_their_actor_as_data_and_evaluate(tmp_path, algo):
    """SAC and TD3 train from their conf files through the same agent interface; the run
    saves the actor as a saved agent (JSON + safetensors), which loads without pickles
    and acts as the model's own actor does."""
    import torch

    from agents.policies import load_policy, make_agent_env, read_agent_json
    from agents.train import TrainConfig, train

    cfg = TrainConfig(env_id="LMRobot-R1-v0", algo=algo, timesteps=300, n_envs=2, out=str(tmp_path),
                      eval_freq=100_000, max_episode_steps=50, progress_bar=False,
                      overrides={"learning_starts": 100, "gradient_steps": 1})
    res = train(cfg)
    meta = read_agent_json(res.run_dir)
    assert res.run_dir.endswith(os.path.join(algo, "seed0")) and meta["algo"] == algo
    assert meta["policy"]["class"] == {"sac": "SACActor", "td3": "TD3Actor"}[algo]
    agent = load_policy(res.run_dir)
    env = make_agent_env("LMRobot-R1-v0", agent, max_episode_steps=20)
    obs, _ = env.reset(seed=0)
    a, _ = agent.predict(obs)
    norm = res.model.get_env().normalize_obs(obs[None])
    with torch.no_grad():
        b = res.model.actor(torch.as_tensor(norm, dtype=torch.float32), deterministic=True).numpy()[0] \
            if algo == "sac" else res.model.actor(torch.as_tensor(norm, dtype=torch.float32)).numpy()[0]
    assert np.allclose(a, np.clip(b, -1, 1), atol=1e-5)
    with pytest.raises(ValueError, match="takes neither"):
        TrainConfig(algo=algo, guidance={"oracle": "feedback"}).check()


@pytest.mark.parametrize("algo", ["sac", pytest.param("td3", marks=pytest.mark.slow)])
def test_her_runs_on_the_goal_format_save_a_flat_agent_that_acts_as_the_model(tmp_path, algo):
    """SAC / TD3 + HER (the goal/<id> conf entries) train on obs_format="goal"; the saved
    agent acts through ContactCommand and FlattenGoal with the actor stored as a flat MLP,
    and its action on a flattened Dict observation is the model's on the Dict."""
    from stable_baselines3 import HerReplayBuffer

    from agents.policies import load_policy, make_agent_env
    from agents.train import TrainConfig, train

    cfg = TrainConfig(env_id="LMRobot-R1-v0", algo=algo, env_kwargs={"obs_format": "goal"}, timesteps=400, n_envs=2,
                      out=str(tmp_path), eval_freq=100_000, max_episode_steps=50, progress_bar=False,
                      overrides={"learning_starts": 100, "gradient_steps": 1, "buffer_size": 2000})
    res = train(cfg)
    assert isinstance(res.model.replay_buffer, HerReplayBuffer)
    agent = load_policy(res.run_dir)
    assert agent.env_wrapper[-1] == "agents.wrappers.FlattenGoal" and agent.meta["env_kwargs"]["obs_format"] == "goal"
    venv = res.model.get_env()
    venv.training = False                               # the saved statistics, not updated by this reset
    venv.reset()
    raw = {k: v[0] for k, v in venv.get_original_obs().items()}
    dict_obs = venv.normalize_obs({k: v[None] for k, v in raw.items()})
    want = res.model.predict(dict_obs, deterministic=True)[0][0]
    env = make_agent_env("LMRobot-R1-v0", agent)
    np.testing.assert_allclose(agent.predict(env.observation(raw))[0], want, atol=1e-5)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and obs.shape == agent.policy.observation_space.shape
    with pytest.raises(ValueError, match="SAC or TD3"):
        TrainConfig(env_id="LMRobot-R1-v0", env_kwargs={"obs_format": "goal"}).check()


def test_contact_command_acts_alike_on_the_flat_and_the_goal_format():
    """ContactCommand reads theta1 and the mode from a goal observation's state part: the
    same actions give the same states in both formats; FlattenGoal refuses a flat env."""
    from agents.wrappers import ContactCommand, FlattenGoal

    flat, goal = (ContactCommand(gym.make("LMRobot-R3-v0", obs_format=f)) for f in ("flat", "goal"))
    a, _ = flat.reset(seed=4)
    b, _ = goal.reset(seed=4)
    rng = np.random.default_rng(0)
    n = len(b["observation"])
    for _ in range(60):
        act = rng.uniform(-1, 1, flat.action_space.shape).astype(np.float32)
        a, *_ = flat.step(act)
        b, *_ = goal.step(act)
        np.testing.assert_array_equal(a[:n], b["observation"])
    with pytest.raises(ValueError, match="Dict"):
        FlattenGoal(flat)


def test_cached_episodes_equal_a_new_run_and_rerun_when_the_key_changes(tmp_path):
    """The evaluation cache gives back exactly the episodes it stored, runs again for
    another key (another policy file time, another task count) and is off without a folder."""
    from agents.evaluation import cached_episodes, run_episodes, saved_at
    from baselines import make_oracle

    calls = []

    def run(n=2):
        calls.append(n)
        env = gym.make("LMRobot-R1-v0")
        return run_episodes(lambda: env, make_oracle(env, "stroke"), "oracle:stroke", n_tasks=n)

    first = cached_episodes(str(tmp_path), ["R1", "stroke", 2], run)
    again = cached_episodes(str(tmp_path), ["R1", "stroke", 2], run)
    assert calls == [2] and [e.row() for e in again] == [e.row() for e in first]
    assert [e.row() for e in run()] == [e.row() for e in first]          # the cache holds what a new run gives
    cached_episodes(str(tmp_path), ["R1", "stroke", 3], lambda: run(3))
    cached_episodes(None, ["R1", "stroke", 2], run)
    assert calls == [2, 2, 3, 2] and len(os.listdir(tmp_path)) == 2
    assert saved_at(str(tmp_path / "nothing")) == 0.0


def test_side_by_side_gif_keeps_every_clip_and_its_colours(tmp_path):
    """The demo's GIF: clips side by side at the stride, a shorter clip holding its last
    frame, the scenes' flat colours exact under the one shared palette, looping."""
    from PIL import Image

    from agents.report import side_by_side_gif

    def clip(n: int, colour: tuple) -> list[np.ndarray]:
        frames = []
        for k in range(n):
            f = np.full((8, 6, 3), 255, dtype=np.uint8)
            f[:, : 1 + k % 6] = colour                  # a bar that grows: every frame differs
            frames.append(f)
        return frames

    path = str(tmp_path / "clips.gif")
    side_by_side_gif([clip(9, (200, 30, 40)), clip(4, (20, 90, 210)), []], path, stride=2, duration=0.3)
    gif = Image.open(path)
    assert gif.n_frames == 5 and gif.size == (12, 8) and gif.info["loop"] == 0 and gif.info["duration"] == 300
    gif.seek(4)                                         # frame 8: the first clip's, the second's last (3)
    last = np.asarray(gif.convert("RGB"))
    assert (last[:, :3] == (200, 30, 40)).all() and (last[:, 3:6] == 255).all()
    assert (last[:, 6:10] == (20, 90, 210)).all() and (last[:, 10:] == 255).all()
