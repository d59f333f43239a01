"""Obstacles in the envs (lm_envs.obstacles) and the geometric planner of paper Sec. 3
(baselines.geometric): physics, validation, C-space geometry, leaves, plans, oracle."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401  (registers the envs)
from agents.wrappers import MirrorSymmetry
from baselines import make_oracle
from baselines.geometric import (CSpace, GeometricPlanner, Leg, Staircase, merge, point_cobstacle, waypoints)
from lm_envs.actions import encode_mode_action
from lm_envs.obstacles import (MAX_OBSTACLES, MIN_GROUND_GAP, ObstacleLayout, _segment_distance, arm_clearance,
                               check_obstacles, clearance_at, obstacles_from_fields, solvable)
from lm_envs.observation import decode_observation, obs_fields
from lm_envs.robot import Mode, RobotModel
from lm_envs.params import RobotParams

ROBOTS = ("R1", "R2", "R3")


def _start(env) -> dict:
    s = env.unwrapped.get_state()
    return {k: s[k] for k in ("xi", "alpha", "theta1") if k in s}


# ------------------------------------------------------------------- the env
def test_obstacle_free_env_is_unchanged():
    env = gym.make("LMRobot-R1-v0")
    obs, info = env.reset(seed=3)
    assert obs.shape == (len(obs_fields("R1")),)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert "collision" not in info and "reward_collision" not in info
    assert env.unwrapped.get_state().get("obstacles") is None


def test_has_obstacles_reads_the_registered_and_the_given_kwargs():
    from gymnasium.envs.registration import register, registry

    from lm_envs.observation import has_obstacles

    assert not has_obstacles("LMRobot-R1-v0") and has_obstacles("lm_envs:LMRobot-R2-Obstacles-v0")
    assert has_obstacles("LMRobot-R1-v0", obstacles="random") and not has_obstacles("LMRobot-R3-Obstacles-v0",
                                                                                      obstacles=None)
    register(id="TestCircles-v0", entry_point="lm_envs.robots:R2Env", kwargs={"obstacles": "random"})
    try:                                          # another name, the same env: not the id's spelling decides
        assert has_obstacles("TestCircles-v0")
    finally:
        del registry["TestCircles-v0"]
    with pytest.raises(ValueError, match="unknown env id"):
        has_obstacles("LMRobot-R9-v0")


@pytest.mark.parametrize("robot", ROBOTS)
def test_registered_obstacle_ids_sample_seeded_solvable_layouts(robot):
    env = gym.make(f"LMRobot-{robot}-Obstacles-v0")
    model = env.unwrapped.model
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        circles = env.unwrapped.obstacles
        assert 1 <= len(circles) <= MAX_OBSTACLES
        assert obs.shape == (len(obs_fields(robot, True)),)
        env.reset(seed=seed)
        assert env.unwrapped.obstacles == circles          # seeded
        s = env.unwrapped.get_state()
        assert solvable(model, circles, _start(env), s["goal"])
        f = decode_observation(robot, obs)
        back = obstacles_from_fields({k: float(v) for k, v in f.items()}, s.get("xi", 0.0))
        assert np.allclose(back, circles, atol=1e-5)
        assert sum(float(f[f"obstacle{i}_present"]) for i in range(MAX_OBSTACLES)) == len(circles)


def test_links_collide_with_a_circle_and_info_reports_it():
    circle = (0.5, 0.75, 0.1)
    env = gym.make("LMRobot-R1-v0", obstacles=[circle])
    env.reset(seed=0, options={"start": {"xi": 0.0, "theta1": 0.5}, "goal": {"xi": 1.0}})
    model = env.unwrapped.model
    hit, lowest = False, math.inf
    for _ in range(40):                                  # swing theta1 up into the circle
        _, reward, _, _, info = env.step(encode_mode_action(model, Mode.FREE, (1.0, -2.0)))
        hit |= info["collision"]
        lowest = min(lowest, info["obstacle_clearance"])
        if info["collision"]:
            assert info["reward_collision"] == -1.0
    assert hit
    assert lowest > -0.02                                 # Pymunk stops the link at the circle


def test_reset_option_sets_one_episodes_circles_and_state_round_trips():
    env = gym.make("LMRobot-R3-v0", obstacles=[])
    obs, info = env.reset(seed=1, options={"obstacles": [(0.3, 0.9, 0.1)]})
    assert env.unwrapped.obstacles == ((0.3, 0.9, 0.1),)
    assert obs[-4 * MAX_OBSTACLES:][3] == 1.0 and obs[-4 * MAX_OBSTACLES:][7] == 0.0
    for _ in range(5):
        env.step(env.action_space.sample())
    state = env.unwrapped.get_state()
    a = [env.step(np.full(env.action_space.shape, 0.3, np.float32))[0] for _ in range(5)]
    env.unwrapped.set_state(state)
    b = [env.step(np.full(env.action_space.shape, 0.3, np.float32))[0] for _ in range(5)]
    assert np.array_equal(np.array(a), np.array(b))
    env.reset(seed=1)
    assert env.unwrapped.obstacles == ()                  # the option held for one episode


@pytest.mark.parametrize("bad, match", [
    ([(0.0, 0.5, 0.1)] * (MAX_OBSTACLES + 1), "at most"),
    ([(0.0, 0.5, -0.1)], "radius"),
    ([(0.0, float("nan"), 0.1)], "finite"),
    ([(0.0, 0.1, 0.1)], "above"),
    ([(0.0, 0.5)], "three"),
    ("squares", "not valid"),
])
def test_bad_obstacles_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        gym.make("LMRobot-R1-v0", obstacles=bad)


def test_circle_on_the_start_arm_raises_before_reset_changes_anything():
    env = gym.make("LMRobot-R1-v0", obstacles=[])
    env.reset(seed=0)
    before = env.unwrapped.get_state()
    model = env.unwrapped.model
    th = 1.0
    ex, ey = model.elbow(0.0, th)
    with pytest.raises(ValueError, match="overlap the robot"):
        env.reset(options={"start": {"xi": 0.0, "theta1": th}, "obstacles": [(ex, ey, 0.05)]})
    assert env.unwrapped.get_state()["xi"] == before["xi"]
    with pytest.raises(ValueError, match="obstacle slots"):
        gym.make("LMRobot-R1-v0").reset(options={"obstacles": [(0.0, 0.5, 0.1)]})
    with pytest.raises(ValueError, match="count"):
        ObstacleLayout(count=(0, 2))
    assert check_obstacles([(0.0, MIN_GROUND_GAP + 0.1, 0.1)])


def test_mirror_symmetry_mirrors_the_obstacle_slots():
    env = MirrorSymmetry(gym.make("LMRobot-R1-Obstacles-v0").unwrapped)
    names = obs_fields("R1", True)
    for seed in range(20):
        raw, _ = env.env.reset(seed=seed)
        shown = env.observation(raw)
        i = names.index("obstacle0_dx")
        if env.mirrored(raw):
            assert shown[i] == -raw[i] and shown[i + 1] == raw[i + 1]
            return
    pytest.fail("no mirrored task in 20 seeds")


# ------------------------------------------------------------ C-space geometry
def test_clearance_agrees_with_a_brute_force_distance():
    model = RobotModel("R1", RobotParams())
    rng = np.random.default_rng(0)
    circles = [(0.4, 0.6, 0.1), (-0.5, 0.3, 0.05)]
    for _ in range(50):
        xi, th1, th2 = rng.uniform(-1, 1), rng.uniform(0.3, 2.8), rng.uniform(-3, 3)
        l, rf = model.params.l, model.params.foot_radius
        ex, ey = xi + l * math.cos(th1), l * math.sin(th1)
        fx, fy = ex + l * math.cos(th1 + th2), ey + l * math.sin(th1 + th2)
        t = np.linspace(0, 1, 4001)
        pts = np.concatenate([np.stack([xi + (ex - xi) * t, ey * t], 1), np.stack([ex + (fx - ex) * t, ey + (fy - ey) * t], 1)])
        brute = min(np.min(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy)) - 0.01 - r for cx, cy, r in circles)
        brute = min(brute, min(math.hypot(fx - cx, fy - cy) - rf - r for cx, cy, r in circles))
        assert abs(float(arm_clearance(model, xi, th1, th2, circles)) - brute) < 1e-3
        assert abs(clearance_at(model, xi, th1, th2, circles) - float(arm_clearance(model, xi, th1, th2, circles))) < 1e-12


def test_point_cobstacle_matches_direct_checks_on_a_grid():
    model = RobotModel("R1", RobotParams())
    px, py = 0.3, 0.5
    th = np.linspace(0.6, 2.5, 60)
    x1, x2 = point_cobstacle(model, px, py, th)
    l = model.params.l
    for curve, link in ((x1, 1), (x2, 2)):                # on the curves the link passes through the point
        ok = np.isfinite(curve)
        xi, t = curve[ok], th[ok]
        ex, ey = xi + l * np.cos(t), l * np.sin(t)
        a = (xi, 0.0 * xi, ex, ey) if link == 1 else (ex, ey, xi + 2 * l * np.cos(t), 0.0 * xi)
        assert np.max(_segment_distance(px, py, *a)) < 1e-9
    # a grid: the cells where a link passes within 1 mm of the point lie on the curves
    xs = np.linspace(-1.5, 2.0, 701)
    grid_t = th[:, None]
    ex, ey = xs[None, :] + l * np.cos(grid_t), l * np.sin(grid_t)
    d1 = _segment_distance(px, py, xs[None, :], 0.0, ex, ey)
    d2 = _segment_distance(px, py, ex, ey, xs[None, :] + 2 * l * np.cos(grid_t), 0.0)
    near = np.minimum(d1, d2) < 1e-3
    for i, j in zip(*np.nonzero(near)):
        gap = np.nanmin(np.abs(np.array([x1[i], x2[i]]) - xs[j]))
        assert gap < 0.01
    assert near.sum() > 20


# ------------------------------------------------------------------ the leaves
def test_staircase_of_a_hand_made_case_is_the_known_stroke():
    model = RobotModel("R1", RobotParams())
    planner = GeometricPlanner(model)
    stairs = Staircase(CSpace(model, ()), planner)
    start, goal = (0.0, 0.0, 1.0), (0.3, 0.0, 1.0)
    legs = stairs.reduce(start, [start, goal])
    th_b = planner.U_inv(planner.U(1.0) + 0.3, *planner.sides[0])
    assert len(legs) == 1 and legs[0].mode == Mode.LOCOMOTION
    assert legs[0].start == start
    assert legs[0].end[0] == pytest.approx(0.3, abs=1e-12) and legs[0].end[2] == pytest.approx(th_b, abs=1e-12)
    # a goal beyond one side's span: two strokes with one swing back between them
    # 2.5 m is beyond one side's span (1.53 m): the farthest waypoint is the goal, in
    # two equal strokes of 1.25 m, each after a swing back to where it fits
    legs = stairs.reduce(start, [(x, 0.0, t) for x, t in waypoints([(0.0, 1.0), (2.5, 1.0)])])
    assert [leg.mode for leg in legs] == [Mode.FREE, Mode.LOCOMOTION, Mode.FREE, Mode.LOCOMOTION]
    assert legs[1].end[0] == pytest.approx(1.25, abs=1e-12)
    assert legs[-1].end[0] == pytest.approx(2.5, abs=1e-12)
    for leg in legs[1::2]:
        assert planner.U(leg.end[2]) - planner.U(leg.start[2]) == pytest.approx(1.25, abs=1e-12)


def test_merge_joins_leaves_of_one_family():
    a, b, c, d, e = (0, 0, 1.0), (0, 0, 1.2), (0, 0, 0.9), (0.3, 0, 1.2), (0.5, 0, 1.3)
    legs = [Leg(Mode.FREE, a, b), Leg(Mode.FREE, b, c), Leg(Mode.LOCOMOTION, c, d), Leg(Mode.LOCOMOTION, d, e)]
    assert merge(legs) == [Leg(Mode.FREE, a, c), Leg(Mode.LOCOMOTION, c, e)]
    assert merge([Leg(Mode.FREE, a, b), Leg(Mode.FREE, b, a)]) == []


def _plan(robot: str, seed: int):
    env = gym.make(f"LMRobot-{robot}-Obstacles-v0")
    env.reset(seed=seed)
    planner = GeometricPlanner(env.unwrapped.model)
    planner.obstacles = env.unwrapped.obstacles
    s = env.unwrapped.get_state()
    return env, planner, planner.plan(_start(env), s["goal"])


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_leaf_of_a_plan_holds_its_invariants_and_is_collision_free(robot):
    for seed in range(4):
        env, planner, plan = _plan(robot, seed)
        model = env.unwrapped.model
        assert plan.solved and plan.legs
        cs = CSpace(model, planner.obstacles, margin=0.0)
        s = env.unwrapped.get_state()
        cur = (s.get("xi", 0.0), s.get("alpha", 0.0), s["theta1"])
        for leg in plan.legs:
            assert leg.start == cur                              # the leaves join exactly
            (x0, a0, t0), (x1, a1, t1) = leg.start, leg.end
            if leg.mode == Mode.FREE:
                assert (x1, a1) == (x0, a0)
            else:
                du = planner.U(t1) - planner.U(t0)
                sx, sa = model.split(leg.mode)
                assert abs((x1 - x0) - sx * du) < 1e-9 and abs((a1 - a0) - sa * du) < 1e-9
                assert planner.side_of(t0) == planner.side_of(t1) is not None
            xi, th = Staircase(cs, planner).samples(leg, 1e-3)
            assert np.all(cs.clearance(xi, th) > 0.0)            # dense: every 1e-3 rad
            cur = leg.end
        for k in model.sliders:
            assert cur[("xi", "alpha").index(k)] == pytest.approx(s["goal"][k], abs=1e-9)
        assert len(plan.primitives) == len(plan.legs) and plan.plan_time > 0.0


@pytest.mark.parametrize("robot", ROBOTS)
def test_geometric_oracle_solves_obstacle_tasks_without_touching(robot):
    env = gym.make(f"LMRobot-{robot}-Obstacles-v0")
    oracle = make_oracle(env.unwrapped, "geometric")
    for seed in (11, 12):
        obs, _ = env.reset(seed=seed)
        oracle.reset()
        start, hits = True, 0
        while True:
            action, _ = oracle.predict(obs, episode_start=np.array([start]))
            start = False
            obs, _, term, trunc, info = env.step(action)
            hits += info["collision"]
            if term or trunc:
                break
        assert info["is_success"] and hits == 0
        assert oracle.reports[0]["plans"] >= 1 and oracle.reports[0]["failures"] == 0


def test_geometric_oracle_needs_mode_control():
    with pytest.raises(ValueError, match="control='mode'"):
        make_oracle(gym.make("LMRobot-R1-Obstacles-v0", control="torque"), "geometric")


# --------------------------------------------------------------------- slow runs
def _success_and_hits(env_id: str, n: int) -> tuple[float, int, list]:
    from agents.evaluation import run_episodes
    env = gym.make(env_id)
    oracle = make_oracle(env.unwrapped, "geometric")
    eps = run_episodes(lambda: gym.make(env_id), oracle, "geometric", seeds=range(n))
    return np.mean([e.success for e in eps]), sum(e.collisions for e in eps), oracle.plan_times


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_geometric_oracle_on_200_obstacle_tasks(robot):
    success, hits, times = _success_and_hits(f"LMRobot-{robot}-Obstacles-v0", 200)
    assert success >= 0.98 and hits == 0
    assert np.median(times) < 0.1


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_geometric_oracle_on_200_default_tasks(robot):
    success, _, _ = _success_and_hits(f"LMRobot-{robot}-v0", 200)
    assert success >= 0.99


def test_swing_band_covers_the_fold_and_lifts_into_it():
    from lm_envs.obstacles import FOLD_SWING_MARGIN, in_swing_band, lifted
    model = RobotModel("R1", RobotParams())
    lo, hi = model.fold_limits()
    assert in_swing_band(model, 0.5 * math.pi) and in_swing_band(model, hi + 0.5 * FOLD_SWING_MARGIN)
    assert not in_swing_band(model, 1.0) and not in_swing_band(model, 2.3)
    th = np.linspace(0.3, math.pi - 0.3, 400)
    a, _ = lifted(model, th, model.params.clearance)
    lifted_in = (a > lo - FOLD_SWING_MARGIN) & (a < hi + FOLD_SWING_MARGIN)
    assert np.all(in_swing_band(model, th)[lifted_in])            # lifting next to the fold turns into it
    assert lifted_in.sum() > ((th > lo - FOLD_SWING_MARGIN) & (th < hi + FOLD_SWING_MARGIN)).sum()
    x, y = model.foot(0.0, float(a[100]), float(lifted(model, th[100], 0.02)[1]))
    assert y == pytest.approx(0.02, abs=1e-12) and x == pytest.approx(2 * math.cos(th[100]), abs=1e-12)


def _reference_breadth_first(free, contact, start, goal_col):
    """The grid search written plainly (dict parents, deque), as the compiled one must behave."""
    from collections import deque

    rows, cols = len(free), len(free[0])
    parent = {start: None}
    queue = deque([start])
    while queue:
        i, j = cur = queue.popleft()
        if j == goal_col and contact[i]:
            cells = []
            while cur is not None:
                cells.append(cur)
                cur = parent[cur]
            return cells[::-1]
        moves = [(i + 1, j), (i - 1, j)]
        if contact[i]:
            moves += [(i + di, j + dj) for dj in (-1, 1) for di in (-1, 0, 1)]
        for a, b in moves:
            if 0 <= a < rows and 0 <= b < cols and free[a][b] and (b == j or contact[a]) and (a, b) not in parent:
                parent[(a, b)] = (i, j)
                queue.append((a, b))
    return None


def test_compiled_grid_search_finds_the_reference_paths():
    """The compiled breadth-first search returns exactly the plain search's path (same
    move order, same tie-breaks) on random grids, reachable or not."""
    from lm_envs.obstacles import _breadth_first

    rng = np.random.default_rng(0)
    found = 0
    for _ in range(300):
        rows, cols = int(rng.integers(3, 30)), int(rng.integers(1, 30))
        free = rng.random((rows, cols)) < rng.uniform(0.5, 0.95)
        contact = rng.random(rows) < 0.7
        i0, j0 = int(rng.integers(rows)), int(rng.integers(cols))
        free[i0, j0] = True
        goal = int(rng.integers(cols))
        want = _reference_breadth_first(free.tolist(), contact.tolist(), (i0, j0), goal)
        assert _breadth_first(free, contact, (i0, j0), goal) == want
        found += want is not None
    assert 50 < found < 300
