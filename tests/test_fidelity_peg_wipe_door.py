"""Peg Insertion, Wipe and Door against the original code (the robosuite fork MAPLE used, train.py)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import maple_rl
from maple_rl.sim.tasks.base import PlanStep
from maple_rl.sim.tasks.peg_insertion import align_score
from maple_rl.training.config import apply_overrides, load_preset
from maple_rl.training.setup import build_agent

COLLISION_ONLY = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # mj_ray: geom group 0 (collision geoms)


@pytest.fixture(scope="module")
def peg_env():
    env = maple_rl.make("peg_insertion")
    env.reset(seed=0)
    yield env
    env.close()


def _place_peg(env, centre: np.ndarray, yaw: float) -> None:
    """Put the peg's body-box centre at `centre` with its axis turned by `yaw` about world z."""
    sim_env = env.sim_env
    axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    peg = next(obj for obj in sim_env.objects if obj.name == "peg")
    root = centre - 0.025 * axis  # the root body sits 2.5 cm behind the body box's centre
    sim_env.sim.data.set_joint_qpos(peg.joints[0], np.concatenate([root, quat]))
    sim_env.sim.forward()


def _ray(env, start, direction) -> float:
    """Distance along `direction` to the first collision geom from `start` (-1: none)."""
    sim = env.sim_env.sim
    geom = np.array([-1], dtype=np.int32)
    return mujoco.mj_ray(
        sim.model._model,
        sim.data._data,
        np.asarray(start, float),
        np.asarray(direction, float),
        COLLISION_ONLY,
        1,
        -1,
        geom,
    )


def test_peg_align_pays_the_depth_term_only_on_the_axis(peg_env):
    """Tip at the hole's depth, 0.2 m off the axis, pointing sideways: about 0.16 of the maximum."""
    env = peg_env
    _place_peg(env, env.sim_env.hole_pos + [0.0, 0.0, 0.20], yaw=0.0)
    cos, t, d = env.task.insertion(env.sim_env)
    assert (cos, t, d) == pytest.approx((0.0, 0.0, 0.20), abs=1e-6)
    held = {"reach": 1.0, "grasp": 1.0, "align": align_score(cos, t, d), "insert": 0.0}
    assert env.task.reward(held, env.multipliers) == pytest.approx(0.16, abs=0.005)
    # On the axis and pointing in, the same depth pays (nearly) everything the align stage can.
    _place_peg(env, env.sim_env.hole_pos, yaw=-np.pi / 2)
    assert align_score(*env.task.insertion(env.sim_env)) == pytest.approx(1.0)


def test_peg_hole_is_a_through_hole_at_the_original_height(peg_env):
    env = peg_env
    hole = env.sim_env.hole_pos
    assert hole[2] == pytest.approx(0.90)
    _place_peg(env, hole + [0.0, 0.6, 0.3], yaw=0.0)  # the peg out of the way
    # Along the axis from the robot side the ray leaves the block at its back: no back wall.
    assert _ray(env, hole + [0.0, 0.30, 0.0], [0.0, -1.0, 0.0]) == -1
    # From above, the roof's top is 10 cm above the hole's centre (block top at z 1.00).
    assert _ray(env, hole + [0.0, 0.0, 0.5], [0.0, 0.0, -1.0]) == pytest.approx(0.40)
    model = env.sim_env.sim.model
    for name in ("peg_body", "peg_tip"):
        geom = model.geom_name2id(name)
        np.testing.assert_allclose(model.geom_friction[geom], (0.95, 0.3, 0.2))
        assert model.geom_condim[geom] == 4


def test_peg_controller_goals_stay_below_one_metre(peg_env):
    env = peg_env
    env.reset(seed=0)
    up = np.zeros(env.param_dim, dtype=np.float32)
    up[2] = 1.0
    heights = [env.step((env.primitive_names.index("atomic"), up))[0][2] for _ in range(4)]
    assert max(heights) <= 1.005


@pytest.mark.parametrize(("preset", "scale"), [("maple", 0.375), ("thesis", 0.5)])
def test_peg_task_entropy_target_after_the_switch(preset, scale):
    cfg = apply_overrides(load_preset(preset), {"env.task": "peg_insertion", "sac.hidden_size": "8"})
    agent = build_agent(cfg, obs_dim=27, num_primitives=5, param_dim=7, device="cpu")
    agent.set_epoch(cfg.sac.entropy_switch_epoch + 2)  # the original switches after epoch 201
    assert agent.target_entropy_task == pytest.approx(scale * math.log(5))
    lift = apply_overrides(load_preset(preset), {"env.task": "lift", "sac.hidden_size": "8"})
    lift_agent = build_agent(lift, obs_dim=21, num_primitives=5, param_dim=7, device="cpu")
    lift_agent.set_epoch(cfg.sac.entropy_switch_epoch + 2)  # the original switches after epoch 201
    assert lift_agent.target_entropy_task == pytest.approx(0.5 * math.log(5))


@pytest.fixture(scope="module")
def wipe_env():
    env = maple_rl.make("wipe")
    yield env
    env.close()


def test_wipe_parameters_are_position_only_with_six_slots(wipe_env):
    env = wipe_env
    env.reset(seed=0)
    assert env.action_space[1].shape == (6,)
    index, params = env.encode(
        PlanStep("push", pos=np.array([0.05, 0.0, 0.82]), delta=np.array([0.1, 0.0, 0.0]))
    )
    assert params.shape == (6,) and params[3] == pytest.approx(0.4)  # dx 0.1 m of 0.25 m per unit
    with pytest.raises(ValueError, match="6 entries"):
        env.step((index, np.zeros(7)))


def test_wipe_positions_refer_to_the_pad_centre(wipe_env):
    """A reach to z 0.85 leaves the pad's centre there, 1.5 cm behind its wiping face along the tilted
    gripper's axis (the fork's grip site, a site on the pad)."""
    env = wipe_env
    env.reset(seed=0)
    target = np.array([0.05, 0.0, 0.85])
    obs, *_ = env.step(env.encode(PlanStep("reach", pos=target)))
    sim_env = env.sim_env
    corners = sim_env.robots[0].gripper["right"].important_geoms["corners"]
    face = np.mean([sim_env.sim.data.geom_xpos[sim_env.sim.model.geom_name2id(c)] for c in corners], axis=0)
    axis = sim_env.sim.data.site_xmat[sim_env.robots[0].eef_site_id["right"]].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(obs[:3], target, atol=0.02)
    assert np.degrees(np.arccos(-axis[2])) > 4.0  # the pad is tilted
    np.testing.assert_allclose(obs[:3], face - 0.015 * axis, atol=1e-5)
    _, centroid, _ = sim_env._get_wipe_information()
    np.testing.assert_allclose(obs[-3:], centroid - obs[:3], atol=1e-5)  # pad centre to the dirt


def test_wipe_force_penalty_reads_the_primitives_largest_force(wipe_env):
    """A push that presses the pad into the table is charged for its peak force, not its last one."""
    env = wipe_env
    env.reset(seed=0)
    sim_env = env.sim_env
    forces: list[float] = []
    env.control_step_hooks.append(
        lambda: forces.append(float(np.linalg.norm(sim_env.robots[0].ee_force["right"])))
    )
    try:
        start = np.array([0.0, -0.05, 0.80])
        _, _, _, _, info = env.step(env.encode(PlanStep("push", pos=start, delta=np.array([0.0, 0.1, 0.0]))))
        assert max(forces) > 60.0 and forces[-1] < max(forces)
        assert sim_env.force_max == pytest.approx(max(forces))
        assert info["stage_rewards"]["force"] == pytest.approx(max(forces) / 100.0)
        forces.clear()
        _, _, _, _, info = env.step(env.encode(PlanStep("reach", pos=np.array([0.05, 0.0, 0.95]))))
        assert sim_env.force_max == pytest.approx(max(forces)) and info["stage_rewards"]["force"] == 0.0
    finally:
        env.control_step_hooks.clear()


def test_wipe_marks_markers_while_robosuites_gate_would_stop_it(wipe_env):
    """robosuite 1.5 wipes nothing while a joint is near its limit; the fork, and maple-rl, do."""
    env = wipe_env
    env.reset(seed=2)  # this scene has dirt where a stroke toward the robot runs joint 6 to its limit
    sim_env = env.sim_env
    gated: list[int] = []
    before = [0]

    def count() -> None:
        if sim_env.robots[0].check_q_limits() or sim_env.check_contact(sim_env.robots[0].robot_model):
            gated.append(len(sim_env.wiped_markers) - before[0])
        before[0] = len(sim_env.wiped_markers)

    env.control_step_hooks.append(count)
    try:
        stroke = PlanStep("push", pos=np.array([0.0, 0.05, 0.80]), delta=np.array([-0.08, 0.0, 0.0]))
        env.step(env.encode(stroke))
    finally:
        env.control_step_hooks.clear()
    assert sum(gated) > 0


def test_wipe_clamps_every_goal_to_the_original_box(wipe_env):
    env = wipe_env
    env.reset(seed=0)
    forward_up = np.zeros(env.param_dim, dtype=np.float32)
    forward_up[[0, 2]] = (1.0, 1.0)
    positions = np.array([env.step((0, forward_up))[0][:3] for _ in range(12)])  # atomic
    # The pad starts at z 1.095; pushed up and forward, it ends at the box's corner (x 0.20, z 1.00).
    np.testing.assert_allclose(positions[-1, [0, 2]], (0.20, 1.00), atol=0.01)
    assert positions[:, 0].max() <= 0.205


def test_door_clamps_every_goal_to_the_original_box():
    env = maple_rl.make("door")
    env.reset(seed=0)
    atomic = env.primitive_names.index("atomic")
    forward_down = np.zeros(env.param_dim, dtype=np.float32)
    forward_down[[0, 2]] = (1.0, -1.0)
    positions = np.array([env.step((atomic, forward_down))[0][:3] for _ in range(5)])
    env.close()
    assert positions[:, 0].max() <= 0.055 and positions[:, 2].min() >= 0.895


@pytest.mark.parametrize(
    ("task", "step"),
    [
        ("door", PlanStep("reach_osc", pos=np.array([-0.10, -0.10, 1.00]))),
        ("wipe", PlanStep("reach", pos=np.array([0.05, -0.10, 0.90]))),
    ],
)
def test_position_only_tasks_hold_the_reset_orientation(task, step):
    """Door and Wipe control position only (the original's OSC_POSITION): every command's orientation
    goal is the end effector's at reset, about 8 degrees off vertical, and a reach keeps it, on both
    simulation paths."""
    orientations = []
    for path in ("fast", "robosuite"):
        env = maple_rl.make(task, sim_path=path)
        env.reset(seed=0)
        site = env.sim_env.robots[0].eef_site_id["right"]
        reset = env.sim_env.sim.data.site_xmat[site].reshape(3, 3).copy()
        env.step(env.encode(step))
        after = env.sim_env.sim.data.site_xmat[site].reshape(3, 3).copy()
        np.testing.assert_allclose(env.last_command.rotation(), reset, atol=1e-6)
        env.close()
        assert 6.0 < np.degrees(np.arccos(-reset[2, 2])) < 10.0  # tilted at reset, not straight down
        turned = np.degrees(np.arccos(np.clip((np.trace(after @ reset.T) - 1.0) / 2.0, -1.0, 1.0)))
        assert turned < 3.0
        orientations.append(after)
    np.testing.assert_allclose(orientations[0], orientations[1], atol=1e-4)
