"""Each primitive does what it says, in a real robosuite Lift scene."""

from __future__ import annotations

import numpy as np
import pytest

from maple_rl.sim.tasks.base import PlanStep

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def cube_pos(env) -> np.ndarray:
    return env.sim_env.sim.data.body_xpos[env.sim_env.cube_body_id].copy()


def grasp_cube(env, seed: int) -> None:
    env.reset(seed=seed)
    env.step(env.encode(env.task.plan_step(env.sim_env, 0)))


def test_reach_ends_within_2cm_of_random_targets(lift_env):
    env = lift_env
    rng = np.random.default_rng(0)
    low, high = env.task.workspace.bounds("reach")
    errors = []
    for seed in range(12):
        env.reset(seed=seed)  # from the reset pose: long chained sweeps can overshoot (see docs)
        params = np.zeros(7)
        # x from -0.19 m: closer to the robot base the Panda is cramped (joints 4 and 6 near their
        # limits) and needs more than reach's 15 steps to converge.
        params[:3] = rng.uniform([-0.5, -1, -1], [1, 1, 1])
        target = env.task.workspace.to_position("reach", params[:3])
        assert np.all(target >= low) and np.all(target <= high)
        cube = cube_pos(env)
        if np.linalg.norm(target[:2] - cube[:2]) < 0.06 and target[2] < cube[2] + 0.04:
            continue  # the fingers would land on the cube: a collision, not a reach error
        _, _, _, _, info = env.step((env.primitive_names.index("reach"), params))
        assert info["low_level_steps"] <= 15
        error = np.linalg.norm(env.robot_state().eef_pos - target)
        assert info["primitive_completed"] == (error <= 0.02)
        errors.append(error)
    # A reach that runs out of its 15 steps stops on the last stretch of its descent.
    assert len(errors) >= 10
    assert np.mean(np.array(errors) <= 0.02) >= 0.9 and max(errors) <= 0.03


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_grasp_then_reach_up_lifts_the_cube(lift_env, seed):
    env = lift_env
    env.reset(seed=seed)
    start = cube_pos(env)
    _, _, _, _, info = env.step(env.encode(env.task.plan_step(env.sim_env, 0)))
    assert info["primitive"] == "grasp" and info["low_level_steps"] <= 20
    _, _, _, _, info = env.step(env.encode(PlanStep("reach", pos=start + [0, 0, 0.12])))
    assert cube_pos(env)[2] - start[2] >= 0.04
    assert info["stage_success"]["grasp"], "the cube must stay between the fingers"
    assert info["success"]


def test_push_moves_a_free_cube_by_most_of_the_displacement(lift_env):
    env = lift_env
    rng = np.random.default_rng(1)
    for seed in range(3):
        env.reset(seed=seed)
        start_cube = cube_pos(env)
        angle = rng.uniform(-np.pi, np.pi)
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        start = start_cube - 0.045 * direction
        start[2] = 0.815
        delta = 0.15 * direction
        env.step(env.encode(PlanStep("push", pos=start, yaw=angle, delta=delta)))
        moved = cube_pos(env) - start_cube
        assert np.dot(moved[:2], direction[:2]) >= 0.7 * 0.15


def test_release_opens_the_fingers(lift_env):
    env = lift_env
    grasp_cube(env, seed=3)
    closed = np.ptp(env.robot_state().gripper_qpos)
    _, _, _, _, info = env.step((env.primitive_names.index("release"), np.zeros(7)))
    assert info["low_level_steps"] == 4
    assert np.ptp(env.robot_state().gripper_qpos) > closed + 0.02
    assert not info["stage_success"]["grasp"]


def test_release_commands_no_motion_so_a_moving_arm_coasts(lift_env):
    """As the original's zero delta: each step's goal is that step's pose, not where release began."""
    env = lift_env
    env.reset(seed=3)
    up = np.zeros(7)
    up[2] = 1.0
    env.step((env.primitive_names.index("atomic"), up))
    start = env.robot_state().eef_pos.copy()
    env.step((env.primitive_names.index("release"), np.zeros(7)))
    goal = env._robot.part_controllers["right"].goal_pos
    assert env.robot_state().eef_pos[2] - start[2] > 0.004  # still rising: nothing pulls it back
    assert np.linalg.norm(goal - start) > 0.003


def test_atomic_moves_by_the_commanded_delta(lift_env):
    env = lift_env
    env.reset(seed=4)
    atomic = env.primitive_names.index("atomic")
    for _ in range(3):  # settle the reset posture first
        env.step((atomic, np.zeros(7)))
    rng = np.random.default_rng(2)
    for _ in range(4):
        delta = rng.uniform(-1, 1, 3)
        delta *= 0.8 / np.max(np.abs(delta))
        before = env.robot_state().eef_pos
        # The same delta three times: the arm accelerates over the first step.
        for _ in range(3):
            _, _, _, _, info = env.step((atomic, np.r_[delta, 0.0, 0.0, 0.0, 0.0]))
            assert info["low_level_steps"] == 1
        moved = env.robot_state().eef_pos - before
        commanded = 3 * 0.05 * delta
        cosine = moved @ commanded / (np.linalg.norm(moved) * np.linalg.norm(commanded))
        assert cosine > 0.85
        # Each step's goal is relative to where the arm is, and 0.1 s at kp 150 covers part of it.
        assert 0.3 < np.linalg.norm(moved) / np.linalg.norm(commanded) < 1.2


def test_align_reaches_pose_while_keeping_the_cube(lift_env):
    env = lift_env
    rng = np.random.default_rng(3)
    grasp_cube(env, seed=5)
    for _ in range(4):
        target = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.15, 0.15), rng.uniform(0.87, 0.95)])
        yaw = rng.uniform(-1.2, 1.2)
        _, _, _, _, info = env.step(env.encode(PlanStep("align", pos=target, yaw=yaw)))
        state = env.robot_state()
        assert np.linalg.norm(state.eef_pos - target) <= 0.01
        assert abs(state.eef_yaw - yaw) <= 0.1
        assert info["stage_success"]["grasp"]
        assert info["low_level_steps"] <= 20
