"""Sweeps on Ray Tune: the file format, a small sweep end to end (training trials,
evaluation as Ray tasks, the aggregated report, resume without training, a failing
trial that does not stop the others) and the same on a Ray cluster by address."""
import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "scripts", "sweep.py")


def _write(tmp_path, text, name="s.yml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


@pytest.mark.parametrize("body,match", [
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [ppo]\nseeds: [0]\ncolour: 3\n", "unknown key"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: a2c}]\nseeds: [0]\n", "trainer 'a2c'"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: sac, hyperparams: {n_epochs: 2}}]\nseeds: [0]\n",
     "not SAC arguments"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: td3, guidance: {oracle: feedback}}]\n"
     "seeds: [0]\n", "ppo trainer only"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo_bc, controls: [torque]}]\nseeds: [0]\n",
     "clones the feedback oracle, which acts in mode control"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: bc, controls: [mode], bc: {expert: dynamic}}]\n"
     "seeds: [0]\n", "clones the dynamic oracle, which acts in torque control"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: bc, bc: {expert: teleop}}]\nseeds: [0]\n",
     "bc.expert='teleop'"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: bc, bc: {demos: 0}}]\nseeds: [0]\n",
     "bc.demos must be an int >= 1"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: bc, bc: {replan: 1}}]\nseeds: [0]\n",
     "bc.replan must be true or false"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: sac, bc: {demos: 5}}]\nseeds: [0]\n",
     "bc settings are for the cloning trainers"),
    ("name: x\nenvs: [{id: LMRobot-R1-v0, algorithms: [ppo2]}]\nalgorithms: [ppo]\nseeds: [0]\n",
     "algorithms \\['ppo2'\\] are not among the sweep's algorithms"),
    ("name: x\nenvs: [{id: LMRobot-R1-v0, oracles: [planner]}]\nalgorithms: [ppo]\nseeds: [0]\n",
     "oracles must be a non-empty list of oracle methods"),
    ("name: x\nenvs: [LMRobot-R1-v0, LMRobot-R2-v0]\nalgorithms: [ppo]\nseeds: [0]\n"
     "search: {optuna: {space: {learning_rate: [loguniform, 1.0e-5, 1.0e-3]}}}\n", "exactly one env"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, hyperparams: {lerning_rate: 1}}]\nseeds: [0]\n",
     "not PPO arguments"),
    ("name: x\nenvs: [{id: LMRobot-R1-v0, kwargs: {control: walk}}]\nalgorithms: [ppo]\nseeds: [0]\n", "control"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [ppo]\nseeds: [-1]\n", "seeds"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, envs: [LMRobot-R2-v0]}]\nseeds: [0]\n",
     "envs must be a list of the sweep's env ids"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, seeds: [1, 1]}]\nseeds: [0]\n",
     "repeat a seed"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: offline, offline: {algo: bc}}]\nseeds: [0]\n",
     "needs offline"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: offline, offline: {algo: bc, dataset: "
     "feedback-best}}]\nseeds: [0]\n", "dataset 'feedback-best' is not valid"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: offline, offline: {algo: dqn, dataset: "
     "feedback-expert}}]\nseeds: [0]\n", "algo='dqn'"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: offline, controls: [mode], offline: {algo: bc, "
     "dataset: dynamic-expert}}]\nseeds: [0]\n", "acts in torque control"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: offline, offline: {algo: bc, dataset: "
     "feedback-expert, epochs: 3}}]\nseeds: [0]\n", "unknown key"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: sac, offline: {algo: bc}}]\nseeds: [0]\n",
     "offline trainer only"),
    ("name: x\nenvs: [{id: LMRobot-R1-v0, kwargs: {obs_format: image}}]\nalgorithms: [sac]\nseeds: [0]\n",
     "obs_format='image'"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, obs_formats: [goal]}]\nseeds: [0]\n",
     "sac and td3 trainers"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: offline, obs_formats: [goal], offline: {algo: "
     "bc, dataset: feedback-expert}}]\nseeds: [0]\n", "sac and td3 trainers"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, conf_file: ppo_obstacle.yml}]\nseeds: [0]\n",
     "neither a file nor one of agents/hyperparams/ .*'ppo_obstacles.yml'"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo_bc, conf_file: ppo.yml}]\nseeds: [0]\n",
     "for the ppo, sac and td3 trainers"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, train: {keep_best: 1}}]\nseeds: [0]\n",
     "train.keep_best is true or false"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, train: [50]}]\nseeds: [0]\n",
     "train must be a mapping of TrainConfig fields"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, train: {eval_episods: 50}}]\nseeds: [0]\n",
     "valid: the fields of agents.train.TrainConfig"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: bc, train: {keep_best: true}}]\nseeds: [0]\n",
     "for the ppo, ppo_bc, sac and td3 trainers"),
])
def test_bad_sweep_files_are_refused_before_anything_runs(tmp_path, body, match):
    from agents.sweep import load_sweep

    with pytest.raises(ValueError, match=match):
        load_sweep(_write(tmp_path, body), out=str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


def test_trials_are_the_product_in_the_train_ppo_layout(tmp_path):
    from agents.sweep import load_sweep, run_dir_of, train_config, trial_configs
    from agents.sweep.spec import offline_config

    spec = load_sweep(os.path.join(ROOT, "sweeps", "benchmark.yml"), out=str(tmp_path))
    trials = trial_configs(spec)
    # 3 robots x (ppo, ppo_bc) x 5 seeds in mode control, 3 robots x ppo x 5 seeds in torque control,
    # R3 x ppo_unseen x its own 10 seeds; 3 robots x (sac, td3, 4 offline algorithms x 2 feedback datasets)
    # x 3 seeds in mode control, 3 robots x 4 offline algorithms x 2 dynamic-oracle datasets x 3 seeds in
    # torque control, and 2 of them with clipped observations; 3 robots x (sac_her, td3_her) x 3 seeds on the
    # goal format, which no other algorithm trains on; 3 robots x bc-dynamic x 3 seeds in torque control,
    # R1 and R2 x (ppo-bc-dynamic, ppo-bc-dynamic-lr) x 3 and ppo-bc-dynamic x 3 on the variants with a tenth
    # of the slip penalty, their only algorithm; 3 obstacle ids x bc-geometric x 3 seeds, 2 x bc-geometric-800
    # x 3 and R1's ppo-room x 3, the only algorithms of those variants
    assert len(trials) == 55 + 3 * 10 * 3 + 3 * 10 * 3 + 3 * 2 * 3 + 3 * 3 + 2 * 3 * 3 + 3 * 3 + 2 * 3 + 3 \
        and len(spec.seeds) >= 5
    obstacles = [t for t in trials if "Obstacles" in t["env_id"]]
    assert {t["algo"] for t in obstacles} == {"bc-geometric", "bc-geometric-800", "ppo-room"} and len(obstacles) == 18
    room = [train_config(t) for t in obstacles if t["algo"] == "ppo-room"]      # its own conf file, read by train
    assert {c.conf_file for c in room} == {os.path.join(ROOT, "agents", "hyperparams", "ppo_obstacles.yml")}
    from agents.config import load_hyperparams
    assert load_hyperparams("LMRobot-R1-Obstacles-v0", room[0].conf_file)["env_wrapper"][-1] == {
        "agents.wrappers.RelativeObservation": {"stroke_room": 0.1}}
    assert {t["env_id"] for t in obstacles if t["algo"] == "bc-geometric-800"} == {
        "LMRobot-R1-Obstacles-v0", "LMRobot-R2-Obstacles-v0"}
    assert not {"bc-geometric", "bc-geometric-800"} & {t["algo"] for t in trials if "Obstacles" not in t["env_id"]}
    goal = [t for t in trials if t["env_kwargs"].get("obs_format") == "goal"]
    assert {t["algo"] for t in goal} == {"sac_her", "td3_her"} and len(goal) == 18
    unseen = [t for t in trials if t["algo"] == "ppo_unseen"]
    assert {t["env_id"] for t in unseen} == {"LMRobot-R3-v0"} and [t["seed"] for t in unseen] == list(range(100, 110))
    torque = [t for t in trials if t["env_kwargs"].get("control") == "torque"]
    tuned = [t for t in torque if t["algo"].startswith("ppo-bc-dynamic")]     # PPO from the dynamic oracle's clone
    assert {(t["trainer"], t["bc"]["expert"], t["no_curriculum"], t["overrides"]["target_kl"]) for t in tuned} == {
        ("ppo_bc", "dynamic", True, 0.02)} and {t["env_id"] for t in tuned} == {"LMRobot-R1-v0", "LMRobot-R2-v0"}
    assert {t["overrides"].get("learning_rate") for t in tuned} == {None, 5e-5} and len(tuned) == 18
    assert all(train_config(t).keep_best for t in tuned) and not train_config(trials[0]).keep_best
    light = [t for t in torque if t["env_kwargs"].get("slip_weight") is not None]     # the reward's weight only
    assert {(t["algo"], t["env_kwargs"]["slip_weight"]) for t in light} == {("ppo-bc-dynamic", 10.0)} \
        and len(light) == 6 and train_config(light[0]).env_kwargs == {"control": "torque", "slip_weight": 10.0}
    assert len(torque) == 15 + 90 + 9 + 18 and {t["tag"] for t in torque} == {
        "ppo-control=torque", "bc-dynamic-control=torque", "ppo-bc-dynamic-control=torque",
        "ppo-bc-dynamic-lr-control=torque", "ppo-bc-dynamic-control=torque-slip_weight=10.0"} | {
        f"{a}-dynamic-{d}-control=torque" for a in ("bc", "iql", "td3bc", "cql") for d in ("expert", "medium")} | {
        f"{a}-dynamic-expert-clip-control=torque" for a in ("bc", "iql")}
    clipped = [offline_config(t) for t in torque if "clip" in t["tag"]]
    assert {c.obs_clip for c in clipped} == {10} and {c.algo for c in clipped} == {"bc", "iql"}
    offline = [t for t in trials if t["trainer"] == "offline"]
    assert {t["offline"]["dataset"] for t in offline} == {
        "feedback-expert", "feedback-medium", "dynamic-expert", "dynamic-medium"}
    assert run_dir_of(trials[0]) == os.path.join(spec.root, "runs", "LMRobot-R1-v0", "ppo", "seed0")
    grid = load_sweep(_write(tmp_path, """
        name: g
        envs: [LMRobot-R1-v0]
        algorithms: [ppo]
        seeds: [0, 1]
        search: {grid: {learning_rate: [0.001, 0.0001], n_epochs: [2, 5]}}
    """), out=str(tmp_path))
    assert len(trial_configs(grid)) == 8
    own = load_sweep(_write(tmp_path, """
        name: o
        envs: [LMRobot-R1-v0]
        algorithms: [ppo, {name: fine, trainer: ppo, train: {eval_episodes: 50}}]
        seeds: [0]
        train: {eval_freq: 25000, eval_episodes: 20}
    """), out=str(tmp_path))
    assert {t["algo"]: (train_config(t).eval_freq, train_config(t).eval_episodes) for t in trial_configs(own)} == {
        "ppo": (25000, 20), "fine": (25000, 50)}          # a part's own train fields over the sweep's


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.early
def test_sweep_runs_and_resumes(tmp_path, monkeypatch, capsys):
    """The tiny sweep trains its trials under Ray (one fails and is reported; a PPO, a
    SAC and, where d3rlpy is installed, an offline BC trial on a recorded dataset
    finish), evaluates them next to the oracle as Ray tasks and writes the report; the
    same command with --resume trains nothing."""
    pytest.importorskip("ray")
    offline = importlib.util.find_spec("d3rlpy") is not None
    env = dict(os.environ, PYTHONPATH=ROOT, RAY_DISABLE_USAGE_STATS="1", MINARI_DATASETS_PATH=str(tmp_path / "minari"))
    if offline:                                   # lm_envs/R1/feedback-expert-v0, two short episodes
        from agents.datasets import DatasetSpec, record
        monkeypatch.setenv("MINARI_DATASETS_PATH", env["MINARI_DATASETS_PATH"])
        record(DatasetSpec("LMRobot-R1-v0", "feedback", "expert", episodes=2, max_episode_steps=60), log=None)
    bc = ("\n          - {name: bc-expert, trainer: offline, offline: {algo: bc, dataset: feedback-expert, steps: 20, "
          "hidden: [16]}}") if offline else ""
    sweep = _write(tmp_path, """
        name: tiny
        envs: [LMRobot-R1-v0]
        algorithms:
          - {name: ppo, trainer: ppo, timesteps: 1024, hyperparams: {n_epochs: 1}}
          - {name: broken, trainer: ppo, timesteps: 1024, hyperparams: {policy_kwargs: {net_arch: [-1]}}}
          - {name: sac, trainer: sac, timesteps: 400, hyperparams: {learning_starts: 100, gradient_steps: 1}}%s
        seeds: [0]
        train: {n_envs: 2, eval_freq: 512, eval_episodes: 1, checkpoint_freq: 512, max_episode_steps: 50}
        evaluation: {oracles: [stroke], random: true, tasks: 2, max_steps: 60}
    """ % bc)
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, SCRIPT, sweep, "--out", str(out), "--max-concurrent", "2"],
                         capture_output=True, text=True, timeout=900, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    n = 4 if offline else 3
    assert f"{n} trials ({n - 1} trained now, 1 failed)" in res.stdout, res.stdout[-2000:]
    root = out / "tiny"
    report = (root / "report.md").read_text()
    assert "| oracle:stroke | 1 |" in report and "| ppo | 1 |" in report and "## Failed trials" in report
    assert "| sac | 1 |" in report and (not offline or "| bc-expert | 1 |" in report)
    assert "broken/seed0" in report and "wall time per run" in report
    run = root / "runs" / "LMRobot-R1-v0" / "ppo" / "seed0"
    from agents.policies import load_policy
    assert load_policy(str(run)).algo == "ppo"            # the train_ppo.py layout: evaluate.py reads it
    assert load_policy(str(root / "runs" / "LMRobot-R1-v0" / "sac" / "seed0")).algo == "sac"
    if offline:
        bc_agent = load_policy(str(root / "runs" / "LMRobot-R1-v0" / "bc-expert" / "seed0"))
        assert bc_agent.algo == "bc" and bc_agent.meta["dataset"] == "lm_envs/R1/feedback-expert-v0"
    assert (root / "report" / "LMRobot-R1-v0" / "episodes.csv").exists() and (root / "summary.csv").exists()
    import csv
    with open(root / "runs.csv", newline="") as fh:                   # one row per finished trial
        runs = {(r["tag"], r["seed"]): r for r in csv.DictReader(fh)}
    assert {("ppo", "0"), ("sac", "0")} <= set(runs) and ("broken", "0") not in runs
    assert runs[("ppo", "0")]["timesteps"] == "1024" and float(runs[("ppo", "0")]["steps_per_s"]) > 0
    mtime = (run / "model.zip").stat().st_mtime
    again = subprocess.run([sys.executable, SCRIPT, sweep, "--out", str(out), "--resume"], capture_output=True,
                           text=True, timeout=900, env=env)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "0 trained now" in again.stdout and (run / "model.zip").stat().st_mtime == mtime
    from agents.commands.sweep import main                  # again without --resume: refused, in this process
    monkeypatch.setattr(sys, "argv", ["sweep.py", sweep, "--out", str(out)])
    with pytest.raises(SystemExit) as refused:
        main()
    assert refused.value.code == 2 and "--resume" in capsys.readouterr().err


@pytest.mark.slow
def test_sweep_runs_on_a_cluster_by_address(tmp_path):
    """A Ray cluster started with `ray start` on 127.0.0.1 runs a sweep given its address."""
    pytest.importorskip("ray")
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=ROOT, RAY_DISABLE_USAGE_STATS="1")
    # a cluster of our own: `ray start --block` as its own process group, ended by signalling
    # that group only (`ray stop` would end every Ray instance on the machine)
    ray = shutil.which("ray") or os.path.join(os.path.dirname(sys.executable), "ray")
    port = _free_port()
    ray_tmp = tempfile.mkdtemp(prefix="rt", dir="/tmp")     # Ray's socket paths must stay short
    head = subprocess.Popen([ray, "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}",
                             "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
                             f"--temp-dir={ray_tmp}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)
    try:
        one = _write(tmp_path, """
            name: cluster
            envs: [LMRobot-R2-v0]
            algorithms: [{name: ppo, trainer: ppo, timesteps: 512}]
            seeds: [3]
            train: {n_envs: 2, eval_freq: 512, eval_episodes: 1, max_episode_steps: 40}
            evaluation: {oracles: [stroke], random: false, tasks: 1, max_steps: 40}
        """, "cluster.yml")
        deadline = time.time() + 120          # the head takes a few seconds to accept drivers
        while time.time() < deadline and head.poll() is None and subprocess.run(
                [ray, "status", f"--address=127.0.0.1:{port}"], capture_output=True, env=env).returncode != 0:
            time.sleep(1)
        assert head.poll() is None, head.stderr.read()[-3000:]
        res = subprocess.run([sys.executable, SCRIPT, one, "--out", str(out), "--address", f"127.0.0.1:{port}"],
                             capture_output=True, text=True, timeout=900, env=env)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "1 trials (1 trained now, 0 failed)" in res.stdout
        assert (out / "cluster" / "runs" / "LMRobot-R2-v0" / "ppo" / "seed3" / "trial.json").exists()
    finally:
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(head.pid, sig)
                head.wait(timeout=60)
                break
            except (ProcessLookupError, subprocess.TimeoutExpired):
                continue
        shutil.rmtree(ray_tmp, ignore_errors=True)


def test_progress_reports_to_tune_are_throttled(tmp_path, monkeypatch):
    """An off-policy rollout ends after every env step: the sweep's progress callback
    reports to Ray Tune at most once per ``every`` seconds, and at the end of training."""
    pytest.importorskip("ray")
    from types import SimpleNamespace

    from ray import tune

    from agents.sweep.runner import tune_report_callback

    sent = []
    monkeypatch.setattr(tune, "report", sent.append)
    cb = tune_report_callback(str(tmp_path), every=3600.0)
    cb.model = SimpleNamespace(ep_info_buffer=[{"r": 1.0}], ep_success_buffer=[1.0, 0.0])
    for t in range(100):
        cb.num_timesteps = t
        cb.on_rollout_end()
    cb.on_training_end()
    assert [m["timesteps"] for m in sent] == [0, 99] and sent[0]["rollout_success"] == 0.5
    often = tune_report_callback(str(tmp_path), every=0.0)
    often.model, often.num_timesteps = cb.model, 1
    for _ in range(3):
        often.on_rollout_end()
    assert len(sent) == 5


def test_a_bc_trial_clones_the_dynamic_oracle_in_torque_control(tmp_path):
    """A ``bc`` trial with ``bc.expert: dynamic`` runs only in the torque variants; its
    clone is a saved agent that records the torque control and acts in the torque
    env's action space (the sweep's evaluation rebuilds that env from agent.json)."""
    from agents.policies import load_policy, make_agent_env
    from agents.sweep import load_sweep, trial_configs
    from agents.sweep.runner import _train_clone

    spec = load_sweep(_write(tmp_path, """
        name: c
        envs: [LMRobot-R1-v0, {id: LMRobot-R1-v0, kwargs: {control: torque}}]
        algorithms: [{name: bc-dyn, trainer: bc, bc: {expert: dynamic, demos: 2, dagger: 0, epochs: 2}}]
        seeds: [0]
    """), out=str(tmp_path))
    (trial,) = trial_configs(spec)
    assert trial["env_kwargs"] == {"control": "torque"} and trial["tag"] == "bc-dyn-control=torque"
    out = str(tmp_path / "clone")
    metrics = _train_clone(trial, out)
    agent = load_policy(out)
    assert agent.algo == "bc" and agent.meta["env_kwargs"] == {"control": "torque"} and agent.meta["expert"] == "dynamic"
    assert metrics["pairs"] > 20 and np.isnan(metrics["rollout_success"])
    env = make_agent_env("LMRobot-R1-v0", agent, max_episode_steps=5)
    obs, _ = env.reset(seed=0)
    action = agent.predict(obs)[0]
    assert env.action_space.shape == (2,) and env.action_space.contains(action)
    with np.load(tmp_path / "c" / "demos" / "LMRobot-R1-v0" / "dynamic-2.npz") as f:   # the demonstrations, kept
        assert len(f["observations"]) == len(f["actions"]) == metrics["pairs"]


def test_a_sweeps_clones_share_one_set_of_demonstrations(tmp_path):
    """Cloning trials collect an expert's demonstrations once per sweep: the file is
    written whole, and every later trial (another seed, a rerun) reads it instead of
    running the oracle again."""
    from agents.demos import oracle_pairs
    from agents.sweep.runner import demo_pairs

    obs, act = demo_pairs(str(tmp_path), "LMRobot-R1-v0", "stroke", 1)
    ref_obs, ref_act = oracle_pairs("LMRobot-R1-v0", "stroke", 1)
    assert np.array_equal(obs, ref_obs) and np.array_equal(act, ref_act)
    path = tmp_path / "demos" / "LMRobot-R1-v0" / "stroke-1.npz"
    assert [p.name for p in path.parent.iterdir()] == [path.name]        # no temporary file left
    np.savez(path, observations=obs[:3] + 1.0, actions=act[:3])          # what is on disk is what a trial clones
    again_obs, again_act = demo_pairs(str(tmp_path), "LMRobot-R1-v0", "stroke", 1)
    assert np.array_equal(again_obs, obs[:3] + 1.0) and np.array_equal(again_act, act[:3])


def test_a_variant_is_evaluated_with_its_own_oracles(tmp_path):
    """An envs entry's ``oracles`` replace the evaluation's for that variant only (the
    first in its control is the report's reference); its ``algorithms`` alone train on it."""
    from agents.sweep import load_sweep, trial_configs
    from agents.sweep.report import _reference
    from agents.sweep.runner import evaluation_jobs

    spec = load_sweep(_write(tmp_path, """
        name: v
        envs: [LMRobot-R1-v0, {id: LMRobot-R1-Obstacles-v0, algorithms: [b], oracles: [geometric, stroke]}]
        algorithms: [{name: a, trainer: ppo, timesteps: 100}, {name: b, trainer: ppo, timesteps: 100}]
        seeds: [0]
        evaluation: {oracles: [stroke, feedback], random: true}
    """), out=str(tmp_path))
    assert sorted((t["algo"], t["env_id"]) for t in trial_configs(spec)) == [
        ("a", "LMRobot-R1-v0"), ("b", "LMRobot-R1-Obstacles-v0"), ("b", "LMRobot-R1-v0")]
    jobs = {(j[1]["id"], j[2]) for j in evaluation_jobs(spec)}
    assert jobs == {("LMRobot-R1-v0", "oracle:stroke"), ("LMRobot-R1-v0", "oracle:feedback"), ("LMRobot-R1-v0", "random"),
                    ("LMRobot-R1-Obstacles-v0", "oracle:geometric"), ("LMRobot-R1-Obstacles-v0", "oracle:stroke"),
                    ("LMRobot-R1-Obstacles-v0", "random")}
    groups = {"oracle:geometric": [], "oracle:stroke": [], "random": []}
    assert _reference(spec, "LMRobot-R1-Obstacles-v0", groups) == "oracle:geometric"
