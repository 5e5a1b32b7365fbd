"""Clutter: YCB-like objects placed without contacts, counted and seeded right; render writes a PNG."""

from __future__ import annotations

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

import maple_rl
from maple_rl.cli.main import main
from maple_rl.sim.scenes.clutter import clutter_in_workspace
from maple_rl.sim.scenes.ycb_objects import YCB_ITEMS
from maple_rl.sim.scripted import solve

LIFT_CUBE_RANGE = 0.03  # robosuite Lift samples the cube within +-3 cm of the table's centre


@pytest.fixture(scope="module")
def high_env():
    """Lift with four clutter objects."""
    env = maple_rl.make("lift", clutter="high")
    yield env
    env.close()


@pytest.fixture(scope="module")
def low_env():
    """Lift with one clutter object."""
    env = maple_rl.make("lift", clutter="low")
    yield env
    env.close()


def clutter_contacts(sim_env, names: list[str]) -> int:
    """Number of contacts that involve a geom of the named clutter objects."""
    model, data = sim_env.sim.model._model, sim_env.sim.data._data
    bodies = [model.body(obj.root_body).id for obj in sim_env.clutter_objects if obj.name in names]
    geoms = np.flatnonzero(np.isin(model.geom_bodyid, bodies))
    contacts = data.contact[: data.ncon]
    return int(np.sum(np.isin(contacts.geom1, geoms) | np.isin(contacts.geom2, geoms)))


def clutter_layout(sim_env) -> np.ndarray:
    """Positions of all clutter bodies."""
    return np.array([sim_env.sim.data.body_xpos[body] for body in sim_env.clutter_body_ids])


def test_high_clutter_four_objects_on_the_table_touching_nothing(high_env):
    sim_env = high_env.sim_env
    table_top = sim_env.table_offset[2]
    for seed in range(4):
        high_env.reset(seed=seed)
        placed = clutter_in_workspace(sim_env)
        assert len(placed) == 4
        assert clutter_contacts(sim_env, placed) == 0
        bodies = [
            b
            for b, o in zip(sim_env.clutter_body_ids, sim_env.clutter_objects, strict=True)
            if o.name in placed
        ]
        heights = [sim_env.sim.data.body_xpos[b][2] for b in bodies]
        assert all(table_top < z < table_top + 0.05 for z in heights)
        # The task's own object keeps its start region.
        cube = sim_env.sim.data.body_xpos[sim_env.cube_body_id]
        assert np.all(np.abs(cube[:2] - sim_env.table_offset[:2]) <= LIFT_CUBE_RANGE + 1e-6)


def test_objects_have_the_ycb_masses(high_env):
    model = high_env.sim_env.sim.model._model
    masses = [model.body_mass[b] for b in high_env.sim_env.clutter_body_ids]
    np.testing.assert_allclose(masses, [item.mass for item in YCB_ITEMS], rtol=1e-6)


def test_layout_is_reproducible_with_the_seed(high_env):
    high_env.reset(seed=7)
    first = clutter_layout(high_env.sim_env)
    high_env.reset(seed=8)
    other = clutter_layout(high_env.sim_env)
    high_env.reset(seed=7)
    np.testing.assert_array_equal(clutter_layout(high_env.sim_env), first)
    assert not np.allclose(other, first)


def surface_under(sim_env, xy: np.ndarray) -> float:
    """Height of the first geom straight below `xy`, looking down from 10 cm above the table."""
    model, data = sim_env.sim.model._model, sim_env.sim.data._data
    geom = np.array([-1], dtype=np.int32)
    start = np.array([xy[0], xy[1], sim_env.table_offset[2] + 0.1])
    return start[2] - mujoco.mj_ray(model, data, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)


@pytest.mark.parametrize(
    ("name", "probe_radius", "min_depth"), [("bowl", 0.07, 0.025), ("plate", 0.12, 0.008)]
)
def test_bowl_is_hollow_and_plate_has_a_rim(high_env, name, probe_radius, min_depth):
    # Looking down, the centre is deep below the wall near the rim: a hollow inside, not a solid puck.
    sim_env = high_env.sim_env
    for seed in range(20):
        high_env.reset(seed=seed)
        if f"clutter_{name}" in clutter_in_workspace(sim_env):
            break
    index = [obj.name for obj in sim_env.clutter_objects].index(f"clutter_{name}")
    centre = sim_env.sim.data.body_xpos[sim_env.clutter_body_ids[index]][:2].copy()
    bottom = surface_under(sim_env, centre)
    wall = max(
        surface_under(sim_env, centre + probe_radius * np.array([np.cos(a), np.sin(a)]))
        for a in (0.3, 2.0, 4.0)
    )
    assert wall - bottom > min_depth
    assert bottom - sim_env.table_offset[2] < 0.01


def test_low_clutter_one_object_and_lift_plan_still_succeeds(low_env):
    low_env.reset(seed=0)
    assert len(clutter_in_workspace(low_env.sim_env)) == 1
    result = solve(low_env, episodes=3, seed=0)
    assert result["success_rate"] == 1.0


def test_no_clutter_adds_no_objects(lift_env):
    names = list(lift_env.sim_env.sim.model.body_names)
    assert not any(name.startswith("clutter_") for name in names)


def test_render_writes_png_of_requested_size(tmp_path, capsys):
    out = tmp_path / "scene.png"
    assert (
        main(["render", "lift", "--clutter", "high", "--size", "64", "--seed", "2", "--out", str(out)]) == 0
    )
    image = iio.imread(out)
    assert image.shape == (64, 64, 3)
    assert image.std() > 10  # a scene, not a blank frame
    assert main(["render", "lift", "--out", str(tmp_path / "scene.jpg")]) == 2
    assert ".png" in capsys.readouterr().err


def test_clutter_never_rests_on_clean_ups_bin_walls():
    # Placed only where one flat surface lies under the whole footprint. Without that rule these seeds
    # put the plate (origin 8.8 cm up) or the bowl (10.2 cm) on a bin wall's top (7.5 cm), over the bin.
    env = maple_rl.make("cleanup", clutter="low")
    try:
        sim_env = env.sim_env
        for seed in (1, 2, 4, 10):
            env.reset(seed=seed)
            placed = set(clutter_in_workspace(sim_env))
            for obj, body in zip(sim_env.clutter_objects, sim_env.clutter_body_ids, strict=True):
                if obj.name in placed:
                    height = sim_env.sim.data.body_xpos[body][2] - sim_env.table_offset[2]
                    assert height < 0.05, (seed, obj.name, height)
    finally:
        env.close()
