"""MAPLE's Nut Assembly scene: robosuite 1.5's NutAssemblyRound with the pegs of MAPLE's robosuite.

MAPLE's robosuite fork (`models/assets/arenas/pegs_arena.xml`, lines 45-51) stands both pegs at
x = 0.05 with a half-length of 0.05: their bottoms rest on the table top (z 0.80) and their tops are
at z 0.90. robosuite 1.5's arena puts them at x = 0.23 with a half-length of 0.10 (top at 0.95).
MAPLE also moves the table 7.5 cm toward the robot (its `scripts/train.py`, line 58), which moves
the nut's start region with it but not the pegs. Everything else (nuts, placement, reward, success
check) is robosuite 1.5's.
"""

from __future__ import annotations

from typing import Any

from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.tabletop import MAPLE_TABLE_OFFSET

import_robosuite()
from robosuite.environments.manipulation.nut_assembly import NutAssemblyRound  # noqa: E402
from robosuite.utils.mjcf_utils import array_to_string, string_to_array  # noqa: E402

# World positions of the peg bodies (the fork's; peg1 is the square peg, peg2 the round one).
PEG_POSITIONS = {"peg1": (0.05, 0.10, 0.85), "peg2": (0.05, -0.10, 0.85)}
PEG_HALF_LENGTH = 0.05  # m: each peg spans z 0.80-0.90


class MapleNutAssemblyRound(NutAssemblyRound):
    """NutAssemblyRound with the fork's shorter pegs, 18 cm closer to the robot, and MAPLE's table."""

    def __init__(self, table_offset: tuple[float, float, float] = MAPLE_TABLE_OFFSET, **kwargs: Any) -> None:
        super().__init__(table_offset=table_offset, **kwargs)

    def _load_model(self) -> None:
        super()._load_model()
        # The task model holds the arena's own elements, so editing them edits the compiled scene.
        arena = self.model.mujoco_arena
        for body in (arena.peg1_body, arena.peg2_body):
            body.set("pos", array_to_string(PEG_POSITIONS[body.get("name")]))
            for geom in body.findall("geom"):
                size = string_to_array(geom.get("size"))
                size[-1] = PEG_HALF_LENGTH  # box (hx, hy, hz) or cylinder (radius, half-length)
                geom.set("size", array_to_string(size))
