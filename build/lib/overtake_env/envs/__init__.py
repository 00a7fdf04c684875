"""The Gymnasium environments: ``overtake/Rural-v0`` and ``overtake/Highway-v0``."""

from overtake_env.envs.config import EnvConfig, load_env_config
from overtake_env.envs.overtake import OvertakeEnv

__all__ = ["EnvConfig", "OvertakeEnv", "load_env_config"]
