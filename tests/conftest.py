import importlib
import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import pytest  # noqa: E402

import lm_envs  # noqa: E402,F401  (registers the envs)

# The optional packages the library imports lazily, imported here before any test ran.
# h5py (Minari's storage) alone loads dozens of extension modules; on Python 3.11 a garbage
# collector finalizer that imports (a warning does) while one of them is being imported
# raises ``KeyError: <thread id>`` from importlib's module lock (CPython gh-91351, fixed in
# 3.12), and mid-suite there is garbage to collect.
for _module in ("h5py", "minari.dataset._storages.hdf5_storage", "stable_baselines3", "safetensors.numpy",
                "imageio"):
    try:
        importlib.import_module(_module)
    except ImportError:
        pass

ENV_IDS = list(lm_envs.ENV_IDS)


@pytest.fixture(params=ENV_IDS)
def env_id(request):
    return request.param


def pytest_collection_modifyitems(config, items):
    """Tests marked ``early`` (the suite's longest) run first, so that with ``-n 2``
    the other worker shares out the rest while they run instead of after."""
    items.sort(key=lambda item: item.get_closest_marker("early") is None)
