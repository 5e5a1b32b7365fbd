"""The env as other libraries see it: gymnasium ids, render_mode, check_env, vector envs, flat actions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import maple_rl
from maple_rl.sim.registry import GYM_IDS


def test_every_task_has_a_gym_id_built_by_make_without_a_second_time_limit():
    assert sorted(GYM_IDS.values()) == sorted(name for name in maple_rl.task_names() if name != "toy_point")
    for gym_id, task in GYM_IDS.items():
        spec = gym.spec(gym_id)
        assert spec.kwargs == {"task": task} and spec.max_episode_steps is None
    env = gym.make("maple_rl/Lift-v0", horizon=30)
    reference = maple_rl.make("lift", horizon=30)
    try:
        wrapper, names = env, []
        while wrapper is not wrapper.unwrapped:
            names.append(type(wrapper).__name__)
            wrapper = wrapper.env
        assert "TimeLimit" not in names and env.unwrapped.horizon == 30
        assert np.array_equal(env.reset(seed=4)[0], reference.reset(seed=4)[0])
        assert env.action_space == reference.action_space
    finally:
        env.close()
        reference.close()


def test_render_mode_rgb_array_renders_frames_and_passes_check_env_with_its_render_check():
    env = gym.make("maple_rl/Stack-v0", render_mode="rgb_array", camera="agentview", image_size=48)
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (48, 48, 3) and frame.dtype == np.uint8 and frame.std() > 0
        check_env(env.unwrapped)  # its render check re-makes the env through the spec
    finally:
        env.close()
    with pytest.raises(ValueError, match="render_mode"):
        maple_rl.make("lift", render_mode="human")
    with pytest.raises(ValueError, match="unknown camera 'nowhere'"):
        maple_rl.make("lift", render_mode="rgb_array", camera="nowhere")


@pytest.mark.parametrize("mode", ["async", "sync"])
def test_make_vec_batches_the_tuple_action_seeds_sub_envs_apart_and_reports_sub_env_errors(mode):
    envs = gym.make_vec("maple_rl/Lift-v0", num_envs=2, vectorization_mode=mode, horizon=40)
    try:
        param_dim = envs.single_action_space[1].shape[0]
        assert envs.action_space[0].shape == (2,) and envs.action_space[1].shape == (2, param_dim)
        first, _ = envs.reset(seed=7)
        assert not np.array_equal(first[0], first[1])  # seeds 7 and 8
        again, _ = envs.reset(seed=7)
        assert np.array_equal(first, again)
        envs.action_space.seed(0)
        ended = np.zeros(2, bool)
        for _ in range(10):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
            assert obs.shape == (2, envs.single_observation_space.shape[0]) and reward.shape == (2,)
            # A sub-env that ended on the previous step resets on this one (gymnasium's next-step
            # autoreset) and executes no primitive.
            if not ended.all():
                assert np.array_equal(info["_primitive"], ~ended)
            ended = terminated | truncated
        envs.reset(seed=0)  # no sub-env is due for an autoreset (which would skip its action)
        bad = (np.array([0, 99]), np.zeros((2, param_dim), np.float32))
        with pytest.raises(ValueError, match="primitive index 99 out of range"):
            envs.step(bad)
    finally:
        envs.close()


def test_flat_action_option_gives_one_box_for_continuous_action_libraries():
    env = gym.make("maple_rl/Lift-v0", flat_action=True)
    try:
        inner = env.unwrapped
        assert isinstance(env.action_space, gym.spaces.Box)
        assert env.action_space.shape == (len(inner.primitive_names) + inner.param_dim,)
        env.reset(seed=0)
        action = np.zeros(env.action_space.shape, np.float32)
        action[inner.primitive_names.index("grasp")] = 1.0
        assert env.step(action)[4]["primitive"] == "grasp"
    finally:
        env.close()
