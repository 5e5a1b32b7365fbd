"""Wipe: wipe all the dirt markers off the table (robosuite's Wipe, MAPLE's changes).

MAPLE's changes (docs/original_code.md#environments-and-task-rewards): 150 markers, table at
(0.05, 0, 0.8), no early termination, the condensed object state plus the wiper's contact flag, and
its own reward. The scene (`scenes/wipe_scene.py`) marks markers wiped the fork's way inside
robosuite's `reward()`, which both simulation paths call after every control step. Control is
position-only with P = 6 (the original's OSC_POSITION with the WipingGripper), and every position
refers to the pad's centre, the fork's grip site: robosuite 1.5's sits 1.5 cm further along the
gripper's axis, on the wiping face (`grippers/wiping_gripper.xml` of both). The gripper holds its
reset orientation, so the pad is tilted (see the scripted strokes).
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from maple_rl.sim.primitives import Workspace
from maple_rl.sim.tasks.base import PlanStep, Task

NUM_MARKERS = 150
TABLE_OFFSET = (0.05, 0.0, 0.8)
# The fork's grip site (the pad's centre) from robosuite 1.5's (its wiping face), in their frame: 1.5 cm
# back along the gripper's axis, whatever the gripper's tilt.
PAD_CENTRE = (0.0, 0.0, -0.015)
REACH_HEIGHT = 0.01  # the fork's reach term counts height above table + 0.01
FORCE_LIMIT = 60.0  # N: above it the fork subtracts 0.01 per N of the primitive's largest force
FORCE_SCALE = 100.0  # N: the force stage is F / 100 above the limit
PRESS_MIN = 0.5  # N: between this and the limit (with contacts) the fork adds 0.001 per N
PRESS_SCALE = 1000.0
# The scripted strokes. The pad holds the reset orientation, its length along world y and its width
# tilted, the edge toward the robot lowest: only a narrow strip along that edge reaches below the
# markers' centres. So every stroke sweeps the pad's whole length toward the robot (-x), which also
# keeps the tilt (a stroke away from the robot drags it steeper), in pushes short enough that the
# strip moves less than its width per control step (markers are wiped where the pad is at the end of
# each step). The tilt and the strip's width: docs/tasks.md#wipe.
# Pad-centre z of every push's start and end: a little below where the pressed pad rests, so that
# the push presses it and still ends within 2 cm of its goal; lower, the pushes stall short and run
# all their steps, higher they press less (the heights tried: docs/tasks.md#wipe).
STROKE_HEIGHT = 0.805
STROKE_STEP = 0.03  # m toward the robot per push
BAND_HALF_WIDTH = 0.05  # m of world y about the pad's centre that a stroke wipes (the pad's is 0.06)
STROKE_BACKUP = 0.02  # m a stroke starts beyond its band's farthest marker
ON_TABLE = 0.83  # pad-centre z below which the pad is pressed on the table and a stroke goes on
MAX_PLAN_STEPS = 120

# MAPLE's Wipe bounds; the controller clamps every goal to the base box (MAPLE's train.py, wipe).
WIPE_BOX = ((-0.10, -0.30, 0.75), (0.20, 0.30, 1.00))
WIPE_WORKSPACE = Workspace(
    low=WIPE_BOX[0],
    high=WIPE_BOX[1],
    position_limits=WIPE_BOX,
    overrides={
        "grasp": ((-0.10, -0.30, 0.80), (0.20, 0.30, 0.85)),
        "push": ((-0.10, -0.30, 0.80), (0.20, 0.30, 0.85)),
    },
)


def wipe_config() -> dict[str, Any]:
    """robosuite's default Wipe config with MAPLE's changes."""
    from maple_rl.sim.robosuite_setup import import_robosuite

    import_robosuite()
    from robosuite.environments.manipulation.wipe import DEFAULT_WIPE_CONFIG

    return {
        **DEFAULT_WIPE_CONFIG,
        "num_markers": NUM_MARKERS,
        "table_offset": list(TABLE_OFFSET),
        "early_terminations": False,
    }


class Wipe(Task):
    """All 150 markers must be wiped by the wiper pressed on the table."""

    name = "wipe"
    robosuite_env = "MapleWipe"
    primitives = ("atomic", "reach", "push")
    controls_yaw = False  # MAPLE drives Wipe with OSC_POSITION
    param_slots = (0, 1, 2, 4, 5, 6)  # x, y, z (atomic: dx, dy, dz) and the push displacement
    eef_offset = PAD_CENTRE
    horizon = 300
    workspace = WIPE_WORKSPACE
    thresholds = {name: (0.15, 0.25, 0.03) for name in ("reach", "grasp", "push", "align")}
    # MAPLE: wiped/150 + 0.05 reach + 0.05 contact, or 1.5 when all are wiped; minus 0.01 per N of
    # the primitive's largest force above 60 N, else plus 0.001 per N while pressing. robosuite's
    # weights relative to its 50 per marker: distance 5 -> 0.1, contact 0.01 -> 0.0002, completion
    # 25.5 -> 0.51 on top of all markers (its force terms are kept at MAPLE's).
    multipliers = {
        "maple": {"wiped": 1.0, "reach": 0.05, "contact": 0.05, "done": 1.5, "force": 1.0, "press": 1.0},
        "robosuite": {
            "wiped": 1.0,
            "reach": 0.1,
            "contact": 0.0002,
            "done": 1.51,
            "force": 1.0,
            "press": 1.0,
        },
        "uniform": {"wiped": 1.0, "reach": 1.0, "contact": 1.0, "done": 1.0, "force": 1.0, "press": 1.0},
    }
    plan = ("push",)

    def __init__(self) -> None:
        importlib.import_module("maple_rl.sim.scenes.wipe_scene")  # registers MapleWipe

    def start_primitive(self, env: Any) -> None:
        """The force penalty reads the largest force of each primitive (the fork's `_reset_skill`)."""
        env.reset_force_max()

    @property
    def robosuite_kwargs(self) -> dict[str, Any]:  # type: ignore[override]
        """MAPLE's task config (built when the env is, robosuite imported through its setup)."""
        return {"task_config": wipe_config()}

    def object_state(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The wiper's contact flag, then [fraction wiped, radius, centroid 3, pad centre to centroid 3]
        (robosuite's last 3 measured from its grip site; 0 once all is wiped, as in both)."""
        state = np.array(obs["object-state"], dtype=float)
        if len(env.wiped_markers) < env.num_markers:
            state[-3:] -= self.pad_centre(env) - env._get_eef_xpos("right")
        return np.concatenate([np.atleast_1d(obs["robot0_contact"]).astype(float), state])

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Reach and push at the centroid of the remaining dirt; grasping is never afforded."""
        _, centroid, _ = env._get_wipe_information()
        return {"grasp": [], "reach": [centroid], "push": [centroid]}

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """wiped fraction; reach 1 - tanh(5 (xy outside the dirt's circle + pad height above the
        table + 0.01)); contact (wiper force over robosuite's 1 N); done. With F the largest force of
        the last primitive: force F / 100 above 60 N (not capped, so it can exceed 1); press F / 1000
        between 0.5 and 60 N while there are contacts."""
        radius, centroid, _ = env._get_wipe_information()
        pad = self.pad_centre(env)
        xy_out = max(float(np.linalg.norm(pad[:2] - centroid[:2])) - radius, 0.0)
        z_above = max(float(pad[2] - env.table_offset[2] - REACH_HEIGHT), 0.0)
        force = env.force_max
        pressing = PRESS_MIN < force <= FORCE_LIMIT and env.sim.data.ncon > 1
        return {
            "wiped": len(env.wiped_markers) / env.num_markers,
            "reach": 1.0 - float(np.tanh(5.0 * (xy_out + z_above))),
            "contact": float(env._has_gripper_contact),
            "done": float(self.success(env)),
            "force": force / FORCE_SCALE if force > FORCE_LIMIT else 0.0,
            "press": force / PRESS_SCALE if pressing else 0.0,
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """The completion reward once all is wiped, else wiped + reach + contact; minus the force
        penalty, plus the pressing bonus (normalised by the largest reward possible)."""
        m = multipliers
        best = max(m["done"], m["wiped"] + m["reach"] + m["contact"])
        if stages["done"]:
            value = m["done"]
        else:
            value = (
                m["wiped"] * stages["wiped"] + m["reach"] * stages["reach"] + m["contact"] * stages["contact"]
            )
        return (value - m["force"] * stages["force"] + m["press"] * stages["press"]) / best

    def success(self, env: Any) -> bool:
        """All markers are wiped."""
        return bool(env._check_success())

    def stage_success(self, env: Any) -> dict[str, bool]:
        """half: half the markers wiped; done: all."""
        wiped = len(env.wiped_markers) / env.num_markers
        return {"half": wiped >= 0.5, "done": self.success(env)}

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Stroke the pad toward the robot, one short push at a time, while remaining markers lie
        ahead of it within its length; otherwise start a stroke at the far end of the band of world y
        that holds the most remaining markers. Recomputed from the markers and the pad each step."""
        if self.success(env) or step >= MAX_PLAN_STEPS:
            return None
        remaining = self._remaining(env)
        pad = self.pad_centre(env)
        ahead = remaining[(np.abs(remaining[:, 1] - pad[1]) <= BAND_HALF_WIDTH) & (remaining[:, 0] < pad[0])]
        if pad[2] < ON_TABLE and len(ahead):
            # Go on from where the pad is (a start it is at needs no approach), re-centred on the band.
            begin = np.array([pad[0], pad[1], STROKE_HEIGHT])
            centre = 0.5 * (ahead[:, 1].min() + ahead[:, 1].max())
        else:
            # The best band has a marker on its lower edge: try the band above each marker.
            above = remaining[None, :, 1] - remaining[:, 1, None]
            inside = (above >= 0.0) & (above <= 2.0 * BAND_HALF_WIDTH)
            band = remaining[inside[int(np.argmax(inside.sum(axis=1)))]]
            centre = 0.5 * (band[:, 1].min() + band[:, 1].max())
            begin = np.array([band[:, 0].max() + STROKE_BACKUP, centre, STROKE_HEIGHT])
        end = np.array([begin[0] - STROKE_STEP, centre, STROKE_HEIGHT])
        return PlanStep("push", pos=begin, delta=end - begin)

    @staticmethod
    def pad_centre(env: Any) -> np.ndarray:
        """World position of the pad's centre (the fork's grip site), on the pad as it is tilted."""
        rotation = env.sim.data.site_xmat[env.robots[0].eef_site_id["right"]].reshape(3, 3)
        return env._get_eef_xpos("right") + rotation @ np.asarray(PAD_CENTRE)

    @staticmethod
    def _remaining(env: Any) -> np.ndarray:
        markers = [m for m in env.model.mujoco_arena.markers if m not in env.wiped_markers]
        return np.array([env.sim.data.body_xpos[env.sim.model.body_name2id(m.root_body)] for m in markers])
