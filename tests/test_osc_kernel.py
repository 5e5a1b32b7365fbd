"""The numba OSC law against the same law written with numpy's inv/pinv, without robosuite or MuJoCo.

The reference follows robosuite 1.5's OSC_POSE with uncoupled position and orientation:
opspace_matrices (lambda = pinv(J M^-1 J^T), lambda_pos/ori from the position and orientation blocks,
Jbar = M^-1 J^T lambda, N = I - Jbar J), the force and torque from kp/kd errors, the nullspace torque
N^T M (kp (q0 - q) - kd qd) and the gravity bias. The kernel leaves clipping to its caller.
"""

from __future__ import annotations

import numpy as np

from maple_rl.sim.osc_kernel import NULLSPACE_KP, ArmLaw, KernelBuffers, MjArrays, osc_torques

# A scene's dofs as MuJoCo orders them: a free object (6 dofs, a chain), the 7-dof arm (a chain from
# the world), two fingers hanging off the arm's last dof.
PARENT = np.array([-1, 0, 1, 2, 3, 4, -1, 6, 7, 8, 9, 10, 11, 12, 12], dtype=np.int64)
ARM_DOF = np.arange(6, 13, dtype=np.int64)
ARM_QPOS = ARM_DOF + 1  # the free joint has 7 qpos (a quaternion) for its 6 dofs
NV, N, NSITE, SITE = len(PARENT), len(ARM_DOF), 3, 1
TOLERANCE = 1e-9  # relative to the largest torque


def ancestors(dof: int) -> list[int]:
    """`dof` then its ancestors, nearest first: the order of its row in MuJoCo's sparse qM."""
    chain = []
    while dof >= 0:
        chain.append(dof)
        dof = int(PARENT[dof])
    return chain


def random_mass(rng: np.random.Generator) -> np.ndarray:
    """An SPD mass matrix with the tree's sparsity, as MuJoCo builds it: L^T D L, L unit lower with
    entries only toward ancestors."""
    lower = np.eye(NV)
    for dof in range(NV):
        for ancestor in ancestors(dof)[1:]:
            lower[dof, ancestor] = rng.uniform(-0.5, 0.5)
    return lower.T @ np.diag(rng.uniform(0.2, 3.0, NV)) @ lower


def sparse(mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qM, dof_Madr): `mass` in MuJoCo's sparse layout."""
    madr = np.cumsum([0] + [len(ancestors(dof)) for dof in range(NV - 1)]).astype(np.int64)
    qm = np.concatenate([[mass[dof, j] for j in ancestors(dof)] for dof in range(NV)])
    return qm, madr


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_case(rng: np.random.Generator, zero_z_row: bool = False) -> dict:
    """A state, a goal near the site and the controller's gains; with `zero_z_row` the site cannot
    move along world z (a zero row of the position Jacobian: lambda_pos's block is singular)."""
    mass = random_mass(rng)
    jacp, jacr = rng.normal(size=(3, NV)), rng.normal(size=(3, NV))
    if zero_z_row:
        jacp[2] = 0.0
    kp = np.full(6, 150.0) * rng.uniform(0.5, 1.5, 6)
    site_xpos, site_xmat = rng.normal(size=(NSITE, 3)), rng.normal(size=(NSITE, 9))
    site_xmat[SITE] = random_rotation(rng).ravel()
    return {
        "mass": mass,
        "jacp": jacp,
        "jacr": jacr,
        "qpos": rng.normal(size=NV + 1),
        "qvel": rng.normal(size=NV),
        "qfrc_bias": rng.normal(size=NV) * 5.0,
        "site_xpos": site_xpos,
        "site_xmat": site_xmat,
        "kp": kp,
        "kd": 2.0 * np.sqrt(kp),
        "initial_joint": rng.normal(size=N),
        "goal_pos": site_xpos[SITE] + rng.uniform(-0.1, 0.1, 3),
        "goal_ori": random_rotation(rng),
    }


def kernel_torques(case: dict, work: KernelBuffers) -> np.ndarray:
    qm, madr = sparse(case["mass"])
    law = ArmLaw(
        site=SITE,
        dof=ARM_DOF,
        qpos_index=ARM_QPOS,
        kp=case["kp"],
        kd=case["kd"],
        initial_joint=case["initial_joint"],
        torque_low=np.full(N, -80.0),
        torque_high=np.full(N, 80.0),
        dof_madr=madr,
        dof_parentid=PARENT,
    )
    mjdata = MjArrays(
        case["qpos"], case["qvel"], qm, case["qfrc_bias"], case["site_xpos"], case["site_xmat"], np.zeros(N)
    )
    work.jacp[:], work.jacr[:] = case["jacp"], case["jacr"]
    osc_torques(law, case["goal_pos"], case["goal_ori"], mjdata, work)
    return work.torques.copy()


def reference_torques(case: dict) -> np.ndarray:
    """robosuite's uncoupled OSC_POSE law with numpy's inv and pinv."""
    mass = case["mass"][np.ix_(ARM_DOF, ARM_DOF)]
    jacp, jacr = case["jacp"][:, ARM_DOF], case["jacr"][:, ARM_DOF]
    jac = np.vstack([jacp, jacr])
    mass_inv = np.linalg.inv(mass)
    lambda_full = np.linalg.pinv(jac @ mass_inv @ jac.T)
    lambda_pos = np.linalg.pinv(jacp @ mass_inv @ jacp.T)
    lambda_ori = np.linalg.pinv(jacr @ mass_inv @ jacr.T)
    nullspace = np.eye(N) - mass_inv @ jac.T @ lambda_full @ jac

    current = case["site_xmat"][SITE].reshape(3, 3)
    lin_vel, ang_vel = case["jacp"] @ case["qvel"], case["jacr"] @ case["qvel"]
    ori_error = 0.5 * sum(np.cross(current[:, c], case["goal_ori"][:, c]) for c in range(3))
    kp, kd = case["kp"], case["kd"]
    force = kp[:3] * (case["goal_pos"] - case["site_xpos"][SITE]) - kd[:3] * lin_vel
    torque = kp[3:] * ori_error - kd[3:] * ang_vel

    q, qd = case["qpos"][ARM_QPOS], case["qvel"][ARM_DOF]
    posture = NULLSPACE_KP * (case["initial_joint"] - q) - 2.0 * np.sqrt(NULLSPACE_KP) * qd
    return (
        jacp.T @ (lambda_pos @ force)
        + jacr.T @ (lambda_ori @ torque)
        + nullspace.T @ (mass @ posture)
        + case["qfrc_bias"][ARM_DOF]
    )


def test_the_kernel_is_robosuites_osc_law():
    rng = np.random.default_rng(0)
    work = KernelBuffers.allocate(NV, N)  # reused across states, as the fast path reuses it
    for _ in range(5):
        case = random_case(rng)
        expected = reference_torques(case)
        got = kernel_torques(case, work)
        assert np.abs(got - expected).max() < TOLERANCE * np.abs(expected).max()


def test_a_singular_block_falls_back_to_pinv():
    rng = np.random.default_rng(1)
    case = random_case(rng, zero_z_row=True)
    work = KernelBuffers.allocate(NV, N)
    expected = reference_torques(case)
    got = kernel_torques(case, work)
    assert np.isfinite(got).all()
    assert np.abs(got - expected).max() < TOLERANCE * np.abs(expected).max()
    # pinv drops the direction the site cannot move in: a goal elsewhere along z changes nothing.
    case["goal_pos"] = case["goal_pos"] + np.array([0.0, 0.0, 0.3])
    assert np.abs(kernel_torques(case, work) - got).max() < TOLERANCE * np.abs(got).max()
