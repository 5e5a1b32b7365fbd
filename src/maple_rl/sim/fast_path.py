"""The fast primitive-execution path: robosuite's OSC law, 50 substeps at a time, in one numba kernel.

robosuite's `env.step` spends most of its time in Python around the physics (the controller stack
runs on every 2 ms substep; docs/performance.md#simulation-the-fast-path). `FastPath.step` runs one
10 Hz control step with the same law as robosuite 1.5's OSC_POSE in `yaw_osc_config` (uncoupled
position/orientation, the live controller's kp and kd, lambda matrices, nullspace torques toward the
controller's reset posture with kp 10, gravity compensation `qfrc_bias`, clipping to the actuators'
ctrlrange) in one compiled loop that calls MuJoCo's C API in lite-physics order: mj_step1, Jacobian,
mass matrix, control law, ctrl, mj_step2. The law itself is `sim.osc_kernel.osc_torques`, which
solves with Cholesky factors instead of robosuite's inv/pinv and allocates nothing per substep. The
gripper command ramps on every substep as `sim.gripper.GripperRamp` moves it on robosuite's own
stepping, mapped onto the finger actuators' control range as robosuite's gripper controller maps it.
`sync` brings robosuite's bookkeeping back in line afterwards, so that `env.step`, observations,
rewards and success checks read the same state as the reference path's.
"""

from __future__ import annotations

import ctypes
from collections import OrderedDict
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numba
import numpy as np
from scipy.spatial.transform import Rotation

from maple_rl.sim.controller import Command
from maple_rl.sim.gripper import GripperRamp
from maple_rl.sim.osc_kernel import ArmLaw, KernelBuffers, MjArrays, osc_torques
from maple_rl.sim.robosuite_setup import import_robosuite

SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def _mujoco_functions() -> tuple[Any, Any, Any]:
    """mj_step1, mj_step2 and mj_jacSite from the libmujoco the Python bindings load.

    Pointers are declared as size_t integers (same calling convention on x86-64/aarch64), so the
    kernel passes MjModel/MjData addresses and array data pointers without ctypes objects.
    """
    library_path = next(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    library = ctypes.CDLL(str(library_path))
    address = ctypes.c_size_t
    step1, step2 = library.mj_step1, library.mj_step2
    for function in (step1, step2):
        function.argtypes, function.restype = [address, address], None
    jac_site = library.mj_jacSite
    jac_site.argtypes, jac_site.restype = [address, address, address, address, ctypes.c_int], None
    return step1, step2, jac_site


MJ_STEP1, MJ_STEP2, MJ_JAC_SITE = _mujoco_functions()


def _state_only_rewards() -> tuple[Any, ...]:
    """robosuite rewards that are functions of the current state alone (no history, no side effect
    that outlives the next call): for these, `_post_action` once at a primitive's end leaves robosuite
    exactly as one per control step would. Wipe's, for one, counts wiped markers over time."""
    import_robosuite()
    from robosuite.environments.manipulation.door import Door
    from robosuite.environments.manipulation.lift import Lift
    from robosuite.environments.manipulation.nut_assembly import NutAssembly
    from robosuite.environments.manipulation.pick_place import PickPlace
    from robosuite.environments.manipulation.stack import Stack

    return tuple(env_class.reward for env_class in (Door, Lift, NutAssembly, PickPlace, Stack))


def _defers_post_action(sim_env: Any) -> bool:
    """Whether `sim_env`'s `_post_action` is robosuite's plain one around a state-only reward."""
    from robosuite.environments.base import MujocoEnv

    env_class = type(sim_env)
    return env_class._post_action is MujocoEnv._post_action and env_class.reward in _state_only_rewards()


class GripperLaw(NamedTuple):
    """The gripper actuators and their ramp: value += step per substep, ctrl = bias + weight * value."""

    actuators: np.ndarray
    value: np.ndarray  # the ramp's normalised command, updated in place
    step: np.ndarray
    bias: np.ndarray
    weight: np.ndarray
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray


@numba.njit(cache=False)  # calls ctypes functions by address: not cacheable across processes
def _control_step(
    model: int,
    data: int,
    substeps: int,
    law: ArmLaw,
    arm_actuators: np.ndarray,
    gripper: GripperLaw,
    goal_pos: np.ndarray,
    goal_ori: np.ndarray,
    mjdata: MjArrays,
    work: KernelBuffers,
) -> None:
    """`substeps` physics substeps of OSC toward (goal_pos, goal_ori) with the gripper command
    ramping, in lite-physics order."""
    for _ in range(substeps):
        MJ_STEP1(model, data)  # kinematics, mass matrix (mj_crb), qfrc_bias for the current state
        MJ_JAC_SITE(model, data, work.jacp.ctypes.data, work.jacr.ctypes.data, law.site)
        osc_torques(law, goal_pos, goal_ori, mjdata, work)
        for i in range(arm_actuators.shape[0]):
            value = min(max(work.torques[i], law.torque_low[i]), law.torque_high[i])
            mjdata.ctrl[arm_actuators[i]] = value
        for i in range(gripper.actuators.shape[0]):
            gripper.value[i] = min(max(gripper.value[i] + gripper.step[i], -1.0), 1.0)
            ctrl = gripper.bias[i] + gripper.weight[i] * gripper.value[i]
            mjdata.ctrl[gripper.actuators[i]] = min(max(ctrl, gripper.ctrl_low[i]), gripper.ctrl_high[i])
        MJ_STEP2(model, data)


class FastPath:
    """Runs 10 Hz control steps of a robosuite Panda env outside `env.step`; `sync` re-syncs robosuite."""

    def __init__(self, sim_env: Any, gripper_ramp: GripperRamp | None, arm: str = "right") -> None:
        self.sim_env = sim_env
        self.arm = arm
        robot = sim_env.robots[0]
        self._arm_actuators = np.asarray(robot._ref_actuators_indexes_dict[arm], dtype=np.int64)
        gripper_actuators = robot._ref_actuators_indexes_dict.get(robot.get_gripper_name(arm), [])
        actuators = np.asarray(gripper_actuators, dtype=np.int64)
        ctrlrange = np.array(sim_env.sim.model.actuator_ctrlrange[actuators], dtype=np.float64).reshape(-1, 2)
        low, high = ctrlrange[:, 0].copy(), ctrlrange[:, 1].copy()
        # A gripper without actuators (Wipe's WipingGripper) has no ramp.
        ramp = gripper_ramp or GripperRamp(0)
        self._gripper = GripperLaw(
            actuators, ramp.value, ramp.step, 0.5 * (high + low), 0.5 * (high - low), low, high
        )
        self.substeps = int(round(sim_env.control_timestep / sim_env.model_timestep))
        self._controller: Any = None  # the arm controller `_law` was read from
        self._law: ArmLaw | None = None
        self._mjdata: MjArrays | None = None
        self._work: KernelBuffers | None = None
        self._last_goal: tuple[np.ndarray, np.ndarray] | None = None
        # robosuite's reward is most of the Python cost of a control step; where it depends on the
        # current state alone it runs once per primitive (in `sync`) instead of once per step. Then
        # nothing reads the wrist force/torque sensors between control steps either, so they are
        # computed on each step's last substep only (they are outputs: the dynamics are unchanged;
        # with many contacts their mj_rnePostConstraint is a noticeable part of a substep:
        # docs/performance.md#simulation-the-fast-path).
        self._defer_post_action = _defers_post_action(sim_env)
        self._pending_action: np.ndarray | None = None

    def _live_law(self) -> ArmLaw:
        """The law of robosuite's live arm controller (rebuilt on every reset), read once per controller."""
        controller = self.sim_env.robots[0].part_controllers[self.arm]
        if controller is not self._controller:
            sim = self.sim_env.sim
            model, data = sim.model._model, sim.data._data
            self._law = ArmLaw(
                site=sim.model.site_name2id(controller.ref_name),
                dof=np.asarray(controller.qvel_index, dtype=np.int64),
                qpos_index=np.asarray(controller.qpos_index, dtype=np.int64),
                kp=np.asarray(controller.kp, dtype=np.float64),
                kd=np.asarray(controller.kd, dtype=np.float64),
                initial_joint=np.asarray(controller.initial_joint, dtype=np.float64),
                torque_low=np.asarray(controller.actuator_min, dtype=np.float64),
                torque_high=np.asarray(controller.actuator_max, dtype=np.float64),
                dof_madr=np.asarray(model.dof_Madr, dtype=np.int64),
                dof_parentid=np.asarray(model.dof_parentid, dtype=np.int64),
            )
            self._mjdata = MjArrays(
                data.qpos, data.qvel, data.qM, data.qfrc_bias, data.site_xpos, data.site_xmat, data.ctrl
            )
            self._work = KernelBuffers.allocate(model.nv, len(self._law.dof))
            self._controller = controller
        return self._law

    def arm_torques(self, command: Command) -> np.ndarray:
        """The law's arm torques (before clipping) toward `command` at the sim's current kinematics."""
        law = self._live_law()
        sim = self.sim_env.sim
        action = command.to_osc_action()
        mujoco.mj_jacSite(sim.model._model, sim.data._data, self._work.jacp, self._work.jacr, law.site)
        goal_ori = Rotation.from_rotvec(action[3:6]).as_matrix()
        osc_torques(law, np.array(action[:3]), goal_ori, self._mjdata, self._work)
        return self._work.torques.copy()

    def step(self, command: Command) -> None:
        """One control step toward the absolute goal `command` (yaw already rate-limited), as env.step."""
        env = self.sim_env
        sim = env.sim
        law = self._live_law()
        action = command.to_osc_action()[: env.action_dim]
        env.timestep += 1
        substeps = self.substeps
        if not self._controller.new_update:
            # Right after a reset, robosuite's controller runs its first substep on the state it cached
            # when it was built (before the gripper was posed): that substep is robosuite's own, as in
            # env.step (its gripper controller advances the ramp); the kernel runs the others.
            sim.step1()
            env._pre_action(action, True)
            sim.step2()
            env._update_observables()
            substeps -= 1
        goal_pos = np.array(action[:3])
        goal_ori = Rotation.from_rotvec(action[3:6]).as_matrix()
        model = sim.model._model
        arguments = (law, self._arm_actuators, self._gripper, goal_pos, goal_ori, self._mjdata, self._work)
        if self._defer_post_action and substeps:
            flags = model.opt.disableflags
            model.opt.disableflags = flags | SENSORS_OFF
            try:
                _control_step(model._address, sim.data._data._address, substeps - 1, *arguments)
            finally:
                model.opt.disableflags = flags
            _control_step(model._address, sim.data._data._address, 1, *arguments)
        else:
            _control_step(model._address, sim.data._data._address, substeps, *arguments)
        env.cur_time += env.control_timestep
        # Reward bookkeeping with side effects (done flag, some tasks' internal state) as env.step does.
        if self._defer_post_action:
            self._pending_action = action
        else:
            env._post_action(action)
        self._last_goal = (goal_pos, goal_ori)

    def sync(self) -> OrderedDict:
        """Bring robosuite's controller and observations up to date; return the observations."""
        arm = self.sim_env.robots[0].part_controllers[self.arm]
        if self._last_goal is not None:
            # The arm goal env.step would have left; its cached kinematics are stale, so recompute.
            arm.goal_pos, arm.goal_ori = self._last_goal
            self._last_goal = None
        arm.new_update = True
        if self._pending_action is not None:
            self.sim_env._post_action(self._pending_action)
            self._pending_action = None
        return self.sim_env._get_observations(force_update=True)
