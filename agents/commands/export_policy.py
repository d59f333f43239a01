#!/usr/bin/env python
"""Export a training run (or convert a saved agent of format_version 1) as a saved agent
in the current format of agents.policies (what the demo ships):

    python scripts/export_policy.py runs/LMRobot-R3-v0/ppo/seed0 my_agents/R3
    python scripts/export_policy.py old_agent/ new_agent/ --trusted      # reads SB3 pickles

Writes the policy's architecture (agent.json), its weights (policy.safetensors) and
its observation statistics (obs_rms.npz): files that load without unpickling anything.
A run written by this version of agents.train already holds them; older runs and
format-1 agents are SB3 pickles, read only with --trusted (files you made yourself).
"""
from __future__ import annotations

import argparse
import json
import os

from agents.policies import AGENT_FILE, load_policy, save_policy


OWN_FIELDS = ("format", "format_version", "algo", "env", "env_wrapper", "max_episode_steps", "env_kwargs", "policy")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("source", help="a training run directory or a saved agent")
    ap.add_argument("out", help="directory of the saved agent (may be the source: converted in place)")
    ap.add_argument("--trusted", action="store_true", help="read SB3 pickles (model.zip, policy.zip) of the source")
    args = ap.parse_args()
    run = load_policy(args.source, trusted=args.trusted)
    # every recorded field but those save_policy writes itself: provenance, and what decides
    # the actions (obs_clip: an offline agent's null must not become the default clip)
    keep = {k: v for k, v in run.meta.items() if k not in OWN_FIELDS}
    if "timesteps" not in keep and os.path.isfile(os.path.join(args.source, "progress.csv")):
        keep["timesteps"] = _last_steps(os.path.join(args.source, "progress.csv"))
    keep.setdefault("source", args.source)
    meta = save_policy(args.out, run.policy, run.obs_rms, run.algo, run.env_id, run.env_wrapper,
                       run.meta.get("max_episode_steps"), env_kwargs=run.meta.get("env_kwargs"), **keep)
    for old in ("policy.zip",):
        if os.path.abspath(args.out) == os.path.abspath(args.source) and os.path.isfile(os.path.join(args.out, old)):
            os.remove(os.path.join(args.out, old))
    print(f"wrote {args.out} ({json.dumps({k: meta[k] for k in ('algo', 'env')})}, {meta.get('timesteps')} steps)")
    assert os.path.isfile(os.path.join(args.out, AGENT_FILE))


def _last_steps(progress_csv: str) -> int | None:
    import csv
    with open(progress_csv) as fh:
        rows = list(csv.DictReader(fh))
    for row in reversed(rows):
        if row.get("time/total_timesteps"):
            return int(float(row["time/total_timesteps"]))
    return None


if __name__ == "__main__":
    main()
