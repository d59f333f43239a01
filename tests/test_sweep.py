"""Sweeps on Ray Tune: the file format, a small sweep end to end (training trials,
evaluation as Ray tasks, the aggregated report, resume without training, a failing
trial that does not stop the others) and the same on a Ray cluster by address."""
import os
import shutil
import socket
import subprocess
import sys
import textwrap

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "scripts", "sweep.py")


def _write(tmp_path, text, name="s.yml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


@pytest.mark.parametrize("body,match", [
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [ppo]\nseeds: [0]\ncolour: 3\n", "unknown key"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: sac}]\nseeds: [0]\n", "trainer 'sac'"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo_bc, controls: [torque]}]\nseeds: [0]\n",
     "mode-control oracle"),
    ("name: x\nenvs: [LMRobot-R1-v0, LMRobot-R2-v0]\nalgorithms: [ppo]\nseeds: [0]\n"
     "search: {optuna: {space: {learning_rate: [loguniform, 1.0e-5, 1.0e-3]}}}\n", "exactly one env"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [{name: a, trainer: ppo, hyperparams: {lerning_rate: 1}}]\nseeds: [0]\n",
     "not PPO arguments"),
    ("name: x\nenvs: [{id: LMRobot-R1-v0, kwargs: {control: walk}}]\nalgorithms: [ppo]\nseeds: [0]\n", "control"),
    ("name: x\nenvs: [LMRobot-R1-v0]\nalgorithms: [ppo]\nseeds: [-1]\n", "seeds"),
])
def test_bad_sweep_files_are_refused_before_anything_runs(tmp_path, body, match):
    from agents.sweep import load_sweep

    with pytest.raises(ValueError, match=match):
        load_sweep(_write(tmp_path, body), out=str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()


def test_trials_are_the_product_in_the_train_ppo_layout(tmp_path):
    from agents.sweep import load_sweep, run_dir_of, trial_configs

    spec = load_sweep(os.path.join(ROOT, "sweeps", "benchmark.yml"), out=str(tmp_path))
    trials = trial_configs(spec)
    # 3 robots x (ppo, ppo_bc) x 5 seeds in mode control, 3 robots x ppo x 5 seeds in torque control
    assert len(trials) == 45 and len(spec.seeds) >= 5
    torque = [t for t in trials if t["env_kwargs"].get("control") == "torque"]
    assert len(torque) == 15 and {t["tag"] for t in torque} == {"ppo-control=torque"}
    assert run_dir_of(trials[0]) == os.path.join(spec.root, "runs", "LMRobot-R1-v0", "ppo", "seed0")
    grid = load_sweep(_write(tmp_path, """
        name: g
        envs: [LMRobot-R1-v0]
        algorithms: [ppo]
        seeds: [0, 1]
        search: {grid: {learning_rate: [0.001, 0.0001], n_epochs: [2, 5]}}
    """), out=str(tmp_path))
    assert len(trial_configs(grid)) == 8


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sweep_runs_resumes_and_runs_on_a_cluster_by_address(tmp_path):
    """The tiny sweep trains 3 trials under Ray (one fails and is reported, the others
    finish), evaluates them next to the oracle as Ray tasks and writes the report; the
    same command with --resume trains nothing; a Ray cluster started with `ray start`
    on 127.0.0.1 runs a sweep given its address."""
    pytest.importorskip("ray")
    sweep = _write(tmp_path, """
        name: tiny
        envs: [LMRobot-R1-v0]
        algorithms:
          - {name: ppo, trainer: ppo, timesteps: 1024, hyperparams: {n_epochs: 1}}
          - {name: broken, trainer: ppo, timesteps: 1024, hyperparams: {clip_range: not-a-number}}
        seeds: [0, 1]
        train: {n_envs: 2, eval_freq: 512, eval_episodes: 1, checkpoint_freq: 512, max_episode_steps: 50}
        evaluation: {oracles: [stroke], random: true, tasks: 2, max_steps: 60}
    """)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=ROOT, RAY_DISABLE_USAGE_STATS="1")
    res = subprocess.run([sys.executable, SCRIPT, sweep, "--out", str(out), "--max-concurrent", "2"],
                         capture_output=True, text=True, timeout=900, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "4 trials (2 trained now, 2 failed)" in res.stdout, res.stdout[-2000:]
    root = out / "tiny"
    report = (root / "report.md").read_text()
    assert "| oracle:stroke | 1 |" in report and "| ppo | 2 |" in report and "## Failed trials" in report
    assert "broken/seed0" in report and "wall time per run" in report
    run = root / "runs" / "LMRobot-R1-v0" / "ppo" / "seed0"
    from agents.policies import load_policy
    assert load_policy(str(run)).algo == "ppo"            # the train_ppo.py layout: evaluate.py reads it
    assert (root / "report" / "LMRobot-R1-v0" / "episodes.csv").exists() and (root / "summary.csv").exists()
    mtime = (run / "model.zip").stat().st_mtime
    again = subprocess.run([sys.executable, SCRIPT, sweep, "--out", str(out), "--resume"], capture_output=True,
                           text=True, timeout=900, env=env)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "0 trained now" in again.stdout and (run / "model.zip").stat().st_mtime == mtime
    refused = subprocess.run([sys.executable, SCRIPT, sweep, "--out", str(out)], capture_output=True, text=True,
                             timeout=300, env=env)
    assert refused.returncode != 0 and "--resume" in refused.stderr

    ray = shutil.which("ray") or os.path.join(os.path.dirname(sys.executable), "ray")
    port = _free_port()
    start = subprocess.run([ray, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
                            "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"],
                           capture_output=True, text=True, timeout=300, env=env)
    try:
        assert start.returncode == 0, start.stderr[-3000:]
        one = _write(tmp_path, """
            name: cluster
            envs: [LMRobot-R2-v0]
            algorithms: [{name: ppo, trainer: ppo, timesteps: 512}]
            seeds: [3]
            train: {n_envs: 2, eval_freq: 512, eval_episodes: 1, max_episode_steps: 40}
            evaluation: {oracles: [stroke], random: false, tasks: 1, max_steps: 40}
        """, "cluster.yml")
        res = subprocess.run([sys.executable, SCRIPT, one, "--out", str(out), "--address", f"127.0.0.1:{port}"],
                             capture_output=True, text=True, timeout=900, env=env)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "1 trials (1 trained now, 0 failed)" in res.stdout
        assert (out / "cluster" / "runs" / "LMRobot-R2-v0" / "ppo" / "seed3" / "trial.json").exists()
    finally:
        subprocess.run([ray, "stop", "--force"], capture_output=True, text=True, timeout=300, env=env)


def test_only_selects_a_part_and_timesteps_per_env(tmp_path):
    from agents.sweep import load_sweep, select, trial_configs

    spec = load_sweep(os.path.join(ROOT, "sweeps", "benchmark.yml"), out=str(tmp_path))
    part = select(trial_configs(spec), {"env": ["LMRobot-R1-v0", "LMRobot-R2-v0"], "algo": ["ppo"],
                                        "control": ["mode"]})
    assert len(part) == 10 and {t["timesteps"] for t in part} == {400_000}
    r3 = select(trial_configs(spec), {"env": ["LMRobot-R3-v0"], "algo": ["ppo"], "control": ["mode"]})
    assert {t["timesteps"] for t in r3} == {1_500_000}
    with pytest.raises(ValueError, match="unknown key"):
        select(trial_configs(spec), {"robot": ["R1"]})
    with pytest.raises(ValueError, match="selects no trial"):
        select(trial_configs(spec), {"seed": ["99"]})
    with pytest.raises(ValueError, match="not among the envs"):
        load_sweep(_write(tmp_path, """
            name: y
            envs: [LMRobot-R1-v0]
            algorithms: [{name: ppo, trainer: ppo, timesteps: {LMRobot-R3-v0: 10}}]
            seeds: [0]
        """), out=str(tmp_path))


def test_evaluation_results_are_cached_per_policy(tmp_path):
    from agents.sweep import evaluate_spec

    ev = {"oracles": ["stroke"], "random": False, "tasks": 2, "task_set": 0, "sampled": False, "max_steps": 80}
    variant = {"id": "LMRobot-R1-v0", "kwargs": {}}
    _, first = evaluate_spec(variant, "oracle:stroke", ev, cache=str(tmp_path))
    assert len(os.listdir(tmp_path)) == 1
    _, again = evaluate_spec(variant, "oracle:stroke", ev, cache=str(tmp_path))
    assert [e.row() for e in first[0][2]] == [e.row() for e in again[0][2]]
    _, other = evaluate_spec(variant, "oracle:stroke", dict(ev, tasks=3), cache=str(tmp_path))
    assert len(other[0][2]) == 3 and len(os.listdir(tmp_path)) == 2
