"""The fast path's operational-space control law: numpy arrays in, numpy arrays out, compiled by numba.

`osc_torques` computes robosuite 1.5's OSC_POSE arm torques (uncoupled position and orientation,
lambda matrices, nullspace torques toward a joint posture, gravity compensation) from a site
Jacobian, MuJoCo's sparse mass matrix and the joint state, with Cholesky solves in place of
robosuite's inv/pinv and nothing allocated per call; docs/performance.md#simulation-the-fast-path
derives the identities. Nothing here touches MuJoCo or robosuite: `sim.fast_path` fills the arrays
from the live simulation and calls the law on every physics substep.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

NULLSPACE_KP = 10.0  # robosuite's nullspace_torques default joint_kp
SPD_PIVOT_MIN = 1e-12  # below this a Cholesky pivot counts as singular: fall back to robosuite's pinv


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
    """The MjData arrays the law reads and the fast path writes (there, views MuJoCo updates in place)."""

    qpos: np.ndarray
    qvel: np.ndarray
    qm: np.ndarray  # MuJoCo's sparse mass matrix: dof i's row, from dof_madr[i], is i then its ancestors
    qfrc_bias: np.ndarray
    site_xpos: np.ndarray  # (nsite, 3)
    site_xmat: np.ndarray  # (nsite, 9) row-major rotation matrices
    ctrl: np.ndarray


class KernelBuffers(NamedTuple):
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
    def allocate(cls, nv: int, n: int) -> KernelBuffers:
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
def osc_torques(
    law: ArmLaw, goal_pos: np.ndarray, goal_ori: np.ndarray, mjdata: MjArrays, work: KernelBuffers
) -> None:
    """robosuite's OSC_POSE arm torques toward the goal pose, unclipped, into `work.torques`."""
    # The inputs: the site Jacobian in `work.jacp`/`jacr` (all dofs), the state in `mjdata`. The
    # quantities of robosuite's opspace_matrices without forming inverses: X = M^-1 J^T by a Cholesky
    # of the arm's mass block; lambda_pos/ori times the force/torque by 3x3 solves; the nullspace
    # term N^T M u = M u - J^T lambda_full J u (since M^-1 M u = u).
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
