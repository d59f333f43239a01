"""numba's cache for lm_envs' compiled code (the controller every env steps with,
the obstacle layouts' grid search): on where a cache can be written, off (with one warning) where
none can; the one notice of a cold compile."""
from __future__ import annotations

import hashlib
import os
import warnings

import numba

# the sources numba compiles lm_envs' cached functions from (directly or through
# register_jitable and frozen globals); numba stamps a cached function with its own
# file only, so a change in any of these clears them all (_clear_stale)
COMPILED_FROM = ("_jit.py", "_kernel.py", "_task_rows.py", "_grid.py", "_chipmunk.py", "controller.py", "robot.py",
                 "task.py", "obstacles.py")
_STAMP = "lm_envs-sources.sha256"


def _cache_probe(x):
    return x


def _cache_dir() -> str | None:
    """Where numba caches this package's compiled code: a writable directory next to
    it, in ``NUMBA_CACHE_DIR`` or in the user's cache; None where none can be written
    (a read-only install with a read-only home)."""
    try:
        probe = numba.njit(cache=True)(_cache_probe)
    except RuntimeError:
        return None
    return getattr(getattr(probe, "_cache", None), "_cache_path", "")


def _clear_stale(path: str) -> None:
    """Remove lm_envs' cached functions in ``path`` unless they were compiled from the
    sources of :data:`COMPILED_FROM` as they are now (their digest, kept next to them)."""
    here = os.path.dirname(os.path.abspath(__file__))
    digest = hashlib.sha256()
    for name in COMPILED_FROM:
        with open(os.path.join(here, name), "rb") as f:
            digest.update(f.read())
    stamp, now = os.path.join(path, _STAMP), digest.hexdigest()
    try:
        with open(stamp) as f:
            if f.read() == now:
                return
    except OSError:
        pass
    stems = tuple(n[:-3] + "." for n in COMPILED_FROM)
    try:
        for name in os.listdir(path):
            if name.startswith(stems) and name.endswith((".nbi", ".nbc")):
                os.remove(os.path.join(path, name))
        with open(stamp, "w") as f:
            f.write(now)
    except OSError:                 # another process cleared it first, or a read-only corner: numba recompiles
        pass


_DIR = _cache_dir()
CACHE = _DIR is not None
if _DIR:
    _clear_stale(_DIR)
if not CACHE:
    warnings.warn("lm_envs: numba finds no writable cache for the compiled controller (read-only "
                  "install and home); it compiles in every process (~10 s). Set NUMBA_CACHE_DIR to a writable "
                  "directory to keep it.", RuntimeWarning, stacklevel=2)
_JIT = dict(cache=CACHE)
COMPILE_SECONDS = 10      # [s] a cold compile of step_batch on a loaded 2-core machine (measured)
_told = False


def tell_if_cold(dispatcher) -> None:
    """Say once per process, before its first compile, that a cold compile of
    ``dispatcher`` (a numba function, e.g. the controller's step) is coming."""
    global _told
    if _told:
        return
    _told = True
    cached = False
    try:
        cached = CACHE and os.path.exists(dispatcher._cache._cache_file._index_path)
    except AttributeError:          # another numba's internals: say nothing
        cached = True
    if not cached:
        warnings.warn(f"lm_envs: compiling the controller (numba), about {COMPILE_SECONDS} s once"
                      f"{' per install; cached after' if CACHE else ' per process (no writable cache)'}",
                      CompileNotice, stacklevel=4)


class CompileNotice(UserWarning):
    """The one notice of a cold compile (filter it with warnings.simplefilter)."""
