"""A spatial actor-critic for the task planner: a conv score map whose soft-argmax is the action.

The paper's policy is an MLP over the flattened 3×10×10 grid; it has to learn, separately for
each of the 100 cells, that a block there is worth aiming at unless an arm covers it (its
learning curve: docs/training.md). Whether a block is
a good task is a *local* question — a block in the cell, no arm on or next to it — so a small
convolution answers it once for every cell, and the action can point at the best-scoring cell
directly:

    scores   = conv(grid) + block_bias · grid[0]              (B, 10, 10)
    weights  = softmax(scores over the 100 cells)
    mean     = Σ weights · cell_centre (in action units, [-1, 1]²)   (B, 2)

The action stays the paper's Box(2) in [-1, 1] (snapped to the nearest remaining block by the
env) with SB3's diagonal Gaussian around ``mean``; the value head reads pooled conv features.
Both are a standard SB3 ``ActorCriticPolicy`` (PPO unchanged): :class:`SpatialSoftArgmaxPolicy`
only supplies the features extractor and initialises the action layer to pass the soft-argmax
through (it stays trainable). Saved models load with ``PPO.load`` wherever this module is
importable.

Grid convention as in :mod:`hrc_task_rl.core.grid`: row i along x, column j along y; cell
(i, j)'s centre in action units is (-1 + (2i + 1) / rows, -1 + (2j + 1) / cols), exactly the
``ActionMap`` image of the cell centre.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


def cell_centres(rows: int, cols: int) -> torch.Tensor:
    """(rows * cols, 2) cell centres in action units, row-major (index i * cols + j)."""
    x = -1.0 + (2.0 * torch.arange(rows, dtype=torch.float32) + 1.0) / rows
    y = -1.0 + (2.0 * torch.arange(cols, dtype=torch.float32) + 1.0) / cols
    xx, yy = torch.meshgrid(x, y, indexing="ij")
    return torch.stack([xx.reshape(-1), yy.reshape(-1)], dim=1)


class SoftArgmaxExtractor(BaseFeaturesExtractor):
    """Conv features of the (layers, rows, cols) grid (the paper's 3 layers first, layer 0
    the blocks; extra layers of :mod:`hrc_task_rl.core.observation` after them): the
    soft-argmax point, then pooled features.

    Output (B, 2 + 2 · channels): ``[mean_x, mean_y]`` (action units, the score map's
    softmax-expected cell centre), then the global average and max of the last hidden conv
    layer (for the value head).

    Args:
        observation_space: Box of shape (layers, rows, cols), layers >= 3.
        channels: hidden conv channels.
        block_bias: initial weight of the block layer added to the scores (a prior that the
            policy should point at a cell with a block; learnable). 5 rather than 2: fewer
            failures early in training on the surrogate (bench/ppo_surrogate.py; the
            comparison is in docs/training.md).
    """

    def __init__(self, observation_space: gym.spaces.Box, channels: int = 16,
                 block_bias: float = 5.0) -> None:
        shape = observation_space.shape
        if shape is None or len(shape) != 3 or shape[0] < 3:
            raise ValueError(f"expected a (layers >= 3, rows, cols) observation space, got "
                             f"{shape}")
        super().__init__(observation_space, features_dim=2 + 2 * channels)
        layers, rows, cols = shape
        self.hidden = nn.Sequential(
            nn.Conv2d(layers, channels, 3, padding=1), nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU())
        self.score = nn.Conv2d(channels, 1, 1)
        self.block_bias = nn.Parameter(torch.tensor(float(block_bias)))
        self.register_buffer("centres", cell_centres(rows, cols))

    def score_map(self, observations: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, rows * cols) cell scores and the (B, C, rows, cols) hidden features."""
        hidden = self.hidden(observations)
        scores = self.score(hidden)[:, 0] + self.block_bias * observations[:, 0]
        return scores.flatten(1), hidden

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        scores, hidden = self.score_map(observations)
        mean = torch.softmax(scores, dim=1) @ self.centres
        pooled = torch.cat([hidden.mean(dim=(2, 3)), hidden.amax(dim=(2, 3))], dim=1)
        return torch.cat([mean, pooled], dim=1)


class SpatialSoftArgmaxPolicy(ActorCriticPolicy):
    """ActorCriticPolicy over :class:`SoftArgmaxExtractor` whose action mean starts as its
    soft-argmax point.

    Defaults: no hidden policy layers (the action layer reads the extractor's features), a
    [64] tanh value MLP. After SB3 builds the networks (orthogonal init, gain 0.01 for the
    action layer), the action layer is set to pass the soft-argmax through (weight [I, 0],
    bias 0): a random initial action layer would scramble the point the conv map names.
    Every SB3 keyword (``log_std_init``, ``net_arch``, ...) still applies.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("features_extractor_class", SoftArgmaxExtractor)
        kwargs.setdefault("net_arch", {"pi": [], "vf": [64]})
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        if self.mlp_extractor.latent_dim_pi == self.features_dim:
            with torch.no_grad():
                self.action_net.weight.zero_()
                self.action_net.weight[:, :2] = torch.eye(2)
                self.action_net.bias.zero_()
