"""Stratified driftless kinematic models of R1, R2, R3 (paper Sec. 4, corrected).

Built on :class:`lm_envs.RobotModel` (one source of geometry). Coordinates:
R1 q = (xi, theta1, theta2), R2 q = (alpha, theta1, theta2), R3 q = (xi, theta1,
theta2, alpha). Lie bracket [f, g] = (dg/dq) f - (df/dq) g; a loop (X, Y, -X, -Y)
of legs of duration eps moves q by eps^2 [X, Y] + O(eps^3).

Fields on S1 (theta2 = -2 theta1), with the foot disc's rolling term r (0 in the
paper; see RobotModel.leaf_rate):

* R1: b1 = contact (2 l sin th1 + r) d_xi + d_th1 - 2 d_th2, b2 = free d_th1 - 2 d_th2;
  [b1, b2] = -2 l cos th1 d_xi (ERRATA: the paper's b3 = +2 l cos th1 d_xi is [b2, b1]).
* R2: b1 = -(2 l sin th1 + r) d_alpha + d_th1 - 2 d_th2, b2 as R1;
  [b1, b2] = +2 l cos th1 d_alpha.
* R3: g1 = free, g2 = locomotion, g3 = manipulation (eq. 73);
  [g1, g2] = +2 l cos th1 d_xi, [g1, g3] = -2 l cos th1 d_alpha, [g2, g3] = b5 - b4.
"""
from __future__ import annotations

import math

import numpy as np

from lm_envs.robot import Mode, RobotModel


class StratifiedModel:
    """Control fields, brackets and exact flows of one robot on S1."""

    def __init__(self, model: RobotModel):
        self.model = model
        self.dim = 2 + len(model.sliders)

    # ----------------------------------------------------------------- fields
    def field_names(self) -> tuple[str, ...]:
        return ("free", "locomotion", "manipulation") if len(self.model.sliders) == 2 else ("contact", "free")

    def _mode_of(self, name: str) -> Mode:
        robot = self.model.name
        if name == "free":
            return Mode.FREE
        if name == "contact":
            return Mode.LOCOMOTION if robot == "R1" else Mode.MANIPULATION
        return {"locomotion": Mode.LOCOMOTION, "manipulation": Mode.MANIPULATION,
                "loco_manip": Mode.LOCO_MANIP}[name]

    def _add_delta(self, v: np.ndarray, mode: Mode, amount: float) -> np.ndarray:
        """Add a change ``amount`` of delta = xi - alpha in ``mode`` to the slider
        coordinates of v (split by RobotModel.split: R1 xi, R2 alpha, R3 both)."""
        dxi, dal = self.model.split(mode)
        if self.model.name == "R1":
            v[0] += amount * dxi
        elif self.model.name == "R2":
            v[0] += amount * dal
        else:
            v[0] += amount * dxi
            v[3] += amount * dal
        return v

    def field(self, name: str, q: np.ndarray) -> np.ndarray:
        """Value of a control field at q (unit theta1 rate)."""
        v = np.zeros(self.dim)
        v[1], v[2] = 1.0, -2.0
        mode = self._mode_of(name)
        if mode == Mode.FREE:
            return v
        return self._add_delta(v, mode, self.model.leaf_rate(q[1]))

    def bracket(self, a: str, b: str, q: np.ndarray) -> np.ndarray:
        """Analytic [a, b] at q (fields depend on q only through theta1)."""
        def dfield(name: str) -> np.ndarray:  # d(field)/d(theta1)
            mode = self._mode_of(name)
            v = np.zeros(self.dim)
            if mode == Mode.FREE:
                return v
            return self._add_delta(v, mode, 2.0 * self.model.params.l * math.cos(q[1]))
        fa, fb = self.field(a, q), self.field(b, q)
        return dfield(b) * fa[1] - dfield(a) * fb[1]

    # ------------------------------------------------------------------ flows
    def flow(self, name: str, q: np.ndarray, t: float) -> np.ndarray:
        """Exact flow of a field for duration t (theta1 changes by t): paper eq.
        53/54/61/87 with the factor l restored and the rolling term."""
        q = np.array(q, dtype=float)
        th0 = q[1]
        out = q.copy()
        out[1] = th0 + t
        out[2] = q[2] - 2.0 * t
        mode = self._mode_of(name)
        if mode != Mode.FREE:
            self._add_delta(out, mode, self.model.delta_change(th0, th0 + t))
        return out

    def loop(self, x: str, y: str, q: np.ndarray, eps: float) -> np.ndarray:
        """Run (X, Y, -X, -Y), each leg of duration eps (negative eps: legs reversed)."""
        for name, t in ((x, eps), (y, eps), (x, -eps), (y, -eps)):
            q = self.flow(name, q, t)
        return q
