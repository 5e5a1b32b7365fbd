"""robosuite 1.5's Wipe with the robosuite fork's marker wiping and force bookkeeping.

The fork's `wipe.py` (`reward`, `_reset_skill`, `_post_action`) wipes a marker whenever the pad
touches it, with no joint-limit or arm-contact gate (robosuite 1.5 wipes nothing while an arm link
touches anything or a joint is within 0.1 rad of its limit), and keeps the largest end-effector
force seen since the current primitive started. robosuite calls `reward` after every control step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maple_rl.sim.robosuite_setup import import_robosuite

import_robosuite()
from robosuite.environments.manipulation.wipe import Wipe  # noqa: E402


class MapleWipe(Wipe):
    """Wipe whose markers go under the pad whatever the arm touches; `force_max` per primitive."""

    force_max = 0.0

    def reset_force_max(self) -> None:
        """Start a new primitive's force maximum (the fork's `_reset_skill`)."""
        self.force_max = 0.0

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self.reset_force_max()

    def reward(self, action: Any = None) -> float:
        """Mark the markers under the pad wiped and update `force_max`; the value is unused (0)."""
        force = float(np.linalg.norm(self.robots[0].ee_force["right"]))
        self.force_max = max(self.force_max, force)
        corners = self.robots[0].gripper["right"].important_geoms["corners"]
        for marker in self._get_active_markers(corners):
            if marker not in self.wiped_markers:
                self.sim.model.geom_rgba[self.sim.model.geom_name2id(marker.visual_geoms[0])][3] = 0
                self.wiped_markers.append(marker)
        return 0.0
