"""Session-wide test settings."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _demo_cache_in_a_temporary_folder(tmp_path_factory):
    """Cached demonstrations (agents.pretrain) go to a temporary folder, not ~/.cache, and SB3's default
    log folders to another, not the system's temporary folder."""
    mp = pytest.MonkeyPatch()
    mp.setenv("OVERTAKE_ENV_CACHE", str(tmp_path_factory.mktemp("cache")))
    # SB3 models trained without a logger of their own (PPO(...).learn in a test) make an empty
    # folder under the system's temporary folder each; these go to pytest's instead.
    mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))
    yield
    mp.undo()
