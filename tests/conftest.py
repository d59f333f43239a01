import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import pytest  # noqa: E402

import lm_envs  # noqa: E402,F401  (registers the envs)

ENV_IDS = list(lm_envs.ENV_IDS)


@pytest.fixture(params=ENV_IDS)
def env_id(request):
    return request.param


def pytest_collection_modifyitems(config, items):
    """Tests marked ``early`` (the suite's longest) run first, so that with ``-n 2``
    the other worker shares out the rest while they run instead of after."""
    items.sort(key=lambda item: item.get_closest_marker("early") is None)
