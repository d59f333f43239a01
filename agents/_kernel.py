"""The agent interface's compiled part: :class:`agents.wrappers.ContactCommand` for a
whole batch at once (what :class:`agents.vec.BatchContactCommand` runs). Agent code,
so it lives in agents; it reads the env only through public names (the action
encoding's ``clearance_rate_of`` and the batch's numba cache setting)."""
from __future__ import annotations

import math

import numba
from numba.extending import register_jitable

from lm_envs.actions import clearance_rate_of as _clearance_rate_of
from lm_envs.vector import NUMBA_CACHE

clearance_rate_of = register_jitable(_clearance_rate_of)


@numba.njit(cache=NUMBA_CACHE)
def contact_command(obs, actions, i_modes, free, i_theta1, i_theta2, hysteresis, contact_speed, l, r, clearance,
                    u_max, out):
    """agents.wrappers.ContactCommand.env_action for every row (``free``: 1 for the FREE
    score's index), into the float32 env actions ``out``: the same statements on the
    same libm functions, so the batch's actions equal the single wrapper's."""
    k = actions.shape[1] - 1
    for i in range(actions.shape[0]):
        a = actions[i]
        cur = 0
        for j in range(1, k):
            if obs[i, i_modes[j]] > obs[i, i_modes[cur]]:
                cur = j
        best = 0
        for j in range(1, k):
            if a[j] > a[best]:
                best = j
        if best != cur and a[best] < a[cur] + hysteresis:
            best = cur
        u = min(1.0, max(-1.0, a[k]))
        th1 = obs[i, i_theta1]
        if free[best]:
            u1 = u * u_max
            u2 = clearance_rate_of(l, clearance, u_max, th1, obs[i, i_theta2], u1)
        else:
            u1 = u * contact_speed / (2.0 * l * math.sin(th1) + r)
            u2 = 0.0
        for j in range(k):
            out[i, j] = -1.0
        out[i, best] = 1.0
        out[i, k] = min(1.0, max(-1.0, u1 / u_max))
        out[i, k + 1] = min(1.0, max(-1.0, u2 / u_max))
