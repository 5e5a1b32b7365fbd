"""Clutter: YCB-like objects scattered in the workspace of any robosuite task (thesis 6.2.1, Table 7.2).

All five objects are compiled into every cluttered model (the MJCF model is built once, since the env
uses hard_reset=False). Each reset draws, from robosuite's seeded Generator, which objects take part
(one for `low`, four for `high`), their yaw and their position; the others are parked on the floor
behind the front camera. Positions are rejection-sampled so that no clutter object touches a task
object, the robot, the arena or another clutter object; task objects keep their own start region.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from maple_rl.errors import UserError
from maple_rl.sim.primitives import Workspace
from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.ycb_objects import YCB_ITEMS, build_object

CLUTTER_COUNTS = {"none": 0, "low": 1, "high": 4}
DROP_GAP = 0.001  # objects start 1 mm above their support so they touch nothing at reset
PARKING = np.array([2.5, 0.0])  # floor spot behind the front camera, rows along y
PARKING_SPACING = 0.35
TRIES_PER_OBJECT = 200
LAYOUT_TRIES = 50
# An object is placed only where one flat surface lies under its footprint: the support heights at
# these directions, this fraction of its radius out from its centre, agree within FLAT_TOLERANCE.
FOOTPRINT_ANGLES = np.arange(8) * np.pi / 4
FOOTPRINT_FRACTION = 0.8
FLAT_TOLERANCE = 0.005  # m

_CLUTTERED_CLASSES: dict[str, type] = {}


class ClutterMixin:
    """Adds the five clutter objects to a robosuite env's model and places them at every reset."""

    def __init__(self, *args: Any, clutter_count: int, clutter_region: tuple, **kwargs: Any) -> None:
        self.clutter_count = clutter_count
        self.clutter_region = (np.asarray(clutter_region[0], float), np.asarray(clutter_region[1], float))
        self.clutter_objects = [build_object(item, f"clutter_{item.name}") for item in YCB_ITEMS]
        super().__init__(*args, **kwargs)

    def _load_model(self) -> None:
        super()._load_model()
        self.model.merge_objects(self.clutter_objects)

    def _setup_references(self) -> None:
        super()._setup_references()
        model = self.sim.model
        self.clutter_body_ids = [model.body_name2id(obj.root_body) for obj in self.clutter_objects]
        self.clutter_qpos = [model.get_joint_qpos_addr(obj.joints[0])[0] for obj in self.clutter_objects]
        self.clutter_qvel = [model.get_joint_qvel_addr(obj.joints[0])[0] for obj in self.clutter_objects]
        raw = model._model
        geom_body = raw.geom_bodyid
        self.clutter_geoms = [np.flatnonzero(geom_body == body) for body in self.clutter_body_ids]
        # Horizontal radius of each object about its origin (bounding spheres of its geoms).
        self.clutter_radii = [
            float(max(np.linalg.norm(raw.geom_pos[g, :2]) + raw.geom_rbound[g] for g in geoms))
            for geoms in self.clutter_geoms
        ]

    def _reset_internal(self) -> None:
        super()._reset_internal()
        place_clutter(self)


def cluttered(env_name: str, level: str, workspace: Workspace) -> tuple[str, dict[str, Any]]:
    """The robosuite env name and extra `suite.make` kwargs that give `env_name` this clutter level."""
    if level not in CLUTTER_COUNTS:
        raise UserError(f"unknown clutter level {level!r}; valid: {', '.join(CLUTTER_COUNTS)}")
    if CLUTTER_COUNTS[level] == 0:
        return env_name, {}
    if env_name not in _CLUTTERED_CLASSES:
        import_robosuite()
        from robosuite.environments.base import REGISTERED_ENVS

        if env_name not in REGISTERED_ENVS:
            raise ValueError(f"unknown robosuite environment {env_name!r}")
        base = REGISTERED_ENVS[env_name]
        # The metaclass registers the subclass with robosuite, so suite.make finds it by name.
        _CLUTTERED_CLASSES[env_name] = type(base)(f"{env_name}Cluttered", (ClutterMixin, base), {})
    region = (tuple(workspace.low[:2]), tuple(workspace.high[:2]))
    return f"{env_name}Cluttered", {"clutter_count": CLUTTER_COUNTS[level], "clutter_region": region}


def place_clutter(env: Any) -> None:
    """Park every clutter object, then place `env.clutter_count` of them without contacts."""
    rng = env.rng
    for index in range(len(env.clutter_objects)):
        _park(env, index)
    for _ in range(LAYOUT_TRIES):
        # A fresh choice each try: in a crowded scene (cube_sort) the plate may not fit at all.
        chosen = rng.choice(len(env.clutter_objects), env.clutter_count, replace=False)
        # Largest first: the plate and the bowl are hardest to fit once the table fills up.
        chosen = sorted(chosen.tolist(), key=lambda i: -env.clutter_radii[i])
        if all(_place_one(env, index, rng) for index in chosen):
            env.sim.forward()
            return
        for index in chosen:
            _park(env, index)
    raise RuntimeError(
        f"could not place {env.clutter_count} clutter objects without contacts in the workspace"
    )


def clutter_in_workspace(env: Any) -> list[str]:
    """Names of the clutter objects whose origin lies inside the clutter region (x, y)."""
    low, high = env.clutter_region
    names = []
    for obj, body in zip(env.clutter_objects, env.clutter_body_ids, strict=True):
        xy = env.sim.data.body_xpos[body][:2]
        if np.all(xy >= low) and np.all(xy <= high):
            names.append(obj.name)
    return names


def _park(env: Any, index: int) -> None:
    xy = PARKING + np.array([0.0, (index - (len(env.clutter_objects) - 1) / 2.0) * PARKING_SPACING])
    floor = _support_height(env, xy, env.clutter_body_ids[index])
    _set_pose(env, index, xy, 0.0, floor if floor is not None else 0.0)


def _place_one(env: Any, index: int, rng: np.random.Generator) -> bool:
    low, high = env.clutter_region
    radius = env.clutter_radii[index]
    for _ in range(TRIES_PER_OBJECT):
        xy = rng.uniform(low + radius, high - radius)
        yaw = rng.uniform(-np.pi, np.pi)
        support = _flat_support(env, xy, radius, env.clutter_body_ids[index])
        if support is None:
            continue
        _set_pose(env, index, xy, yaw, support)
        if not _touches_anything(env, index):
            return True
    _park(env, index)
    return False


def _set_pose(env: Any, index: int, xy: np.ndarray, yaw: float, support: float | None = None) -> None:
    # Set the free joint, then lift the object so that its lowest point is DROP_GAP above `support`.
    data, model = env.sim.data._data, env.sim.model._model
    qpos, qvel = env.clutter_qpos[index], env.clutter_qvel[index]
    data.qpos[qpos : qpos + 7] = [xy[0], xy[1], 1.0, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    data.qvel[qvel : qvel + 6] = 0.0
    if support is None:
        return
    mujoco.mj_kinematics(model, data)
    bottom = min(_geom_bottom(model, data, g) for g in env.clutter_geoms[index])
    data.qpos[qpos + 2] += support + DROP_GAP - bottom


def _geom_bottom(model: Any, data: Any, geom: int) -> float:
    # Lowest world z of the geom's bounding box (geom_aabb: centre and half sizes, geom frame).
    centre, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
    rot = data.geom_xmat[geom].reshape(3, 3)
    return float(data.geom_xpos[geom][2] + rot[2] @ centre - np.abs(rot[2]) @ half)


def _support_height(env: Any, xy: np.ndarray, exclude_body: int) -> float | None:
    # The static surface under `xy` (table, bin floor, ground); None if a moving body is in the way.
    model, data = env.sim.model._model, env.sim.data._data
    start = np.array([xy[0], xy[1], 3.0])
    down = np.array([0.0, 0.0, -1.0])
    geom = np.array([-1], dtype=np.int32)
    while True:
        distance = mujoco.mj_ray(model, data, start, down, None, 1, exclude_body, geom)
        if geom[0] < 0:
            return None
        if model.geom_contype[geom[0]] or model.geom_conaffinity[geom[0]]:
            break
        start = start + (distance + 1e-4) * down  # a visual-only geom: look through it
    if model.body_weldid[model.geom_bodyid[geom[0]]] != 0:
        return None
    return float(start[2] - distance)


def _flat_support(env: Any, xy: np.ndarray, radius: float, exclude_body: int) -> float | None:
    """The support height under `xy` if the same surface lies under the whole footprint, else None.

    A plate centred on a bin wall finds the wall's top under its centre; its rim then hangs over the
    bin and catches what is dropped there.
    """
    support = _support_height(env, xy, exclude_body)
    if support is None:
        return None
    for angle in FOOTPRINT_ANGLES:
        edge = xy + FOOTPRINT_FRACTION * radius * np.array([np.cos(angle), np.sin(angle)])
        other = _support_height(env, edge, exclude_body)
        if other is None or abs(other - support) > FLAT_TOLERANCE:
            return None
    return support


def _touches_anything(env: Any, index: int) -> bool:
    model, data = env.sim.model._model, env.sim.data._data
    mujoco.mj_fwdPosition(model, data)
    geoms = env.clutter_geoms[index]
    contacts = data.contact[: data.ncon]
    return bool(np.any(np.isin(contacts.geom1, geoms) | np.isin(contacts.geom2, geoms)))
