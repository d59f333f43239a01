"""pygame rendering: ``rgb_array`` draws on an off-screen Surface (no display
needed); ``human`` opens a window lazily on the first frame."""
from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from lm_envs.robot import Mode, RobotModel

WIDTH, HEIGHT = 640, 360
SCALE = 70.0            # pixels per metre
SHOULDER_ROW = 200      # pixel row of the contact line y = 0

COLOURS = {
    "bg": (250, 250, 247), "obstacle": (150, 150, 160), "obstacle_hit": (230, 120, 0), "ground": (120, 110, 100), "platform": (200, 60, 60),
    "mark": (255, 225, 225), "base": (40, 40, 40), "link1": (40, 90, 200),
    "link2": (60, 140, 230), "foot": (20, 20, 20), "goal_base": (40, 160, 60),
    "goal_platform": (220, 120, 30), "force": (150, 0, 150), "text": (20, 20, 20),
}
MODE_COLOURS = {Mode.FREE: (90, 90, 90), Mode.LOCOMOTION: (40, 90, 200),
                Mode.MANIPULATION: (200, 60, 60), Mode.LOCO_MANIP: (140, 60, 170)}


class Renderer:
    def __init__(self, model: RobotModel, render_mode: str):
        if render_mode == "rgb_array":
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        import pygame

        self.pg = pygame
        self.model = model
        self.render_mode = render_mode
        pygame.font.init()
        self.font = pygame.font.SysFont(None, 20)
        self.surface = pygame.Surface((WIDTH, HEIGHT))
        self.window = None
        self.clock = None
        self.centre: float | None = None

    def _px(self, x: float, y: float) -> tuple[int, int]:
        return int(WIDTH / 2 + (x - self.centre) * SCALE), int(SHOULDER_ROW - y * SCALE)

    def draw(self, s: dict[str, float], goal: dict[str, float], mode: Mode,
             info: dict[str, Any], fps: int, obstacles: tuple = ()) -> np.ndarray | None:
        """One frame of state ``s``: shown in the window (human, returns None) or as an RGB array."""
        # follow the shoulder (R2: the platform's goal region stays in view)
        target = s["xi"] if self.model.has_base else 0.0
        if self.centre is None or abs(target - self.centre) > 2.5:
            self.centre = target
        self.surface.fill(COLOURS["bg"])
        self._draw_ground(s["alpha"], goal)
        for ox, oy, orad in obstacles:
            colour = COLOURS["obstacle_hit"] if info.get("collision") else COLOURS["obstacle"]
            self.pg.draw.circle(self.surface, colour, self._px(ox, oy), max(2, int(orad * SCALE)))
        self._draw_robot(s, info)
        self._draw_text(s, goal, mode, info)
        if self.render_mode == "human":
            self._show(fps)
            return None
        return np.ascontiguousarray(np.transpose(self.pg.surfarray.array3d(self.surface), (1, 0, 2)))

    def _draw_ground(self, alpha: float, goal: dict[str, float]) -> None:
        """The platform with its markings and goal (or the ground), and the base goal."""
        pg, m, c, surf = self.pg, self.model, COLOURS, self.surface
        y_surf = -m.params.foot_radius
        if m.has_platform:
            half = 0.5 * m.params.platform_length
            x0, y0 = self._px(alpha - half, y_surf)
            x1, y1 = self._px(alpha + half, y_surf - 0.3)
            pg.draw.rect(surf, c["platform"], pg.Rect(x0, y0, x1 - x0, y1 - y0))
            k0 = math.ceil((self.centre - 6 - alpha) / 0.5)
            for k in range(k0, k0 + 25):   # markings every 0.5 m, so motion is visible
                mx, my = self._px(alpha + 0.5 * k, y_surf)
                pg.draw.line(surf, c["mark"], (mx, my + 2), (mx, my + 5 + 4 * (k % 2 == 0)), 2)
            gx, gy = self._px(goal["alpha"], y_surf - 0.3)
            pg.draw.polygon(surf, c["goal_platform"], [(gx, gy + 2), (gx - 7, gy + 14), (gx + 7, gy + 14)])
            ax, ay = self._px(alpha, y_surf - 0.3)
            pg.draw.line(surf, c["text"], (ax, ay), (ax, ay + 14), 2)
        else:
            x0, y0 = self._px(self.centre - 6, y_surf)
            pg.draw.rect(surf, c["ground"], pg.Rect(0, y0, WIDTH, HEIGHT - y0))
        if m.has_base:                  # groove of the base and the base goal
            gx, gy = self._px(goal["xi"], 0.0)
            pg.draw.line(surf, c["goal_base"], (gx, gy - 40), (gx, gy + 6), 3)
            pg.draw.circle(surf, c["goal_base"], (gx, gy - 44), 5)

    def _draw_robot(self, s: dict[str, float], info: dict[str, Any]) -> None:
        """The base, the two links, the foot and the contact force."""
        pg, m, c, surf = self.pg, self.model, COLOURS, self.surface
        r = m.params.foot_radius
        xi, th1, th2 = s["xi"], s["theta1"], s["theta2"]
        sx, sy = self._px(xi, 0.0)
        pg.draw.line(surf, (190, 190, 190), (0, sy), (WIDTH, sy), 1)
        pg.draw.rect(surf, c["base"], pg.Rect(sx - 18, sy - 10, 36, 20), border_radius=3)
        ex, ey = m.elbow(xi, th1)
        fx, fy = m.foot(xi, th1, th2)
        pg.draw.line(surf, c["link1"], (sx, sy), self._px(ex, ey), 6)
        pg.draw.line(surf, c["link2"], self._px(ex, ey), self._px(fx, fy), 6)
        pg.draw.circle(surf, c["foot"], self._px(fx, fy), max(3, int(r * SCALE)))
        pg.draw.circle(surf, (255, 255, 255), (sx, sy), 4)
        pg.draw.circle(surf, (255, 255, 255), self._px(ex, ey), 4)
        if info.get("contact"):
            ft, fn = info["contact_force"]
            px, py = self._px(fx, fy - r)
            k = 40.0  # pixels per newton
            pg.draw.line(surf, c["force"], (px, py), (int(px + k * ft), int(py - k * fn)), 3)

    def _draw_text(self, s: dict[str, float], goal: dict[str, float], mode: Mode, info: dict[str, Any]) -> None:
        """The robot, mode and stratum; the errors to the goal; the slip."""
        font, surf = self.font, self.surface
        text = f"{self.model.name}  mode {Mode(int(mode)).name}  {info.get('stratum', '')}"
        surf.blit(font.render(text, True, MODE_COLOURS[Mode(int(mode))]), (10, 10))
        errs = "  ".join(f"{k}: {s[k]:+.3f} -> {v:+.3f} m" for k, v in goal.items())
        surf.blit(font.render(errs, True, COLOURS["text"]), (10, 30))
        if info.get("slip", 0.0) > 1e-4:
            surf.blit(font.render(f"slip {1000 * info['slip']:.1f} mm", True, (200, 0, 0)), (10, 50))

    def _show(self, fps: int) -> None:
        """The frame in the window (opened on first use), at ``fps``."""
        pg = self.pg
        if self.window is None:
            pg.display.init()
            self.window = pg.display.set_mode((WIDTH, HEIGHT))
            pg.display.set_caption(f"lm_envs {self.model.name}")
            self.clock = pg.time.Clock()
        self.window.blit(self.surface, (0, 0))
        pg.event.pump()
        pg.display.flip()
        self.clock.tick(fps)

    def close(self) -> None:
        if self.window is not None:
            self.pg.display.quit()
            self.window = None
