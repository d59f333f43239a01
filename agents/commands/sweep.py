#!/usr/bin/env python
"""Run a benchmark sweep on Ray Tune (agents.sweep): every training run a trial,
then the evaluation of everything next to the oracles and one aggregated report.

    python scripts/sweep.py sweeps/smoke.yml                      # Ray on this machine
    python scripts/sweep.py sweeps/smoke.yml --resume             # skips finished trials
    python scripts/sweep.py sweeps/benchmark.yml --only env=LMRobot-R1-v0 algo=ppo control=mode   # a part
    python scripts/sweep.py sweeps/benchmark.yml --address 10.0.0.5:6379   # an existing Ray cluster

Writes <out>/<name>/: runs/ (the run layout of train_ppo.py, readable by
evaluate.py), ray/ (Ray Tune's experiment state), report.md, summary.csv and
report/<variant>/ (results.md, episodes.csv, plots). Ctrl-C stops the trials; run
again with --resume to finish them from their checkpoints.
"""
from __future__ import annotations

import argparse
import sys

import lm_envs  # noqa: F401


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="the sweep file (YAML; format: agents/sweep/__init__.py)")
    ap.add_argument("--address", default=None, help="an existing Ray cluster (default: start Ray on this machine)")
    ap.add_argument("--resume", action="store_true", help="continue the sweep in its output folder")
    ap.add_argument("--max-concurrent", type=int, default=None, help="trials at once (default: as CPUs allow)")
    ap.add_argument("--out", default=None, help="output root (default: the file's 'out', else sweeps_out)")
    ap.add_argument("--only", nargs="+", default=[], metavar="KEY=V1,V2",
                    help="run a part of the sweep: trials whose env, algo, control or seed is listed, e.g. "
                         "env=LMRobot-R1-v0,LMRobot-R2-v0 algo=ppo control=mode (the report covers every "
                         "finished trial)")
    args = ap.parse_args()
    only = {}
    for item in args.only:
        key, sep, values = item.partition("=")
        if not sep or not values:
            ap.error(f"--only takes KEY=V1,V2 items, got {item!r}")
        only[key] = values.split(",")
    try:
        from agents.sweep import load_sweep, run_sweep
        spec = load_sweep(args.sweep, out=args.out)
    except ImportError as err:
        ap.error(str(err))
    except ValueError as err:
        ap.error(str(err))
    try:
        result = run_sweep(spec, address=args.address, resume=args.resume, max_concurrent=args.max_concurrent,
                           only=only)
    except ValueError as err:
        ap.error(str(err))
    print(f"{result.trials} trials ({result.trained} trained now, {len(result.errors)} failed); "
          f"report: {result.report}")
    for key, err in result.errors.items():
        print(f"  failed: {key}: {err}", file=sys.stderr)


if __name__ == "__main__":
    main()
