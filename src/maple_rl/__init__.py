"""maple-rl: MAPLE with parameterized behaviour primitives on robosuite 1.5.

The public API, one import away:

    import maple_rl
    env = maple_rl.make("lift")  # or gymnasium.make("maple_rl/Lift-v0")
    run_dir = maple_rl.train(maple_rl.load_preset("smoke"))
"""

from typing import Any

from maple_rl.sim.registry import make, register_gym_ids, register_task, task_names
from maple_rl.sim.wrappers import FlatActionWrapper
from maple_rl.version import __version__

# The training API imports torch; it loads on first use so `import maple_rl` stays light.
_TRAINING_API = (
    "TrainConfig",
    "apply_overrides",
    "evaluate_run",
    "load_agent",
    "load_preset",
    "train",
)

__all__ = ["FlatActionWrapper", "make", "register_task", "task_names", "__version__", *_TRAINING_API]

register_gym_ids()


def __getattr__(name: str) -> Any:
    if name in _TRAINING_API:
        import maple_rl.training

        return getattr(maple_rl.training, name)
    raise AttributeError(f"module 'maple_rl' has no attribute {name!r}")
