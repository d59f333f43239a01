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
        pg, m, c = self.pg, self.model, COLOURS
        r = m.params.foot_radius
        xi, alpha = s["xi"], s["alpha"]
        th1, th2 = s["theta1"], s["theta2"]
        # follow the shoulder (R2: the platform's goal region stays in view)
        target = xi if m.has_base else 0.0
        if self.centre is None or abs(target - self.centre) > 2.5:
            self.centre = target
        surf = self.surface
        surf.fill(c["bg"])
        y_surf = -r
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
        # groove of the base and the base goal
        if m.has_base:
            gx, gy = self._px(goal["xi"], 0.0)
            pg.draw.line(surf, c["goal_base"], (gx, gy - 40), (gx, gy + 6), 3)
            pg.draw.circle(surf, c["goal_base"], (gx, gy - 44), 5)
        for ox, oy, orad in obstacles:
            colour = c["obstacle_hit"] if info.get("collision") else c["obstacle"]
            pg.draw.circle(surf, colour, self._px(ox, oy), max(2, int(orad * SCALE)))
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
        text = f"{m.name}  mode {Mode(int(mode)).name}  {info.get('stratum', '')}"
        surf.blit(self.font.render(text, True, MODE_COLOURS[Mode(int(mode))]), (10, 10))
        errs = "  ".join(f"{k}: {s[k]:+.3f} -> {v:+.3f} m" for k, v in goal.items())
        surf.blit(self.font.render(errs, True, c["text"]), (10, 30))
        if info.get("slip", 0.0) > 1e-4:
            surf.blit(self.font.render(f"slip {1000 * info['slip']:.1f} mm", True, (200, 0, 0)), (10, 50))
        if self.render_mode == "human":
            if self.window is None:
                pg.display.init()
                self.window = pg.display.set_mode((WIDTH, HEIGHT))
                pg.display.set_caption(f"lm_envs {m.name}")
                self.clock = pg.time.Clock()
            self.window.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(fps)
            return None
        return np.ascontiguousarray(np.transpose(pg.surfarray.array3d(surf), (1, 0, 2)))

    def close(self) -> None:
        if self.window is not None:
            self.pg.display.quit()
            self.window = None
