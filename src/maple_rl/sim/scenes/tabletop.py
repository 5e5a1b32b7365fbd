"""The shared base of the custom robosuite scenes: a Panda at a table, free objects, fixed scenery.

A scene subclass lists its free objects with their placement ranges and adds fixed scenery (bins,
blocks, coloured areas) to the arena. Reward, success and observation live in the maple-rl task
(`maple_rl.sim.tasks`), so the scene's own `reward` is 0. robosuite's environment metaclass
registers every subclass by class name, so importing a scene module makes `suite.make(name)` work.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from maple_rl.sim.robosuite_setup import import_robosuite

import_robosuite()
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import TableArena  # noqa: E402
from robosuite.models.objects import MujocoObject  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402
from robosuite.utils.mjcf_utils import new_body, new_geom  # noqa: E402
from robosuite.utils.placement_samplers import (  # noqa: E402
    SequentialCompositeSampler,
    UniformRandomSampler,
)

# The original MAPLE environments move the table 7.5 cm towards the robot
# (docs/original_code.md#environments-and-task-rewards).
MAPLE_TABLE_OFFSET = (-0.075, 0.0, 0.8)
TABLE_FULL_SIZE = (0.8, 0.8, 0.05)


@dataclass(frozen=True)
class Placement:
    """Where a free object starts: table-relative x/y ranges and a yaw range (None: unrotated)."""

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    rotation: tuple[float, float] | float | None = None


class TabletopScene(ManipulationEnv):
    """A Panda in front of a table with randomly placed free objects and fixed scenery."""

    def __init__(
        self,
        robots: Any,
        table_full_size: tuple[float, float, float] = TABLE_FULL_SIZE,
        table_offset: tuple[float, float, float] = MAPLE_TABLE_OFFSET,
        reward_scale: float | None = None,
        reward_shaping: bool = True,
        **kwargs: Any,
    ) -> None:
        # reward_scale / reward_shaping are accepted for robosuite's interface; the task rewards.
        self.table_full_size = table_full_size
        self.table_offset = np.array(table_offset, dtype=float)
        self.reward_scale = reward_scale
        self.reward_shaping = reward_shaping
        super().__init__(robots=robots, **kwargs)

    # -- what a scene defines ------------------------------------------------------------------
    def free_objects(self) -> list[tuple[MujocoObject, Placement]]:
        """The movable objects and where they start, in placement order."""
        raise NotImplementedError

    def add_scenery(self, arena: TableArena) -> None:
        """Add fixed bodies (bins, blocks, areas) to the arena; positions in the world frame."""

    def setup_scene_references(self) -> None:
        """Look up scene-specific ids once the simulation exists."""

    # -- robosuite hooks -----------------------------------------------------------------------
    def _load_model(self) -> None:
        super()._load_model()
        robot = self.robots[0].robot_model
        robot.set_base_xpos(robot.base_xpos_offset["table"](self.table_full_size[0]))
        arena = TableArena(table_full_size=self.table_full_size, table_offset=self.table_offset)
        arena.set_origin([0, 0, 0])
        self.add_scenery(arena)
        placed = self.free_objects()
        self.objects = [obj for obj, _ in placed]
        self.placement_initializer = SequentialCompositeSampler(name="SceneSampler")
        for obj, where in placed:
            self.placement_initializer.append_sampler(
                UniformRandomSampler(
                    name=f"{obj.name}Sampler",
                    mujoco_objects=obj,
                    x_range=where.x_range,
                    y_range=where.y_range,
                    rotation=where.rotation,
                    ensure_object_boundary_in_range=False,
                    ensure_valid_placement=True,
                    reference_pos=self.table_offset,
                    z_offset=0.005,
                    rng=self.rng,
                )
            )
        self.model = ManipulationTask(
            mujoco_arena=arena,
            mujoco_robots=[r.robot_model for r in self.robots],
            mujoco_objects=self.objects,
        )

    def _setup_references(self) -> None:
        super()._setup_references()
        self.object_body_ids = {obj.name: self.sim.model.body_name2id(obj.root_body) for obj in self.objects}
        self.setup_scene_references()

    def _reset_internal(self) -> None:
        super()._reset_internal()
        for pos, quat, obj in self.placement_initializer.sample().values():
            self.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([np.array(pos), np.array(quat)]))

    def reward(self, action: Any = None) -> float:
        """Unused: maple-rl's task computes the reward."""
        return 0.0

    def _check_success(self) -> bool:
        return False

    # -- helpers -------------------------------------------------------------------------------
    def table_point(self, offset: tuple[float, float, float]) -> np.ndarray:
        """A world point given relative to the table top's centre."""
        return self.table_offset + np.asarray(offset, dtype=float)


def static_box(
    name: str,
    world_pos: np.ndarray,
    half_size: tuple[float, float, float],
    rgba: tuple[float, float, float, float],
    collide: bool = True,
) -> Any:
    """A fixed box body (collision + visual geom, or visual only) at a world position."""
    body = new_body(name=name, pos=tuple(world_pos))
    if collide:
        # Group 0 collides but robosuite's cameras do not draw it; the group-1 twin below is what shows.
        body.append(new_geom(name=f"{name}_geom", type="box", size=half_size, rgba=rgba, group=0))
    visual_name = f"{name}_visual" if collide else f"{name}_geom"
    body.append(
        new_geom(
            name=visual_name, type="box", size=half_size, rgba=rgba, group=1, contype="0", conaffinity="0"
        )
    )
    return body
