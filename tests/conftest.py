import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import pytest  # noqa: E402

import lm_envs  # noqa: E402,F401  (registers the envs)

ENV_IDS = list(lm_envs.ENV_IDS)


@pytest.fixture(params=ENV_IDS)
def env_id(request):
    return request.param
