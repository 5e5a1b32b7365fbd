"""The robosuite tasks (stack, pick_place, nut_assembly, door, wipe): reproducible resets, observation sizes,
success checks, staged-reward order, multiplier sets, and the scripted plans, on real robosuite."""

from __future__ import annotations

import numpy as np
import pytest

import maple_rl
from maple_rl.sim.scripted import run_plan_episode

# task -> observation size (robot 11 + robosuite's object-state; wipe: robot 7 without gripper joints,
# contact flag 1, condensed object-state 8)
OBS_SIZE = {"stack": 34, "pick_place": 25, "nut_assembly": 25, "door": 25, "wipe": 16}
PLAN_SEEDS = {
    "stack": (0, 1, 2),
    "pick_place": (0, 1, 2),
    "nut_assembly": (40, 41),
    "door": (0, 1, 2),
    "wipe": (0, 2),
}


@pytest.fixture(scope="module", params=sorted(OBS_SIZE))
def task_env(request):
    """One real primitive env per task, shared by this module's tests."""
    env = maple_rl.make(request.param)
    yield env
    env.close()


def set_body_pos(env, body_id: int, pos) -> None:
    """Teleport a free body (at rest) and recompute the kinematics."""
    sim = env.sim_env.sim
    joint = sim.model.body_jntadr[body_id]
    addr = sim.model.jnt_qposadr[joint]
    sim.data.qpos[addr : addr + 3] = pos
    sim.data.qvel[sim.model.jnt_dofadr[joint] : sim.model.jnt_dofadr[joint] + 6] = 0.0
    sim.forward()


def build_success_state(env) -> None:
    """Place the task's object where the success check holds, the gripper away from it."""
    rs = env.sim_env
    name = env.task.name
    if name == "stack":
        cube_b = rs.sim.data.body_xpos[rs.cubeB_body_id].copy()
        set_body_pos(env, rs.cubeA_body_id, cube_b + np.array([0.0, 0.0, 0.044]))
    elif name == "pick_place":
        can = rs.obj_body_id[rs.objects[rs.object_id].name]
        target = rs.target_bin_placements[rs.object_id]
        set_body_pos(env, can, np.array([target[0], target[1], rs.bin2_pos[2] + 0.05]))
    elif name == "door":
        rs.sim.data.qpos[rs.hinge_qpos_addr] = 0.35
        rs.sim.forward()
    elif name == "wipe":
        rs.wiped_markers = list(rs.model.mujoco_arena.markers)
    else:
        nut = rs.obj_body_id[rs.nuts[rs.nut_id].name]
        peg = rs.sim.data.body_xpos[rs.peg2_body_id]
        set_body_pos(env, nut, np.array([peg[0], peg[1], rs.table_offset[2] + 0.02]))


def test_reset_is_reproducible_and_sized(task_env):
    env = task_env
    first, _ = env.reset(seed=5)
    again, _ = env.reset(seed=5)
    other, _ = env.reset(seed=6)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    assert first.shape == (OBS_SIZE[env.task.name],) == env.observation_space.shape


def test_success_check_false_at_start_true_in_built_state(task_env):
    env = task_env
    _, info = env.reset(seed=0)
    assert info["success"] is False
    build_success_state(env)
    assert env.task.success(env.sim_env)
    stages = env.task.stage_rewards(env.sim_env)
    assert env.task.reward(stages, env.task.stage_multipliers("maple")) == pytest.approx(1.0)


def test_staged_rewards_increase_along_the_stages(task_env):
    task = task_env.task
    m = task.stage_multipliers("maple")
    if task.name == "stack":
        reached = {"reach": 0.9, "grasp": 0, "lift": 0, "align": 0, "contact": 0, "release": 0}
        grasped = {**reached, "grasp": 1}
        lifted = {**grasped, "lift": 1, "align": 0.5}
        touching = {**lifted, "contact": 1}
        stacked = {**touching, "grasp": 0, "release": 1}
        chain = [reached, grasped, lifted, touching, stacked]
    elif task.name == "door":
        reached = {"reach": 0.9, "rotate": 0.0, "open": 0}
        chain = [reached, {**reached, "rotate": 0.5}, {**reached, "rotate": 1.0}, {**reached, "open": 1}]
    elif task.name == "wipe":
        near = {"wiped": 0.0, "reach": 0.8, "contact": 0, "done": 0, "force": 0.0, "press": 0.0}
        touching = {**near, "contact": 1}
        chain = [
            near,
            touching,
            {**touching, "wiped": 0.5},
            {**touching, "wiped": 0.99},
            {**touching, "done": 1},
        ]
        assert task.reward({**touching, "force": 0.8}, m) < task.reward(touching, m)
    else:
        placed = "in_bin" if task.name == "pick_place" else "on_peg"
        reached = {"reach": 0.9, "grasp": 0, "lift": 0, "hover": 0.1, "above": 0, placed: 0}
        grasped = {**reached, "grasp": 1}
        lifted = {**grasped, "lift": 1}
        hovering = {**lifted, "hover": 0.9}
        chain = [reached, grasped, lifted, hovering, {**reached, placed: 1}]
    values = [task.reward(stages, m) for stages in chain]
    assert values == sorted(values) and len(set(values)) == len(values), values
    assert values[-1] == pytest.approx(1.0)


def test_multiplier_sets_selectable_and_uniform_differs(task_env):
    task = task_env.task
    assert set(task.multipliers) == {"maple", "robosuite", "uniform"}
    assert len(set(task.stage_multipliers("uniform").values())) == 1
    assert task.stage_multipliers("uniform") != task.stage_multipliers("maple")
    with pytest.raises(ValueError, match="valid: maple, robosuite, uniform"):
        task.stage_multipliers("bogus")


def test_scripted_plan_solves_the_task(task_env):
    env = task_env
    results = [run_plan_episode(env, seed) for seed in PLAN_SEEDS[env.task.name]]
    assert all(r["success"] for r in results), results
    assert all(r["primitives"][:1] == [env.task.plan[0]] for r in results)
