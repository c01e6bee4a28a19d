"""An independent MuJoCo model of the same mechanism, to check the PyBullet device's dynamics.

Built from the same link table (``build_mechanism``): the same tree of bodies, masses, centres of
mass and inertias, hinge and slide joints; the rotor's reflected inertia as the disk joints'
armature; the loop closures as stiff equality constraints (``connect`` between two sites for the
points, ``joint`` polynomials for the full tree's gears); no contacts; Newton solver to 1e-12;
the same 1 ms semi-implicit Euler step as PyBullet. MuJoCo is an optional dependency
(``pip install delta-gym[mujoco]``); only the validation suite (``checks.suite``) imports this module.

- ``MujocoDelta``: the model, ``reset(alpha)``, ``step(torque, handle_force)``, the handle state;
- ``reduced_inertia``: the closed chain's M(alpha) from MuJoCo's own tree inertia,
  Z^T M_tree Z with Z = dq/dalpha (the tree's joint velocities per disk velocity);
- ``mujoco_comparison``: M(alpha) against ``dynamics.mass_matrix``, and the open-loop run of
  ``comparison.open_loop_run`` (same torques, same spring hand) against PyBullet's default device.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.checks.comparison import (
    OPEN_LOOP_START_RAD,
    SPRING_HAND_NPM,
    SPRING_HAND_NSPM,
    open_loop_run,
    open_loop_torques,
)
from delta_gym.device.description import DEFAULT_MECHANISM, _rpy, build_mechanism, joint_positions
from delta_gym.device.drive import DriveParams
from delta_gym.device.dynamics import mass_matrix
from delta_gym.device.sim import DeltaSim
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses
from delta_gym.model.workspace import random_workspace_poses

#: Equality constraints' reference (time constant = 2 dt, critically damped) and impedance.
EQUALITY_SOLREF = "0.002 1"
EQUALITY_SOLIMP = "0.9999 0.9999 0.0001 0.5 2"


def _quat(rpy) -> str:
    r = _rpy(tuple(rpy))
    w = math.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    if w > 1e-8:
        x, y, z = (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)
    else:  # a half turn: fall back on the largest diagonal term
        i = int(np.argmax(np.diag(r)))
        v = np.zeros(3)
        v[i] = math.sqrt(max(0.0, 1.0 + 2 * r[i, i] - np.trace(r))) / 2.0
        j, k = (i + 1) % 3, (i + 2) % 3
        v[j] = (r[j, i] + r[i, j]) / (4 * v[i])
        v[k] = (r[k, i] + r[i, k]) / (4 * v[i])
        x, y, z = v
    return f"{w:.17g} {x:.17g} {y:.17g} {z:.17g}"


def _v(x) -> str:
    return " ".join(f"{float(c):.17g}" for c in x)


def mjcf_text(
    params: DeltaParams = DEFAULT_PARAMS,
    mechanism: str = DEFAULT_MECHANISM,
    drive: DriveParams | None = None,
    dt_s: float = 1e-3,
) -> str:
    """The MJCF of ``mechanism`` (see the module docstring)."""
    drive = drive if drive is not None else DriveParams().ideal()
    links, joints, closures = build_mechanism(params, mechanism)
    by_name = {link.name: link for link in links}
    children: dict[str, list] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    sites: dict[str, list[tuple[str, tuple]]] = {}
    for c in closures:
        if c.kind == "point":
            sites.setdefault(c.link_a, []).append((f"{c.name}_a", c.point_a_m))
            sites.setdefault(c.link_b, []).append((f"{c.name}_b", c.point_b_m))
    armature = drive.reflected_inertia_kgm2

    def body(j, depth: int) -> list[str]:
        pad = "  " * depth
        link = by_name[j.child]
        kind = "slide" if j.kind == "prismatic" else "hinge"
        arm = f' armature="{armature:.17g}"' if j.name.startswith("disk_") else ""
        out = [
            f'{pad}<body name={quoteattr(link.name)} pos="{_v(j.xyz)}" quat="{_quat(j.rpy)}">',
            f'{pad}  <joint name={quoteattr(j.name)} type="{kind}" axis="{_v(j.axis)}"{arm}/>',
            f'{pad}  <inertial pos="{_v(link.com_m)}" mass="{link.mass_kg:.17g}" diaginertia="{_v(link.inertia)}"/>',
        ]
        out += [f'{pad}  <site name="{name}" pos="{_v(p)}"/>' for name, p in sites.get(link.name, [])]
        for child in children.get(link.name, []):
            out += body(child, depth + 1)
        out.append(f"{pad}</body>")
        return out

    inboard = {j.child: j.name for j in joints}
    eq = []
    for c in closures:
        if c.kind == "point":
            eq.append(
                f'    <connect name="{c.name}" site1="{c.name}_a" site2="{c.name}_b" '
                f'solref="{EQUALITY_SOLREF}" solimp="{EQUALITY_SOLIMP}"/>'
            )
        else:  # q_a + ratio q_b = 0  ->  q_a = -ratio q_b
            eq.append(
                f'    <joint name="{c.name}" joint1="{inboard[c.link_a]}" joint2="{inboard[c.link_b]}" '
                f'polycoef="0 {-c.ratio:.17g} 0 0 0" solref="{EQUALITY_SOLREF}" solimp="{EQUALITY_SOLIMP}"/>'
            )
    lines = [
        f'<mujoco model="delta_{mechanism}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{dt_s:.17g}" gravity="0 0 {-params.gravity_mps2:.17g}" integrator="Euler" '
        'solver="Newton" iterations="100" tolerance="1e-12">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    for j in children.get("base", []):
        lines += body(j, 2)
    lines += ["  </worldbody>", "  <equality>", *eq, "  </equality>", "</mujoco>"]
    return "\n".join(lines) + "\n"


class MujocoDelta:
    """The MuJoCo model of one mechanism, stepped like ``DeltaSim.step_fast`` (friction-free)."""

    def __init__(
        self, params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM, dt_s: float = 1e-3
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.params, self.mechanism, self.dt_s = params, mechanism, dt_s
        self.model = mujoco.MjModel.from_xml_string(mjcf_text(params, mechanism, dt_s=dt_s))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = {m.joint(i).name: int(m.jnt_qposadr[i]) for i in range(m.njnt)}
        self._dadr = {m.joint(i).name: int(m.jnt_dofadr[i]) for i in range(m.njnt)}
        self._disk_dofs = [self._dadr[f"disk_{i}"] for i in (1, 2, 3)]
        self._slider_q = [self._qadr[f"platform_{a}"] for a in "xyz"]
        self._slider_d = [self._dadr[f"platform_{a}"] for a in "xyz"]
        self._platform = m.body("platform").id

    def reset(self, alpha: ArrayLike) -> None:
        """The closed chain exactly at disk angles ``alpha``, at rest."""
        d = self.data
        self._mj.mj_resetData(self.model, d)
        for name, value in joint_positions(alpha, self.params, self.mechanism).items():
            d.qpos[self._qadr[name]] = float(value)
        self._mj.mj_forward(self.model, d)

    @property
    def handle_pos_m(self) -> np.ndarray:
        return self.data.qpos[self._slider_q].copy()

    @property
    def handle_vel_mps(self) -> np.ndarray:
        return self.data.qvel[self._slider_d].copy()

    def step(self, torque_nm: ArrayLike, handle_force_n: ArrayLike | None = None) -> None:
        d = self.data
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self._disk_dofs] = np.asarray(torque_nm, dtype=float)
        d.xfrc_applied[:] = 0.0
        if handle_force_n is not None:
            d.xfrc_applied[self._platform, :3] = np.asarray(handle_force_n, dtype=float)
        self._mj.mj_step(self.model, d)


def reduced_inertia(model: MujocoDelta, alpha: ArrayLike, step_rad: float = 1e-7) -> np.ndarray:
    """The closed chain's M(alpha) (kg m^2) from MuJoCo's tree inertia: Z^T M_tree Z."""
    mj = model._mj
    alpha = np.asarray(alpha, dtype=float)
    model.reset(alpha)
    m_tree = np.zeros((model.model.nv, model.model.nv))
    mj.mj_fullM(model.model, model.data, m_tree)
    z = np.zeros((model.model.nv, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = step_rad
        qp = joint_positions(alpha + e, model.params, model.mechanism)
        qm = joint_positions(alpha - e, model.params, model.mechanism)
        for name in qp:
            z[model._dadr[name], k] = float(qp[name] - qm[name]) / (2 * step_rad)
    return z.T @ m_tree @ z


def mujoco_open_loop_run(model: MujocoDelta, duration_s: float = 0.5) -> np.ndarray:
    """``comparison.open_loop_run`` in MuJoCo: handle positions (n, 3) after each step."""
    start = np.asarray(OPEN_LOOP_START_RAD)
    model.reset(start)
    hold = GravityCompensator(model.params, LumpedMasses.exact_split(model.params)).torque(start)
    home = model.handle_pos_m
    n = round(duration_s / model.dt_s)
    out = np.empty((n, 3))
    for k in range(n):
        p, v = model.handle_pos_m, model.handle_vel_mps
        model.step(open_loop_torques(k * model.dt_s, hold), SPRING_HAND_NPM * (home - p) - SPRING_HAND_NSPM * v)
        out[k] = model.handle_pos_m
    return out


def mujoco_comparison(n_poses: int = 8, duration_s: float = 0.5) -> dict:
    """MuJoCo against the analytic M(alpha) and against PyBullet's default device (friction-free):
    largest relative Frobenius error of M over ``n_poses`` poses, and the handle distance at
    ``duration_s`` of the open-loop run (m), for both mechanisms' MuJoCo models."""
    out: dict = {}
    poses = np.vstack([np.asarray(OPEN_LOOP_START_RAD), random_workspace_poses(n_poses - 1, 3)])
    sim = DeltaSim(drive=DriveParams().ideal())
    try:
        pyb = open_loop_run(sim, duration_s)
    finally:
        sim.close()
    for mech in ("reduced", "full"):
        model = MujocoDelta(mechanism=mech)
        errs = []
        for a in poses:
            ana = mass_matrix(a, mechanism=sim.mechanism)
            errs.append(float(np.linalg.norm(reduced_inertia(model, a) - ana) / np.linalg.norm(ana)))
        path = mujoco_open_loop_run(model, duration_s)
        dev = np.linalg.norm(path - pyb, axis=1)
        out[mech] = {
            "inertia_vs_analytic_max": max(errs),
            "open_loop_vs_pybullet_default_at_end_m": float(dev[-1]),
            "open_loop_vs_pybullet_default_max_m": float(dev.max()),
            "open_loop_travel_m": float(np.linalg.norm(path - path[0], axis=1).max()),
        }
    out["duration_s"] = duration_s
    out["n_poses"] = len(poses)
    return out
