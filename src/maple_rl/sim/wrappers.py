"""Wrappers for the primitive environment."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


def flatten_action(index: int, params: np.ndarray, num_primitives: int) -> np.ndarray:
    """The flat action `[one-hot (K) | parameters (P)]` of `(index, params)`: `FlatActionWrapper.action`'s
    inverse (no one-hot part for K = 1)."""
    if not 0 <= index < num_primitives:
        raise ValueError(f"primitive index {index} out of range for {num_primitives} primitives")
    one_hot = np.zeros(num_primitives if num_primitives > 1 else 0, np.float32)
    if num_primitives > 1:
        one_hot[index] = 1.0
    return np.concatenate([one_hot, np.asarray(params, np.float32).reshape(-1)])


class FlatActionWrapper(gym.ActionWrapper):
    """MAPLE's flat action layout: `[one-hot (K) | parameters (P)]` in one Box(-1, 1, (K + P,)).

    The primitive is the argmax of the first K entries, as in the original code; for K = 1 there is
    no one-hot part. Any library for continuous actions (Stable-Baselines3's SAC, CleanRL) can train
    on the wrapped env; `maple_rl.make(task, flat_action=True)` builds it wrapped.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.num_primitives = env.action_space[0].n
        self.param_dim = env.action_space[1].shape[0]
        self.one_hot_dim = self.num_primitives if self.num_primitives > 1 else 0
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.one_hot_dim + self.param_dim,), np.float32)

    def action(self, action: Any) -> tuple[int, np.ndarray]:
        """Split a flat action into (primitive index, parameters)."""
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"flat action must have {self.action_space.shape[0]} entries, got {action.shape[0]}"
            )
        index = int(np.argmax(action[: self.one_hot_dim])) if self.one_hot_dim else 0
        return index, action[self.one_hot_dim :]
