"""The fast primitive-execution path: robosuite's OSC law, 50 substeps at a time, in one numba kernel.

robosuite's `env.step` spends about 85 % of its time in Python around the physics (the controller
stack runs on every 2 ms substep). `FastPath.step` runs one 10 Hz control step with the same law as
robosuite 1.5's OSC_POSE in `yaw_osc_config` (uncoupled position/orientation, the live controller's
kp and kd, lambda matrices, nullspace torques toward the controller's reset posture with kp 10,
gravity compensation `qfrc_bias`, clipping to the actuators' ctrlrange) in one compiled loop that
calls MuJoCo's C API in lite-physics order: mj_step1, Jacobian, mass matrix, control law, ctrl,
mj_step2. The law solves with Cholesky factors instead of robosuite's inv/pinv and allocates nothing
per substep (docs/performance.md derives the identities). The gripper command ramps on every substep
as `sim.gripper.GripperRamp` moves it on robosuite's own stepping, mapped onto the finger actuators'
control range as robosuite's gripper controller maps it. `sync` brings
robosuite's bookkeeping back in line afterwards, so that `env.step`, observations, rewards and
success checks read the same state as the reference path's.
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
from maple_rl.sim.robosuite_setup import import_robosuite

NULLSPACE_KP = 10.0  # robosuite's nullspace_torques default joint_kp
SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
SPD_PIVOT_MIN = 1e-12  # below this a Cholesky pivot counts as singular: fall back to robosuite's pinv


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


class ArmLaw(NamedTuple):
    """The live arm controller's parameters and the model's indices the law needs (fixed per reset)."""

    site: int
    dof: np.ndarray  # the arm's qvel indices
    qpos_index: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    initial_joint: np.ndarray  # nullspace posture target (the reset posture, reset noise included)
    torque_low: np.ndarray
    torque_high: np.ndarray
    dof_madr: np.ndarray  # model.dof_Madr: where each dof's row starts in the sparse qM
    dof_parentid: np.ndarray


class MjArrays(NamedTuple):
    """Views of the MjData arrays the law reads and writes (MuJoCo updates them in place)."""

    qpos: np.ndarray
    qvel: np.ndarray
    qm: np.ndarray
    qfrc_bias: np.ndarray
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    ctrl: np.ndarray


class GripperLaw(NamedTuple):
    """The gripper actuators and their ramp: value += step per substep, ctrl = bias + weight * value."""

    actuators: np.ndarray
    value: np.ndarray  # the ramp's normalised command, updated in place
    step: np.ndarray
    bias: np.ndarray
    weight: np.ndarray
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray


class Workspace(NamedTuple):
    """Preallocated buffers: the kernel allocates nothing per substep."""

    jacp: np.ndarray  # (3, nv), filled by mj_jacSite
    jacr: np.ndarray
    local_dof: np.ndarray  # (nv,) arm-local index of each dof, -1 outside the arm
    jacobian: np.ndarray  # (6, n) arm columns
    mass: np.ndarray  # (n, n) arm block of the mass matrix
    lower: np.ndarray  # (n, n) its Cholesky factor
    minv_jt: np.ndarray  # (n, 6) M^-1 J^T
    gram: np.ndarray  # (6, 6) J M^-1 J^T, the inverse of robosuite's lambda_full
    block3: np.ndarray  # (3, 3) its position or orientation block
    lower3: np.ndarray
    lower6: np.ndarray
    column: np.ndarray  # (n,)
    wrench: np.ndarray  # (6,) desired force/torque, then lambda_pos/ori times them
    posture: np.ndarray  # (n,) u = kp (q0 - q) - kv qd
    task_posture: np.ndarray  # (6,) J u, then lambda_full J u
    torques: np.ndarray  # (n,)

    @classmethod
    def allocate(cls, nv: int, n: int) -> Workspace:
        """Buffers for a model with `nv` dofs and an `n`-joint arm."""
        return cls(
            jacp=np.zeros((3, nv)),
            jacr=np.zeros((3, nv)),
            local_dof=np.full(nv, -1, dtype=np.int64),
            jacobian=np.zeros((6, n)),
            mass=np.zeros((n, n)),
            lower=np.zeros((n, n)),
            minv_jt=np.zeros((n, 6)),
            gram=np.zeros((6, 6)),
            block3=np.zeros((3, 3)),
            lower3=np.zeros((3, 3)),
            lower6=np.zeros((6, 6)),
            column=np.zeros(n),
            wrench=np.zeros(6),
            posture=np.zeros(n),
            task_posture=np.zeros(6),
            torques=np.zeros(n),
        )


@numba.njit(cache=True, error_model="numpy")
def _cholesky(a: np.ndarray, lower: np.ndarray) -> bool:
    """Lower Cholesky factor of the SPD matrix `a` into `lower`; False if a pivot is (near) singular."""
    n = a.shape[0]
    for j in range(n):
        pivot = a[j, j]
        for k in range(j):
            pivot -= lower[j, k] * lower[j, k]
        if pivot <= SPD_PIVOT_MIN * max(a[j, j], 1.0):
            return False
        lower[j, j] = np.sqrt(pivot)
        for i in range(j + 1, n):
            value = a[i, j]
            for k in range(j):
                value -= lower[i, k] * lower[j, k]
            lower[i, j] = value / lower[j, j]
    return True


@numba.njit(cache=True, error_model="numpy")
def _cholesky_solve(lower: np.ndarray, b: np.ndarray) -> None:
    """Solve (L L^T) x = b in place for the lower Cholesky factor L."""
    n = lower.shape[0]
    for i in range(n):
        value = b[i]
        for k in range(i):
            value -= lower[i, k] * b[k]
        b[i] = value / lower[i, i]
    for i in range(n - 1, -1, -1):
        value = b[i]
        for k in range(i + 1, n):
            value -= lower[k, i] * b[k]
        b[i] = value / lower[i, i]


@numba.njit(cache=True, error_model="numpy")
def _spd_solve(a: np.ndarray, b: np.ndarray, lower: np.ndarray) -> None:
    """b <- pinv(a) b for the symmetric PSD `a`: Cholesky, or robosuite's pinv at a singularity."""
    if _cholesky(a, lower):
        _cholesky_solve(lower, b)
    else:
        b[:] = np.linalg.pinv(a) @ b


@numba.njit(cache=True, error_model="numpy")
def _osc_torques(
    law: ArmLaw, goal_pos: np.ndarray, goal_ori: np.ndarray, mjdata: MjArrays, work: Workspace
) -> None:
    """robosuite's OSC_POSE torques (uncoupled, nullspace posture, gravity) at the current kinematics
    into `work.torques`, from mj_jacSite's `jacp`/`jacr`.

    Same quantities as robosuite's opspace_matrices without forming inverses: X = M^-1 J^T by a
    Cholesky of the arm's mass block; lambda_pos/ori times the force/torque by 3x3 solves; the
    nullspace term N^T M u = M u - J^T lambda_full J u (since M^-1 M u = u).
    """
    dof, qpos, qvel, qm = law.dof, mjdata.qpos, mjdata.qvel, mjdata.qm
    jacp, jacr, site, kp, kd = work.jacp, work.jacr, law.site, law.kp, law.kd
    n = dof.shape[0]
    jac, mass, lower, x, gram = work.jacobian, work.mass, work.lower, work.minv_jt, work.gram
    for i in range(n):
        for r in range(3):
            jac[r, i] = jacp[r, dof[i]]
            jac[3 + r, i] = jacr[r, dof[i]]
    # The arm block of MuJoCo's sparse mass matrix: row i holds dof i and then its ancestors.
    local = work.local_dof
    local[:] = -1
    mass[:, :] = 0.0
    for i in range(n):
        local[dof[i]] = i
    for i in range(n):
        address = law.dof_madr[dof[i]]
        j = dof[i]
        while j >= 0:
            if local[j] >= 0:
                mass[i, local[j]] = qm[address]
                mass[local[j], i] = qm[address]
            j = law.dof_parentid[j]
            address += 1
    # Site velocities from the full Jacobian and qvel, as robosuite's get_site_xvelp/xvelr do;
    # the fixed base's own velocity is zero.
    rotation = mjdata.site_xmat[site].reshape((3, 3))
    wrench = work.wrench
    for r in range(3):
        lin_vel = 0.0
        ang_vel = 0.0
        for k in range(qvel.shape[0]):
            lin_vel += jacp[r, k] * qvel[k]
            ang_vel += jacr[r, k] * qvel[k]
        a, b = (r + 1) % 3, (r + 2) % 3
        ori_error = 0.0
        for c in range(3):  # sum over columns of cross(current[:, c], goal[:, c]), component r
            ori_error += rotation[a, c] * goal_ori[b, c] - rotation[b, c] * goal_ori[a, c]
        wrench[r] = kp[r] * (goal_pos[r] - mjdata.site_xpos[site, r]) - kd[r] * lin_vel
        wrench[3 + r] = kp[3 + r] * (0.5 * ori_error) - kd[3 + r] * ang_vel

    if not _cholesky(mass, lower):
        lower[:, :] = np.linalg.cholesky(mass)  # raises: the arm's mass matrix is always SPD
    for c in range(6):
        column = work.column
        column[:] = jac[c]
        _cholesky_solve(lower, column)
        x[:, c] = column
    for r in range(6):
        for c in range(6):
            value = 0.0
            for k in range(n):
                value += jac[r, k] * x[k, c]
            gram[r, c] = value
    # Uncoupled position / orientation: lambda_pos @ force, lambda_ori @ torque.
    block = work.block3
    for offset in (0, 3):
        block[:, :] = gram[offset : offset + 3, offset : offset + 3]
        _spd_solve(block, wrench[offset : offset + 3], work.lower3)

    nullspace_kv = 2.0 * np.sqrt(NULLSPACE_KP)
    u, task_u = work.posture, work.task_posture
    for i in range(n):
        u[i] = NULLSPACE_KP * (law.initial_joint[i] - qpos[law.qpos_index[i]]) - nullspace_kv * qvel[dof[i]]
    for r in range(6):
        value = 0.0
        for k in range(n):
            value += jac[r, k] * u[k]
        task_u[r] = value
    _spd_solve(gram, task_u, work.lower6)

    torques = work.torques
    for i in range(n):
        value = mjdata.qfrc_bias[dof[i]]
        for k in range(n):
            value += mass[i, k] * u[k]
        for r in range(6):
            value += jac[r, i] * (wrench[r] - task_u[r])
        torques[i] = value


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
    work: Workspace,
) -> None:
    """`substeps` physics substeps of OSC toward (goal_pos, goal_ori) with the gripper command
    ramping, in lite-physics order."""
    for _ in range(substeps):
        MJ_STEP1(model, data)  # kinematics, mass matrix (mj_crb), qfrc_bias for the current state
        MJ_JAC_SITE(model, data, work.jacp.ctypes.data, work.jacr.ctypes.data, law.site)
        _osc_torques(law, goal_pos, goal_ori, mjdata, work)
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
        self._work: Workspace | None = None
        self._last_goal: tuple[np.ndarray, np.ndarray] | None = None
        # robosuite's reward is most of the Python cost of a control step; where it depends on the
        # current state alone it runs once per primitive (in `sync`) instead of once per step. Then
        # nothing reads the wrist force/torque sensors between control steps either, so they are
        # computed on each step's last substep only (they are outputs: the dynamics are unchanged;
        # with many contacts mj_rnePostConstraint for them is about 15 % of mj_step).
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
            self._work = Workspace.allocate(model.nv, len(self._law.dof))
            self._controller = controller
        return self._law

    def arm_torques(self, command: Command) -> np.ndarray:
        """The law's arm torques (before clipping) toward `command` at the sim's current kinematics."""
        law = self._live_law()
        sim = self.sim_env.sim
        action = command.to_osc_action()
        mujoco.mj_jacSite(sim.model._model, sim.data._data, self._work.jacp, self._work.jacr, law.site)
        goal_ori = Rotation.from_rotvec(action[3:6]).as_matrix()
        _osc_torques(law, np.array(action[:3]), goal_ori, self._mjdata, self._work)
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
