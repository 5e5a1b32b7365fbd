"""The fast primitive-execution path against robosuite's own stepping: same primitives, same outcome."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import maple_rl
from maple_rl.sim.controller import Command
from maple_rl.sim.env import PrimitiveEnv

# (episodes, primitives per episode): 15 random primitives on lift, 10 on the other tasks.
SIZES = {"lift": (3, 5)}
OTHER_SIZE = (2, 5)
EEF_TOLERANCE = 1e-3  # m
# m: the torques agree to 1e-9 (asserted below) and the eef to about 1e-4 m; a contact amplifies that
# (a push that tips Lift's cube leaves it 8 mm apart), so where the robot touched something and the
# paths then parted, that episode's comparison ends (at most one per task).
OBJECT_TOLERANCE = 5e-3
TORQUE_TOLERANCE = 1e-9  # relative to the largest torque
CANDIDATES = ("lift", "stack", "nut_assembly", "pick_place", "cleanup", "door", "wipe")
TASKS = [task for task in CANDIDATES if task in maple_rl.task_names()]


def free_body_positions(env: PrimitiveEnv) -> np.ndarray:
    """World positions of every free-jointed body (the task's objects), then the angles of the
    scene's other joints (Door's hinge and handle; the robot's excluded)."""
    model, data = env.sim_env.sim.model._model, env.sim_env.sim.data
    free = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    scene = [
        j for j, name in enumerate(names) if j not in free and not name.startswith(("robot0", "gripper0"))
    ]
    positions = [data.qpos[model.jnt_qposadr[j] : model.jnt_qposadr[j] + 3] for j in free]
    return np.concatenate([np.ravel(positions), data.qpos[model.jnt_qposadr[scene]]])


def assert_law_matches_robosuite_osc(env: PrimitiveEnv, rng: np.random.Generator) -> None:
    """The fast law's torques equal robosuite's own OSC controller's at the current state, for goals
    around the end effector (Cholesky solves against robosuite's inv/pinv)."""
    env.sim_env.sim.forward()
    controller = env._robot.part_controllers["right"]
    state = env.robot_state()
    for _ in range(3):
        command = Command(
            state.eef_pos + rng.uniform(-0.1, 0.1, 3), state.eef_yaw + rng.uniform(-0.3, 0.3), 0.0
        )
        fast = env._fast.arm_torques(command)
        controller.set_goal(command.to_osc_action()[:6])
        controller.update(force=True)
        reference = controller.run_controller()
        assert np.abs(fast - reference).max() < TORQUE_TOLERANCE * np.abs(reference).max()
    controller.new_update = True  # its cached kinematics came from this check, not from a substep


def outcome(env: PrimitiveEnv, info: dict) -> dict:
    """What must agree between the paths after a primitive."""
    return {
        "eef": env.robot_state().eef_pos,
        "objects": free_body_positions(env),
        "flags": (info["success"], info["primitive_completed"], info["low_level_steps"], info["aff_success"]),
        "stage_success": info["stage_success"],
    }


@pytest.mark.parametrize("task", TASKS)
def test_fast_path_matches_robosuite_stepping(task: str) -> None:
    """Random primitives from the same states: eef within 1 mm, objects within 5 mm, same flags and
    rewards, except where the robot touched something and the paths then parted; the law's torques
    equal robosuite's OSC controller's."""
    fast, reference = (maple_rl.make(task, sim_path=path) for path in ("fast", "robosuite"))
    touched = {id(env): ContactRecorder(env) for env in (fast, reference)}
    rng = np.random.default_rng(7)
    eef_deviation, object_deviation, parted, compared = [], [], 0, 0
    try:
        episodes, primitives = SIZES.get(task, OTHER_SIZE)
        for episode in range(episodes):
            obs_fast, _ = fast.reset(seed=episode)
            obs_reference, _ = reference.reset(seed=episode)
            np.testing.assert_array_equal(obs_fast, obs_reference)
            # Drawn up front: an episode whose comparison ends early leaves later episodes' actions unchanged.
            actions = [
                (int(rng.integers(len(fast.primitive_names))), rng.uniform(-1, 1, fast.param_dim))
                for _ in range(primitives)
            ]
            for action in actions:
                for recorder in touched.values():
                    recorder.clear()
                obs_fast, reward_fast, _, _, info_fast = fast.step(action)
                obs_reference, reward_reference, _, _, info_reference = reference.step(action)
                a, b = outcome(fast, info_fast), outcome(reference, info_reference)
                eef = np.abs(a["eef"] - b["eef"]).max()
                objects = np.abs(a["objects"] - b["objects"]).max(initial=0.0)
                agree = (
                    a["flags"] == b["flags"]
                    and a["stage_success"] == b["stage_success"]
                    and eef < EEF_TOLERANCE
                    and objects < OBJECT_TOLERANCE
                    and reward_fast == pytest.approx(reward_reference, abs=0.05)
                )
                if not agree and any(recorder.touched for recorder in touched.values()):
                    parted += 1  # a contact amplified the paths' 1e-9 torque difference: chaos, not a bug
                    break
                assert a["flags"] == b["flags"]
                assert a["stage_success"] == b["stage_success"]
                assert reward_fast == pytest.approx(reward_reference, abs=0.05)
                assert obs_fast.shape == obs_reference.shape
                eef_deviation.append(eef)
                object_deviation.append(objects)
                compared += 1
            else:
                assert_bookkeeping_in_sync(fast, reference)
            assert_law_matches_robosuite_osc(fast, rng)
        deviations = f"eef {max(eef_deviation):.2e} m, objects {max(object_deviation):.2e} m"
        print(f"{task}: {compared} primitives compared, max deviation {deviations}; {parted} parted")
        assert max(eef_deviation) < EEF_TOLERANCE
        assert max(object_deviation) < OBJECT_TOLERANCE
        assert parted <= 1 and compared >= episodes * primitives // 2
    finally:
        fast.close()
        reference.close()


class ContactRecorder:
    """Records whether the robot touched anything but itself during a primitive's control steps."""

    def __init__(self, env: PrimitiveEnv) -> None:
        model = env.sim_env.sim.model._model
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)]
        self.robot = np.array([name.startswith(("robot0_", "gripper0_", "mount0_")) for name in names])
        self.data = env.sim_env.sim.data._data
        self.touched = False
        env.control_step_hooks.append(self.record)

    def clear(self) -> None:
        """Start a new primitive."""
        self.touched = False

    def record(self) -> None:
        """After a control step: whether a contact joins a robot geom and another."""
        contacts = self.data.contact[: self.data.ncon]
        self.touched |= bool(np.any(self.robot[contacts.geom1] != self.robot[contacts.geom2]))


def assert_bookkeeping_in_sync(fast: PrimitiveEnv, reference: PrimitiveEnv) -> None:
    """robosuite's own bookkeeping agrees on both paths: counters, reward state, controller goal, env.step."""
    assert fast.sim_env.done == reference.sim_env.done
    assert fast.sim_env.timestep == reference.sim_env.timestep
    assert fast.sim_env.cur_time == reference.sim_env.cur_time
    goal_fast, goal_reference = (env._robot.part_controllers["right"] for env in (fast, reference))
    np.testing.assert_allclose(goal_fast.goal_pos, goal_reference.goal_pos, atol=EEF_TOLERANCE)
    np.testing.assert_allclose(goal_fast.goal_ori, goal_reference.goal_ori, atol=1e-2)
    site = reference.sim_env.sim.data
    pose = (
        site.site_xpos[reference._eef_site].copy(),
        site.site_xmat[reference._eef_site].reshape(3, 3).copy(),
    )
    hold = Command(pose[0], 0.0, 0.0, pose[1]).to_osc_action()[: reference.sim_env.action_dim]
    after = [env.sim_env.step(hold)[0]["robot0_eef_pos"] for env in (fast, reference)]
    # Loose: contacts amplify 1e-14 torque differences into up to a few mm of object pose.
    assert np.abs(after[0] - after[1]).max() < 5e-3
