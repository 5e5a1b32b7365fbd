"""Shared fixtures: real robosuite environments, built once per test session."""

from __future__ import annotations

import pytest

import maple_rl

ALL_PRIMITIVES = ("atomic", "reach", "grasp", "push", "release", "align")


@pytest.fixture(scope="session")
def lift_env():
    """A real robosuite Lift primitive environment with every primitive, including align."""
    env = maple_rl.make("lift", primitives=ALL_PRIMITIVES)
    yield env
    env.close()


@pytest.fixture(scope="session")
def smoke_lift_run(tmp_path_factory):
    """A one-epoch smoke-preset Lift run with tiny budgets (a trained run for the tools that load one)."""
    budgets = {"epochs": "1", "warmup_steps": "40", "expl_steps_per_epoch": "40", "eval_steps": "40"}
    cfg = maple_rl.apply_overrides(maple_rl.load_preset("smoke"), budgets)
    return maple_rl.train(cfg, out=tmp_path_factory.mktemp("runs"))
