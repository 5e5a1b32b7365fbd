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


class _MapleTable:
    """Moves the table to MAPLE's offset before robosuite builds the arena and the placement sampler."""

    table_offset: np.ndarray

    def _load_model(self) -> None:
        self.table_offset = np.array(MAPLE_TABLE_OFFSET, dtype=float)
        super()._load_model()  # type: ignore[misc]


class MapleLift(_MapleTable, Lift):
    """robosuite's Lift on MAPLE's table."""


class MapleStack(_MapleTable, Stack):
    """robosuite's Stack on MAPLE's table."""
