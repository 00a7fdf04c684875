"""Session-wide test settings."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _demo_cache_in_a_temporary_folder(tmp_path_factory):
    """Cached demonstrations (agents.pretrain) go to a temporary folder, not ~/.cache."""
    mp = pytest.MonkeyPatch()
    mp.setenv("OVERTAKE_ENV_CACHE", str(tmp_path_factory.mktemp("cache")))
    yield
    mp.undo()
