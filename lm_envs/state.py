"""Validation of env states (:meth:`LMRobotEnv.set_state`) and task starts (``reset``).

Everything is checked before the env touches its scene, so a bad state raises
``ValueError`` naming the field and leaves the env exactly as it was.

A state from :meth:`LMRobotEnv.get_state` carries, besides its named fields, the
``physics`` entry of :meth:`lm_envs.physics.Scene.snapshot` (exact body floats and
Chipmunk's solver caches): with it, ``set_state`` continues the original rollout
bit for bit. The named fields must then agree with it exactly; to set a state by
its named fields (by hand, or edited), drop ``physics``: the scene is then rebuilt
from them with cold solver caches and at rest in the solver's sense (no
pseudo-velocities), as at a reset.
"""
from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Mapping

from lm_envs.obstacles import check_obstacles
from lm_envs.robot import RobotModel, wrap_angle

JOINT_FIELDS = ("theta1", "theta2", "theta1_dot", "theta2_dot")
PHYSICS_KEYS = ("bodies", "impulses", "motor_rates", "brakes", "dt", "arbiters", "fx_filtered")
FOOT_DEPTH_TOL = 2.0e-3     # [m] deepest foot-centre position below the contact line a state may have


def finite(value: Any, name: str) -> float:
    """``value`` as a float; NaN, inf, bools and non-numbers raise ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def state_keys(model: RobotModel) -> tuple[set[str], set[str]]:
    """(required, optional) keys of a state dict of this robot."""
    sliders = set(model.sliders) | {s + "_dot" for s in model.sliders}
    required = {"theta1", "theta2", "mode", "goal"} | set(model.sliders)
    optional = (sliders | set(JOINT_FIELDS) | {"phase", "touchdown_x", "brake_anchors", "elapsed_steps",
                                                "physics", "obstacles"}) - required
    return required, optional


def check_state(model: RobotModel, state: Any, phases: Mapping[str, int]) -> dict[str, Any]:
    """A validated, normalised copy of ``state`` (see the module docstring).

    ``phases`` maps the controller's phase names to their values (ints and names are
    accepted)."""
    if not isinstance(state, Mapping):
        raise ValueError(f"state must be a dict from get_state(), got {type(state).__name__}")
    required, optional = state_keys(model)
    missing = sorted(required - set(state))
    if missing:
        raise ValueError(f"state lacks {missing} (required for {model.name}: {sorted(required)})")
    unknown = sorted(set(state) - required - optional)
    if unknown:
        raise ValueError(f"state has unknown field(s) {unknown}; valid for {model.name}: "
                         f"{sorted(required | optional)}")
    out: dict[str, Any] = {}
    for key in sorted((required | optional) - {"mode", "goal", "phase", "touchdown_x", "brake_anchors",
                                                "elapsed_steps", "physics", "obstacles"}):
        if key in state:
            out[key] = finite(state[key], f"state[{key!r}]")
    for s in model.sliders:
        if abs(out[s]) > model.position_limit():
            raise ValueError(f"state[{s!r}] = {out[s]} is off its rail: |{s}| must be <= {model.position_limit():.6g} m")
    out["mode"] = model.check_mode(state["mode"])
    out["phase"] = _phase(state.get("phase", phases["CONTACT"]), phases)
    goal = state["goal"]
    if not isinstance(goal, Mapping) or set(goal) != set(model.sliders):
        raise ValueError(f"state['goal'] must be a dict with exactly the keys {list(model.sliders)}, got {goal!r}")
    out["goal"] = {s: finite(goal[s], f"state['goal'][{s!r}]") for s in model.sliders}
    td = state.get("touchdown_x")
    out["touchdown_x"] = None if td is None else finite(td, "state['touchdown_x']")
    if out["touchdown_x"] is not None and abs(out["touchdown_x"]) >= 2.0 * model.params.l:
        raise ValueError(f"state['touchdown_x'] must be within the arm's reach |x| < 2 l = "
                         f"{2.0 * model.params.l} m, got {out['touchdown_x']}")
    anchors = state.get("brake_anchors") or {}
    if not isinstance(anchors, Mapping) or not set(anchors) <= set(model.sliders):
        raise ValueError(f"state['brake_anchors'] must be a dict with keys from {list(model.sliders)}, got {anchors!r}")
    out["brake_anchors"] = {k: finite(v, f"state['brake_anchors'][{k!r}]") for k, v in anchors.items()}
    steps = state.get("elapsed_steps", 0)
    if isinstance(steps, bool) or not isinstance(steps, Integral) or steps < 0:
        raise ValueError(f"state['elapsed_steps'] must be an int >= 0, got {steps!r}")
    out["elapsed_steps"] = int(steps)
    out["obstacles"] = check_obstacles(state.get("obstacles", ()), "state['obstacles']")
    if "physics" in state:
        out["physics"] = check_physics(model, state["physics"])
        check_agreement(model, out)
    else:
        check_configuration(model, out, "state")
    return out


def _phase(value: Any, phases: Mapping[str, int]) -> int:
    if isinstance(value, str) and value.upper() in phases:
        return phases[value.upper()]
    if not isinstance(value, bool) and isinstance(value, Integral) and int(value) in phases.values():
        return int(value)
    raise ValueError(f"state['phase'] must be one of {list(phases)} (or its int value), got {value!r}")


def check_configuration(model: RobotModel, s: Mapping[str, float], where: str) -> None:
    """A hand-written state: the foot not inside its surface, and over the platform.

    (Only the foot collides: in torque control the links may pass below the contact
    line, so theta1 is not restricted.)"""
    th1, th2 = s["theta1"], s["theta2"]
    h = model.foot_height(th1, th2)
    if h < -FOOT_DEPTH_TOL:
        raise ValueError(f"{where}: theta1 = {th1}, theta2 = {th2} put the foot {-h:.4g} m below its surface "
                         f"(allowed: {FOOT_DEPTH_TOL} m); on the surface theta2 = -2 theta1")
    delta = s.get("xi", 0.0) - s.get("alpha", 0.0)
    if model.has_platform and abs(delta) > model.slider_limit():
        raise ValueError(f"{where}: xi - alpha = {delta} m leaves the foot beside the {model.params.platform_length} m "
                         f"platform; |xi - alpha| must be <= {model.slider_limit():.6g} m")


def check_physics(model: RobotModel, physics: Any) -> dict[str, Any]:
    """The ``physics`` entry of a state: its structure and that every number is finite."""
    if not isinstance(physics, Mapping) or set(physics) != set(PHYSICS_KEYS):
        raise ValueError(f"state['physics'] must be the dict of get_state() with keys {list(PHYSICS_KEYS)}; "
                         f"drop it to set a state by its named fields")
    bodies = physics["bodies"]
    names = {"link1", "link2"} | ({"base"} if model.has_base else set()) | ({"platform"} if model.has_platform else set())
    if not isinstance(bodies, Mapping) or set(bodies) != names:
        raise ValueError(f"state['physics']['bodies'] must have the bodies {sorted(names)} of {model.name}")
    out = {"bodies": {k: _floats(v, 9, f"state['physics']['bodies'][{k!r}]") for k, v in bodies.items()}}
    imp = physics["impulses"]
    if not isinstance(imp, Mapping):
        raise ValueError("state['physics']['impulses'] must be a dict of constraint impulses")
    out["impulses"] = {k: _floats(v, len(v) if isinstance(v, (list, tuple)) else -1,
                                  f"state['physics']['impulses'][{k!r}]") for k, v in imp.items()}
    out["motor_rates"] = _floats(physics["motor_rates"], 2, "state['physics']['motor_rates']")
    brakes = physics["brakes"]
    if not isinstance(brakes, Mapping):
        raise ValueError("state['physics']['brakes'] must be a dict")
    out["brakes"] = {}
    for k, v in brakes.items():
        try:
            engaged, anchor = v
        except (TypeError, ValueError):
            raise ValueError(f"state['physics']['brakes'][{k!r}] must be (engaged, (x, y)), got {v!r}") from None
        out["brakes"][k] = (bool(engaged), _floats(anchor, 2, f"state['physics']['brakes'][{k!r}] anchor"))
    out["dt"] = finite(physics["dt"], "state['physics']['dt']")
    out["fx_filtered"] = finite(physics["fx_filtered"], "state['physics']['fx_filtered']")
    out["arbiters"] = []
    for item in physics["arbiters"]:
        try:
            a, b, age, st, contacts = item
            contacts = [(int(h), finite(jn, "contact impulse"), finite(jt, "contact impulse")) for h, jn, jt in contacts]
        except (TypeError, ValueError) as err:
            raise ValueError(f"state['physics']['arbiters'] entry {item!r} is malformed ({err})") from None
        out["arbiters"].append((str(a), str(b), int(age), int(st), contacts))
    return out


def _floats(value: Any, n: int, name: str) -> tuple[float, ...]:
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}") from None
    if n >= 0 and len(items) != n:
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return tuple(finite(v, name) for v in items)


def check_agreement(model: RobotModel, s: Mapping[str, Any]) -> None:
    """The named positions and rates equal those of the ``physics`` bodies exactly."""
    b = s["physics"]["bodies"]
    l1, l2 = b["link1"], b["link2"]
    derived = {"theta1": wrap_angle(l1[2]), "theta2": wrap_angle(l2[2] - l1[2]),
               "theta1_dot": l1[5], "theta2_dot": l2[5] - l1[5]}
    if model.has_base:
        derived.update(xi=b["base"][0], xi_dot=b["base"][3])
    if model.has_platform:
        derived.update(alpha=b["platform"][0], alpha_dot=b["platform"][3])
    for k, v in derived.items():
        if k in s and s[k] != v:
            raise ValueError(f"state[{k!r}] = {s[k]!r} disagrees with state['physics'] ({v!r}): edit a state's "
                             f"named fields only after removing its 'physics' entry")


def check_start(model: RobotModel, start: Mapping[str, float], goal: Mapping[str, float]) -> None:
    """A task's start and goal: theta1 where a contact stroke may rest (inside the edge
    guard, outside the fold band), sliders on their rails, foot on the platform."""
    th1 = start["theta1"]
    if not model.contact_theta1_ok(th1):
        (a, b), (c, d) = model.contact_theta1_intervals()
        raise ValueError(f"start theta1 = {th1} must lie in [{a:.4f}, {b:.4f}] or [{c:.4f}, {d:.4f}] rad "
                         f"(inside the edge guard, outside the fold band where the foot cannot hold contact)")
    for name, values in (("start", start), ("goal", goal)):
        for s in model.sliders:
            if abs(values[s]) > model.position_limit():
                raise ValueError(f"{name} {s} = {values[s]} is off its rail: |{s}| must be <= "
                                 f"{model.position_limit():.6g} m")
        if model.has_platform:
            delta = values.get("xi", 0.0) - values.get("alpha", 0.0)
            if abs(delta) > model.slider_limit():
                what = "xi - alpha" if model.has_base else "-alpha"
                raise ValueError(f"{name} {what} = {delta} m puts the foot beside the platform "
                                 f"({model.params.platform_length} m long); it must be within "
                                 f"+-{model.slider_limit():.6g} m")
