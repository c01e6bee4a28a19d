"""The reduced inertia M(alpha) of the closed chain, and the simulation's torque response against it.

``mass_matrix`` derives M(alpha), the 3 x 3 joint-space inertia of the closed chain seen at the
disks, from the link table alone:

    M(alpha) = sum_k ( m_k J_vk^T J_vk + J_wk^T I_k J_wk ) + N^2 J_rotor I

with J_vk = d(COM_k)/d(alpha) and J_wk the angular-velocity Jacobian of link k (from
dR_k/dalpha_i R_k^T), both by central finite differences of the link poses of the tree kinematics
(``link_frames``, the closed chain re-solved at each perturbed alpha), and I_k the link's inertia in
world axes. It is the model the simulated response is measured against.

``response_inertia`` measures what the simulation does: from rest at alpha, held by its exact
gravity torque, the disk torque steps by +-dtau on one joint at a time for ``n_steps`` physics steps;
the change of the disk velocities gives the response M^-1 (the +- difference cancels the velocity
terms and any holding error), and its inverse is the response inertia. At 1 step (1 ms) it is what a
1 kHz observer sees right after a torque change; at 20 steps the solver has converged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.device.description import DEFAULT_MECHANISM, build_mechanism, link_frames
from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.errors import as_vec3
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses


def _vee(skew: np.ndarray) -> np.ndarray:
    return np.stack([skew[..., 2, 1] - skew[..., 1, 2], skew[..., 0, 2] - skew[..., 2, 0],
                     skew[..., 1, 0] - skew[..., 0, 1]], axis=-1) / 2.0  # fmt: skip


def mass_matrix(
    alpha: ArrayLike,
    params: DeltaParams = DEFAULT_PARAMS,
    mechanism: str = DEFAULT_MECHANISM,
    drive: DriveParams | None = None,
    step_rad: float = 1e-6,
) -> np.ndarray:
    """M(alpha) (kg m^2, (3, 3)) of the closed chain at one pose, rotor included (module docstring)."""
    alpha = as_vec3(alpha, "alpha").reshape(3)
    drive = drive if drive is not None else DriveParams()
    links, _, _ = build_mechanism(params, mechanism)
    h = step_rad
    poses = np.concatenate([alpha[None], alpha + h * np.eye(3), alpha - h * np.eye(3)])  # (7, 3)
    frames = link_frames(poses, params, mechanism)
    m = np.zeros((3, 3))
    for link in links:
        if link.mass_kg == 0.0:
            continue
        pos, rot = frames[link.name]
        com = pos + np.einsum("...ij,j->...i", rot, np.asarray(link.com_m, float))
        jv = (com[1:4] - com[4:7]).T / (2 * h)  # (3 xyz, 3 joints)
        drot = (rot[1:4] - rot[4:7]) / (2 * h)  # (3 joints, 3, 3)
        jw = _vee(drot @ rot[0].T).T  # (3 xyz, 3 joints)
        inertia = rot[0] @ np.diag(link.inertia) @ rot[0].T
        m += link.mass_kg * jv.T @ jv + jw.T @ inertia @ jw
    return m + drive.reflected_inertia_kgm2 * np.eye(3)


@dataclass
class ResponseResult:
    """Response inertia (kg m^2) after ``n_steps`` physics steps against M(alpha)."""

    alpha_rad: list[float]
    n_steps: int
    torque_step_nm: float
    response_inertia: list[list[float]]
    analytic_inertia: list[list[float]]
    frobenius_error: float  # ||M_resp - M||_F / ||M||_F
    max_diagonal_error: float  # largest |M_resp_ii / M_ii - 1|


def response_inertia(
    sim: DeltaSim, alpha: ArrayLike, n_steps: int = 1, torque_step_nm: float = 0.01, settle_steps: int = 20
) -> np.ndarray:
    """The simulation's response inertia at ``alpha`` after ``n_steps`` (module docstring). Use a
    friction-free drive: Coulomb friction would hold small steps."""
    alpha = as_vec3(alpha, "alpha").reshape(3)
    hold = sim.gravity_torque_truth(alpha)
    cols = []
    for j in range(3):
        ends = []
        for sign in (1.0, -1.0):
            sim.reset(alpha)
            for _ in range(settle_steps):
                sim.step_fast(hold)
            v0 = sim.alpha_dot_radps
            tau = hold.copy()
            tau[j] += sign * torque_step_nm
            for _ in range(n_steps):
                sim.step_fast(tau)
            ends.append(sim.alpha_dot_radps - v0)
        cols.append((ends[0] - ends[1]) / (2.0 * torque_step_nm * n_steps * sim.dt_s))
    return np.linalg.inv(np.stack(cols, axis=-1))  # inverse of the response M^-1


def gravity_stiffness(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, step_rad: float = 1e-5) -> np.ndarray:
    """K = d(gravity torque)/d(alpha) (N m/rad, (3, 3)): how the holding torque changes as the
    device moves off ``alpha`` (central differences of the exact split's closed form)."""
    comp = GravityCompensator(params, LumpedMasses.exact_split(params))
    alpha = as_vec3(alpha, "alpha").reshape(3)
    return np.stack(
        [(comp.torque(alpha + step_rad * e) - comp.torque(alpha - step_rad * e)) / (2 * step_rad) for e in np.eye(3)],
        axis=-1,
    )


def predicted_response_inertia(m: np.ndarray, k: np.ndarray, n_steps: int, dt_s: float) -> np.ndarray:
    """What ``response_inertia`` returns for a model with inertia ``m`` and gravity stiffness ``k``
    integrated like the simulation (semi-implicit Euler): M itself for one step; over more steps
    the stiffness bends the response by about k t^2 / (6 m) (0.3 % at 20 ms)."""
    minv = np.linalg.inv(m)
    q = np.zeros((3, 3))
    v = np.zeros((3, 3))
    for _ in range(n_steps):  # columns: unit torque steps
        v = v + dt_s * minv @ (np.eye(3) - k @ q)
        q = q + dt_s * v
    return n_steps * dt_s * np.linalg.inv(v)


def response_check(sim: DeltaSim, alpha: ArrayLike, n_steps: int = 1, torque_step_nm: float = 0.01) -> ResponseResult:
    """``response_inertia`` against ``mass_matrix`` of the simulation's mechanism and drive. For
    more than one step the measured response is corrected by the gravity stiffness the analytic
    model predicts (``predicted_response_inertia``), so that only the inertia is compared."""
    alpha = as_vec3(alpha, "alpha").reshape(3)
    ana = mass_matrix(alpha, sim.params, sim.mechanism, sim.drive)
    resp = response_inertia(sim, alpha, n_steps, torque_step_nm)
    if n_steps > 1:
        k = gravity_stiffness(alpha, sim.params)
        resp = ana + (resp - predicted_response_inertia(ana, k, n_steps, sim.dt_s))
    fro = float(np.linalg.norm(resp - ana) / np.linalg.norm(ana))
    diag = float(np.max(np.abs(np.diag(resp) / np.diag(ana) - 1.0)))
    return ResponseResult(alpha.tolist(), n_steps, torque_step_nm, resp.tolist(), ana.tolist(), fro, diag)
