"""robosuite's Lift and Stack with the table where the original MAPLE code put it.

MAPLE passes `table_offset=(-0.075, 0, 0.8)` to Lift and Stack, moving the table (and the cubes'
placement region with it) 7.5 cm towards the robot; robosuite 1.5 fixes their offset at (0, 0, 0.8)
in the constructor. These subclasses set the offset before the model is built. robosuite's
environment metaclass registers them by class name, so importing this module makes
`suite.make("MapleLift")` and `suite.make("MapleStack")` work.
"""

from __future__ import annotations

import numpy as np

from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.tabletop import MAPLE_TABLE_OFFSET

import_robosuite()
from robosuite.environments.manipulation.lift import Lift  # noqa: E402
from robosuite.environments.manipulation.stack import Stack  # noqa: E402
from robosuite.utils.mjcf_utils import array_to_string  # noqa: E402

LIFT_CUBE_HALF = 0.02  # m (O-R `environments/manipulation/lift.py:322-328`)


class _MapleTable:
    """Moves the table to MAPLE's offset before robosuite builds the arena and the placement sampler."""

    table_offset: np.ndarray

    def _load_model(self) -> None:
        self.table_offset = np.array(MAPLE_TABLE_OFFSET, dtype=float)
        super()._load_model()  # type: ignore[misc]


class MapleLift(_MapleTable, Lift):
    """robosuite's Lift on MAPLE's table, with the fork's cube: half size 0.02 on every axis, where
    robosuite 1.5 draws each half side from [0.020, 0.022]."""

    def _load_model(self) -> None:
        super()._load_model()
        half = np.full(3, LIFT_CUBE_HALF)
        self.cube.size = half  # what the placement sampler and the cube's bottom offset read
        for geom in self.model.worldbody.iter("geom"):
            if geom.get("name", "").startswith(self.cube.naming_prefix):
                geom.set("size", array_to_string(half))


class MapleStack(_MapleTable, Stack):
    """robosuite's Stack on MAPLE's table."""
