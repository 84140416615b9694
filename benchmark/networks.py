"""The pieces every learner's networks are built of, from a config's ``policy`` section: the layer
widths within bounds, the activation, and the observation scaler that lives inside the policy."""

from __future__ import annotations

import torch
from stable_baselines3.common.torch_layers import FlattenExtractor

# Far above the paper's 2 x 32 network (a policy of 2 x 32 stores 17 kB of tensors): what a config
# may ask for before anything is built.
MAX_WIDTH = 4096
MAX_LAYERS = 16


class BoundsScaler(FlattenExtractor):
    """Maps each observation component from its [low, high] bounds to [-1, 1] before the MLP.

    The state's components span very different ranges (p_y 0.64 m, the flipper angles 2.7 rad),
    and the decisions hinge on a few centimetres of p_y; a fixed affine map, unlike running
    statistics, is part of the saved policy and identical in every run.
    """

    centre: torch.Tensor  # buffers, saved with the policy
    half_range: torch.Tensor

    def __init__(self, observation_space):
        super().__init__(observation_space)
        low = torch.as_tensor(observation_space.low, dtype=torch.float32)
        high = torch.as_tensor(observation_space.high, dtype=torch.float32)
        self.register_buffer("centre", (high + low) / 2)
        self.register_buffer("half_range", (high - low) / 2)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return super().forward((observations - self.centre) / self.half_range)


ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}


def checked_arch(policy: dict, key: str = "net_arch") -> list[int]:
    """The ``policy`` section's layer widths under ``key`` (``net_arch``, the actor's; a critic's or a
    value network's own), refused unless within :data:`MAX_LAYERS` and :data:`MAX_WIDTH`."""
    arch = policy[key]
    if not (
        isinstance(arch, list)
        and 1 <= len(arch) <= MAX_LAYERS
        and all(isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_WIDTH for w in arch)
    ):
        raise ValueError(
            f"policy.{key} must be a list of 1 to {MAX_LAYERS} layer widths from 1 to {MAX_WIDTH}, got {arch!r}"
        )
    return list(arch)


def activation(policy: dict) -> type[torch.nn.Module]:
    if policy["activation"] not in ACTIVATIONS:
        raise ValueError(f"policy.activation must be one of {sorted(ACTIVATIONS)}, got {policy['activation']!r}")
    return ACTIVATIONS[policy["activation"]]
