"""The three registered environments. Each differs from the others only where the
paper says the robots differ; everything else is :class:`lm_envs.env.LMRobotEnv`."""
from __future__ import annotations

from lm_envs.env import LMRobotEnv

_COMMON_ARGS = """
    ## Arguments

    ```python
    gym.make("LMRobot-{r}-v0", control="mode", obs_format="flat", params=None,
             render_mode=None, goal_range=(0.05, 2.0), start_range=1.0,
             theta1_range=(0.6, pi - 0.6), tolerance=0.02, velocity_tolerance=0.01,
             progress_weight=10.0, success_bonus=10.0, slip_weight=100.0, effort_weight=0.005,
             obstacles=None, collision_weight=1.0)
    ```

    * `control`: `"mode"` (contact-mode actions, default) or `"torque"` (raw joint
      torques; no controller in between: contact and slip are what physics gives).
    * `obs_format`: `"flat"` (Box) or `"goal"` (Dict observation / achieved_goal /
      desired_goal, with a vectorised `compute_reward` for HER).
    * `params`: a `lm_envs.RobotParams` or a dict of overrides (Table 1 defaults;
      rates, link masses, brake force, controller gains; see `RobotParams`).
    * `goal_range`: range of the goal displacement magnitude per slider [m]; its
      sign is random. `start_range`: start positions uniform in +-start_range [m].
      Starts and goals must keep the sliders on their rails and (R2, R3) the foot
      on the 60 m platform: R2 needs start_range + goal_range[1] <= 28 m, R3
      2 (start_range + goal_range[1]) <= 28 m; larger ranges raise.
    * `theta1_range`: start theta1, uniform [rad] on its part inside the edge
      guard and outside the fold band, with the foot on the surface.
    * `tolerance` [m], `velocity_tolerance` [m/s]: success thresholds.
    * `progress_weight`, `success_bonus`, `slip_weight`, `effort_weight`,
      `collision_weight`: the reward's weights (see Rewards).
    * `obstacles`: `None` (no circles, no obstacle slots), a list of at most 3
      circles `(x, y, r)` [m] in the world frame, `"random"` (a seeded
      `lm_envs.ObstacleLayout` per reset: 1-3 circles on the arm's way, only layouts
      the geometric planner's grid check can solve) or an `ObstacleLayout` (or a
      dict of its fields). The links and the foot collide with the circles in
      Pymunk; the ground, grooves and platform never do. With any setting but
      `None`, `options={{"obstacles": [...]}}` sets one episode's circles.
      `LMRobot-{r}-Obstacles-v0` is this env with `obstacles="random"`.
    Unknown arguments or values raise `ValueError` naming the valid choices.

    ## Version History

    * v0: initial version (Pymunk 7, 240 Hz physics, 10 Hz control). Revised
      before any release: the controller keeps the arm in C_free under any
      command (edge guard, touch-down outside the fold band, joint-space approach
      for high touch-downs, contact demand capped at the unsaturated torque cone);
      `get_state`/`set_state` restore exactly (solver caches included), envs
      pickle; reward weights are arguments and the reward terms are in `info`;
      `info["slip_event"]` is a step with more than 1 mm of slip (before: any
      substep faster than 5 mm/s). Obstacles added (`obstacles`, `collision_weight`,
      the `-Obstacles-v0` ids); `obstacles=None` envs are unchanged. The ids gained a
      `vector_entry_point` (`gym.make_vec` returns the native batch,
      `lm_envs.vector`) and lost the `GoalEnvAPI` extra wrapper, which `gym.make_vec`
      refuses: wrap a goal env in `lm_envs.wrappers.GoalEnvAPI` for SB3's `check_env`.
      Then: scenes with obstacles use a spatial-hash broad phase, so that restores are
      exact there too (obstacle-id rollouts differ from those of commit 44b8a54; the
      obstacle-free ids are unchanged); truncation counts the steps since `reset()`
      (`set_state` keeps the count, as Gymnasium's `TimeLimit`); states are checked
      against the scene's own structure and the env's params; `gym.make_vec(...,
      render_mode="rgb_array").render()` returns every robot's frame.
"""

_COMMON_MODE = """
    Contact-mode actions (`control="mode"`): the action is a `Box(-1, 1)` vector
    `[score per allowed mode..., u1 / u_max, u2 / u_max]`; the mode with the largest
    score is used; u (rad/s, u_max = 2 rad/s by default) is the paper's kinematic
    input. In FREE both joints follow u (the foot keeps a 2 cm clearance and
    theta1 stays in [edge_guard, pi - edge_guard] = [0.3, pi - 0.3]); in a contact
    mode u1 drives theta1 along the leaf (theta2 follows to keep the contact) and u2
    is ignored; a stroke is braked to stop short of the fold (foot under the
    shoulder) and of the stretched arm (theta1 within edge_guard of 0 or pi).
    Switching into a contact mode from FREE lowers the foot onto the surface at its
    current horizontal position, moved out of the fold band and inside the edge
    guard (touch-down); switching to FREE lifts it (lift-off). Build
    actions with `env.unwrapped.encode_action(mode, u)`; read them with
    `env.unwrapped.decode_action(a)`.

    The controller realises a contact mode honestly: it asks for a contact force
    inside the friction cone with a 20 % margin and inside the torque box
    |tau_i| <= tau_max, saturating (never exceeding) when a command needs more.
    Any slip that happens is measured and reported in `info["slip"]`.
"""

_COMMON_OBS_REWARD = """
    ## Observation Space

    `obs_format="flat"`: a float32 `Box` of the full state; see
    `lm_envs.observation` for the field order and `lm_envs.decode_observation(env,
    obs)` for named fields: slider positions and velocities, theta1, theta2 (wrapped
    to (-pi, pi]), their rates, foot height above the contact line, contact flag,
    one-hot mode, goal and goal error. Units SI. With obstacles, 3 slots follow
    (`obstacle{i}_dx` = x - xi, `_y`, `_r` [m], `_present` 1/0), also at the end of
    the goal format's `observation`.

    ## Rewards

    Dense and potential-based: `progress_weight * (d_prev - d)` (10 per metre of
    progress of the Euclidean goal distance d [m]), `+success_bonus` (10) on success,
    `-slip_weight` (100) per metre of foot slip, and `-effort_weight` (0.005) times
    `mean((tau1^2 + tau2^2) / tau_max^2)` over the substeps. Each term is in `info`
    (`reward_progress`, `reward_success`, `reward_slip`, `reward_effort`; they sum to
    the reward). With obstacles also `-collision_weight` (1) per step with a
    robot-obstacle contact (`reward_collision`). With `obs_format="goal"` the reward is
    `compute_reward(achieved, desired, info) = -d` (the terms are still reported).
    For HER (SB3's `HerReplayBuffer`), pass `max_episode_steps` (e.g. 400 for R1/R2,
    800 for R3, `agents.config.RL_EPISODE_STEPS`) and a `learning_starts` above it:
    HER cannot sample before the first episode ends, and the registered limits
    (1500 / 4000 steps) fit the slowest oracle, not RL.

    ## Episode End

    `terminated` when every slider is within `tolerance` of its goal and slower
    than `velocity_tolerance` (`info["is_success"]`). `truncated` at
    `max_episode_steps` of the registration.

    ## Info

    `is_success`, `distance`, `mode` (a `lm_envs.Mode`), `phase` (controller phase),
    `stratum` ("S0" foot off the surface, "S1" on it), `contact`, `contact_force`
    (tangential, normal force of the surface on the foot [N]), `friction_margin`
    (1 - |f_t| / (mu f_n); 1 without contact, 0 at the cone's edge), `slip` (foot
    contact-point travel relative to the surface in this step [m]), `slip_event`
    (`slip > lm_envs.SLIP_EVENT` = 1 mm, the slip events of the evaluation tables),
    `saturation` (smallest torque-cone scale this step, 1 = none), `torque` (last
    substep's joint torques [N*m]), `torque_peak` (max |tau_i| over the substeps),
    `effort`, and the reward terms. With obstacles: `collision` (a robot-obstacle
    contact in this step's substeps) and `obstacle_clearance` (smallest robot-obstacle
    distance at the step's end [m], negative when overlapping).

    ## State

    `env.unwrapped.get_state()` returns plain data (named fields plus a `physics`
    entry with the exact bodies and Pymunk's solver caches); `set_state` continues
    the rollout from there bit for bit (tree search, shooting, resets to recorded
    states). States are validated first; see `lm_envs.state`. Envs pickle and
    deep-copy (the copy continues bit for bit).
"""


class R1Env(LMRobotEnv):
    __doc__ = """
    ## Description

    R1 of Bouyarmane & Kheddar (2018), the locomotion robot: a base of mass
    m0 = 2 kg slides on a frictionless horizontal groove; a two-link arm
    (l = 1 m, light links) ends in a foot that can push on the static ground with
    Coulomb friction mu = 0.5. The base moves only by pushing the foot on the
    ground (locomotion). Goal: the final base position xi*; the arm's final
    configuration is free.

    ## Action Space

    `control="mode"`: `Box(-1, 1, (4,))` = `[score FREE, score LOCOMOTION, u1, u2]`.
    LOCOMOTION: foot on the ground, base released. FREE: foot off the ground, base
    braked (the stabiliser of the paper's footnote 3; `params={"stabiliser": False}`
    switches it off). `control="torque"`: `Box(-1, 1, (2,))` = torques / tau_max.
    """ + _COMMON_MODE + _COMMON_OBS_REWARD + """
    ## Starting State

    Base at rest at xi ~ U(-1, 1) m; foot on the ground (theta2 = -2 theta1) with
    theta1 ~ U(0.6, pi - 0.6) outside the fold band (|2 l cos theta1| < fold_guard);
    mode LOCOMOTION. Goal xi* = xi + s * U(0.05, 2.0) m,
    s = +-1. Set them with `options={"start": {"xi": .., "theta1": ..},
    "goal": {"xi": ..}}`.
    """ + _COMMON_ARGS.format(r="R1")
    robot = "R1"


class R2Env(LMRobotEnv):
    __doc__ = """
    ## Description

    R2 of Bouyarmane & Kheddar (2018), the manipulation robot: a two-link arm
    with a fixed shoulder pushes a long sliding platform (m0 = 2 kg, frictionless
    groove) with its foot (mu = 0.5). Goal: the final platform position alpha*.

    ## Action Space

    `control="mode"`: `Box(-1, 1, (4,))` = `[score FREE, score MANIPULATION, u1, u2]`.
    MANIPULATION: foot on the platform, platform released. FREE: foot off, platform
    braked (stabiliser). `control="torque"`: `Box(-1, 1, (2,))` = torques / tau_max.
    """ + _COMMON_MODE + _COMMON_OBS_REWARD + """
    ## Starting State

    Platform at rest at alpha ~ U(-1, 1) m; foot on the platform with theta1 ~
    U(0.6, pi - 0.6) outside the fold band; mode MANIPULATION. Goal alpha* = alpha + s * U(0.05, 2.0) m.
    Options: `{"start": {"alpha": .., "theta1": ..}, "goal": {"alpha": ..}}`.
    """ + _COMMON_ARGS.format(r="R2")
    robot = "R2"


class R3Env(LMRobotEnv):
    __doc__ = """
    ## Description

    R3 of Bouyarmane & Kheddar (2018), the locomotion-and-manipulation robot: a
    base (m_xi = 8 kg) on a groove carries the two-link arm, whose foot pushes on
    a sliding platform (m_alpha = 4 kg) - to move itself, the platform, or both.
    Goal: the final base AND platform positions (xi*, alpha*); the agent decides
    how to interleave locomotion and manipulation (non-decoupled planning).

    ## Action Space

    `control="mode"`: `Box(-1, 1, (6,))` = `[score FREE, LOCOMOTION, MANIPULATION,
    LOCO_MANIP, u1, u2]`. The paper's switch u_d: LOCOMOTION brakes the platform and
    releases the base; MANIPULATION brakes the base and releases the platform;
    LOCO_MANIP releases both (Corollary 1's locomotion-while-manipulation; the
    momentum m_xi xi + m_alpha alpha is conserved); FREE brakes both.
    `control="torque"`: `Box(-1, 1, (4,))` = `[tau1, tau2] / tau_max` and two brake
    scores (> 0 brakes the base / the platform).
    """ + _COMMON_MODE + _COMMON_OBS_REWARD + """
    ## Starting State

    Base and platform at rest at U(-1, 1) m each; foot on the platform with theta1 ~
    U(0.6, pi - 0.6) outside the fold band; mode LOCOMOTION. Goals: each slider displaced by
    s * U(0.05, 2.0) m. Options: `{"start": {"xi", "alpha", "theta1"}, "goal":
    {"xi", "alpha"}}`.
    """ + _COMMON_ARGS.format(r="R3")
    robot = "R3"
