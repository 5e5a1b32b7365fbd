"""toy_point follows the environment contract and its rewards, horizons and cuts are right."""

import numpy as np
import pytest

import maple_rl

INFO_KEYS = {
    "primitive",
    "target",
    "low_level_steps",
    "affordance",
    "aff_success",
    "success",
    "task_reward",
    "stage_rewards",
    "stage_success",
    "cut",
}


def test_spaces_and_info_follow_the_contract():
    env = maple_rl.make("toy_point")
    assert env.primitive_names == ["move", "press"]
    assert env.param_dim == env.action_space[1].shape[0] == 2
    assert env.action_space[0].n == 2
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    _, _, _, _, info = env.step((0, np.zeros(2, np.float32)))
    assert set(info) == INFO_KEYS


def test_move_onto_goal_then_press_solves_and_stays_solved():
    env = maple_rl.make("toy_point", reward_scale=5.0, affordance_penalty=15.0)
    obs, _ = env.reset(seed=3)
    goal = obs[2:4]
    _, reward, _, _, info = env.step((1, np.zeros(2)))  # press away from the goal: low affordance
    assert not info["success"] and info["affordance"] < 1.0
    assert reward == pytest.approx(5.0 * info["task_reward"] - 15.0 * (1.0 - info["affordance"]))
    obs, _, _, _, info = env.step((0, goal))
    assert np.allclose(obs[:2], goal, atol=1e-6) and info["stage_success"]["reach"] and not info["success"]
    obs, reward, _, _, info = env.step((1, np.zeros(2)))
    assert info["success"] and info["aff_success"] and obs[4] == 1.0 and reward == pytest.approx(5.0)
    _, _, _, _, info = env.step((0, -goal))  # moving away afterwards keeps the task solved
    assert info["success"] and info["stage_rewards"]["press"] == 1.0


def test_reset_is_reproducible_per_seed():
    env = maple_rl.make("toy_point")
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_primitive_horizon_truncates_after_n_primitives():
    env = maple_rl.make("toy_point", horizon=3)
    env.reset(seed=0)
    truncations = [env.step((1, np.zeros(2)))[3] for _ in range(3)]
    assert truncations == [False, False, True]


def test_step_horizon_cuts_the_primitive_that_overshoots():
    env = maple_rl.make("toy_point", horizon=4, horizon_unit="steps")
    obs, _ = env.reset(seed=0)
    far = -np.sign(obs[:2])  # the opposite corner: more than 4 steps of 0.2 away
    _, _, _, truncated, info = env.step((0, far))
    assert info["cut"] and info["low_level_steps"] == 4 and truncated


def test_bad_options_raise_clear_errors():
    with pytest.raises(ValueError, match="primitives"):
        maple_rl.make("toy_point", primitives=("move", "grasp"))
    with pytest.raises(ValueError, match="horizon_unit"):
        maple_rl.make("toy_point", horizon_unit="seconds")
    with pytest.raises(ValueError, match="clutter"):
        maple_rl.make("toy_point", clutter="high")
