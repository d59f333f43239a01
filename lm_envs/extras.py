"""Optional extras: a clear error naming the extra to install, as Gymnasium does for box2d.

The core (``lm_envs``, ``baselines``) needs only gymnasium, pymunk, numpy and pygame.
Training and evaluation (``agents``) need the ``train`` extra, demonstrations the
``demos`` extra, videos the ``video`` extra, sweeps the ``sweep`` extra, the geometric
planner (OMPL) the ``plan`` extra (see pyproject.toml).
"""
from __future__ import annotations

import importlib
from types import ModuleType

EXTRAS = {"agent": ("torch", "stable_baselines3", "safetensors"), "demo": ("torch", "imageio"),
          "train": ("torch", "stable_baselines3", "yaml", "matplotlib"),
          "demos": ("minari",), "video": ("imageio", "moviepy"), "sweep": ("ray", "optuna"), "plan": ("ompl",),
          "offline": ("d3rlpy",), "docs": ("sphinx",)}


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module`` or raise ImportError telling how to install ``extra``."""
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}; valid: {sorted(EXTRAS)}")
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ImportError(f"{what} needs {module!r}, which is not installed: "
                          f"pip install \"lm_envs[{extra}]\"") from err
