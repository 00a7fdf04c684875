"""overtake_env: reinforcement learning for autonomous overtaking on realistic vehicle dynamics.

Importing the package is cheap: it loads neither torch, pygame nor matplotlib.
"""

from overtake_env.config import ConfigError

__version__ = "0.1.0"
__all__ = ["ConfigError", "__version__"]
