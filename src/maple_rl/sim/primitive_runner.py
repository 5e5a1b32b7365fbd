"""Runs one primitive to completion with low-level steps on a simulator backend."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from maple_rl.sim.controller import Command
from maple_rl.sim.primitives import Primitive, RobotState


@dataclass(frozen=True)
class Execution:
    """What running a primitive did."""

    steps: int  # low-level steps used
    completed: bool  # the primitive reached its goal (False: ran out of steps or was cut)
    cut: bool  # stopped early because the episode's low-level budget ran out


def run_primitive(
    primitive: Primitive,
    params: np.ndarray,
    state: RobotState,
    apply: Callable[[Command], RobotState],
    budget: int,
) -> Execution:
    """Reset `primitive` with `params` and step it through `apply` until done, out of steps or budget."""
    primitive.reset(params, state)
    limit = min(primitive.max_steps, budget)
    steps = 0
    while steps < limit:
        state = apply(primitive.command(state))
        steps += 1
        primitive.observe(state)
        if primitive.done:
            break
    cut = not primitive.done and steps < primitive.max_steps
    return Execution(steps=steps, completed=primitive.done, cut=cut)
