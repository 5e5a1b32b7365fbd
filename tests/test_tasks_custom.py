"""The custom-scene tasks (cleanup, peg_insertion, stack3, cube_sort) on real robosuite scenes."""

from __future__ import annotations

import numpy as np
import pytest

import maple_rl
from maple_rl.sim.scripted import run_plan_episode
from maple_rl.sim.tasks.custom_scene import scene_object

# task -> object-state size (documented in each task module)
OBJECT_STATE = {"cleanup": 14, "peg_insertion": 16, "stack3": 30, "cube_sort": 30}
ROBOT_STATE = 11
UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])  # wxyz


def _make(name: str):
    env = maple_rl.make(name)
    yield env
    env.close()


@pytest.fixture(scope="module")
def cleanup_env():
    yield from _make("cleanup")


@pytest.fixture(scope="module")
def peg_env():
    yield from _make("peg_insertion")


@pytest.fixture(scope="module")
def stack3_env():
    yield from _make("stack3")


@pytest.fixture(scope="module")
def cube_sort_env():
    yield from _make("cube_sort")


ENVS = ("cleanup_env", "peg_env", "stack3_env", "cube_sort_env")


def place(env, name: str, pos, quat=UPRIGHT) -> None:
    """Put a scene object at a pose and update the derived quantities (contacts included)."""
    sim_env = env.sim_env
    obj = scene_object(sim_env, name)
    sim_env.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([np.asarray(pos, float), quat]))
    sim_env.sim.forward()


def reward(env) -> float:
    """The task reward of the current state, normalised to 1 at best."""
    return env.task.reward(env.task.stage_rewards(env.sim_env), env.multipliers)


@pytest.mark.parametrize("fixture", ENVS)
def test_reset_is_reproducible_and_observation_has_documented_size(fixture, request):
    env = request.getfixturevalue(fixture)
    first, info = env.reset(seed=5)
    again, _ = env.reset(seed=5)
    other, _ = env.reset(seed=6)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first[ROBOT_STATE:], other[ROBOT_STATE:])
    assert first.shape == (ROBOT_STATE + OBJECT_STATE[env.task.name],)
    assert info["success"] is False


def test_cleanup_success_state_and_stage_order(cleanup_env):
    env = cleanup_env
    env.reset(seed=0)
    sim_env = env.sim_env
    start = reward(env)
    bin_centre = sim_env.bin_pos + [0.0, 0.0, 0.03]
    place(env, "spam", bin_centre)
    spam_only = reward(env)
    assert env.task.stage_success(sim_env) == {"in_bin": True, "pushed": False, "success": False}
    place(env, "jello", sim_env.push_target + [0.06, -0.05, 0.016])  # 7.8 cm off: on the area
    near = reward(env)
    assert env.task.success(sim_env)
    place(env, "jello", sim_env.push_target + [0.0, 0.0, 0.016])
    assert env.task.success(sim_env) and reward(env) == pytest.approx(1.0)
    assert start < spam_only < near < 1.0


def test_peg_success_state_geometry_and_stage_order(peg_env):
    env = peg_env
    env.reset(seed=0)
    sim_env = env.sim_env
    assert not env.task.success(sim_env)
    # yaw -pi/2: the peg's axis points along -y, into the hole; root 2.5 cm behind the centre.
    quat = np.array([np.cos(-np.pi / 4), 0.0, 0.0, np.sin(-np.pi / 4)])
    centre = sim_env.hole_pos + [0.0, 0.02, 0.0]
    place(env, "peg", centre + [0.0, 0.025, 0.0], quat)
    cos, t, d = env.task.insertion(sim_env)
    assert cos == pytest.approx(1.0) and t == pytest.approx(0.02) and d == pytest.approx(0.0, abs=1e-9)
    assert env.task.success(sim_env)
    place(env, "peg", centre + [0.0, 0.10, 0.0], quat)  # t = 0.095: not inserted deep enough
    assert not env.task.success(sim_env)
    m = env.multipliers
    levels = [
        {"reach": 0.5, "grasp": 0.0, "align": 0.0, "insert": 0.0},
        {"reach": 1.0, "grasp": 1.0, "align": 0.0, "insert": 0.0},
        {"reach": 1.0, "grasp": 1.0, "align": 0.8, "insert": 0.0},
        {"reach": 1.0, "grasp": 1.0, "align": 1.0, "insert": 1.0},
    ]
    values = [env.task.reward(stages, m) for stages in levels]
    assert values == sorted(values) and len(set(values)) == 4 and values[-1] == 1.0


def test_stack3_success_state_and_stages(stack3_env):
    env = stack3_env
    env.reset(seed=0)
    sim_env = env.sim_env
    start = reward(env)
    base = sim_env.table_point((0.0, 0.0, 0.026))
    place(env, "cube_large", base)
    place(env, "cube_medium", base + [0.004, 0.0, 0.0475])  # 0.5 mm overlap: in contact
    place(env, "cube_small", sim_env.table_point((0.0, 0.15, 0.018)))
    two = reward(env)
    assert env.task.stage_success(sim_env) == {"stage_1": True, "stage_2": False}
    place(env, "cube_small", base + [0.0, 0.003, 0.0475 + 0.0395])
    assert env.task.stage_success(sim_env) == {"stage_1": True, "stage_2": True}
    assert start < two < reward(env) == pytest.approx(1.0)


def test_cube_sort_success_needs_ascending_order(cube_sort_env):
    env = cube_sort_env
    env.reset(seed=0)
    sim_env = env.sim_env
    start = reward(env)
    halves = {"cube_small": 0.018, "cube_medium": 0.022, "cube_large": 0.026}
    place(env, "cube_large", sim_env.cell_centre(2) + [0.0, 0.0, halves["cube_large"]])
    largest = reward(env)
    assert env.task.stage_success(sim_env) == {"stage_1": True, "stage_2": False}
    place(env, "cube_medium", sim_env.cell_centre(1) + [0.0, 0.0, halves["cube_medium"]])
    place(env, "cube_small", sim_env.cell_centre(0) + [0.0, 0.0, halves["cube_small"]])
    assert env.task.success(sim_env) and reward(env) == pytest.approx(1.0)
    assert start < largest < 1.0
    # Small and medium swapped: all on grey, but not ascending from left (-y) to right.
    place(env, "cube_small", sim_env.cell_centre(1) + [0.0, 0.0, halves["cube_small"]])
    place(env, "cube_medium", sim_env.cell_centre(0) + [0.0, 0.0, halves["cube_medium"]])
    assert not env.task.success(sim_env)


@pytest.mark.parametrize("fixture", ("peg_env", "stack3_env", "cube_sort_env"))
def test_scripted_plan_solves_the_task(fixture, request):
    env = request.getfixturevalue(fixture)
    runs = [run_plan_episode(env, seed) for seed in (2, 3)]
    assert all(run["success"] for run in runs), runs
    # The cube plans may repeat a reach to bring the cube over its target before releasing it.
    sequence = [
        name for i, name in enumerate(runs[0]["primitives"]) if i == 0 or name != runs[0]["primitives"][i - 1]
    ]
    assert sequence[: len(env.task.plan)] == list(env.task.plan)


def test_cleanup_plan_solves_held_out_episodes(cleanup_env):
    # Seeds the plan was not tuned on (0-19 were); it solves all of seeds 20-39.
    runs = [run_plan_episode(cleanup_env, seed) for seed in (21, 22)]
    assert all(run["success"] for run in runs), runs
    assert all(run["primitives"][:4] == list(cleanup_env.task.plan) for run in runs)


@pytest.mark.parametrize("name", ["cleanup", "peg_insertion", "stack3", "cube_sort"])
def test_no_robosuite_multipliers_for_custom_scenes(name):
    with pytest.raises(ValueError, match="robosuite does not ship"):
        maple_rl.make(name, reward_multipliers="robosuite")
