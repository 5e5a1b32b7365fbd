"""A stacked network's weights in its compute dtype, cut per member once per weight version.

Converting and slicing each weight on every call costs a noticeable share of an update at MAPLE's
sizes (docs/performance.md#learner-the-update), so `FusedStackedMLP` builds the cut weights once per
dtype and weight version and reuses them until a parameter changes.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import torch
from torch import Tensor


class MemberWeights:
    """A stacked network's parameters in one compute dtype, stacked and cut into per-member matrices.

    `stacked[layer]` holds all members' (n, in, out) weights, `w_t[layer][m]` member m's (out, in)
    transpose (a view, as the fused linear takes it), `b[layer][m]` its (out,) bias.
    """

    def __init__(self, params: Sequence[Tensor], dtype: torch.dtype) -> None:
        num_layers = len(params) // 2
        self.dtype, self.num_layers, self.num_members = dtype, num_layers, len(params[0])
        self.stacked = [p.detach().to(dtype) for p in params[:num_layers]]  # (n, in, out) per layer
        self.w_t = [[w.T for w in layer.unbind(0)] for layer in self.stacked]
        self.b = [p.detach()[:, 0].to(dtype).unbind(0) for p in params[num_layers:]]


class WeightCache:
    """`MemberWeights` per dtype, rebuilt only when a parameter changed.

    In-place ops bump a parameter's version counter and `load_state_dict` copies in place; fused
    optimizers and writes through `.data` bump none, so after those call `invalidate`
    (`StaleAfterStep` does after every step of an optimizer).
    """

    def __init__(self) -> None:
        self.entries: dict[torch.dtype, tuple[tuple, MemberWeights]] = {}
        self.invalidations = 0

    def get(self, params: Sequence[Tensor], dtype: torch.dtype) -> MemberWeights:
        """The parameters `params` (weights, then biases) in `dtype`, from the cache where still current."""
        if torch.compiler.is_compiling():  # inductor traces the casts and slices itself
            return MemberWeights(params, dtype)
        key = (self.invalidations, *(p._version for p in params), *(p.data_ptr() for p in params))
        cached = self.entries.get(dtype)
        if cached is None or cached[0] != key:
            cached = self.entries[dtype] = (key, MemberWeights(params, dtype))
        return cached[1]

    def invalidate(self) -> None:
        """Drop the cached weights (after a change that bypasses version counters)."""
        self.invalidations += 1


class StaleAfterStep:
    """An optimizer step hook: the networks' cached weights are stale after every step."""

    def __init__(self, networks: Iterable) -> None:
        self.networks = list(networks)

    def __call__(self, *_hook_args: object) -> None:
        """Invalidate each network's cached weights."""
        for network in self.networks:
            network.weights_changed()
