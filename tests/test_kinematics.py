"""The kinematic models and planners against the ERRATA corrections, one by one."""
import math

import numpy as np
import pytest

from baselines.kinematics import StratifiedModel
from baselines.planner import KinematicPlanner, sec_tan_log
from lm_envs import Mode, RobotModel, RobotParams

POINT_FOOT = RobotParams(foot_radius=1e-9)   # the paper's point foot (no rolling)


def fd_bracket(sm, a, b, q, eps=1e-4):
    """[a, b] from the loop (a, b, -a, -b): q moves by eps^2 [a, b] + O(eps^3)."""
    return (sm.loop(a, b, q, eps) - q) / eps ** 2


@pytest.mark.parametrize("th1", [0.5, 1.2, 2.0, 2.7])
def test_brackets_match_loops_and_errata_signs(th1):
    l = 1.0
    r1 = StratifiedModel(RobotModel("R1", POINT_FOOT))
    q = np.array([0.3, th1, -2 * th1])
    br = r1.bracket("contact", "free", q)
    assert np.allclose(br, fd_bracket(r1, "contact", "free", q), atol=1e-3)
    # ERRATA: [b1, b2] = -2 l cos th1 d_xi; the paper's +2 l cos th1 d_xi is [b2, b1]
    assert br[0] == pytest.approx(-2 * l * math.cos(th1))
    r2 = StratifiedModel(RobotModel("R2", POINT_FOOT))
    assert r2.bracket("contact", "free", q)[0] == pytest.approx(+2 * l * math.cos(th1))
    assert np.allclose(r2.bracket("contact", "free", q), fd_bracket(r2, "contact", "free", q), atol=1e-3)
    r3 = StratifiedModel(RobotModel("R3", POINT_FOOT))
    q3 = np.array([0.1, th1, -2 * th1, -0.4])
    b4 = r3.bracket("free", "locomotion", q3)
    b5 = r3.bracket("free", "manipulation", q3)
    assert b4[0] == pytest.approx(2 * l * math.cos(th1)) and b4[3] == 0      # eq. 75 is right
    assert b5[3] == pytest.approx(-2 * l * math.cos(th1)) and b5[0] == 0
    assert np.allclose(r3.bracket("locomotion", "manipulation", q3), b5 - b4)
    for a, b in (("free", "locomotion"), ("free", "manipulation"), ("locomotion", "manipulation")):
        assert np.allclose(r3.bracket(a, b, q3), fd_bracket(r3, a, b, q3), atol=1e-3)


def test_flows_restore_the_factor_l():
    """ERRATA: eq. 53 drops l: the contact flow is xi0 + 2 l (cos th0 - cos(th0 + t))."""
    sm = StratifiedModel(RobotModel("R1", RobotParams(l=0.7, foot_radius=1e-9)))
    q = sm.flow("contact", np.array([0.0, 0.8, -1.6]), 0.5)
    assert q[0] == pytest.approx(2 * 0.7 * (math.cos(0.8) - math.cos(1.3)), abs=1e-8)


def test_h3_keeps_the_F_theta1_i_term():
    """ERRATA: h3(1) = d/(2 l dth) [F(th_f) - F(th_i)] (the paper drops F(th_i))."""
    d, l = 0.7, 1.0
    for th_i, th_f in ((0.4, 1.1), (1.1, 0.4), (2.0, 2.6)):
        dth = th_f - th_i
        # h3 = int_0^1 v3 dt with v3 = d / (2 l cos(th_i + dth t)) (b3 = [b2, b1])
        t = np.linspace(0, 1, 200001)
        numeric = np.trapezoid(d / (2 * l * np.cos(th_i + dth * t)), t)
        corrected = d / (2 * l * dth) * (sec_tan_log(th_f) - sec_tan_log(th_i))
        paper = d / (2 * l * dth) * sec_tan_log(th_f)
        assert corrected == pytest.approx(numeric, rel=1e-6)
        assert abs(paper - numeric) > 0.05
    # dth < 0: the paper's h3 even has the wrong sign
    th_i, th_f = 1.1, 0.4
    numeric = d / (2 * l * (th_f - th_i)) * (sec_tan_log(th_f) - sec_tan_log(th_i))
    paper = d / (2 * l * (th_f - th_i)) * sec_tan_log(th_f)
    assert numeric > 0 > paper
    # d theta1 = 0: h3 = d / (2 l cos th1) (eq. 49 drops the cos): a free-first loop of
    # eps = sqrt(h3) moves xi by d to second order; eq. 49's h3 misses by cos th1
    sm = StratifiedModel(RobotModel("R1", POINT_FOOT))
    th, small = 0.9, 1e-4
    q = np.array([0.0, th, -2 * th])
    moved = sm.loop("free", "contact", q, math.sqrt(small / (2 * l * math.cos(th))))[0]
    assert moved == pytest.approx(small, rel=0.03)
    moved_paper = sm.loop("free", "contact", q, math.sqrt(small / (2 * l)))[0]
    assert moved_paper == pytest.approx(small * math.cos(th), rel=0.03)


@pytest.mark.parametrize("th", [0.6, 1.0, 2.2])
def test_loop_direction_rule(th):
    """Free-first moves delta by +8 l sin^2(eps/2) cos(th + eps), contact-first by the
    negative; eq. 52 (contact-first for d_xi >= 0) moves R1 backwards when th < pi/2."""
    sm = StratifiedModel(RobotModel("R1", POINT_FOOT))
    q = np.array([0.0, th, -2 * th])
    eps = 0.3
    free_first = sm.loop("free", "contact", q, eps)[0]
    contact_first = sm.loop("contact", "free", q, eps)[0]
    assert free_first == pytest.approx(8 * math.sin(eps / 2) ** 2 * math.cos(th + eps))
    assert contact_first == pytest.approx(-free_first)
    down = sm.loop("free", "contact", q, -eps)[0]          # downward excursion
    assert down == pytest.approx(8 * math.sin(eps / 2) ** 2 * math.cos(th - eps))
    # the paper's order for a positive goal
    if th + eps < math.pi / 2:
        assert contact_first < 0


def test_paper_rule_diverges_corrected_converges():
    """ERRATA: iterating eq. 52/55 as printed diverges for R1; the corrected rule converges."""
    model = RobotModel("R1", POINT_FOOT)
    sm = StratifiedModel(model)
    q = np.array([0.0, 1.0, -2.0])
    goal = 0.05
    errs = []
    for _ in range(5):                                     # the paper: eps = sqrt(d/(2l)), contact-first if d >= 0
        d = goal - q[0]
        eps = math.sqrt(abs(d) / 2.0)
        q = sm.loop("contact", "free", q, eps) if d >= 0 else sm.loop("free", "contact", q, eps)
        errs.append(abs(goal - q[0]))
    assert errs[-1] > errs[0] > 0.05
    planner = KinematicPlanner(model, "bracket", "exact")
    s = {"xi": 0.0, "theta1": 1.0}
    s = planner.simulate(s, planner.plan(s, {"xi": goal}))
    assert abs(s["xi"] - goal) < 1e-9


def test_r3_sign_test_uses_h4_h5():
    """ERRATA: R3's loops are right when the sign test uses h5 = -d_alpha/(2 l cos th1),
    not d_alpha: for d_alpha > 0 at th1 < pi/2 the manipulation loop is contact-first."""
    model = RobotModel("R3", POINT_FOOT)
    sm = StratifiedModel(model)
    planner = KinematicPlanner(model, "bracket", "exact")
    state = {"xi": 0.0, "alpha": 0.0, "theta1": 1.0}
    plan = planner.plan(state, {"xi": 0.0, "alpha": 0.2})
    manip = [p for p in plan.primitives if p.mode != Mode.FREE]
    first_leg = plan.primitives[1] if plan.primitives[0].mode == Mode.FREE else plan.primitives[0]
    assert all(p.mode == Mode.MANIPULATION for p in manip)
    assert first_leg.mode == Mode.MANIPULATION          # contact-first, as h5 < 0 says
    end = planner.simulate(state, plan)
    assert end["alpha"] == pytest.approx(0.2, abs=1e-9) and end["xi"] == pytest.approx(0.0, abs=1e-12)
    # the sign test on d_alpha (free-first for d_alpha > 0) moves alpha the wrong way
    q = np.array([0.0, 1.0, -2.0, 0.0])
    assert sm.loop("free", "manipulation", q, 0.2)[3] < 0


@pytest.mark.parametrize("robot", ["R1", "R2", "R3"])
@pytest.mark.parametrize("method", ["stroke", "bracket"])
def test_exact_kinematic_bvp(robot, method):
    """plan -> simulate -> re-plan reaches random goals to 1e-9 (theta1 free)."""
    model = RobotModel(robot, RobotParams())
    planner = KinematicPlanner(model, method)
    rng = np.random.default_rng(5)
    for _ in range(100):
        s = {"xi": rng.uniform(-1, 1), "alpha": rng.uniform(-1, 1), "theta1": rng.uniform(0.4, math.pi - 0.4)}
        goal = {k: s[k] + rng.choice([-1, 1]) * rng.uniform(0.05, 3.0) for k in model.sliders}
        for _ in range(3):
            plan = planner.plan(s, goal)
            s = planner.simulate(s, plan)
            if max(abs(s[k] - goal[k]) for k in model.sliders) < 1e-9:
                break
        assert max(abs(s[k] - goal[k]) for k in model.sliders) < 1e-9
        # contact never crosses the fold nor leaves [THETA_MIN, pi - THETA_MIN]
        th = s["theta1"]
        assert planner.side_of(th) is not None


def test_philip_hall_iteration_is_superlinear():
    model = RobotModel("R1", RobotParams())
    planner = KinematicPlanner(model, "bracket", "philip_hall")
    rng = np.random.default_rng(1)
    orders = []
    for _ in range(20):
        s = {"xi": 0.0, "theta1": rng.uniform(0.5, 2.6)}
        goal = {"xi": rng.choice([-1, 1]) * rng.uniform(0.05, 0.5)}
        errs = []
        for _ in range(12):
            s = planner.simulate(s, planner.plan(s, goal))
            errs.append(abs(s["xi"] - goal["xi"]))
            if errs[-1] < 1e-12:
                break
        assert errs[-1] < 1e-9
        tail = [e for e in errs if 1e-11 < e < 1e-2]
        orders += [math.log(b) / math.log(a) for a, b in zip(tail, tail[1:])]
    assert np.median(orders) > 1.2, f"convergence order {np.median(orders):.2f}"


def test_corrected_free_space():
    """ERRATA eq. 2/5: C_free = {0 < th1 < pi, 0 < 2 th1 + th2 < 2 pi}."""
    m = RobotModel("R1", RobotParams())
    assert not m.in_free_space(0.9 * math.pi, 0.5 * math.pi)      # eq. 5 admits it: foot below
    assert m.foot_height(0.9 * math.pi, 0.5 * math.pi) < 0
    assert m.in_free_space(2.0, 0.5)                               # eq. 2 rejects it: foot above, behind
    assert m.foot_height(2.0, 0.5) > 0 and 2 * 2.0 + 0.5 > math.pi
    rng = np.random.default_rng(0)
    for th1, th2 in zip(rng.uniform(0.01, math.pi - 0.01, 2000), rng.uniform(-math.pi, math.pi, 2000)):
        assert m.in_free_space(th1, th2) == (m.foot_height(th1, th2) > 0)


def test_contact_forces_keep_l():
    """ERRATA eq. 91: f_x (s1 + s12) - f_y (c1 + c12) = tau1 / l (no stray l); eq. 92/94
    right: f_x = (tau1 - 2 tau2)/sqrt(4 l^2 - xi^2), f_y = tau1 / xi (contact at x = 0)."""
    for l in (0.5, 2.0):
        m = RobotModel("R1", RobotParams(l=l))
        for th1 in (0.7, 1.2, 2.3):
            xi = -2 * l * math.cos(th1)
            fx, fy = 0.3, 0.8
            t1, t2 = m.contact_torques(th1, m.s1_theta2(th1), fx, fy)
            assert (t1 - 2 * t2) / math.sqrt(4 * l * l - xi * xi) == pytest.approx(fx)
            assert t1 / xi == pytest.approx(fy)


def test_accel_bounds_match_lp():
    """ERRATA Sec. 5 closed forms == an LP over (tau1, tau2) on the torque cone."""
    from scipy.optimize import linprog

    p = RobotParams()
    m = RobotModel("R1", p)
    l, mu, tmax, m0 = p.l, p.mu, p.tau_max, p.m0
    for s in (-1.7, -0.9, -0.3, 0.2, 0.8, 1.5, 1.9):
        S = math.sqrt(4 * l * l - s * s)
        c = np.array([1.0, -2.0]) / (m0 * S)        # u = (tau1 - 2 tau2) / (m0 S)
        # f_y = tau1 / s >= 0 ; |f_x| <= mu f_y with f_x = (tau1 - 2 tau2) / S
        A = [[-1.0 / s, 0.0], [1 / S - mu / s, -2 / S], [-1 / S - mu / s, 2 / S]]
        res_max = linprog(-c, A_ub=A, b_ub=[0, 0, 0], bounds=[(-tmax, tmax)] * 2)
        res_min = linprog(c, A_ub=A, b_ub=[0, 0, 0], bounds=[(-tmax, tmax)] * 2)
        umin, umax = m.accel_bounds(s, m0)
        assert umax == pytest.approx(-res_max.fun, rel=1e-6)
        assert umin == pytest.approx(res_min.fun, rel=1e-6)


def test_r3_reduced_mass():
    """ERRATA eq. 103-104: m_red = m_xi m_alpha / (m_xi + m_alpha) = 8/3, not 2."""
    m = RobotModel("R3", RobotParams())
    assert m.reduced_mass(Mode.LOCO_MANIP) == pytest.approx(8 / 3)
    assert m.split(Mode.LOCO_MANIP) == pytest.approx((4 / 12, -8 / 12))
    assert m.reduced_mass(Mode.LOCOMOTION) == 8 and m.reduced_mass(Mode.MANIPULATION) == 4


@pytest.mark.parametrize("robot", ["R1", "R3"])
def test_plan_controls_drive_the_flows(robot):
    """A plan in the paper's notation (mode, u1 = +-1, duration), run through the exact
    flows of the stratified model, lands where KinematicPlanner.simulate says."""
    model = RobotModel(robot, RobotParams())
    sm = StratifiedModel(model)
    names = {Mode.FREE: "free", Mode.LOCOMOTION: "locomotion" if robot == "R3" else "contact",
             Mode.MANIPULATION: "manipulation"}
    for method in ("stroke", "bracket"):
        planner = KinematicPlanner(model, method)
        s = {"xi": 0.2, "alpha": -0.3, "theta1": 2.0}
        goal = {k: s[k] + 1.3 for k in model.sliders}
        plan = planner.plan(s, goal)
        q = np.array([0.2, 2.0, -4.0, -0.3])[: sm.dim] if robot == "R3" else np.array([0.2, 2.0, -4.0])
        for mode, u1, duration in plan.controls(s["theta1"]):
            assert u1 in (-1.0, 1.0) and duration >= 0
            q = sm.flow(names[mode], q, u1 * duration)
        end = planner.simulate(s, plan)
        assert q[0] == pytest.approx(end["xi"], abs=1e-12)
        assert q[1] == pytest.approx(end["theta1"], abs=1e-12)
        if robot == "R3":
            assert q[3] == pytest.approx(end["alpha"], abs=1e-12)
        assert max(abs(end[k] - goal[k]) for k in model.sliders) < 1e-9
