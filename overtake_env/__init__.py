"""overtake_env: reinforcement learning for autonomous overtaking on realistic vehicle dynamics.

Importing the package registers ``overtake/Rural-v0`` and ``overtake/Highway-v0`` with Gymnasium;
it loads neither torch, pygame nor matplotlib.
"""

import sys

if sys.argv[:1] == ["-m"]:  # `python -m` is importing its packages: Ctrl-C gives one line, not a traceback
    from overtake_env.cli import exit_on_startup_interrupt

    exit_on_startup_interrupt()

from gymnasium.envs.registration import register, registry

from overtake_env.config import ConfigError
from overtake_env.kernel_cache import drop_stale_kernels

drop_stale_kernels()  # before any kernel loads: numba's cache does not see a changed callee's file

__version__ = "0.1.0"
__all__ = ["ENV_IDS", "ConfigError", "__version__"]

#: The registered environment ids and their scenario files.
ENV_IDS = {"overtake/Rural-v0": "rural", "overtake/Highway-v0": "highway"}

for _env_id, _scenario in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point="overtake_env.envs:OvertakeEnv",
                 vector_entry_point="overtake_env.envs.vector:OvertakeVectorEnv",
                 kwargs={"scenario": _scenario}, max_episode_steps=None)
