"""numba's cache for lm_envs' compiled code (the controller every env steps with,
the obstacle layouts' grid search): on where a cache can be written, off (with one warning) where
none can; the one notice of a cold compile."""
from __future__ import annotations

import os
import warnings

import numba


def _cache_probe(x):
    return x


def _cache_available() -> bool:
    """numba can cache this module's compiled code: a writable cache directory next to
    it, in ``NUMBA_CACHE_DIR`` or in the user's cache (a read-only install with a
    read-only home has none)."""
    try:
        numba.njit(cache=True)(_cache_probe)
    except RuntimeError:
        return False
    return True


CACHE = _cache_available()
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
