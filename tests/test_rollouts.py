"""Every rollout is the recorded one: seeded 1500-step rollouts of every id, control and
observation format, with random and oracle actions, hash to tests/data/rollout_hashes.json
(recorded at 44b8a54 for the obstacle-free ids, and for the obstacle ids at the commit
that gave their scenes the spatial-hash broad phase: tests/rollout_hashes.py)."""
import json
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from rollout_hashes import STEPS, keys, rollout_hash  # noqa: E402

RECORDED = json.load(open(os.path.join(HERE, "data", "rollout_hashes.json")))
ALL = ["/".join(k) for k in keys()]
FAST = [k for k in ALL if k.endswith("/flat/random")]      # every id and control, in the default suite


def test_every_key_is_recorded():
    assert sorted(RECORDED) == sorted(ALL)


@pytest.mark.parametrize("key", FAST)
def test_rollouts_are_the_recorded_ones(key):
    env_id, control, obs_format, policy = key.split("/")
    assert rollout_hash(env_id, control, obs_format, policy, STEPS[policy]) == RECORDED[key]


@pytest.mark.slow
@pytest.mark.parametrize("key", [k for k in ALL if k not in FAST])
def test_rollouts_are_the_recorded_ones_all_formats_and_oracles(key):
    env_id, control, obs_format, policy = key.split("/")
    assert rollout_hash(env_id, control, obs_format, policy, STEPS[policy]) == RECORDED[key]
