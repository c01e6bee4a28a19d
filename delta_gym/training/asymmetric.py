"""An asymmetric actor-critic for SAC (Pinto et al. 2017, "Asymmetric Actor Critic"): privileged learning.

The observation is the Dict of ``delta_gym.envs.privileged.PrivilegedObservation``: ``"device"`` (what
a device knows) and ``"privileged"`` (what only the simulator knows). ``AsymmetricSACPolicy`` is SB3's
``MultiInputPolicy`` for SAC with separate features extractors (``share_features_extractor=False``):

- the actor's extractor (``DeviceExtractor``) reads **only** the ``"device"`` key, so the deployed
  policy needs nothing a device lacks, and ``control.residual.ResidualPolicyController`` can run it on
  the flat device observation (``"observation": "asymmetric"`` in the policy's metadata);
- each critic's extractor (SB3's ``CombinedExtractor``) reads both keys: with the true hand force, the
  critic can predict its own cost (held-out R^2 0.92 against < 0 without it, measured).

It saves and loads like any SB3 policy (``SAC.load``: the class is pickled by reference to this
module). ``callbacks.ResidualZeroInit`` zeroes its actor's mean layer as for the flat policy.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor
from stable_baselines3.sac.policies import Actor, MultiInputPolicy

from delta_gym.envs.privileged import DEVICE_KEY

__all__ = ["AsymmetricSACPolicy", "DeviceExtractor"]


class DeviceExtractor(BaseFeaturesExtractor):
    """The ``key`` entry of a Dict observation, flattened; every other key is ignored."""

    def __init__(self, observation_space: spaces.Dict, key: str = DEVICE_KEY) -> None:
        if not isinstance(observation_space, spaces.Dict) or key not in observation_space.spaces:
            raise ValueError(f"DeviceExtractor needs a Dict observation space with a {key!r} key")
        sub = observation_space.spaces[key]
        super().__init__(observation_space, int(spaces.flatdim(sub)))
        self.key = key
        self.flatten = th.nn.Flatten()

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        return self.flatten(observations[self.key])


class AsymmetricSACPolicy(MultiInputPolicy):
    """SAC's MultiInputPolicy whose actor reads only the ``"device"`` key and whose critics read all
    keys (``share_features_extractor`` is forced to False). ``device_key`` names the actor's key."""

    def __init__(self, *args: Any, device_key: str = DEVICE_KEY, **kwargs: Any) -> None:
        self.device_key = device_key
        kwargs["share_features_extractor"] = False
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        return super().make_actor(DeviceExtractor(self.observation_space, self.device_key))

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None):
        return super().make_critic(features_extractor or CombinedExtractor(self.observation_space))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["device_key"] = self.device_key
        return data
