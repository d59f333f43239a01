"""The agents shipped with the package, loadable by name from an installed copy::

    agents.load_policy("LMRobot-R3-v0")      # a shipped agent, by name
    agents.pretrained.names()                # the names there are

Each is a saved agent directory beside this file (README.md says how each was made).
"""
from __future__ import annotations

import os

HERE = os.path.dirname(os.path.abspath(__file__))


def names() -> list[str]:
    """The shipped agents' names (their directories here)."""
    return sorted(d for d in os.listdir(HERE) if os.path.isfile(os.path.join(HERE, d, "agent.json")))


def path(name: str) -> str:
    """The directory of a shipped agent (ValueError naming the valid names)."""
    if name not in names():
        raise ValueError(f"no shipped agent {name!r}; shipped: {names()}")
    return os.path.join(HERE, name)


def resolve(name_or_path: str) -> str:
    """A shipped agent's directory for its name; anything else as given (a path)."""
    if isinstance(name_or_path, str) and not os.path.exists(name_or_path) and name_or_path in names():
        return os.path.join(HERE, name_or_path)
    return name_or_path
