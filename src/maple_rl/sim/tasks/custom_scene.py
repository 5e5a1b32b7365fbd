"""The common part of the tasks built on maple-rl's own robosuite scenes (`maple_rl.sim.scenes`).

Such a task imports its scene module when it is constructed (registering the robosuite class),
observes its objects from the simulator, and has no robosuite reward multipliers: robosuite has
no version of these tasks, so there is no robosuite default to follow.
"""

from __future__ import annotations

import importlib
from typing import Any, ClassVar

import numpy as np

from maple_rl.errors import UserError
from maple_rl.sim.controller import yaw_of
from maple_rl.sim.tasks.base import Task

OBJECT_STATE_PER_OBJECT = 10  # position (3), quaternion xyzw (4), object minus gripper position (3)


class CustomSceneTask(Task):
    """A task on one of maple-rl's scenes; `observed` names the objects in the observation."""

    scene_module: ClassVar[str]
    observed: ClassVar[tuple[str, ...]]

    def __init__(self) -> None:
        importlib.import_module(self.scene_module)  # robosuite registers the scene class on import

    def stage_multipliers(self, which: str) -> dict[str, float]:
        """maple or uniform; robosuite has no defaults for a scene it does not ship."""
        if which == "robosuite":
            raise UserError(
                f"task {self.name!r} is a maple-rl scene that robosuite does not ship, so it has no "
                "'robosuite' reward multipliers; use reward_multipliers='maple' or 'uniform'"
            )
        return super().stage_multipliers(which)

    def object_state(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Per observed object: position, quaternion (xyzw), position relative to the gripper."""
        eef = gripper_pos(env)
        parts = []
        for name in self.observed:
            body = env.object_body_ids[name]
            pos = np.array(env.sim.data.body_xpos[body])
            wxyz = np.array(env.sim.data.body_xquat[body])
            parts += [pos, np.roll(wxyz, -1), pos - eef]
        return np.concatenate(parts + [self.extra_state(env)])

    def extra_state(self, env: Any) -> np.ndarray:
        """Task-specific observation entries after the per-object ones (none by default)."""
        return np.zeros(0)


def gripper_pos(env: Any) -> np.ndarray:
    """World position of the gripper's grip site."""
    return np.array(env.sim.data.site_xpos[env.robots[0].eef_site_id["right"]])


def gripper_yaw(env: Any) -> float:
    """The gripper's yaw relative to the reset (pointing down) orientation."""
    return yaw_of(np.array(env.sim.data.site_xmat[env.robots[0].eef_site_id["right"]]).reshape(3, 3))


def object_pos(env: Any, name: str) -> np.ndarray:
    """World position of a scene object's root body."""
    return np.array(env.sim.data.body_xpos[env.object_body_ids[name]])


def object_yaw(env: Any, name: str) -> float:
    """Yaw of a scene object about world z."""
    rot = env.sim.data.body_xmat[env.object_body_ids[name]].reshape(3, 3)
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


def scene_object(env: Any, name: str) -> Any:
    """The scene's MujocoObject called `name`."""
    return next(obj for obj in env.objects if obj.name == name)


def holds(env: Any, name: str, geoms: Any = None) -> bool:
    """Whether both finger pads touch the object (or the given geoms of it)."""
    target = geoms if geoms is not None else scene_object(env, name)
    return bool(env._check_grasp(gripper=env.robots[0].gripper, object_geoms=target))


def closeness(distance: float, scale: float) -> float:
    """MAPLE's shaped distance reward 1 - tanh(scale * distance), in (0, 1]."""
    return 1.0 - float(np.tanh(scale * distance))
