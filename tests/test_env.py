"""The primitive environment's API: spaces, errors, clipping, seeding, affordance, the scripted plan."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from maple_rl.cli.main import main
from maple_rl.sim.affordance import affordance_score
from maple_rl.sim.primitives.base import PARAM_DIM, POS
from maple_rl.sim.tasks.base import PlanStep


def test_spaces_and_observation_layout(lift_env):
    env = lift_env
    assert isinstance(env.action_space, gym.spaces.Tuple)
    assert env.action_space[0].n == len(env.primitive_names) == 6
    assert env.action_space[1].shape == (7,)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape == (21,)
    np.testing.assert_allclose(obs[:3], env.robot_state().eef_pos, atol=1e-5)


def test_default_primitive_set_is_maples():
    import maple_rl

    env = maple_rl.make("lift")
    assert env.primitive_names == ["atomic", "reach", "grasp", "push", "release"]
    env.close()


def test_bad_actions_give_clear_errors(lift_env):
    env = lift_env
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step((1, np.array([np.nan, 0, 0, 0, 0, 0, 0])))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step((1, np.array([np.inf, 0, 0, 0, 0, 0, 0])))
    with pytest.raises(ValueError, match="out of range"):
        env.step((17, np.zeros(7)))
    with pytest.raises(ValueError, match="7 entries"):
        env.step((1, np.zeros(3)))


def test_parameters_outside_the_box_are_clipped(lift_env):
    env = lift_env
    reach = env.primitive_names.index("reach")
    env.reset(seed=1)
    env.step((reach, np.array([5.0, -9.0, 3.0, 0, 0, 0, 0])))
    clipped = env.robot_state().eef_pos
    env.reset(seed=1)
    env.step((reach, np.array([1.0, -1.0, 1.0, 0, 0, 0, 0])))
    np.testing.assert_allclose(env.robot_state().eef_pos, clipped, atol=1e-9)


def test_same_seed_same_scene_and_outcome(lift_env):
    env = lift_env
    actions = [(2, np.full(7, 0.1)), (1, np.full(7, -0.3)), (0, np.full(7, 0.5))]
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=42)
        rewards = [env.step(a)[1] for a in actions]
        runs.append((obs, rewards, env.robot_state().eef_pos))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]
    np.testing.assert_array_equal(runs[0][2], runs[1][2])
    other, _ = env.reset(seed=43)
    assert not np.array_equal(other, runs[0][0])


def test_affordance_scores_at_and_away_from_keypoints():
    cube = np.array([0.0, 0.0, 0.82])
    tau = np.full(3, 0.03)
    assert affordance_score(cube + 0.02, [cube], tau) == (1.0, True)
    score, success = affordance_score(cube + [0.13, 0, 0], [cube], tau)
    assert not success and score == pytest.approx(1 - np.tanh(10 * 0.10))
    assert affordance_score(cube, [], tau) == (0.0, False)
    assert affordance_score(cube, None, tau) == (1.0, True)
    assert affordance_score(None, [cube], tau) == (1.0, True)
    score, success = affordance_score(cube + [0.5, 0, 0], [cube], tau, formula="thesis")
    assert score == pytest.approx(1 - np.tanh(0.47)) and not success


def test_affordance_penalty_in_the_reward(lift_env):
    env = lift_env
    env.reset(seed=0)
    push = env.primitive_names.index("push")
    _, reward, _, _, info = env.step((push, np.zeros(7)))
    assert info["affordance"] == 0.0  # Lift affords no push
    assert reward == pytest.approx(info["task_reward"] - 15.0)
    _, reward, _, _, info = env.step((env.primitive_names.index("release"), np.zeros(7)))
    assert info["affordance"] == 1.0 and reward == pytest.approx(info["task_reward"])


def test_grasp_is_scored_at_its_target(lift_env):
    """The original scores a grasp at its target against the cube's keypoint: a grasp 15 cm beside the
    cube pays the penalty, one at the cube none."""
    env = lift_env
    env.reset(seed=0)
    cube = env.sim_env.sim.data.body_xpos[env.sim_env.cube_body_id].copy()
    _, reward, _, _, info = env.step(env.encode(PlanStep("grasp", pos=cube + [0.0, 0.15, 0.0], yaw=0.0)))
    assert info["affordance"] < 0.2
    assert reward == pytest.approx(info["task_reward"] - 15.0 * (1.0 - info["affordance"]))
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.encode(PlanStep("grasp", pos=cube, yaw=0.0)))
    assert info["affordance"] == 1.0 and reward == pytest.approx(info["task_reward"])


def test_every_aiming_primitive_is_scored_where_it_aims(lift_env):
    """Every primitive that aims at a point (all but atomic and release) has its affordance scored
    there, as in the original; atomic and release are always afforded."""
    env = lift_env
    env.reset(seed=0)
    params = np.full(PARAM_DIM, 0.3)
    for primitive in env.primitives:
        primitive.reset(params, env.robot_state())
        point = primitive.affordance_point()
        if primitive.name in ("atomic", "release"):
            assert point is None
        else:
            target = primitive.workspace.to_position(primitive.name, params[POS])
            assert point is not None and np.allclose(point, target), primitive.name


def test_horizon_truncates_in_low_level_steps(lift_env):
    env = lift_env
    env.reset(seed=0)
    atomic = env.primitive_names.index("atomic")
    release = env.primitive_names.index("release")
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(
            (release, np.zeros(7)) if steps < 144 else (atomic, np.zeros(7))
        )
        assert not terminated
        steps += info["low_level_steps"]
    assert steps == 150


def test_solve_lift_cli(capsys):
    assert main(["solve", "lift", "--episodes", "10", "--seed", "100", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["task"] == "lift" and result["plan"] == ["grasp", "reach"]
    assert result["success_rate"] >= 0.9


def test_unknown_task_is_a_clear_error(capsys):
    assert main(["solve", "no_such_task", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "unknown task 'no_such_task'" in err and "lift" in err


def test_flat_action_layout_matches_the_tuple_layout(lift_env):
    from maple_rl.sim.wrappers import FlatActionWrapper

    env = lift_env
    flat = FlatActionWrapper(env)
    assert flat.action_space.shape == (6 + 7,)
    params = np.linspace(-0.5, 0.5, 7)
    one_hot = -np.ones(6)
    one_hot[1] = 0.3  # reach
    flat.reset(seed=7)
    _, reward_flat, _, _, info = flat.step(np.r_[one_hot, params])
    assert info["primitive"] == "reach"
    env.reset(seed=7)
    _, reward_tuple, _, _, _ = env.step((1, params))
    assert reward_flat == reward_tuple
    with pytest.raises(ValueError, match="13 entries"):
        flat.step(np.zeros(5))
