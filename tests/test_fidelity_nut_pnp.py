"""NutAssembly and PickPlace against the original code: the fork's pegs and table offset, MAPLE's
workspace and lift target, the can's quadrant of bin 2 (fidelity audit items 1, 2 and 19)."""

from __future__ import annotations

import numpy as np
import pytest

import maple_rl
from test_tasks_robosuite import set_body_pos

SEEDS = range(5)


@pytest.fixture(scope="module")
def nut_env():
    """A real nut_assembly primitive env."""
    env = maple_rl.make("nut_assembly")
    yield env
    env.close()


@pytest.fixture(scope="module")
def pnp_env():
    """A real pick_place primitive env."""
    env = maple_rl.make("pick_place")
    yield env
    env.close()


def geom_half_heights(env, body: str) -> list[float]:
    """The z half-extent of each geom of `body` (box: size[2]; cylinder: size[1])."""
    model = env.sim_env.sim.model._model
    body_id = model.body(body).id
    geoms = np.flatnonzero(model.geom_bodyid == body_id)
    return [float(model.geom_size[g][2] if model.geom_type[g] == 6 else model.geom_size[g][1]) for g in geoms]


def nut_body(env) -> int:
    rs = env.sim_env
    return rs.obj_body_id[rs.nuts[rs.nut_id].name]


def test_pegs_stand_where_the_fork_puts_them_with_their_tops_at_0_90(nut_env):
    rs = nut_env.sim_env
    nut_env.reset(seed=0)
    np.testing.assert_allclose(rs.sim.data.body_xpos[rs.peg2_body_id], (0.05, -0.10, 0.85))
    np.testing.assert_allclose(rs.sim.data.body_xpos[rs.peg1_body_id], (0.05, 0.10, 0.85))
    for peg in ("peg1", "peg2"):
        assert geom_half_heights(nut_env, peg) == pytest.approx([0.05, 0.05])
    assert nut_env.task._peg_top(rs) == pytest.approx(0.90)
    # MAPLE's table offset: the table body's centre is 7.5 cm toward the robot, its top at 0.80.
    np.testing.assert_allclose(rs.sim.data.body_xpos[rs.table_body_id], (-0.075, 0.0, 0.775))


def test_nut_to_peg_carry_from_the_reset_scene_is_about_0_24_m(nut_env):
    rs = nut_env.sim_env
    distances = []
    for seed in SEEDS:
        nut_env.reset(seed=seed)
        nut = rs.sim.data.body_xpos[nut_body(nut_env)]
        peg = rs.sim.data.body_xpos[rs.peg2_body_id]
        assert peg[0] - nut[0] == pytest.approx(0.2375, abs=0.003)  # nut x in -0.075 + [-0.115, -0.11]
        distances.append(np.linalg.norm(nut[:2] - peg[:2]))
    assert min(distances) >= 0.237 and max(distances) <= 0.27, distances


def test_reach_keypoint_is_5_cm_above_the_peg_top_inside_maple_bounds(nut_env):
    rs = nut_env.sim_env
    nut_env.reset(seed=0)
    (reach,) = nut_env.task.keypoints(rs)["reach"]
    np.testing.assert_allclose(reach, (0.05, -0.10, 0.95))
    assert reach[2] - nut_env.task._peg_top(rs) == pytest.approx(0.05)
    # MAPLE's base bounds (x <= 0.15, safe height 0.95) hold the keypoint without clipping.
    workspace = nut_env.task.workspace
    np.testing.assert_allclose(workspace.to_position("reach", workspace.to_unit("reach", reach)), reach)
    assert workspace.lift_height == pytest.approx(0.95)
    np.testing.assert_allclose(workspace.clip_goal(np.array([0.30, 0.0, 1.0])), (0.15, 0.0, 1.0))


def test_success_means_around_the_moved_peg_low_and_released(nut_env):
    rs, task = nut_env.sim_env, nut_env.task
    nut_env.reset(seed=0)
    peg = rs.sim.data.body_xpos[rs.peg2_body_id].copy()
    set_body_pos(nut_env, nut_body(nut_env), (peg[0] + 0.02, peg[1] - 0.02, 0.81))
    assert task.success(rs)
    set_body_pos(nut_env, nut_body(nut_env), (peg[0] + 0.035, peg[1], 0.81))  # 3.5 cm off the axis
    assert not task.success(rs)
    set_body_pos(nut_env, nut_body(nut_env), (peg[0], peg[1], 0.86))  # above table + 5 cm
    assert not task.success(rs)
    # robosuite 1.5's peg position is no longer a target.
    set_body_pos(nut_env, nut_body(nut_env), (0.23, -0.10, 0.81))
    assert not task.success(rs)


def test_lift_reward_targets_0_925_the_table_body_centre_plus_0_15(nut_env):
    rs, task = nut_env.sim_env, nut_env.task
    nut_env.reset(seed=0)
    nut_env.step(nut_env.encode(task.plan_step(rs, 0)))
    assert task.stage_rewards(rs)["grasp"] == 1.0
    z = rs.sim.data.body_xpos[nut_body(nut_env)][2]
    assert z < 0.90
    assert task.stage_rewards(rs)["lift"] == pytest.approx(1.0 - np.tanh(15.0 * (0.925 - z)))


def test_can_target_is_the_forks_quadrant_about_0_42_m_from_bin_1(pnp_env):
    rs, task = pnp_env.sim_env, pnp_env.task
    pnp_env.reset(seed=0)
    target = task._target(rs)
    np.testing.assert_allclose(target, (-0.0975, 0.1575, 0.80))
    assert np.linalg.norm(target[:2] - rs.bin1_pos[:2]) == pytest.approx(0.42, abs=0.005)
    # The visual can marks the same quadrant; the reach keypoint stays at bin 2's centre + 0.20.
    np.testing.assert_allclose(rs.sim.data.body_xpos[rs.obj_body_id["VisualCan"]][:2], target[:2])
    np.testing.assert_allclose(task.keypoints(rs)["reach"][0], (0.0, 0.28, 1.00))
    # The observation is the can's: robot 11, then its gripper-relative pose (7) and its position.
    can = rs.sim.data.body_xpos[rs.obj_body_id["Can"]]
    np.testing.assert_allclose(pnp_env._observation()[18:21], can, atol=1e-6)


def test_can_succeeds_only_in_the_forks_quadrant(pnp_env):
    rs, task = pnp_env.sim_env, pnp_env.task
    pnp_env.reset(seed=0)
    can = rs.obj_body_id["Can"]
    set_body_pos(pnp_env, can, (-0.0975, 0.1575, 0.85))
    assert task.success(rs)
    stages = task.stage_rewards(rs)
    assert stages["above"] == 1.0 and stages["hover"] == pytest.approx(1.0)
    for quadrant in ((0.0975, 0.4025), (0.0975, 0.1575), (-0.0975, 0.4025)):  # robosuite 1.5's is the first
        set_body_pos(pnp_env, can, (*quadrant, 0.85))
        assert not task.success(rs)
        assert task.stage_rewards(rs)["above"] == 0.0


def test_can_controller_limits_x_within_0_15(pnp_env):
    workspace = pnp_env.task.workspace
    np.testing.assert_allclose(workspace.clip_goal(np.array([0.20, 0.40, 1.0])), (0.15, 0.40, 1.0))
    np.testing.assert_allclose(workspace.clip_goal(np.array([-0.20, -0.40, 1.0])), (-0.15, -0.40, 1.0))


def test_the_first_observation_of_an_episode_holds_the_gripper_relative_nut_pose():
    # robosuite 1.5's reset leaves the gripper-relative entries at zero; the env recomputes them.
    env = maple_rl.make("nut_assembly")
    try:
        obs, _ = env.reset(seed=0)
        nut = env.sim_env.sim.data.body_xpos[
            env.sim_env.obj_body_id[env.sim_env.nuts[env.sim_env.nut_id].name]
        ]
        eef = env.robot_state().eef_pos
        relative = obs[11:14]  # object state: gripper-relative position first (robosuite 1.5's order)
        assert np.linalg.norm(relative) > 0.1
        assert np.linalg.norm(relative) == pytest.approx(np.linalg.norm(nut - eef), abs=0.02)
    finally:
        env.close()
