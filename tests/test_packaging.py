"""The built wheel, installed (not editable) into a directory of its own, is the whole
product: the quick start, the hyperparameters and the shipped agent work from it. The
dependencies are those of the interpreter running the tests (a venv or the system's)."""
import glob
import os
import subprocess
import sys
import textwrap

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CHECK = textwrap.dedent("""
    import os, sys
    import gymnasium as gym
    import lm_envs, baselines, agents
    from agents.config import load_hyperparams
    from agents.policies import load_policy, make_agent_env
    from baselines import make_oracle
    site = os.environ["WHEEL_SITE"]
    for mod in (lm_envs, baselines, agents):
        assert mod.__file__.startswith(site), (mod.__file__, site)
    # quick start (README)
    env = gym.make("LMRobot-R3-v0")
    oracle = make_oracle(env, "stroke")
    obs, info = env.reset(seed=0)
    for _ in range(400):
        obs, reward, terminated, truncated, info = env.step(oracle.predict(obs)[0])
        if terminated or truncated:
            break
    assert info["is_success"], info
    for env_id in lm_envs.ENV_IDS:
        assert load_hyperparams(env_id)["env_wrapper"]
    import agents.pretrained
    assert "LMRobot-R3-v0" in agents.pretrained.names()
    for name in agents.pretrained.names():                # every shipped agent loads by name
        assert load_policy(name).path.startswith(site)
    agent = load_policy("LMRobot-R3-v0")               # its episodes: the demo below
    assert agent.path.startswith(site)
    obs, _ = make_agent_env("LMRobot-R3-v0", agent).reset(seed=0)
    assert make_agent_env("LMRobot-R3-v0", agent).action_space.contains(agent.predict(obs)[0])
    print("wheel ok", agent.algo, agent.meta["timesteps"])
""")


def _has_build_backend() -> bool:
    """setuptools >= 68 (pyproject.toml's build requirement) and wheel importable here."""
    try:
        import setuptools
        import wheel  # noqa: F401
    except ImportError:
        return False
    return int(setuptools.__version__.split(".")[0]) >= 68


@pytest.mark.early
def test_installed_wheel_runs_the_quick_start_and_the_shipped_agent(tmp_path):
    # the build backend of this interpreter when it has the one pyproject.toml asks for
    # (an isolated build installs it first: ~5 s)
    isolation = ["--no-build-isolation"] if _has_build_backend() else []
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", ROOT, "--no-deps", "-q", "-w", str(tmp_path / "dist"),
                            *isolation], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-3000:]
    wheel, = glob.glob(str(tmp_path / "dist" / "lm_envs-*.whl"))
    # a target directory first on the path, not a venv: a venv made from inside a venv
    # would see the base interpreter's packages, not this one's
    site = tmp_path / "site"
    inst = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), wheel],
                          capture_output=True, text=True, timeout=300)
    assert inst.returncode == 0, inst.stderr[-3000:]
    env = dict(os.environ, PYTHONPATH=str(site), WHEEL_SITE=str(site))
    run = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=600,
                         cwd=str(tmp_path), env=env)
    assert run.returncode == 0 and "wheel ok ppo" in run.stdout, run.stderr[-3000:]
    # the command line comes with the wheel: the shipped agents by name, and the demo
    cli = str(site / "bin" / "lm-envs")
    names = subprocess.run([cli, "agents"], capture_output=True, text=True, timeout=300, cwd=str(tmp_path), env=env)
    assert names.returncode == 0, names.stderr[-2000:]
    listed = {line.split("\t")[0]: line.split("\t")[1:] for line in names.stdout.splitlines()}
    assert {"LMRobot-R1-v0", "LMRobot-R2-v0", "LMRobot-R3-v0", "LMRobot-R1-v0-torque"} <= set(listed), names.stdout
    assert listed["LMRobot-R3-v0"] == ["ppo, mode control", str(site / "agents" / "pretrained" / "LMRobot-R3-v0")]
    assert listed["LMRobot-R1-v0-torque"][0] == "ppo, torque control"
    demo = subprocess.run([cli, "demo", "--tasks", "1", "--gif", str(tmp_path / "demo.gif")], capture_output=True,
                          text=True, timeout=600, cwd=str(tmp_path), env=env)
    assert demo.returncode == 0, demo.stderr[-3000:]
    for name in ("dynamic oracle (torque)", "stroke oracle (mode)", "shipped agent (ppo, mode)"):
        assert f"| {name} | 100 % |" in demo.stdout, demo.stdout
    assert (tmp_path / "demo.gif").stat().st_size > 10_000


def test_core_packages_import_without_torch_and_agents_name_the_extra():
    """lm_envs and baselines never need torch; agents says which extra to install."""
    code = textwrap.dedent("""
        import sys
        sys.modules["torch"] = None              # as if torch were not installed
        sys.modules["stable_baselines3"] = None
        import gymnasium as gym, lm_envs, baselines
        env = gym.make("LMRobot-R1-v0")
        baselines.make_oracle(env).predict(env.reset(seed=0)[0])
        try:
            import agents
        except ImportError as err:
            print("ERR", err)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, PYTHONPATH=ROOT))
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'pip install "lm_envs[train]"' in out.stdout


def test_sweeps_without_ray_say_how_to_install_it(tmp_path):
    code = textwrap.dedent(f"""
        import sys
        sys.modules["ray"] = None
        sys.argv = ["sweep.py", {os.path.join(ROOT, "sweeps", "smoke.yml")!r}, "--out", {str(tmp_path)!r}]
        import runpy
        runpy.run_path({os.path.join(ROOT, "scripts", "sweep.py")!r}, run_name="__main__")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, PYTHONPATH=ROOT))
    assert out.returncode != 0 and 'pip install "lm_envs[sweep]"' in out.stderr


def test_every_command_has_its_module_and_script():
    """lm-envs' commands map to agents.commands modules with a main(), each with its thin
    scripts/ wrapper."""
    import ast

    from agents.cli import COMMANDS

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for name, (module, help_) in COMMANDS.items():
        tree = ast.parse(open(os.path.join(root, "agents", "commands", f"{module}.py")).read())
        assert help_ and any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body), name
        script = os.path.join(root, "scripts", f"{module}.py")
        assert os.path.isfile(script) and f"agents.commands.{module} import main" in open(script).read(), name
