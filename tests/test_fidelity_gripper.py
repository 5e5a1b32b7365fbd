"""The gripper, the grasp and push primitives and the Lift/Stack table behave as in the original code."""

from __future__ import annotations

import numpy as np
import pytest

import maple_rl
from maple_rl.sim.tasks.base import PlanStep

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

MAPLE_TABLE_X = -0.075


def finger_opening(env) -> float:
    """Distance between the two fingers' joint positions (0.08 fully open, 0 closed)."""
    qpos = env.robot_state().gripper_qpos
    return float(qpos[0] - qpos[1])


def atomic_gripper(env, gripper: float) -> None:
    """One atomic step that only commands the gripper."""
    env.step((env.primitive_names.index("atomic"), np.r_[np.zeros(4), gripper, 0.0, 0.0]))


@pytest.mark.parametrize("sim_path", ["fast", "robosuite"])
def test_gripper_closes_over_four_control_steps(sim_path):
    """The command moves 0.01 per substep, 0.5 per step: the fingers close 2 cm a step, fully in 4."""
    env = maple_rl.make("lift", sim_path=sim_path)
    try:
        env.reset(seed=0)
        assert finger_opening(env) == pytest.approx(0.04, abs=0.002)  # reset command: half open
        atomic_gripper(env, -1.0)
        assert finger_opening(env) == pytest.approx(0.06, abs=0.0015)  # not yet fully open
        atomic_gripper(env, -1.0)
        assert finger_opening(env) == pytest.approx(0.08, abs=0.0015)
        openings = []
        for _ in range(4):
            atomic_gripper(env, 1.0)
            openings.append(finger_opening(env))
        np.testing.assert_allclose(openings, [0.06, 0.04, 0.02, 0.0], atol=0.0015)
    finally:
        env.close()


def test_grasp_starting_at_its_pose_closes_for_exactly_five_steps(lift_env):
    """Reached at its first step, grasp closes there for 5 steps (2 REACHED + 3 GRASPED) and ends closed."""
    env = lift_env
    env.reset(seed=0)
    point = np.array([0.05, 0.2, 0.84])  # free air, away from the cube
    env.step(env.encode(PlanStep("reach", pos=point)))
    assert np.linalg.norm(env.robot_state().eef_pos - point) < 0.02
    atomic_gripper(env, -1.0)
    atomic_gripper(env, -1.0)
    openings: list[float] = []

    def record() -> None:
        openings.append(finger_opening(env))

    env.control_step_hooks.append(record)
    try:
        _, _, _, _, info = env.step(env.encode(PlanStep("grasp", pos=point, yaw=env.robot_state().eef_yaw)))
    finally:
        env.control_step_hooks.remove(record)
    assert info["primitive_completed"] and info["low_level_steps"] == 5
    np.testing.assert_allclose(openings, [0.06, 0.04, 0.02, 0.0, 0.0], atol=0.0015)


def test_push_aimed_past_the_controller_limits_runs_all_its_steps(lift_env):
    """The end point is checked unclipped: past the x limit (0.15) the push never ends early."""
    env = lift_env
    env.reset(seed=0)
    start = np.array([0.05, 0.2, 0.83])
    _, _, _, _, info = env.step(env.encode(PlanStep("push", pos=start, delta=np.array([0.25, 0.0, 0.0]))))
    assert not info["primitive_completed"] and info["low_level_steps"] == 20
    assert env.robot_state().eef_pos[0] == pytest.approx(0.15, abs=0.02)  # at the clipped goal
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.encode(PlanStep("push", pos=start, delta=np.array([0.08, 0.0, 0.0]))))
    assert info["primitive_completed"] and info["low_level_steps"] < 20


def test_lift_and_stack_tables_sit_at_maples_offset(lift_env):
    """The table and the cubes' start region are 7.5 cm nearer the robot than robosuite 1.5's."""
    sim = lift_env.sim_env
    assert sim.table_offset.tolist() == [MAPLE_TABLE_X, 0.0, 0.8]
    cubes = []
    for seed in range(10):
        lift_env.reset(seed=seed)
        cubes.append(sim.sim.data.body_xpos[sim.cube_body_id][:2].copy())
    assert np.all(np.abs(np.array(cubes) - [MAPLE_TABLE_X, 0.0]) <= 0.03 + 1e-9)  # Lift's +-3 cm region
    stack = maple_rl.make("stack")
    try:
        rs = stack.sim_env
        model = rs.sim.model
        assert model.body_pos[model.body_name2id("table")][0] == pytest.approx(MAPLE_TABLE_X)
        stack.reset(seed=0)
        for body in (rs.cubeA_body_id, rs.cubeB_body_id):
            assert abs(rs.sim.data.body_xpos[body][0] - MAPLE_TABLE_X) <= 0.08 + 1e-9  # Stack's +-8 cm
    finally:
        stack.close()


def test_lift_cube_is_the_forks_4_cm_cube(lift_env):
    """Half size 0.02 on every axis, resting on the table (robosuite 1.5 draws each in [0.020, 0.022])."""
    sim = lift_env.sim_env
    model = sim.sim.model._model
    geoms = np.flatnonzero(model.geom_bodyid == sim.cube_body_id)
    np.testing.assert_allclose(model.geom_size[geoms], 0.02)
    lift_env.reset(seed=0)  # the cube starts 1 cm up (robosuite's placement) and drops onto the table
    for _ in range(3):
        lift_env.step((lift_env.primitive_names.index("atomic"), np.zeros(lift_env.param_dim)))
    table_top = sim.table_offset[2]
    assert sim.sim.data.body_xpos[sim.cube_body_id][2] - table_top == pytest.approx(0.02, abs=1e-3)
