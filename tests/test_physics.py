"""The Pymunk physics against the paper's invariants (Sec. 2-5, corrected by ERRATA)."""
import math

import gymnasium as gym
import numpy as np
import pytest

import lm_envs
from lm_envs import Mode, decode_observation
from lm_envs.controller import LowLevelController, Phase
from lm_envs.physics import Scene
from lm_envs.robot import RobotModel


def _run(env, mode, u, steps):
    out = []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.unwrapped.encode_action(mode, u))
        out.append((decode_observation(env, obs), info))
    return out


def _foot_contact_x(env):
    """World x of the foot centre minus the disc rolling, relative to the surface."""
    sc = env.unwrapped._scene
    p = env.unwrapped.params
    x = sc.link2.local_to_world((0.5 * p.l, 0.0)).x
    surf = sc.platform.position.x if sc.platform is not None else 0.0
    return x - surf - p.foot_radius * sc.link1.angle


@pytest.mark.parametrize("env_id,mode,slider", [
    ("LMRobot-R1-v0", Mode.LOCOMOTION, "xi"), ("LMRobot-R2-v0", Mode.MANIPULATION, "alpha")])
@pytest.mark.parametrize("theta1,u1", [(0.7, 0.1), (2.4, -0.1)])
def test_contact_stroke_follows_leaf(env_id, mode, slider, theta1, u1):
    """xi = x - 2 l cos(theta1) (R1) / alpha = beta + 2 l cos(theta1) (R2), foot stuck."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0, options={"start": {slider: 0.0, "theta1": theta1}})
    d0 = decode_observation(env, obs)
    x0 = _foot_contact_x(env)
    traj = _run(env, mode, (u1, 0.0), 60)
    d1, _ = traj[-1]
    dth = d1["theta1"] - d0["theta1"]
    assert abs(dth) > 0.4, "the stroke must be long enough to test"
    paper = 2.0 * (math.cos(d0["theta1"]) - math.cos(d1["theta1"]))   # change of delta = xi - alpha
    moved = d1[slider] - d0[slider]
    delta = moved if slider == "xi" else -moved
    assert abs(delta - paper) <= 0.02 * abs(paper)
    model = env.unwrapped.model     # with the disc's rolling term the model is exact
    assert abs(delta - model.delta_change(d0["theta1"], d1["theta1"])) <= 0.002 * abs(paper)
    assert abs(_foot_contact_x(env) - x0) < 0.01
    slip = sum(i["slip"] for _, i in traj)
    assert slip < 2e-3, f"normal use slips {slip * 1000:.2f} mm (bound 2 mm per stroke)"


@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS))
def test_free_mode_sliders_hold(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=1, options={"start": {"theta1": 1.0}})
    d0 = decode_observation(env, obs)
    traj = _run(env, Mode.FREE, (1.5, -1.5), 10) + _run(env, Mode.FREE, (-1.0, 2.0), 10)
    for s in env.unwrapped.sliders:
        assert abs(traj[-1][0][s] - d0[s]) < 1e-3
    heights = [d["foot_height"] for d, _ in traj[3:]]
    assert min(heights) > 0.5 * env.unwrapped.params.clearance   # never drags
    assert all(i["stratum"] == "S0" for _, i in traj[3:])


def test_r3_mode_invariants():
    env = gym.make("LMRobot-R3-v0")
    p = env.unwrapped.params
    for mode, check in ((Mode.LOCOMOTION, "alpha"), (Mode.MANIPULATION, "xi"), (Mode.LOCO_MANIP, "momentum")):
        obs, _ = env.reset(seed=2, options={"start": {"xi": 0.0, "alpha": 0.0, "theta1": 0.8}})
        d0 = decode_observation(env, obs)
        traj = _run(env, mode, (0.15, 0.0), 50)
        d1 = traj[-1][0]
        dxi, dal = d1["xi"] - d0["xi"], d1["alpha"] - d0["alpha"]
        if check == "alpha":
            assert abs(dxi) > 0.3 and abs(dal) < 1e-3
        elif check == "xi":
            assert abs(dal) > 0.3 and abs(dxi) < 1e-3
        else:
            mom0 = p.m_xi * d0["xi"] + p.m_alpha * d0["alpha"]
            mom1 = p.m_xi * d1["xi"] + p.m_alpha * d1["alpha"]
            assert abs(dxi) > 0.1 and abs(dal) > 0.2
            assert abs(mom1 - mom0) <= 0.01 * (p.m_xi * abs(dxi) + p.m_alpha * abs(dal))
            # ERRATA: the reduced mass moves delta = xi - alpha; split by the masses
            assert dxi / (dxi - dal) == pytest.approx(p.m_alpha / (p.m_xi + p.m_alpha), abs=0.01)


def test_torque_control_outside_cone_slips():
    """A torque command that needs |f_x| > mu f_y slips, and info says so."""
    env = gym.make("LMRobot-R1-v0", control="torque")
    env.reset(seed=0, options={"start": {"theta1": 1.0, "xi": 0.0}})
    # tau1 = -0.2 presses lightly (f_y ~ 0.19 N); tau2 = -1 asks f_x ~ 1 N >> mu f_y
    infos = [env.step(np.array([-0.2, -1.0], dtype=np.float32))[4] for _ in range(3)]
    assert sum(i["slip"] for i in infos) > 0.01
    assert any(i["slip_event"] for i in infos)
    # inside the cone: f_y ~ 0.93 N, f_x ~ 0.04 N
    env.reset(seed=0, options={"start": {"theta1": 1.0, "xi": 0.0}})
    infos = [env.step(np.array([-1.0, -0.5], dtype=np.float32))[4] for _ in range(3)]
    assert sum(i["slip"] for i in infos) < 1e-3
    assert all(i["contact"] for i in infos)
    assert all(0.0 <= i["friction_margin"] <= 1.0 for i in infos)


@pytest.mark.parametrize("control", ["mode", "torque"])
def test_torque_never_exceeds_tau_max(control):
    for env_id in lm_envs.ENV_IDS:
        env = gym.make(env_id, control=control)
        env.action_space.seed(0)
        env.reset(seed=0)
        tau = env.unwrapped.params.tau_max
        peak = 0.0
        for _ in range(400):
            *_, term, trunc, info = env.step(env.action_space.sample())
            peak = max(peak, float(np.max(info["torque_peak"])))
            if term or trunc:
                env.reset()
        assert peak <= tau * (1 + 1e-9)
        assert peak > 0.5 * tau, "the test must exercise the limit"


@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS))
def test_random_actions_stay_finite(env_id):
    for control in ("mode", "torque"):
        env = gym.make(env_id, control=control, max_episode_steps=10_000)
        env.action_space.seed(1)
        obs, _ = env.reset(seed=1)
        for _ in range(5_000):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.isfinite(r)
            if term or trunc:
                obs, _ = env.reset()
        d = decode_observation(env_id, obs)
        for s in env.unwrapped.sliders:
            assert abs(d[s]) < 50.0 and abs(d[s + "_dot"]) < 5.0
        assert abs(d["theta1_dot"]) < 50 and abs(d["theta2_dot"]) < 50


def test_liftoff_touchdown_transitions():
    env = gym.make("LMRobot-R1-v0")
    obs, _ = env.reset(seed=0, options={"start": {"theta1": 1.0}})
    traj = _run(env, Mode.FREE, (0.0, 0.0), 3)
    assert traj[-1][1]["phase"] == "FREE" and traj[-1][0]["foot_height"] >= 0.019
    traj = _run(env, Mode.LOCOMOTION, (0.0, 0.0), 3)
    d, info = traj[-1]
    assert info["phase"] == "CONTACT" and info["contact"] and abs(d["foot_height"]) < 1e-3
    assert sum(i["slip"] for _, i in traj) < 1e-3


def test_fold_is_guarded():
    """Pymunk cannot hold the contact at theta1 = pi/2 (ERRATA: the bracket field
    vanishes there too): a contact command toward it stops short, without slip."""
    env = gym.make("LMRobot-R1-v0")
    env.reset(seed=0, options={"start": {"theta1": 1.0}})
    traj = _run(env, Mode.LOCOMOTION, (1.0, 0.0), 80)
    lo, hi = env.unwrapped.model.fold_limits()
    th = [d["theta1"] for d, _ in traj]
    assert max(th) < lo + 0.03
    assert any(i["fold_guard"] for _, i in traj)
    assert sum(i["slip"] for _, i in traj) < 5e-3


@pytest.mark.parametrize("env_id,mode", [("LMRobot-R1-v0", Mode.LOCOMOTION), ("LMRobot-R2-v0", Mode.MANIPULATION),
                                          ("LMRobot-R3-v0", Mode.LOCO_MANIP)])
@pytest.mark.parametrize("th0,u1", [(2.0, 2.0), (1.0, -2.0)])
def test_stretched_arm_edge_is_guarded(env_id, mode, th0, u1):
    """A full-speed contact stroke away from the fold stops at theta1 = edge_guard
    from 0 or pi: without the guard it slid 6-19 mm per step past pi - 0.15 and then
    left C_free (theta1 past pi, links below the surface)."""
    env = gym.make(env_id)
    env.reset(seed=0, options={"start": {"theta1": th0}})
    traj = _run(env, mode, (u1, 0.0), 150)
    g = env.unwrapped.params.edge_guard
    th = np.array([d["theta1"] for d, _ in traj])
    assert np.all((th > g - 0.01) & (th < math.pi - g + 0.01))
    assert abs(th[-1] - (g if u1 < 0 else math.pi - g)) < 0.01    # it gets there, not stuck short
    assert any(i["edge_guard"] for _, i in traj)
    assert sum(i["slip"] for _, i in traj) < 1e-3


@pytest.mark.parametrize("env_id", ["LMRobot-R1-v0", "LMRobot-R2-v0", "LMRobot-R3-v0"])
def test_random_commands_keep_the_arm_in_c_free(env_id):
    """Sticky random mode-control actions (what an exploring agent sends) keep theta1
    inside the edge guard and the foot above the surface, and the foot barely slips.
    Before the guards, such episodes reached theta1 = -0.37 or past pi (links through
    the surface) and slid 19-57 mm per episode, mostly after touch-downs at the fold."""
    env = gym.make(env_id, max_episode_steps=300)
    g = env.unwrapped.params.edge_guard
    rng = np.random.default_rng(1)
    for ep in range(3):
        env.reset(seed=ep)
        slip, done = 0.0, False
        while not done:
            a = rng.uniform(-1, 1, env.action_space.shape)
            for _ in range(int(rng.integers(1, 10))):
                obs, _, term, trunc, info = env.step(a)
                d = decode_observation(env_id, obs)
                assert g - 0.01 < d["theta1"] < math.pi - g + 0.01, d["theta1"]
                assert d["foot_height"] > -2e-3
                slip += info["slip"]
                done = term or trunc
                if done:
                    break
        assert slip < 0.01


def test_touchdown_lands_outside_the_fold():
    """Touch-down with the foot under the shoulder moves it out to fold_guard first."""
    env = gym.make("LMRobot-R1-v0")
    env.reset(seed=0)
    model = env.unwrapped.model
    state = env.unwrapped.get_state()                  # foot at clearance, 0.14 m from the shoulder
    state.pop("physics")                               # set by named fields (cold solver caches)
    state.update(theta1=1.50, theta2=model.theta2_at_height(1.50, model.params.clearance),
                 mode=Mode.FREE, phase=int(Phase.FREE))
    env.unwrapped.set_state(state)
    traj = _run(env, Mode.LOCOMOTION, (0.0, 0.0), 15)
    d, info = traj[-1]
    assert info["phase"] == "CONTACT"
    off = 2 * math.cos(d["theta1"])                    # foot offset from the shoulder on S1 (l = 1)
    assert abs(off) >= env.unwrapped.params.fold_guard - 0.01
    assert sum(i["slip"] for _, i in traj) < 2e-3


def test_link_masses_keep_massless_model():
    """Contact torques from the massless model explain the physics to a few % of tau_max."""
    model = RobotModel("R1", lm_envs.RobotParams())
    th1 = 0.9
    sc = Scene(model, {"xi": 0.0, "theta1": th1, "theta2": model.s1_theta2(th1)})
    LowLevelController(sc, Mode.LOCOMOTION, Phase.CONTACT).settle()
    sc.set_brakes(False, False)
    # accelerate the base with a known force through the arm and compare
    fx, fy, t1, t2, scale = model.allocate_contact_force(th1, model.s1_theta2(th1), 0.25)
    assert scale == 1.0
    for _ in range(24):
        sc.link1.torque = t1 - t2
        sc.link2.torque = t2
        sc.space.step(model.params.dt)
    acc = sc.base.velocity.x / 0.1
    assert acc == pytest.approx(fx / model.params.m0, rel=0.03)


def test_fast_path_matches_public_pymunk_api():
    """The substep loop calls Chipmunk directly (physics.Fast); same bits as the API."""
    from lm_envs.physics import Fast

    model = RobotModel("R3", lm_envs.RobotParams())
    state = {"xi": 0.1, "alpha": -0.2, "theta1": 1.0, "theta2": model.s1_theta2(1.0),
             "xi_dot": 0.05, "theta1_dot": 0.3}
    a, b = Scene(model, state), Scene(model, state)
    dt = model.params.dt
    for k in range(200):
        t1, t2 = 0.3 * math.sin(0.05 * k), -0.2
        a.link1.torque, a.link2.torque = t1 - t2, t2
        a.space.step(dt)
        Fast.set_torque(b.c_link1, t1 - t2)
        Fast.set_torque(b.c_link2, t2)
        Fast.step(b.c_space, dt)
    assert a.read() == b.read()
    assert Fast.angle(b.c_link1) == b.link1.angle


def test_many_resets_with_aggressive_gc_do_not_abort():
    """Scenes are dismantled before they are dropped (Scene.dispose): Pymunk's
    finalisers, run by the cyclic GC in arbitrary order, must never touch a locked
    space (a Chipmunk abort would kill the process, so run it in a subprocess)."""
    import subprocess
    import sys

    code = ("import gc, gymnasium as gym, lm_envs\n"
            "gc.set_threshold(5, 2, 2)\n"
            "envs = [gym.make(i) for i in lm_envs.ENV_IDS]\n"
            "for k in range(700):\n"
            "    e = envs[k % 3]\n"
            "    e.reset(seed=k)\n"
            "    e.step(e.action_space.sample())\n"
            "    if k % 50 == 0:\n"
            "        e.unwrapped.set_state(e.unwrapped.get_state())\n"
            "print('ok')\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and "ok" in res.stdout, res.stderr[-1500:]


def test_disposed_scene_leaves_nothing_for_pymunks_space_finaliser():
    """After Scene.dispose the C space holds no body (not even Pymunk's static
    body), shape or constraint, so Pymunk's space finaliser runs no Python code
    on a locked space (the path of a Chipmunk abort and of a segfault in training)."""
    from pymunk._chipmunk import ffi, lib

    for robot in ("R1", "R2", "R3"):
        env = gym.make(f"LMRobot-{robot}-v0")
        env.reset(seed=0)
        scene = env.unwrapped._scene
        c_space = scene.space._space
        scene.dispose()
        for each, it in ((lib.cpSpaceEachBody, lib.ext_cpSpaceBodyIteratorFunc),
                         (lib.cpSpaceEachShape, lib.ext_cpSpaceShapeIteratorFunc),
                         (lib.cpSpaceEachConstraint, lib.ext_cpSpaceConstraintIteratorFunc)):
            found: list = []
            each(c_space, it, ffi.new_handle(found))
            assert found == [], (robot, each)
        assert lib.cpBodyGetSpace(scene.space.static_body._body) == ffi.NULL
        env.close()
        env.close()


def test_touchdown_branch_test_matches_its_definition():
    """The controller's trigonometry-free elbow-branch test equals the definition:
    theta2 more than APPROACH_BRANCH_TOL from RobotModel.theta2_at_height(theta1, h)."""
    import math

    from lm_envs import controller as ctl
    from lm_envs.params import RobotParams
    from lm_envs.robot import wrap_angle

    model = RobotModel("R1", RobotParams())
    l = model.params.l
    rng = np.random.default_rng(0)
    checked = 0
    for th1, th12 in rng.uniform([0.05, -math.pi], [math.pi - 0.05, math.pi], size=(20000, 2)):
        h = l * math.sin(th1) + l * math.sin(th12)
        if not -0.5 * l < h <= ctl.APPROACH_HEIGHT:
            continue
        off = abs(wrap_angle((th12 - th1) - model.theta2_at_height(th1, h)))
        if abs(off - ctl.APPROACH_BRANCH_TOL) < 1e-6:
            continue
        fast = ctl.LowLevelController._touchdown_needs_approach(math.cos(th1), math.cos(th12), h)
        assert fast == (off > ctl.APPROACH_BRANCH_TOL), (th1, th12, h)
        checked += 1
    assert checked > 1000
