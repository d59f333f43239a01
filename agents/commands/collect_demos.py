#!/usr/bin/env python
"""Record oracle episodes as Minari datasets (agents.datasets): expert, medium or random.

    lm-envs collect --all                                          # the whole set (27 datasets)
    lm-envs collect --env LMRobot-R3-v0 --method dynamic           # lm_envs/R3/dynamic-expert-v0
    lm-envs collect --env LMRobot-R2-Obstacles-v0 --method geometric --quality medium
    lm-envs collect --env LMRobot-R1-v0 --quality random --control torque
    lm-envs collect --list

Dataset ids: lm_envs/<robot>[-Obstacles]/<method>-<quality>-v0 and
lm_envs/<robot>[-Obstacles]/random-<control>-v0. Minari stores them under
$MINARI_DATASETS_PATH (default ~/.minari/datasets). Episode k uses reset(seed=seed0 + k)
with seed0 in task sets 10-12, apart from the evaluation task sets; --skip-existing
makes a run of --all resumable.
"""
from __future__ import annotations

import argparse
import time

import lm_envs  # noqa: F401
from agents.datasets import QUALITIES, DatasetSpec, collection_limit, dataset_set, record
from baselines import ORACLE_METHODS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--method", default="feedback", choices=list(ORACLE_METHODS),
                    help="the oracle (feedback: the behaviour-cloning expert; dynamic: torque control)")
    ap.add_argument("--quality", default="expert", choices=list(QUALITIES))
    ap.add_argument("--control", default=None, choices=["mode", "torque"], help="random data: the control")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--max-steps", type=int, default=None, help="episode limit (default: agents.datasets."
                    "collection_limit)")
    ap.add_argument("--all", action="store_true", help="the whole set (agents.datasets.dataset_set)")
    ap.add_argument("--skip-existing", action="store_true", help="keep datasets that exist already")
    ap.add_argument("--list", action="store_true", help="print the whole set's ids and stop")
    args = ap.parse_args()
    try:
        specs = dataset_set(args.episodes, args.max_steps) if (args.all or args.list) else [
            DatasetSpec(args.env, args.method, args.quality, args.control, args.episodes,
                        args.max_steps or collection_limit(args.env))]
    except ValueError as err:
        ap.error(str(err))
    if args.list:
        for s in specs:
            print(f"{s.dataset_id}\t{s.env_id}\t{s.control}\t{s.episodes} episodes")
        return
    import minari
    have = set(minari.list_local_datasets()) if args.skip_existing else set()
    for spec in specs:
        if spec.dataset_id in have:
            print(f"{spec.dataset_id}: exists, kept")
            continue
        t0 = time.time()
        ds = record(spec)
        print(f"dataset {ds.spec.dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps, "
              f"{time.time() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
