"""The dynamic (torque-level) oracle: its pieces against the physics and the bounds
model, single strokes against rest_to_rest, and seeded episodes on every robot."""

import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401
from baselines import DynamicOracle, make_oracle, oracle_env_kwargs
from baselines import dynamic as DY
from baselines.dynamic import config as C
from baselines.dynamics import arm_terms, env_dynamics, extreme
from lm_envs import RobotModel, RobotParams
from lm_envs.observation import decode_observation
from lm_envs.robot import Mode

STROKES = [("R1", "LOCOMOTION"), ("R2", "MANIPULATION"), ("R3", "LOCOMOTION"), ("R3", "MANIPULATION"),
           ("R3", "LOCO_MANIP")]


def _fields(model, obs):
    return {k: float(v) for k, v in decode_observation(model, obs).items()}


def test_arm_terms_equal_the_jacobian_model():
    """The closed-form arm (arm_terms, the swing's model) is the links' mass matrix
    built from their Jacobians (arm_mass_matrix, the one env_dynamics uses), and its
    bias is the time derivative of that matrix's momentum (finite differences) plus the
    links' weight: one arm model."""
    from baselines.dynamics import arm_mass_matrix

    model = RobotModel("R1", RobotParams(gravity=9.81))
    rng = np.random.default_rng(0)
    for th1, th2, w1, w2 in rng.uniform(-3, 3, (20, 4)):
        m11, m12, m22, h1, h2 = arm_terms(model, th1, th2, w1, w2)
        big_m = arm_mass_matrix(model, th1, th2)[2:, 2:]
        assert np.allclose([[m11, m12], [m12, m22]], big_m, rtol=1e-12, atol=1e-15)
        # Lagrange: h = M' q' - dT/dq + G, by finite differences of the mass matrix
        q, qd, eps = np.array([th1, th2]), np.array([w1, w2]), 1e-6
        dm = [(arm_mass_matrix(model, *(q + eps * e))[2:, 2:] - arm_mass_matrix(model, *(q - eps * e))[2:, 2:])
              / (2 * eps) for e in np.eye(2)]
        mdot = dm[0] * w1 + dm[1] * w2
        dtdq = np.array([0.5 * qd @ dm[i] @ qd for i in range(2)])
        p = model.params

        def potential(a: float, b: float) -> float:      # the links' centres at mid-length
            return p.link_mass * p.gravity * (0.5 * p.l * np.sin(a) + p.l * np.sin(a) + 0.5 * p.l * np.sin(a + b))

        grav = np.array([(potential(th1 + eps, th2) - potential(th1 - eps, th2)) / (2 * eps),
                         (potential(th1, th2 + eps) - potential(th1, th2 - eps)) / (2 * eps)])
        assert np.allclose([h1, h2], mdot @ qd - dtdq + grav, rtol=1e-6, atol=1e-8)


def test_arm_prediction_matches_pymunk_in_free_flight():
    """predict_arm (the swing tracker's model) against Pymunk: one env step of constant
    torques on a lifted R1 arm, base braked: within 5 % of each coordinate's change."""
    env = gym.make("LMRobot-R1-v0", control="torque")
    model = env.unwrapped.model
    obs, _ = env.reset(seed=1, options={"start": {"theta1": 1.0, "xi": 0.0}})
    for _ in range(3):                                  # lift the foot off the surface
        obs, *_ = env.step(np.array([0.15, 0.05], dtype=np.float32))
    rng = np.random.default_rng(0)
    for _ in range(4):
        f = _fields(model, obs)
        assert f["foot_height"] > 0.01
        tau = rng.uniform(-0.05, 0.05, 2)
        pred = DY.predict_arm(model, (f["theta1"], f["theta2"], f["theta1_dot"], f["theta2_dot"]), tuple(tau),
                              model.params.control_dt, 20)
        obs, *_ = env.step(tau.astype(np.float32))
        g = _fields(model, obs)
        real = np.array([g["theta1"], g["theta2"], g["theta1_dot"], g["theta2_dot"]])
        start = np.array([f["theta1"], f["theta2"], f["theta1_dot"], f["theta2_dot"]])
        # within 5 % of the step's change of each coordinate, plus 3e-3 (rad, rad/s)
        assert np.all(np.abs(np.array(pred) - real) <= 0.05 * np.abs(real - start) + 3e-3), (pred, real, start)


@pytest.mark.parametrize("robot,mode", STROKES)
def test_leaf_torques_realise_the_asked_acceleration_inside_the_cone(robot, mode):
    """LeafTable.torques: s'' = u exactly (inside the bounds), the torque box, and the
    contact force inside the controller's cone with at least the asked slack."""
    model = RobotModel(robot, RobotParams())
    md = model.check_mode(mode)
    table = DY.LeafTable(model, md)
    rng = np.random.default_rng(1)
    for s in np.concatenate([rng.uniform(table.lo, table.hi, 20), -rng.uniform(table.lo, table.hi, 20)]):
        dyn = env_dynamics(model, md, float(s))
        u_lo, u_hi = extreme(dyn, -1.0)[0], extreme(dyn, 1.0)[0]
        for u in np.linspace(0.95 * u_lo, 0.95 * u_hi, 7):
            t1, t2, u_used = table.torques(float(s), float(u))
            assert abs(t1) <= model.params.tau_max + 1e-12 and abs(t2) <= model.params.tau_max + 1e-12
            assert dyn.s_ddot((t1, t2)) == pytest.approx(u_used, rel=2e-3, abs=2e-4)
            fx, fy = dyn.fx((t1, t2)), dyn.fy((t1, t2))
            assert fy - dyn.preload - abs(fx) / dyn.mu_eff >= -2e-3


def _stroke_start(robot: str, mode: Mode, th_a: float, th_b: float):
    """A control="torque" env at rest at theta1 = th_a and an executor whose last
    segment is the contact stroke to th_b (fly_stroke's set-up)."""
    env = gym.make(f"LMRobot-{robot}-v0", control="torque")
    model = env.unwrapped.model
    d = model.delta_change(th_a, th_b)
    split = dict(zip(("xi", "alpha"), model.split(mode)))
    goal = {k: split[k] * d for k in model.sliders}
    obs, _ = env.reset(seed=0, options={"start": {"theta1": th_a, **{k: 0.0 for k in model.sliders}}, "goal": goal})
    ex = DY.DynamicExecutor(DY.DynamicPlanner(model), 0.0)
    f = _fields(model, obs)
    ex.begin(f, DY.Stroke(mode, th_a, th_b, d, 0.0, False), final=True)
    return env.unwrapped, model, ex, f


@pytest.mark.parametrize("th1", [0.6, 1.0, 2.4])
def test_the_stop_after_a_lift_off_holds_the_foot_up(th1):
    """A brake-ended stroke's lift-off (LIFT_UP) throws the foot up at ~0.8 m/s; the
    executor's two stop steps (foot_step_torques on the predicted arm motion) bring it
    to STOP_HEIGHT within 2 mm, slower than 5 cm/s, never below half of it."""
    env = gym.make("LMRobot-R1-v0", control="torque")
    model = env.unwrapped.model
    obs, _ = env.reset(seed=1, options={"start": {"theta1": th1, "xi": 0.0}})
    ex = DY.DynamicExecutor(DY.DynamicPlanner(model), 0.0)
    obs, *_ = env.step(ex._action(*ex._lift_torques(_fields(model, obs), C.LIFT_UP), None))
    heights = []
    for _ in range(C.STOP_STEPS):
        obs, *_ = env.step(ex._stop(_fields(model, obs)))
        heights.append(_fields(model, obs)["foot_height"])
    f = _fields(model, obs)
    jy1, jy2 = model.jacobian(f["theta1"], f["theta2"])[2:]
    assert abs(heights[-1] - C.STOP_HEIGHT) < 2e-3, heights
    assert min(heights) > 0.5 * C.STOP_HEIGHT, heights
    assert abs(jy1 * f["theta1_dot"] + jy2 * f["theta2_dot"]) < 0.05


@pytest.mark.parametrize("robot,mode", [("R1", Mode.LOCOMOTION), ("R2", Mode.MANIPULATION)])
def test_a_stroke_spends_its_penetration_as_predicted(robot, mode):
    """penetration_drift (the chord drift of the foot, Chipmunk integrating link 2 about
    its centre) against Pymunk: in a stroke's acceleration the observed foot height
    rises by 0.75-1.15 x the prediction every step (measured 0.83-0.91)."""
    env, model, ex, f = _stroke_start(robot, mode, 0.45, 1.25)
    ratios = []
    for _ in range(40):
        obs, *_ = env.step(ex.act(f))
        g = _fields(model, obs)
        pred = DY.penetration_drift(model, 0.5 * (f["theta1"] + g["theta1"]), 0.5 * (f["theta1_dot"] + g["theta1_dot"]))
        if pred > 1e-6 and g["contact"] > 0.5 and g["foot_height"] < 0.0:
            ratios.append((g["foot_height"] - f["foot_height"]) / pred)
        f = g
    assert len(ratios) >= 20
    assert 0.75 <= min(ratios) and max(ratios) <= 1.15, ratios


@pytest.mark.parametrize("share,slips", [(None, 0), (1.0, 1)])
def test_refill_steps_keep_the_contact_loss_of_a_long_stroke_harmless(share, slips):
    """A long R1 stroke spends the penetration the reset gives (0.1 mm, the collision
    slop); where it ends the contact is gone for a substep. Flown at REFILL_SHARE of its
    s'' there, that loss slides the foot < 1 mm and refills (no slip event); at the
    full s'' (share 1) it is a slip event."""
    config = DY.DynamicConfig() if share is None else DY.DynamicConfig(refill_share=share)
    env = gym.make("LMRobot-R1-v0", control="torque")
    run = DY.fly_stroke(env, Mode.LOCOMOTION, 0.45, 1.25, brake_end=True, config=config)
    assert run.slip_events == slips, run


@pytest.mark.parametrize("robot,mode", STROKES)
def test_a_brake_ended_stroke_stops_where_planned(robot, mode):
    """A brake-ended stroke in Pymunk: the lift-off and the brakes stop delta within
    1 cm of the stroke's end, the sliders come to rest (< 1 cm/s), and it takes at most
    1.2 x the planner's estimate (measured 0.99-1.17 x)."""
    env = gym.make(f"LMRobot-{robot}-v0", control="torque")
    for th_a, th_b in ((0.45, 1.25), (2.75, 1.85)):
        run = DY.fly_stroke(env, mode, th_a, th_b, brake_end=True)
        assert run.stop_error < 0.01, run
        assert run.duration <= 1.2 * run.planned, run
        assert run.slip_events == 0, run


@pytest.mark.parametrize("robot,mode", STROKES)
def test_a_stroke_in_pymunk_takes_its_time_optimal_duration(robot, mode):
    """Issue acceptance: one stroke flown under the oracle's torques, without a slip
    event, ends slower than 1 cm/s, within 10 % of rest_to_rest(model="env").duration
    (measured 1-5 %). The long strokes' time-optimal profiles spend more penetration
    than the reset gives (the collision slop; LeafTable.stroke_drift) and are flown
    through refill steps, whose braking reserve (REFILL_LEAD) keeps them from
    overshooting the end."""
    from lm_envs.physics import COLLISION_SLOP

    env = gym.make(f"LMRobot-{robot}-v0", control="torque")
    model = env.unwrapped.model
    table = DY.DynamicPlanner(model).tables[model.check_mode(mode)]
    drifts = []
    for th_a, th_b in ((0.45, 1.25), (2.75, 1.85), (0.8, 1.3), (2.5, 1.9)):
        run = DY.fly_stroke(env, mode, th_a, th_b)
        drifts.append(table.stroke_drift(model.leaf_s(th_a), 0.0, model.leaf_s(th_b)))
        assert run.duration <= 1.10 * run.planned, run
        assert run.duration >= 0.97 * run.planned, run             # no faster than the bound allows
        assert run.final_speed < 0.01
        assert run.slip_events == 0, run
    assert min(drifts) < COLLISION_SLOP
    if robot != "R3" or mode == Mode.LOCO_MANIP:                    # the light sliders' long strokes refill
        assert max(drifts) > COLLISION_SLOP


@pytest.mark.parametrize("floor", ["rate", "flat"])
def test_a_slow_stroke_on_a_shallow_contact_refills_briefly(floor):
    """R1 reset(seed=6): the stroke after the first swing starts on ~10 um of
    penetration and slowly (the drift ~0.1 um a step). The refill floor scales with the
    link rate (REFILL_FLOOR_RATE): 6 refill steps at a fifth of the force; a flat 8 um
    floor flew 26, and the episode took 6.3 s instead of its 4.4 s plan."""
    flat = DY.DynamicConfig(refill_floor_low=C.REFILL_FLOOR, refill_floor=0.0)
    env = gym.make("LMRobot-R1-v0", control="torque")
    oracle = make_oracle(env, "dynamic", config=flat if floor == "flat" else None)
    obs, _ = env.reset(seed=6)
    for k in range(env.spec.max_episode_steps):
        obs, _, term, trunc, info = env.step(oracle.predict(obs)[0])
        assert not info["slip_event"]
        if term or trunc:
            break
    assert term
    refills = oracle.reports[0].refills
    assert (refills <= 8) if floor == "rate" else (refills >= 20), refills


@pytest.mark.parametrize("robot,mode,th_a,th_b", [("R1", Mode.LOCOMOTION, 0.45, 1.25),
                                                 ("R2", Mode.MANIPULATION, 0.45, 1.25),
                                                 ("R3", Mode.LOCO_MANIP, 2.75, 1.85)])
def test_a_refill_in_the_braking_does_not_overshoot(robot, mode, th_a, th_b):
    """The long strokes whose refill steps fall in their braking: with the reserve
    (REFILL_LEAD) within 6 % of rest_to_rest (measured 3-5 %); without it the refills
    leave them above the braking curve, they overshoot their end and come back, three
    steps later (measured 7-10 %)."""
    env = gym.make(f"LMRobot-{robot}-v0", control="torque")
    with_lead = DY.fly_stroke(env, mode, th_a, th_b)
    without = DY.fly_stroke(env, mode, th_a, th_b, config=DY.DynamicConfig(refill_lead=0))
    assert with_lead.duration <= 1.06 * with_lead.planned, with_lead
    assert with_lead.duration <= without.duration - 0.25, (with_lead, without)
    assert with_lead.slip_events == 0


def test_dynamic_config_is_validated_and_only_the_dynamic_oracle_takes_one():
    with pytest.raises(ValueError, match="refill_share"):
        DY.DynamicConfig(refill_share=0.0)
    with pytest.raises(ValueError, match="refill_lead"):
        DY.DynamicConfig(refill_lead=-1)
    with pytest.raises(ValueError, match="dynamic oracle"):
        make_oracle("LMRobot-R1-v0", "stroke", config=DY.DynamicConfig())


def test_planner_uses_loco_manip_where_it_pays():
    """R3 with a goal along LOCO_MANIP's split (xi and alpha in the ratio of the
    momentum split) plans one LOCO_MANIP stroke, no other mode."""
    model = RobotModel("R3", RobotParams())
    dx, da = model.split(Mode.LOCO_MANIP)
    plan = DY.DynamicPlanner(model).plan(0.5, {"xi": 0.6 * dx, "alpha": 0.6 * da})
    strokes = [s for s in plan.segments if isinstance(s, DY.Stroke)]
    assert [s.mode for s in strokes] == [Mode.LOCO_MANIP]
    assert sum(s.d_delta for s in strokes) == pytest.approx(0.6)


def test_planner_leaves_an_error_inside_the_hold_tolerance():
    """R3, xi 6 mm and alpha 0.4 m off: holding within 8 mm, one MANIPULATION piece
    (xi left where it is) is faster than correcting xi with a second mode; without a
    hold tolerance both sliders are corrected."""
    model = RobotModel("R3", RobotParams())
    pl = DY.DynamicPlanner(model)
    errors = {"xi": -0.006, "alpha": -0.4}
    held = pl.plan(1.7, errors, hold=0.008)
    exact = pl.plan(1.7, errors)
    modes = lambda plan: {s.mode for s in plan.segments if isinstance(s, DY.Stroke)}
    assert modes(held) == {Mode.MANIPULATION}
    assert len(modes(exact)) == 2
    assert held.duration < exact.duration
    assert pl.plan(1.7, {"xi": -0.012, "alpha": -0.4}, hold=0.008).duration == pytest.approx(
        pl.plan(1.7, {"xi": -0.012, "alpha": -0.4}).duration)        # 12 mm: outside the hold, corrected


def test_planner_chooses_the_faster_of_a_direct_stroke_and_a_swing():
    """The plan is never slower than either a brake-ended stroke from where the foot
    stands or a swing to the best placed one; from next to the fold a short stroke
    needs no swing."""
    model = RobotModel("R1", RobotParams())
    pl = DY.DynamicPlanner(model)
    for th, d in ((1.1, 0.3), (0.6, 0.3), (0.5, 0.9), (1.2, -0.4)):
        plan = pl.plan(th, {"xi": d})
        th_b = pl.kin.U_inv(pl.kin.U(th) + d, *pl.sides[0])
        direct = pl.stroke_time(Mode.LOCOMOTION, th, th_b, brake_end=True)
        th_a, _, placed = pl.best_stroke(Mode.LOCOMOTION, 0, d)
        assert plan.duration <= min(direct, pl.swing_time(th, th_a) + placed) + 1e-9
        assert sum(s.d_delta for s in plan.segments if isinstance(s, DY.Stroke)) == pytest.approx(d)
        assert all(s.brake_end for s in plan.segments if isinstance(s, DY.Stroke))
    assert pl.plan(1.1, {"xi": 0.3}).swings == 0


def test_brake_ended_strokes_are_faster_than_rest_to_rest():
    """A lift-off onto the brakes replaces the braking half of a stroke: R1's 1 m stroke
    toward the fold takes 0.87 of its rest-to-rest time (lift-off and stop included); without the stabiliser (R1, R2)
    there is no brake to end on."""
    model = RobotModel("R1", RobotParams())
    pl = DY.DynamicPlanner(model)
    th_a = 0.7
    th_b = pl.kin.U_inv(pl.kin.U(th_a) + 1.0, *pl.sides[0])
    ratio = pl.stroke_time(Mode.LOCOMOTION, th_a, th_b, True) / pl.stroke_time(Mode.LOCOMOTION, th_a, th_b)
    assert 0.7 < ratio < 0.95
    assert DY.travel_of(RobotModel("R1", RobotParams(stabiliser=False)), Mode.LOCOMOTION) is None
    assert DY.travel_of(RobotModel("R3", RobotParams(stabiliser=False)), Mode.LOCO_MANIP) is not None


def test_a_lift_off_between_two_steps_reach_takes_the_closer_stop():
    """R1 at 0.36 m/s: the end lies 1 mm past what one more step at full s'' and a
    lift-off reach, and two steps overshoot it even braking. Accelerating one more step
    stops 1 mm short; lifting off now would stop ~4 cm short (a swing and a correction
    stroke: R1 reset(seed=20) 3.1 -> 1.5 s)."""
    model = RobotModel("R1", RobotParams())
    pl = DY.DynamicPlanner(model)
    control = DY.StrokeControl(pl.tables[Mode.LOCOMOTION], model.params.control_dt)
    travel = pl.travels[Mode.LOCOMOTION]
    T, s, v = control.dt, -0.62, 0.355
    a = control.table.bounds(control.table.clamp(s + 0.5 * v * T))[1]
    rem = v * T + 0.5 * a * T * T + travel.distance(v + a * T) + 0.001
    b = -control.table.bounds(s)[0]
    assert 2 * v * T - 2 * b * T * T + travel.distance(v - 2 * b * T) > rem      # two steps: too fast
    assert travel.distance(v) < rem - 0.03                                        # lifting now: 3+ cm short
    u, lift = DY.lift_control(control, s, v, s + rem, travel)
    assert not lift and u == pytest.approx(a)
    u, lift = DY.lift_control(control, s + v * T + 0.5 * a * T * T, v + a * T, s + rem, travel)
    assert lift                                                                   # the next step lifts off


def test_stroke_torques_hold_the_foot_down_without_friction_where_the_cone_allows():
    """At mu = 0.8 the smallest cone-slack torques of R3's first LOCOMOTION step next
    to the fold (theta1 = 1.41) hold the foot down only through friction (the sliding
    normal force < 0: Pymunk lifted the foot ~3 cm, 29 slip events in 20 episodes);
    LeafTable.torques moves them along the same s'' until it is SLIDE_HOLD, inside the
    cone. A single stroke from there: no slip event (2 before)."""
    model = RobotModel("R3", RobotParams(mu=0.8))
    table = DY.DynamicPlanner(model).tables[Mode.LOCOMOTION]
    s = model.leaf_s(1.41)
    row = table._row(s)
    u = 0.5 * table.bounds(s)[0]
    t1, t2, u_out = table.torques(s, u)
    assert u_out == pytest.approx(u)
    assert row[0] * t1 + row[1] * t2 + row[2] == pytest.approx(u, abs=1e-9)
    assert row[11] * t1 + row[12] * t2 + row[13] >= C.SLIDE_HOLD - 1e-9
    fx, fy = row[3] * t1 + row[4] * t2 + row[5], row[6] * t1 + row[7] * t2 + row[8]
    assert fy - table.preload - abs(fx) / table.mu_eff >= -1e-9
    env = gym.make("LMRobot-R3-v0", control="torque", params=RobotParams(mu=0.8))
    assert DY.fly_stroke(env, Mode.LOCOMOTION, 1.41, 1.0, brake_end=True).slip_events == 0


def test_travel_coasts_only_where_the_brakes_can_stay_off():
    """R3 sets its own brakes on frictionless grooves: its sliders can coast after a
    lift-off; R1/R2's stabiliser brakes as the foot leaves. The coast adds w T per step,
    and a coasting slider brakes at the step whose stop lands closer to its end."""
    r1 = DY.travel_of(RobotModel("R1", RobotParams()), Mode.LOCOMOTION)
    tr = DY.travel_of(RobotModel("R3", RobotParams()), Mode.LOCOMOTION)
    assert tr.coasts and not r1.coasts
    w = 0.4
    assert tr.distance(w, 3) - tr.distance(w) == pytest.approx(3 * tr.step * w)
    assert tr.time(w, 3) - tr.time(w) == pytest.approx(3 * tr.step)
    stop = tr.k_brake * w * w
    assert tr.brake_now(stop + 0.4 * tr.step * w, w)         # braking now misses by 0.4 w T, later by 0.6
    assert not tr.brake_now(stop + 0.6 * tr.step * w, w)


def test_planner_coasts_past_the_leaf_instead_of_a_second_stroke():
    """R3, a 2 m LOCOMOTION goal: one stroke that lifts off at its side's end and coasts
    the rest, no swing between strokes; without coasting the plan needs a second
    stroke and a swing and takes longer."""
    import dataclasses

    model = RobotModel("R3", RobotParams())
    pl = DY.DynamicPlanner(model)
    plan = pl.plan(0.5, {"xi": 2.0, "alpha": 0.0})
    strokes = [s for s in plan.segments if isinstance(s, DY.Stroke)]
    assert len(strokes) == 1 and strokes[0].coast > 0.3 and plan.swings <= 1
    assert strokes[0].d_delta == pytest.approx(2.0)
    stiff = DY.DynamicPlanner(model)
    stiff.travels = {m: dataclasses.replace(tr, coasts=False) for m, tr in stiff.travels.items()}
    no_coast = stiff.plan(0.5, {"xi": 2.0, "alpha": 0.0})
    assert sum(isinstance(s, DY.Stroke) for s in no_coast.segments) >= 2
    assert plan.duration < 0.9 * no_coast.duration


@pytest.mark.parametrize("mode", ["LOCOMOTION", "MANIPULATION", "LOCO_MANIP"])
def test_a_coasting_stroke_stops_where_planned(mode):
    """A brake-ended R3 stroke whose goal lies 0.3 m past its leaf: it lifts off before
    the side's end, the sliders coast with the foot held COAST_HEIGHT up (the brakes'
    jolt swings it down ~15 mm), brake at the step that stops them closest, and come to
    rest within 1 cm of the goal, without a slip event, in at most 1.1 x the planned
    time (measured 1.02-1.04 x, 0.3-0.9 cm)."""
    env = gym.make("LMRobot-R3-v0", control="torque")
    for th_a, th_b in ((0.45, 1.25), (2.75, 1.85)):
        run = DY.fly_stroke(env, mode, th_a, th_b, brake_end=True, coast=0.3)
        assert run.stop_error < 0.01, run
        assert run.duration <= 1.1 * run.planned, run
        assert run.slip_events == 0, run


def test_dynamic_oracle_needs_torque_control():
    with pytest.raises(ValueError, match="control='torque'"):
        make_oracle(gym.make("LMRobot-R1-v0"), "dynamic")
    with pytest.raises(ValueError, match="method='dynamic'"):
        make_oracle(gym.make("LMRobot-R1-v0", control="torque"), "stroke")
    assert oracle_env_kwargs("dynamic") == {"control": "torque"} and oracle_env_kwargs("stroke") == {}
    assert isinstance(make_oracle("LMRobot-R3-v0", "dynamic"), DynamicOracle)


@pytest.mark.parametrize("robot", ["R1", "R2", "R3"])
def test_seeded_dynamic_oracle_episodes(robot):
    """A few seeded default tasks per robot in torque control: every one reached without
    a slip event, and faster than the stroke oracle (mode control) on the same tasks
    in total."""
    env = gym.make(f"LMRobot-{robot}-v0", control="torque")
    oracle = make_oracle(env, "dynamic")
    mode_env = gym.make(f"LMRobot-{robot}-v0")
    stroke = make_oracle(mode_env, "stroke")
    t_dyn = t_stroke = 0.0
    for seed in (0, 1, 2):
        for e, pol in ((env, oracle), (mode_env, stroke)):
            obs, _ = e.reset(seed=seed)
            pol.reset()
            for k in range(e.spec.max_episode_steps):
                obs, _, term, trunc, info = e.step(pol.predict(obs)[0])
                assert np.all(np.isfinite(obs))
                assert not (e is env and info["slip_event"]), (robot, seed, k)
                if term or trunc:
                    break
            assert term, (robot, seed, e is env)
            if e is env:
                t_dyn += k + 1
            else:
                t_stroke += k + 1
    assert t_dyn < 0.9 * t_stroke


def test_dynamic_oracle_is_batched():
    """One executor per batch entry: a 2-env vector env steps both to their goals."""
    envs = gym.make_vec("LMRobot-R1-v0", num_envs=2, vectorization_mode="sync", control="torque")
    oracle = make_oracle(envs, "dynamic")
    obs, _ = envs.reset(seed=[3, 4])
    done = np.zeros(2, bool)
    for _ in range(200):
        obs, _, term, trunc, _ = envs.step(oracle.predict(obs)[0])
        done |= term
        if done.all():
            break
    assert done.all()
    assert len(oracle.reports) == 2


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["R1", "R2", "R3"])
def test_dynamic_oracle_500_tasks(robot):
    """On the 500 seeded default tasks: success >= 99 %, no slip event in >= 99 % of the
    episodes, and time-to-goal <= 0.75 x the stroke oracle's on the same tasks, within
    1.15 x its own plan."""
    from agents.evaluation import run_episodes

    stroke = run_episodes(lambda: gym.make(f"LMRobot-{robot}-v0"), make_oracle(f"LMRobot-{robot}-v0", "stroke"),
                          "stroke", seeds=range(500))
    stroke_time = np.mean([e.time for e in stroke if e.success])
    oracle = make_oracle(f"LMRobot-{robot}-v0", "dynamic")
    planned, times, ok = [], [], 0
    eps = run_episodes(lambda: gym.make(f"LMRobot-{robot}-v0", **oracle_env_kwargs("dynamic")), oracle,
                       "dynamic", seeds=range(500),
                       on_episode=lambda ep: planned.append(oracle.reports[0].stroke_time
                                                            + oracle.reports[0].swing_time))
    for ep, plan in zip(eps, planned):
        ok += ep.success
        if ep.success:
            times.append(ep.time / plan)
    assert ok >= 495
    assert np.mean([e.time for e in eps if e.success]) <= 0.75 * stroke_time
    assert np.mean(times) <= 1.15
    assert sum(e.slip_events == 0 for e in eps) >= 495


def test_robot_model_foot_ik_and_acceleration_bias():
    """RobotModel.foot_ik inverts RobotModel.foot on S1's elbow branch (theta2 = -2 theta1
    on the surface), and foot_acceleration_bias is d/dt (J q') at q'' = 0."""
    model = RobotModel("R1", RobotParams())
    rng = np.random.default_rng(3)
    for _ in range(50):
        behind = bool(rng.integers(2))
        x, y = (-1 if behind else 1) * rng.uniform(0.2, 1.9), rng.uniform(0.0, 0.3)
        th1, th2 = model.foot_ik(x, y, behind)
        assert np.allclose(model.foot(0.0, th1, th2), (x, y), atol=1e-9)
        assert model.in_free_space(th1, th2) or y == 0.0
    th1 = 0.7
    assert np.allclose(model.foot_ik(-model.leaf_s(th1), 0.0, False), (th1, -2 * th1), atol=1e-9)
    th1, th2, w1, w2, dt = 0.9, -1.5, 0.7, -1.1, 1e-6
    jac = lambda a, b: np.array(model.jacobian(a, b)).reshape(2, 2)  # noqa: E731
    vel = lambda t: jac(th1 + w1 * t, th2 + w2 * t) @ np.array([w1, w2])  # noqa: E731
    assert np.allclose(model.foot_acceleration_bias(th1, th2, w1, w2), (vel(dt) - vel(-dt)) / (2 * dt), atol=1e-6)


# the executor's phase machine: which phase may be entered from which
NEXT_PHASES = {
    "PLAN": {"SETTLE", "STROKE_START", "RELEASE", "SWING", "PLAN"},
    "SETTLE": {"STROKE_START"},
    "STROKE_START": {"STROKE", "UNLOAD", "SWING", "STROKE_START", "RELEASE", "SETTLE", "PLAN"},
    "STROKE": {"UNLOAD", "SWING", "STROKE_START", "SETTLE", "RELEASE", "PLAN"},
    "UNLOAD": {"STOP", "COAST", "PLAN", "SWING"}, "COAST": {"STOP"},
    "STOP": {"PLAN", "SETTLE", "STROKE_START", "RELEASE", "SWING"},
    "RELEASE": {"LIFT"}, "LIFT": {"REPATH"}, "REPATH": {"SWING"},
    "SWING": {"SETTLE", "STROKE_START", "RELEASE", "SWING", "PLAN"},
}


@pytest.mark.parametrize("robot", ["R1", "R2", "R3"])
def test_the_executor_walks_its_phases_in_order(robot):
    """Every phase the executor enters in seeded episodes follows one the machine allows
    (recorded at each ``_enter``), the counted phases start with their step counts, and
    each action is computed in one of the phases."""
    from baselines.dynamic.executor import Phase

    env = gym.make(f"LMRobot-{robot}-v0", control="torque")
    oracle = make_oracle(env, "dynamic")
    obs, _ = env.reset(seed=0)
    oracle.predict(obs)
    ex = oracle.executors[0]
    entered: list[tuple[str, str, int]] = []
    enter = ex._enter

    def recording(phase, steps=0):
        entered.append((ex.phase.name, phase.name, steps))
        enter(phase, steps)

    ex._enter = recording
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        oracle.reset()
        for _ in range(600):
            obs, _, term, trunc, _ = env.step(oracle.predict(obs)[0])
            assert isinstance(ex.phase, Phase) and ex.steps_left >= 0
            if term or trunc:
                break
    for a, b, steps in entered:
        assert b in NEXT_PHASES[a], (a, b)
    counted = {"STOP": C.STOP_STEPS, "LIFT": C.LIFT_STEPS, "RELEASE": C.RELEASE_STEPS, "SETTLE": C.SETTLE_STEPS,
               "UNLOAD": C.UNLOAD_STEPS + 1}
    assert all(steps == counted[b] for _, b, steps in entered if b in counted)
    seen = {b for _, b, _ in entered}
    assert seen >= {"STROKE_START", "STROKE", "STOP", "SWING"}
