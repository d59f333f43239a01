"""Contact dynamics along a leaf (paper Sec. 5, corrected): the bounds against an
independent LP and against Pymunk, and the time-optimal strokes."""
import math

import numpy as np
import pytest

from baselines import dynamics as D
from lm_envs import RobotModel, RobotParams
from lm_envs.robot import Mode
from lm_envs.controller import LowLevelController, Phase
from lm_envs.physics import Scene

CASES = [("R1", None), ("R2", None), ("R3", "LOCOMOTION"), ("R3", "MANIPULATION"), ("R3", "LOCO_MANIP")]


def _lp_bounds(p: RobotParams, s: float, mass: float) -> tuple[float, float]:
    """The paper's bounds by scipy's LP over (tau1, tau2): u = (tau1 - 2 tau2) / (m S),
    f_y = tau1 / s >= 0, |f_x| <= mu f_y with f_x = (tau1 - 2 tau2) / S (eq. 92-97)."""
    from scipy.optimize import linprog

    big_s = math.sqrt(4 * p.l * p.l - s * s)
    c = np.array([1.0, -2.0]) / (mass * big_s)
    a = [[-1.0 / s, 0.0], [1 / big_s - p.mu / s, -2 / big_s], [-1 / big_s - p.mu / s, 2 / big_s]]
    box = [(-p.tau_max, p.tau_max)] * 2
    hi = linprog(-c, A_ub=a, b_ub=[0, 0, 0], bounds=box, method="highs")
    lo = linprog(c, A_ub=a, b_ub=[0, 0, 0], bounds=box, method="highs")
    return lo.fun, -hi.fun


def _points(n, seed, p=RobotParams()):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.01, 2 * p.l - 0.01, n) * rng.choice([-1.0, 1.0], n)


@pytest.mark.parametrize("n", [300, pytest.param(10_000, marks=pytest.mark.slow)])
def test_paper_bounds_equal_an_lp_over_the_torques(n):
    """accel_bounds(model="paper") (the ERRATA closed form) == an independent LP, to 1e-9."""
    p = RobotParams()
    for robot, mode in CASES:
        model, md = D.leaf_model(robot, mode)
        mass = model.reduced_mass(md)
        for s in _points(n // len(CASES), hash(robot + str(mode)) % 1000):
            lo, hi = D.accel_bounds(robot, s, mode)
            lp_lo, lp_hi = _lp_bounds(p, s, mass)
            assert lo == pytest.approx(lp_lo, rel=1e-9, abs=1e-12) and hi == pytest.approx(lp_hi, rel=1e-9, abs=1e-12)
            # the exact vertex LP of the module reaches the same bound with torques in the box
            u, tau = D.bound_torques(robot, s, 1.0, mode)
            assert u == pytest.approx(hi, rel=1e-12) and max(abs(t) for t in tau) <= p.tau_max + 1e-12


def test_paper_bounds_use_the_reduced_mass_of_the_mode():
    """R3's LOCO_MANIP moves the slider pair with m_xi m_alpha / (m_xi + m_alpha) (ERRATA)."""
    lm = D.accel_bounds("R3", 0.8, "LOCO_MANIP")[1]
    loco = D.accel_bounds("R3", 0.8, "LOCOMOTION")[1]
    manip = D.accel_bounds("R3", 0.8, "MANIPULATION")[1]
    assert lm == pytest.approx(loco * 8 / (8 / 3)) and manip == pytest.approx(loco * 2)
    assert D.accel_bounds("R1", 0.8)[1] == pytest.approx(D.accel_bounds("R2", 0.8)[1])


def _measured_response(robot, mode, s, sign, hold=9):
    """s'' in Pymunk with the bound torques held from rest for ``hold`` substeps (the
    acceleration of the last one): the foot pressed on its surface, brakes per mode."""
    model, md = D.leaf_model(robot, mode)
    u, tau = D.bound_torques(model, s, sign, md, model="env")
    th1 = math.acos(-s / (2 * model.params.l))
    sc = Scene(model, {"xi": 0.0, "alpha": 0.0, "theta1": th1, "theta2": model.s1_theta2(th1)})
    LowLevelController(sc, md, Phase.CONTACT).settle()
    base_rel, plat_rel = model.released(md)
    sc.set_brakes(model.has_base and not base_rel, model.has_platform and not plat_rel)
    sc.motor1.max_force = sc.motor2.max_force = 0.0

    def s_dot():
        r = sc.read()
        return r["xi_dot"] - r["alpha_dot"]
    for _ in range(hold):
        v = s_dot()
        sc.link1.torque = tau[0] - tau[1]
        sc.link2.torque = tau[1]
        sc.space.step(model.params.dt)
    return u, (s_dot() - v) / model.params.dt


@pytest.mark.parametrize("robot,mode", CASES)
def test_env_bounds_match_the_pymunk_response(robot, mode):
    """model="env" (link masses, rolling disc, the controller's cone margin and
    preload) predicts Pymunk's acceleration under the bound torques within 5 % at 200
    random points, the whole range the contact controller allows, both signs."""
    model, _ = D.leaf_model(robot, mode)
    lo, hi = D.s_limits(model, "env")
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(200):
        s = rng.uniform(lo, hi) * rng.choice([-1.0, 1.0])
        u, measured = _measured_response(robot, mode, s, rng.choice([-1.0, 1.0]))
        errors.append(abs(measured - u) / abs(u))
    assert max(errors) < 0.05, (max(errors), np.median(errors))


def test_env_bounds_are_inside_the_paper_bounds():
    """The controller's 20 % cone margin and the preload only shrink the paper's bounds."""
    for robot, mode in CASES:
        model, _ = D.leaf_model(robot, mode)
        lo, hi = D.s_limits(model, "env")
        for s in np.linspace(lo, hi, 7):
            for x in (s, -s):
                p_lo, p_hi = D.accel_bounds(robot, x, mode)
                e_lo, e_hi = D.accel_bounds(robot, x, mode, model="env")
                assert p_lo < e_lo < 0 < e_hi < p_hi


def test_rest_to_rest_is_bang_bang_and_matches_constant_bound_kinematics():
    """The stroke accelerates at u_max to the switch and brakes at u_min; with the
    profile's own bounds its duration is the phase-plane integral; and on a stroke
    short enough for the bounds to be nearly constant it is the constant-acceleration
    time sqrt(2 L (1/a + 1/b))."""
    pr = D.rest_to_rest("R1", 0.5, 1.8)
    assert pr.s[0] == 0.5 and pr.s[-1] == 1.8 and pr.s_dot[0] == 0.0 and pr.s_dot[-1] == pytest.approx(0.0, abs=1e-9)
    before = pr.s < pr.switch
    assert np.all(pr.u[before] > 0) and np.all(pr.u[~before] < 0)
    ups = np.array([D.accel_bounds("R1", x)[1] for x in pr.s[before]])
    assert np.allclose(pr.u[before], ups)
    assert np.all(np.diff(pr.t) > 0) and pr.duration == pr.t[-1]
    assert np.all(np.abs(pr.s_dot) <= np.minimum(np.abs(pr.accel_curve), np.abs(pr.decel_curve)) + 1e-12)
    short = D.rest_to_rest("R1", 1.20, 1.21)
    a, b = D.accel_bounds("R1", 1.205)[1], -D.accel_bounds("R1", 1.205)[0]
    assert short.duration == pytest.approx(math.sqrt(2 * 0.01 * (1 / a + 1 / b)), rel=1e-3)
    # the torques along the profile stay in the box and realise the applied s''
    model, md = D.leaf_model("R1")
    for i in range(0, len(pr.s), 250):
        dyn = D.paper_dynamics(model, md, float(pr.s[i]))
        assert max(abs(pr.tau[i])) <= 1.0 + 1e-12 and dyn.s_ddot(pr.tau[i]) == pytest.approx(pr.u[i], rel=1e-9)


def test_profile_with_boundary_velocities_and_infeasible_requests():
    full = D.rest_to_rest("R3", -1.7, -0.5, "MANIPULATION")
    moving = D.profile("R3", -1.7, 0.05, -0.5, 0.0, "MANIPULATION")
    assert moving.duration < full.duration and moving.s_dot[0] == pytest.approx(0.05)
    down = D.rest_to_rest("R2", 1.6, 0.4)                 # toward the fold: negative velocities
    assert np.all(down.s_dot <= 0) and down.duration > 0
    with pytest.raises(ValueError, match="cannot stop"):
        D.profile("R1", 0.5, 2.0, 0.6, 0.0)
    with pytest.raises(ValueError, match="reaches only"):
        D.profile("R1", 0.5, 0.0, 0.6, 2.0)


@pytest.mark.parametrize("call,match", [
    (lambda: D.accel_bounds("R1", 0.0), "fold"),
    (lambda: D.accel_bounds("R1", 2.0), "2 l"),
    (lambda: D.accel_bounds("R1", float("nan")), "finite"),
    (lambda: D.accel_bounds("R3", 0.5), "needs a contact mode"),
    (lambda: D.accel_bounds("R1", 0.5, "MANIPULATION"), "not allowed for R1"),
    (lambda: D.accel_bounds("R1", 0.5, "FREE"), "no contact mode"),
    (lambda: D.accel_bounds("R1", 0.2, model="env"), "fold_guard"),
    (lambda: D.accel_bounds("R1", 1.95, model="env"), "edge_guard"),
    (lambda: D.accel_bounds("R1", 0.5, model="exact"), "model='exact'"),
    (lambda: D.rest_to_rest("R1", -0.5, 0.5), "both sides of the fold"),
    (lambda: D.rest_to_rest("R4", 0.5, 1.0), "unknown robot"),
])
def test_bad_input_raises_with_the_valid_range(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_env_model_follows_the_params():
    """Heavier links and a stronger motor move the env bounds the way the physics says."""
    base = D.accel_bounds("R1", 0.9, model="env")[1]
    strong = D.accel_bounds("R1", 0.9, params={"tau_max": 2.0}, model="env")[1]
    assert strong > 2 * base                  # the fixed preload costs a smaller share of a stronger motor
    free = D.accel_bounds("R1", 0.9, params={"preload": 0.0}, model="env")[1]
    strong_free = D.accel_bounds("R1", 0.9, params={"tau_max": 2.0, "preload": 0.0}, model="env")[1]
    assert strong_free == pytest.approx(2 * free, rel=1e-9)   # without it the bound is linear in tau_max
    heavy = D.accel_bounds("R1", 0.9, params={"m0": 4.0}, model="env")[1]
    assert heavy == pytest.approx(base / 2, rel=0.02)
    assert RobotModel("R1", RobotParams()).accel_bounds(0.9, 2.0)[1] > base   # the margin only shrinks


def test_the_sliding_normal_force_predicts_pymunk_lift_offs():
    """R3 on its LOCOMOTION leaf at theta1 = 1.41, one env step of tau = (-0.5, tau2)
    tau_max from rest: where the normal force of a frictionless contact
    (sliding_normal_force) is well positive the foot stays; where it is negative
    Pymunk lifts the foot off, although the bilateral model's f_y stays ~1.6 N (it holds
    the foot down through friction)."""
    import gymnasium as gym
    from lm_envs.observation import decode_observation

    env = gym.make("LMRobot-R3-v0", control="torque")
    model = env.unwrapped.model
    s = model.leaf_s(1.41)
    slide = D.sliding_normal_force(model, Mode.LOCOMOTION, s)
    bilateral = D.env_dynamics(model, Mode.LOCOMOTION, s).fy
    tm = model.params.tau_max
    for tau2, lifts in ((0.0, False), (0.3, False), (0.5, True), (0.7, True)):
        tau = (-0.5 * tm, tau2 * tm)
        f_slide = slide.a[0] * tau[0] + slide.a[1] * tau[1] + slide.c
        assert bilateral.a[0] * tau[0] + bilateral.a[1] * tau[1] + bilateral.c > 1.4
        assert (f_slide < 0.0) == lifts, (tau2, f_slide)
        env.reset(seed=0, options={"start": {"theta1": 1.41, "xi": 0.0, "alpha": 0.0}, "goal": {"xi": 0.5, "alpha": 0.0}})
        obs, *_ = env.unwrapped.step(np.array([-0.5, tau2, -1.0, 1.0], dtype=np.float32))
        height = float(decode_observation(model, obs)["foot_height"])
        assert (height > 1e-3) == lifts, (tau2, height)
