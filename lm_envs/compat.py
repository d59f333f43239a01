"""What differs across the Gymnasium versions lm_envs supports (1.0 to 1.4; pyproject.toml).

Gymnasium 1.0 (d3rlpy 2.8 pins it) has no ``AutoresetMode``: its vector envs reset a
finished env at the next step only. The batch (:mod:`lm_envs.vector`) implements all
three modes itself, so on 1.0 this module gives the enum of Gymnasium 1.1+, with the
same values.
"""
from __future__ import annotations

from enum import Enum

import gymnasium as gym

try:
    from gymnasium.vector import AutoresetMode
    GYMNASIUM_AUTORESET_MODES = True      # Gymnasium's own vector envs take autoreset_mode
except ImportError:                       # Gymnasium 1.0
    class AutoresetMode(Enum):            # type: ignore[no-redef]
        """Gymnasium 1.1's autoreset modes (its values), for Gymnasium 1.0."""

        NEXT_STEP = "NextStep"
        SAME_STEP = "SameStep"
        DISABLED = "Disabled"
    GYMNASIUM_AUTORESET_MODES = False

GYMNASIUM_VERSION = tuple(int(x) for x in gym.__version__.split(".")[:2])

__all__ = ["AutoresetMode", "GYMNASIUM_AUTORESET_MODES", "GYMNASIUM_VERSION"]
