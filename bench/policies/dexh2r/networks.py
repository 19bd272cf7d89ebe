"""DexH2R's encoders (paper Fig. "network" and its encoder table) as an SB3 features extractor.

Every state entry has its own MLP encoder of the paper's sizes; the features are concatenated
and fed to the actor-critic MLPs. The object shape is encoded from a 1024-point surface cloud
by a PointNet-style network (shared per-point MLP 3 → 256 → 64, then a max over points):
the paper's pretrained PointNeXt is not available offline, so this encoder is **trained end to
end** with the policy. The clouds of every catalog object (seen and unseen) are a fixed buffer
of the extractor; the state carries the object's catalog index, and only the objects present
in a batch are encoded. Without gradients (collecting rollouts, evaluating) the codes of all
catalog objects are computed once per parameter update and reused.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from bench.policies.ppo.storage import EXTRACTORS

ENCODER_SIZES: Mapping[str, tuple[int, ...]] = {
    "object_scale": (64,),
    "human_trajectory": (512, 256),
    "joints": (128,),
    "object_poses": (128,),
    "follow_distances": (128,),
    "hand_object": (128,),
    "contacts": (128,),
}
"""Hidden and output sizes of each entry's MLP encoder (the paper's table, input size first there)."""
SHAPE_SIZES = (256, 64)
"""The shape encoder's per-point layers (the paper's [1024, 256, 64])."""


def mlp(inputs: int, sizes: Sequence[int]) -> nn.Sequential:
    """Linear + ELU layers ``inputs → sizes[0] → … → sizes[-1]``."""
    layers: list[nn.Module] = []
    for size in sizes:
        layers += [nn.Linear(inputs, size), nn.ELU()]
        inputs = size
    return nn.Sequential(*layers)


class PointNetEncoder(nn.Module):
    """f(P) = max_i MLP(p_i) over the points p_i of a cloud P (K, 3) → (out,)."""

    def __init__(self, sizes: Sequence[int] = SHAPE_SIZES):
        super().__init__()
        self.per_point = mlp(3, sizes)
        self.out_features = sizes[-1]

    def forward(self, clouds: torch.Tensor) -> torch.Tensor:
        """(B, K, 3) clouds → (B, out) codes."""
        return self.per_point(clouds).amax(dim=1)


class DexH2RExtractor(BaseFeaturesExtractor):
    """Concatenated encoder features of a DexH2R state (a Dict observation).

    Args:
        observation_space: The env's Dict space (entries of :mod:`bench.policies.dexh2r.observations`).
        point_clouds: (M, 1024, 3) surface clouds of the catalog objects, centred on their
            centres of mass, in catalog order.
    """

    def __init__(self, observation_space: gym.spaces.Dict, point_clouds: np.ndarray):
        encoders = {
            key: mlp(int(np.prod(observation_space[key].shape)), sizes)
            for key, sizes in ENCODER_SIZES.items()
            if key in observation_space.spaces
        }
        shape = PointNetEncoder()
        features = shape.out_features + sum(e[-2].out_features for e in encoders.values())
        super().__init__(observation_space, features_dim=features)
        self.encoders = nn.ModuleDict(encoders)
        self.shape_encoder = shape
        self.register_buffer(
            "point_clouds", torch.as_tensor(np.asarray(point_clouds), dtype=torch.float32)
        )
        self._codes: tuple[int, torch.Tensor] | None = None

    def shape_codes(self, index: torch.Tensor) -> torch.Tensor:
        """Shape codes (B, 64) of catalog indices (B,)."""
        if torch.is_grad_enabled():
            present, inverse = torch.unique(index, return_inverse=True)
            return self.shape_encoder(self.point_clouds[present])[inverse]
        version = sum(p._version for p in self.shape_encoder.parameters())
        if self._codes is None or self._codes[0] != version:
            self._codes = (version, self.shape_encoder(self.point_clouds))
        return self._codes[1][index]

    def __getstate__(self) -> dict:
        """The module without its cached codes. A pickled copy (what a rollout worker gets)
        starts with fresh parameter version counters, so a cached version number would no
        longer tell whether the codes are those of the current parameters."""
        state = super().__getstate__()
        state["_codes"] = None
        return state

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        index = observations["object_index"].reshape(-1).round().long()
        shape_codes = self.shape_codes(index)
        parts = [shape_codes] + [
            encoder(observations[key].reshape(len(index), -1))
            for key, encoder in self.encoders.items()
        ]
        return torch.cat(parts, dim=1)


EXTRACTORS.register("DexH2RExtractor", DexH2RExtractor)  # stored DexH2R policies name it
