"""The zoo's lists of classes (``env_wrapper``, ``callback`` in a conf file or an
agent.json), checked against an allow-list: a name is looked up, never imported."""
from __future__ import annotations

from typing import Any


def check_zoo_list(spec: Any, allowed: dict[str, type], what: str) -> list[tuple[str, dict]]:
    """[(name, kwargs)] of a zoo list ([{'module.Class': kwargs} or 'module.Class', ...]),
    each name one of ``allowed`` and each kwargs a dict of plain data; ValueError otherwise."""
    items = [spec] if isinstance(spec, (str, dict)) else spec
    if not isinstance(items, (list, tuple)):
        raise ValueError(f"{what} must be a list of 'module.Class' or {{'module.Class': {{kwargs}}}}, got {spec!r}")
    out = []
    for item in items:
        if isinstance(item, dict) and len(item) == 1:
            (name, kwargs), = item.items()
        elif isinstance(item, str):
            name, kwargs = item, {}
        else:
            raise ValueError(f"{what}: entry {item!r} must be 'module.Class' or {{'module.Class': {{kwargs}}}}")
        if name not in allowed:
            raise ValueError(f"{what}: {name!r} is not one of this project's classes; valid: {sorted(allowed)}")
        kwargs = kwargs or {}
        if not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs) or not all(
                _plain(v) for v in kwargs.values()):
            raise ValueError(f"{what}: the arguments of {name} must be a dict of numbers, strings, booleans and "
                             f"lists, got {kwargs!r}")
        out.append((name, dict(kwargs)))
    return out


def _plain(value: Any) -> bool:
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    return value is None or isinstance(value, (bool, int, float, str))
