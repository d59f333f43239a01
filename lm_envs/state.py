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

import dataclasses
import math
from numbers import Integral, Real
from typing import Any, Mapping

import numpy as np

from lm_envs.obstacles import check_obstacles
from lm_envs.physics import COLLISION_PERSISTENCE, MAX_CONTACTS, brake_names, constraint_sizes, contact_pairs, rail_heights
from lm_envs.robot import Mode, RobotModel, wrap_angle

JOINT_FIELDS = ("theta1", "theta2", "theta1_dot", "theta2_dot")
PHYSICS_KEYS = ("bodies", "impulses", "motor_rates", "brakes", "dt", "arbiters", "fx_filtered")
FOOT_DEPTH_TOL = 2.0e-3     # [m] deepest foot-centre position below the contact line a state may have
# Bounds of a state's numbers: far beyond anything the robots reach (a few m/s, tens of
# rad/s, impulses below 1 N s per substep), close enough that a state inside them steps
# without overflowing; a state outside raises before the env changes.
MAX_COORD = 100.0           # [m] body position
MAX_ANGLE = 1.0e4           # [rad] body angle (unwrapped: turns accumulate)
MAX_SPEED = 100.0           # [m/s] body velocity and the solver's pseudo-velocity
MAX_SPIN = 1.0e3            # [rad/s] body and motor rates
MAX_IMPULSE = 1.0e3         # [N s] accumulated constraint and contact impulses
MAX_FORCE = 1.0e4           # [N] the controller's filtered contact force
MAX_STEPS = 2 ** 53         # elapsed steps (exact in a float64 and an int64)
RAIL_TOL = 1.0e-2           # [m] a slider's or brake anchor's distance from its groove (rollouts: < 2e-4 m)
JOINT_GAP = 0.25            # gap of a pivot, as a fraction of l, a state may carry: the light links stretch
                            # their pivots by up to 0.085 l under random torques; more means the bodies do
                            # not form the arm
ARBITER_STATES = 4          # Chipmunk's cpArbiterState values a cached arbiter can have (0 .. 3)


def finite(value: Any, name: str, bound: float = math.inf) -> float:
    """``value`` as a float; NaN, inf, magnitudes above ``bound``, bools and non-numbers
    (strings included) raise ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real) or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if abs(float(value)) > bound:
        raise ValueError(f"{name} = {value!r} is out of bounds (|value| <= {bound:g})")
    return float(value)


def check_seed(seed: Any, name: str = "seed") -> None:
    """A reset seed: None or an int >= 0 (ValueError otherwise)."""
    if seed is not None and (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, Integral) or seed < 0):
        raise ValueError(f"{name} must be None or an int >= 0, got {seed!r}")


def state_keys(model: RobotModel) -> tuple[set[str], set[str]]:
    """(required, optional) keys of a state dict of this robot."""
    sliders = set(model.sliders) | {s + "_dot" for s in model.sliders}
    required = {"theta1", "theta2", "mode", "goal"} | set(model.sliders)
    optional = (sliders | set(JOINT_FIELDS) | {"phase", "touchdown_x", "brake_anchors", "elapsed_steps",
                                                "physics", "obstacles"}) - required
    return required, optional


def check_state(model: RobotModel, state: Any, phases: Mapping[str, int], has_obstacles: bool = False
                ) -> dict[str, Any]:
    """A validated, normalised copy of ``state`` (see the module docstring).

    ``phases`` maps the controller's phase names to their values (ints and names are
    accepted); ``has_obstacles``: the env has obstacle slots (its states carry
    ``obstacles``, [] for none; an env without them takes no circles)."""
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
            bound = MAX_SPIN if key in ("theta1_dot", "theta2_dot") else MAX_SPEED if key.endswith("_dot") \
                else MAX_ANGLE
            out[key] = finite(state[key], f"state[{key!r}]", bound)
    for s in model.sliders:
        if abs(out[s]) > model.position_limit():
            raise ValueError(f"state[{s!r}] = {out[s]} is off its rail: |{s}| must be <= {model.position_limit():.6g} m")
    try:
        out["mode"] = model.check_mode(state["mode"])
    except ValueError as e:
        raise ValueError(f"state['mode']: {e}") from None
    free = out["mode"] == Mode.FREE
    out["phase"] = _phase(state.get("phase", phases["FREE" if free else "CONTACT"]), phases)
    allowed = ("FREE", "LIFTOFF") if free else ("CONTACT", "TOUCHDOWN")
    if out["phase"] not in [phases[a] for a in allowed]:
        name = next(k for k, v in phases.items() if v == out["phase"])
        raise ValueError(f"state['phase'] = {name} does not go with mode {out['mode'].name}: "
                         f"{'FREE' if free else 'a contact mode'} runs in the phases {list(allowed)}")
    goal = state["goal"]
    if not isinstance(goal, Mapping) or set(goal) != set(model.sliders):
        raise ValueError(f"state['goal'] must be a dict with exactly the keys {list(model.sliders)}, got {goal!r}")
    out["goal"] = {s: finite(goal[s], f"state['goal'][{s!r}]", MAX_COORD) for s in model.sliders}
    td = state.get("touchdown_x")
    out["touchdown_x"] = None if td is None else finite(td, "state['touchdown_x']")
    if out["touchdown_x"] is not None and abs(out["touchdown_x"]) >= 2.0 * model.params.l:
        raise ValueError(f"state['touchdown_x'] must be within the arm's reach |x| < 2 l = "
                         f"{2.0 * model.params.l} m, got {out['touchdown_x']}")
    anchors = state.get("brake_anchors") or {}
    if not isinstance(anchors, Mapping) or not set(anchors) <= set(model.sliders):
        raise ValueError(f"state['brake_anchors'] must be a dict with keys from {list(model.sliders)}, got {anchors!r}")
    out["brake_anchors"] = {k: finite(v, f"state['brake_anchors'][{k!r}]", model.position_limit())
                            for k, v in anchors.items()}
    out["elapsed_steps"] = _int(state.get("elapsed_steps", 0), "state['elapsed_steps']", 0, MAX_STEPS)
    out["obstacles"] = _check_state_obstacles(state, has_obstacles)
    if "physics" in state:
        out["physics"] = check_physics(model, state["physics"], len(out["obstacles"]))
        check_agreement(model, out)
    else:
        check_configuration(model, out, "state")
    return out


def _check_state_obstacles(state: Mapping[str, Any], has_obstacles: bool) -> tuple:
    """The circles of a state: required (maybe []) in an env with obstacle slots, absent otherwise."""
    if not has_obstacles:
        if state.get("obstacles"):
            raise ValueError("state['obstacles'] needs an env made with obstacles (obstacles=[] or 'random', or an "
                             "-Obstacles-v0 id): this env has no obstacle slots, its circles would be lost")
        return ()
    if "obstacles" not in state:
        raise ValueError("state lacks 'obstacles': this env has obstacle slots; give its circles ([] for none)")
    return check_obstacles(state["obstacles"], "state['obstacles']")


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


def check_physics(model: RobotModel, physics: Any, n_obstacles: int) -> dict[str, Any]:
    """The ``physics`` entry of a state: exactly the structure a scene of this robot
    and these parameters snapshots, every number finite and within physical bounds,
    every name one of the scene's own."""
    if not isinstance(physics, Mapping) or not set(PHYSICS_KEYS) <= set(physics) <= set(PHYSICS_KEYS) | {"params"}:
        raise ValueError(f"state['physics'] must be the dict of get_state() with keys {list(PHYSICS_KEYS)} "
                         f"(and 'params'); drop it to set a state by its named fields")
    p = model.params
    if "params" in physics:
        _check_params(model, physics["params"])
    out: dict[str, Any] = {"bodies": _check_bodies(model, physics["bodies"])}
    out["impulses"] = _check_impulses(model, physics["impulses"])
    out["motor_rates"] = _floats(physics["motor_rates"], 2, "state['physics']['motor_rates']", MAX_SPIN)
    out["brakes"] = _check_brakes(model, physics["brakes"])
    dt = finite(physics["dt"], "state['physics']['dt']")
    if dt not in (0.0, p.dt):
        raise ValueError(f"state['physics']['dt'] = {dt!r}: the previous substep of this env is 0 (none yet) or "
                         f"1 / physics_hz = {p.dt!r}; a state made with other params cannot continue here")
    out["dt"] = dt
    out["fx_filtered"] = finite(physics["fx_filtered"], "state['physics']['fx_filtered']", MAX_FORCE)
    out["arbiters"] = _check_arbiters(physics["arbiters"], n_obstacles)
    return out


def _check_params(model: RobotModel, params: Any) -> None:
    """The params a state was made with equal this env's."""
    mine = dataclasses.asdict(model.params)
    if not isinstance(params, Mapping) or set(params) != set(mine):
        raise ValueError(f"state['physics']['params'] must be the RobotParams fields {sorted(mine)}")
    diff = sorted(k for k in mine if params[k] != mine[k])
    if diff:
        raise ValueError(f"the state was made with other params ({', '.join(f'{k}={params[k]!r}' for k in diff)}) "
                         f"than this env ({', '.join(f'{k}={mine[k]!r}' for k in diff)}): make the env with "
                         f"params={{{', '.join(f'{k!r}: {params[k]!r}' for k in diff)}}}")


def _check_bodies(model: RobotModel, bodies: Any) -> dict[str, tuple[float, ...]]:
    """Nine numbers per body, bounded, the sliders on their grooves, the links on their joints."""
    names = {"link1", "link2"} | set(rail_heights(model))
    if not isinstance(bodies, Mapping) or set(bodies) != names:
        raise ValueError(f"state['physics']['bodies'] must have the bodies {sorted(names)} of {model.name}")
    out = {}
    for k in sorted(names):
        name = f"state['physics']['bodies'][{k!r}]"
        v = _floats(bodies[k], 9, name)
        x, y, a, vx, vy, w, bx, by, bw = v
        limits = ((x, MAX_COORD, "x"), (y, MAX_COORD, "y"), (a, MAX_ANGLE, "angle"), (vx, MAX_SPEED, "vx"),
                  (vy, MAX_SPEED, "vy"), (w, MAX_SPIN, "w"), (bx, MAX_SPEED, "v_bias x"),
                  (by, MAX_SPEED, "v_bias y"), (bw, MAX_SPIN, "w_bias"))
        for value, bound, what in limits:
            if abs(value) > bound:
                raise ValueError(f"{name} {what} = {value!r} is out of bounds (|{what}| <= {bound:g})")
        out[k] = v
    for k, y in rail_heights(model).items():
        if abs(out[k][1] - y) > RAIL_TOL:
            raise ValueError(f"state['physics']['bodies'][{k!r}] y = {out[k][1]!r}: the {k} slides on its groove at "
                             f"y = {y:g} m (within {RAIL_TOL} m)")
        if abs(out[k][0]) > model.position_limit() + RAIL_TOL:
            raise ValueError(f"state['physics']['bodies'][{k!r}] x = {out[k][0]!r} is off its rail "
                             f"(|x| <= {model.position_limit():.6g} m)")
    half = 0.5 * model.params.l
    shoulder = out["base"][:2] if model.has_base else (0.0, 0.0)
    for link, joint, at in (("link1", "shoulder", shoulder), ("link2", "elbow", None)):
        lx, ly, la = out[link][:3]
        if at is None:
            px, py, pa = out["link1"][:3]
            at = (px + half * math.cos(pa), py + half * math.sin(pa))
        gap = math.hypot(lx - half * math.cos(la) - at[0], ly - half * math.sin(la) - at[1])
        if gap > JOINT_GAP * model.params.l:
            raise ValueError(f"state['physics']['bodies'][{link!r}] is {gap:.3g} m off its {joint} joint "
                             f"(at most {JOINT_GAP} l = {JOINT_GAP * model.params.l:g} m): the bodies do not form the arm")
    return out


def _check_impulses(model: RobotModel, impulses: Any) -> dict[str, tuple[float, ...]]:
    sizes = constraint_sizes(model)
    if not isinstance(impulses, Mapping) or set(impulses) != set(sizes):
        got = sorted(impulses) if isinstance(impulses, Mapping) else type(impulses).__name__
        raise ValueError(f"state['physics']['impulses'] must have exactly the constraints {sorted(sizes)} of "
                         f"{model.name}, got {got}")
    return {k: _floats(impulses[k], n, f"state['physics']['impulses'][{k!r}]", MAX_IMPULSE) for k, n in sizes.items()}


def _check_brakes(model: RobotModel, brakes: Any) -> dict[str, tuple[bool, tuple[float, float]]]:
    names = brake_names(model)
    if not isinstance(brakes, Mapping) or set(brakes) != set(names):
        raise ValueError(f"state['physics']['brakes'] must have exactly the brakes {list(names)} of {model.name}, "
                         f"got {brakes!r}")
    heights = rail_heights(model)
    out = {}
    for k in names:
        name = f"state['physics']['brakes'][{k!r}]"
        v = brakes[k]
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ValueError(f"{name} must be (engaged, (x, y)), got {v!r}")
        engaged, anchor = v
        if not isinstance(engaged, (bool, np.bool_)) and engaged not in (0, 1) or isinstance(engaged, float):
            raise ValueError(f"{name} engaged must be True or False, got {engaged!r}")
        ax, ay = _floats(anchor, 2, f"{name} anchor")
        y = heights[k.replace("_brake", "")]
        if abs(ax) > model.position_limit() + RAIL_TOL or abs(ay - y) > RAIL_TOL:
            raise ValueError(f"{name} anchor {anchor!r} must lie on the groove (y = {y:g} m, |x| <= "
                             f"{model.position_limit():.6g} m)")
        out[k] = (bool(engaged), (ax, ay))
    return out


def _check_arbiters(arbiters: Any, n_obstacles: int) -> list[tuple]:
    """Cached contact pairs: each a pair of this scene's shapes, once, with a valid age,
    state and at most MAX_CONTACTS bounded contact impulses."""
    if not isinstance(arbiters, (list, tuple)):
        raise ValueError(f"state['physics']['arbiters'] must be a list, got {type(arbiters).__name__}")
    pairs = contact_pairs(n_obstacles)
    out, seen = [], set()
    for item in arbiters:
        name = f"state['physics']['arbiters'] entry {item!r}"[:200]
        if not isinstance(item, (list, tuple)) or len(item) != 5:
            raise ValueError(f"{name} must be (shape_a, shape_b, age, state, contacts)")
        a, b, age, st, contacts = item
        if not (isinstance(a, str) and isinstance(b, str)) or tuple(sorted((a, b))) not in pairs:
            raise ValueError(f"{name}: ({a!r}, {b!r}) is not a contact pair of this scene; valid: {sorted(pairs)}")
        key = tuple(sorted((a, b)))
        if key in seen:
            raise ValueError(f"{name}: the pair {key} appears twice")
        seen.add(key)
        age = _int(age, f"{name} age", 0, COLLISION_PERSISTENCE - 1)
        st = _int(st, f"{name} state", 0, ARBITER_STATES - 1)
        if not isinstance(contacts, (list, tuple)) or len(contacts) > MAX_CONTACTS:
            raise ValueError(f"{name}: contacts must be a list of at most {MAX_CONTACTS} (hash, jn, jt)")
        checked = []
        for c in contacts:
            if not isinstance(c, (list, tuple)) or len(c) != 3:
                raise ValueError(f"{name}: a contact is (hash, jn, jt), got {c!r}")
            h = _int(c[0], f"{name} contact hash", 0, 2 ** 64 - 1)
            jn = finite(c[1], f"{name} contact jn", MAX_IMPULSE)
            jt = finite(c[2], f"{name} contact jt", MAX_IMPULSE)
            if jn < 0:
                raise ValueError(f"{name}: a contact's normal impulse jn = {jn!r} must be >= 0")
            checked.append((h, jn, jt))
        if len({h for h, _, _ in checked}) != len(checked):
            raise ValueError(f"{name}: two contacts share a hash")
        out.append((a, b, age, st, checked))
    return out


def _int(value: Any, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or not lo <= int(value) <= hi:
        raise ValueError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")
    return int(value)


def _floats(value: Any, n: int, name: str, bound: float = math.inf) -> tuple[float, ...]:
    if isinstance(value, (str, bytes, Mapping)):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}") from None
    if len(items) != n:
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return tuple(finite(v, name, bound) for v in items)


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
