"""``lm-envs``: the project's one command line, installed with the package.

    lm-envs demo                       # the oracles and the shipped agent on five tasks
    lm-envs oracle --env LMRobot-R1-v0 --method dynamic --episodes 20
    lm-envs evaluate --env LMRobot-R1-v0 --policies oracle:stroke agent:LMRobot-R3-v0
    lm-envs train --env LMRobot-R1-v0 --timesteps 400000 --seed 0
    lm-envs agents                     # the shipped agents, loadable by name
    lm-envs <command> --help

Each command is a module of :mod:`agents.commands` (``scripts/`` holds thin wrappers of
the same), imported only when it runs: ``lm-envs oracle`` needs no torch.
"""
from __future__ import annotations

import sys

# command -> (module of agents.commands, one line of help)
COMMANDS = {
    "demo": ("demo", "the dynamic and stroke oracles and the shipped agent on the same tasks, and a video"),
    "oracle": ("run_oracle", "run an oracle (dynamic, stroke, bracket, feedback, geometric) on seeded tasks"),
    "evaluate": ("evaluate", "oracles, random and saved agents on the same seeded tasks: tables, plots"),
    "train": ("train_ppo", "train PPO (the ppo.yml recipe), SAC or TD3; resumable"),
    "train-bc": ("train_bc", "behaviour cloning + DAgger from an oracle"),
    "train-offline": ("train_offline", "offline RL (d3rlpy BC, IQL, TD3+BC, CQL) on a teachers' dataset"),
    "collect": ("collect_demos", "oracle demonstrations as a Minari dataset"),
    "sweep": ("sweep", "a sweep file on Ray Tune: training, evaluation, report"),
    "export": ("export_policy", "a training run as a saved agent"),
    "relative-times": ("relative_times", "learned agents' time-to-goal against an oracle's"),
    "trace": ("trace_episode", "one episode of an agent next to the oracle's labels"),
    "plot-profile": ("plot_profile", "the phase plane of a time-optimal stroke"),
    "plot-cspace": ("plot_cspace", "the paper's C-space figures"),
    "physics-rates": ("physics_rates", "the oracles against the physics rate and solver iterations"),
    "bench": ("benchmark_envs", "env and PPO throughput tables"),
    "render": ("render_robots", "pictures of the three robots"),
}


def _usage() -> str:
    width = max(len(c) for c in COMMANDS) + 2
    lines = [__doc__.strip().splitlines()[0], "", "usage: lm-envs <command> [options]   (lm-envs <command> --help)", "",
             "commands:"]
    lines += [f"  {name:<{width}}{help_}" for name, (_, help_) in COMMANDS.items()]
    lines.append(f"  {'agents':<{width}}list the shipped agents (agents.load_policy(name))")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    name, rest = args[0], args[1:]
    if name == "agents":
        from agents.policies import read_agent_json
        from agents.pretrained import names, path
        for n in names():
            meta = read_agent_json(path(n))
            control = (meta.get("env_kwargs") or {}).get("control", "mode")
            print(f"{n}\t{meta['algo']}, {control} control\t{path(n)}")
        return 0
    if name not in COMMANDS:
        print(f"lm-envs: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    import importlib
    module = importlib.import_module(f"agents.commands.{COMMANDS[name][0]}")
    sys.argv = [f"lm-envs {name}"] + rest
    result = module.main()
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
