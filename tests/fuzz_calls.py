"""Seeded fuzzing of call sequences on the batch and on set_state (tests/test_trust.py
runs it in a subprocess, so a crash of the interpreter is an exit status, not a lost run).

    python tests/fuzz_calls.py --env LMRobot-R1-v0 --cases 200 --seed 0

Each case draws a batch (2-3 robots, either control) and 6-10 operations in random
order: batch reset and step, a sub-env's reset, step, set_state or close, ``call``
(set_state with a good or a corrupted state, close), close, deepcopy, pickle. A
corrupted state has one leaf replaced by a hostile value. Every refusal must be a
ValueError / TypeError (naming a field for set_state) or, for a closed or unstarted
env, RuntimeError; a refused set_state leaves the env as it was; every observation
is finite. Prints one summary line; exits 1 with the case and operation on a failure.
"""
from __future__ import annotations

import argparse
import copy
import pickle
import random
import sys
import traceback

import gymnasium as gym
import numpy as np

import lm_envs  # noqa: F401

HOSTILE = [float("nan"), float("inf"), 1e300, -1, -1e30, 10 ** 30, "x", None, True, (), [0.0] * 5, {}, [[]]]


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, (list, tuple)) and node and len(node) < 50:
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    else:
        yield path


def corrupt(state: dict, rng: random.Random) -> dict:
    """A deep copy of ``state`` with one leaf (or one dict entry) replaced by a hostile value."""
    st = copy.deepcopy(state)
    paths = list(_leaves(st))
    path = rng.choice(paths)
    node = st
    for k in path[:-1]:
        parent, key = node, k
        node = node[k]
        if isinstance(node, tuple):
            node = list(node)
            parent[key] = node
    if not path:
        return {"junk": 1}
    value = rng.choice(HOSTILE)
    if isinstance(node, dict) and rng.random() < 0.2:
        node["__class__" if rng.random() < 0.5 else "extra"] = value
    else:
        node[path[-1]] = value
    return st


def run_case(env_id: str, seed: int) -> tuple[int, int]:
    """One case; returns (operations run, refusals)."""
    rng = random.Random(seed)
    n = rng.choice([2, 3])
    control = rng.choice(["mode", "torque"])
    envs = gym.make_vec(env_id, n, control=control, max_episode_steps=rng.choice([5, 50]))
    envs.reset(seed=seed)
    arng = np.random.default_rng(seed)
    refusals, ops = 0, 0
    for _ in range(rng.randint(6, 10)):
        ops += 1
        op = rng.choice(["step", "step", "step", "reset", "sub_reset", "sub_step", "sub_set_state", "sub_close",
                         "call_set_state", "call_bad_state", "call_close", "close", "deepcopy", "pickle",
                         "bad_state_single"])
        i = rng.randrange(n)
        try:
            if op == "step":
                obs = envs.step(arng.uniform(-1, 1, envs.action_space.shape).astype(np.float32))[0]
                assert np.all(np.isfinite(obs)), "non-finite observation"
            elif op == "reset":
                envs.reset(seed=rng.randrange(10 ** 6))
            elif op == "sub_reset":
                envs.unwrapped.envs[i].reset(seed=rng.randrange(10 ** 6))
            elif op == "sub_step":
                envs.unwrapped.envs[i].step(arng.uniform(-1, 1, envs.single_action_space.shape))
            elif op == "sub_set_state":
                src = envs.unwrapped.envs[rng.randrange(n)]
                envs.unwrapped.envs[i].set_state(src.get_state())
            elif op == "sub_close":
                envs.unwrapped.envs[i].close()
            elif op == "call_set_state":
                envs.call("set_state", envs.unwrapped.envs[i].get_state())
            elif op == "call_bad_state":
                before = envs.call("get_state")
                try:
                    envs.call("set_state", corrupt(before[i], rng))
                except (ValueError, TypeError):
                    refusals += 1
                    assert envs.call("get_state") == before, "a refused call changed the batch"
            elif op == "call_close":
                envs.call("close")
            elif op == "close":
                envs.close()
            elif op == "deepcopy":
                envs = copy.deepcopy(envs)
            elif op == "pickle":
                envs = pickle.loads(pickle.dumps(envs))
            elif op == "bad_state_single":
                env = envs.unwrapped.envs[i]
                before = env.get_state()
                bad = corrupt(before, rng)
                try:
                    env.set_state(bad)
                except (ValueError, TypeError) as e:
                    refusals += 1
                    assert "state" in str(e) or "params" in str(e), f"refusal names no field: {e}"
                    assert env.get_state() == before, "a refused set_state changed the env"
        except (RuntimeError, gym.error.ClosedEnvironmentError) as e:
            # a closed batch, a closed or unstarted env: a clear refusal, the case goes on
            refusals += 1
            if "closed" in str(e) and envs.closed:
                envs = gym.make_vec(env_id, n, control=control)
                envs.reset(seed=seed)
            elif "reset()" not in str(e) and "closed" not in str(e):
                raise
    envs.close()
    return ops, refusals


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    ops = refusals = 0
    for case in range(args.seed, args.seed + args.cases):
        try:
            o, r = run_case(args.env, case)
        except Exception:
            print(f"case {case} of {args.env} failed:\n{traceback.format_exc()}", file=sys.stderr)
            return 1
        ops, refusals = ops + o, refusals + r
    print(f"{args.env}: {args.cases} cases, {ops} operations, {refusals} refusals, no crash")
    return 0


if __name__ == "__main__":
    sys.exit(main())
