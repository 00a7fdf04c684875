"""Policy classes of the project beyond Stable-Baselines3's own.

:class:`BoundedMeanPolicy` (``policy_kwargs.bounded_mean: true``, PPO on Box actions): SB3's
Gaussian policy with ``tanh`` on its mean, so the mean stays inside the action box [−1, 1].

Why: the env clips actions to [−1, 1]. An unbounded mean drifts beyond ±1 whenever the clipped
action pays (full pedal, "stay in the passing lane"); out there every exploration step clips to the
same action, the advantages carry no information about the direction back, and the mean keeps
drifting (measured: lateral-target means of 8–13 and pedal means of 3–10 after 5·10⁵ steps,
docs/learning.md). With the mean bounded, noise of std σ around it always reaches actions that differ.
The noise itself is SB3's (diagonal Gaussian or gSDE), the log-probabilities are those of the
Gaussian around the bounded mean (no change of variables: the squashing is on the mean, not on the
sample).
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

__all__ = ["POLICIES", "BoundedMeanPolicy"]


class BoundedMeanPolicy(ActorCriticPolicy):
    """:class:`~stable_baselines3.common.policies.ActorCriticPolicy` whose action mean is
    ``tanh(W z + b)`` (``action_net`` followed by ``nn.Tanh``)."""

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        # the optimiser built above holds the same parameter tensors: wrapping adds none
        self.action_net = nn.Sequential(self.action_net, nn.Tanh())


#: Project policies by the name a train config's ``policy`` key may give (beside SB3's aliases).
POLICIES: dict[str, type] = {"BoundedMeanPolicy": BoundedMeanPolicy}
