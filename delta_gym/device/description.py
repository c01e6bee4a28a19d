"""The device description: links, joints and loop closures of the delta, and its URDF.

Two mechanisms share the geometry, the masses and the platform on its sliders: the **reduced** tree
of ``delta_gym.device.reduced`` (the default: one body per bar pair, 12 DOF, 9 closure rows) and the
**full** tree described here (every parallelogram link, 18 DOF, 15 closure rows), kept selectable
with ``mechanism="full"``. Files: ``delta.urdf``/``delta_closures.json`` (full),
``delta_reduced.urdf``/``delta_reduced_closures.json`` (reduced).

The full mechanism is a tree (what URDF can say) plus loop closures (what it cannot). Per limb i:

    base -(disk_i: y)-> disk_i -(b_i: y)-> upper_i -(ua_i: x)-> longa_i -(la_i: x)-> lower_i
                                           upper_i -(ub_i: x)-> longb_i

``upper_i``/``lower_i`` are the parallelogram's short links (along the disk axis y_i), ``longa_i``
and ``longb_i`` its bars. The moving platform hangs from the base through three virtual prismatic
joints (``platform_x``, ``platform_y``, ``platform_z``; two massless-in-effect slider links of
SLIDER_MASS_KG that move only horizontally, so they do no work against gravity): it can only
translate, which is what the three parallelograms enforce on the real device. 18 links.

Loop closures (the data file next to the URDF), exactly the 15 independent constraints that take the
tree's 18 degrees of freedom to the mechanism's 3, none redundant:

- each parallelogram by two joint-space gear constraints, ua_i + la_i = 0 (short links stay
  parallel) and ua_i - ub_i = 0 (bars stay parallel). This is the same closed-chain kinematics, and
  so the same statics and dynamics, as a point constraint at the free end of ``longb_i``, without
  that constraint's redundant rows;
- each hinge at C_i between ``lower_i`` and the platform as one point-to-point constraint: with
  the platform level and ``lower_i`` always along y_i, the hinge's axis is already aligned.

A first version closed the loops with point constraints only (21 rows for 13 needed) and hung the
platform from limb 1: its iterative solve converged poorly (the platform tilted under load).

Joint angles of the closed chain follow from the paper's angles (see ``joint_positions``): the
disk turns by alpha_i, the joint at B by beta_i - alpha_i, the corners by +-(gamma_i - pi/2), and
the sliders by the handle position P.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.device.links import (
    BAR_RADIUS_M,
    DISK_THICKNESS_M,  # noqa: F401 - re-exported
    ROD_RPY_Y,
    SLIDER_MASS_KG,  # noqa: F401 - re-exported
    SLIDER_RANGE_M,
    Closure,
    Joint,
    Link,
    base_link,
    disk_and_upper,
    hinge_point,
    platform_link,
    platform_sliders,
    rod_inertia,
)
from delta_gym.device.reduced import build_reduced_mechanism
from delta_gym.errors import DeltaInputError, as_vec3
from delta_gym.model.kinematics import forward_kinematics, passive_angles
from delta_gym.model.params import DEFAULT_PARAMS, LIMB_ANGLES_RAD, DeltaParams

#: The mechanisms a description exists for; "reduced" (``delta_gym.device.reduced``) is the default.
MECHANISMS = ("reduced", "full")
DEFAULT_MECHANISM = "reduced"

URDF_NAME = "delta.urdf"
CLOSURES_NAME = "delta_closures.json"
#: File names per mechanism: (URDF, closures).
FILE_NAMES = {"full": (URDF_NAME, CLOSURES_NAME), "reduced": ("delta_reduced.urdf", "delta_reduced_closures.json")}


def build_mechanism(
    params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM
) -> tuple[list[Link], list[Joint], list[Closure]]:
    """Links (base first, in depth-first order), joints and closures of ``mechanism`` ("reduced",
    the default, or "full") for a DeltaParams."""
    if mechanism == "reduced":
        return build_reduced_mechanism(params)
    if mechanism != "full":
        raise DeltaInputError(f"mechanism must be one of {MECHANISMS}, got {mechanism!r}")
    p = params
    w = p.parallelogram_width_m
    links: list[Link] = [base_link(p)]
    joints: list[Joint] = []
    closures: list[Closure] = []
    slider_links, slider_joints = platform_sliders(p, platform_link(p))
    links += slider_links
    joints += slider_joints
    for i, phi in enumerate(LIMB_ANGLES_RAD, start=1):
        phi = float(phi)
        limb_links, limb_joints = disk_and_upper(p, i, phi)
        links += limb_links
        joints += limb_joints
        bar_visual = f'<cylinder radius="{BAR_RADIUS_M}" length="{p.bar_length_m}"/>'
        bar_origin = ((0.0, 0.0, p.bar_length_m / 2), (0.0, 0.0, 0.0))
        bar_inertia = rod_inertia(p.long_link_mass_kg, p.bar_length_m, 2)
        bar_com = (0.0, 0.0, p.bar_length_m / 2)
        joints.append(Joint(f"ua_{i}", f"upper_{i}", f"longa_{i}", (0.0, -w / 2, 0.0), (0, 0, 0), (1, 0, 0)))
        links.append(
            Link(f"longa_{i}", p.long_link_mass_kg, bar_com, bar_inertia, bar_visual, bar_origin, "0.9 0.9 0.9 1")
        )
        joints.append(Joint(f"la_{i}", f"longa_{i}", f"lower_{i}", (0.0, 0.0, p.bar_length_m), (0, 0, 0), (1, 0, 0)))
        links.append(
            Link(
                f"lower_{i}",
                p.short_link_mass_kg,
                (0.0, w / 2, 0.0),
                rod_inertia(p.short_link_mass_kg, w, 1),
                f'<cylinder radius="{BAR_RADIUS_M}" length="{w}"/>',
                ((0.0, w / 2, 0.0), ROD_RPY_Y),
                "0.7 0.7 0.7 1",
            )
        )
        joints.append(Joint(f"ub_{i}", f"upper_{i}", f"longb_{i}", (0.0, w / 2, 0.0), (0, 0, 0), (1, 0, 0)))
        links.append(
            Link(f"longb_{i}", p.long_link_mass_kg, bar_com, bar_inertia, bar_visual, bar_origin, "0.9 0.9 0.9 1")
        )
        # ua + la = 0 keeps the short links parallel, ua - ub = 0 keeps the bars parallel.
        closures.append(Closure(f"parallelogram_{i}_lower", "gear", f"longa_{i}", f"lower_{i}", ratio=1.0))
        closures.append(Closure(f"parallelogram_{i}_bar", "gear", f"longa_{i}", f"longb_{i}", ratio=-1.0))
        # The hinge at C_i: C_i = P + R(phi_i)[0, 0, b], in the platform frame (at P, level).
        c_local = hinge_point(p, phi)
        closures.append(Closure(f"hinge_c{i}", "point", f"lower_{i}", "platform", (0.0, w / 2, 0.0), c_local))
    return links, joints, closures


def _fmt(v: tuple[float, ...]) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def urdf_text(params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM) -> str:
    """The URDF of the mechanism's spanning tree. Only the handle has a collision shape, so the
    mechanism's links never collide with each other; a user may still touch the handle."""
    links, joints, _ = build_mechanism(params, mechanism)
    out = [
        '<?xml version="1.0"?>',
        "<!-- Generated by `delta-gym urdf`; do not edit by hand. -->",
        '<robot name="delta">',
    ]
    for link in links:
        out.append(f"  <link name={quoteattr(link.name)}>")
        # The fixed base gets an explicit zero inertial: without one PyBullet warns and assumes 1 kg.
        if link.mass_kg >= 0:
            ixx, iyy, izz = link.inertia
            out += [
                "    <inertial>",
                f'      <origin xyz="{_fmt(link.com_m)}" rpy="0 0 0"/>',
                f'      <mass value="{link.mass_kg:.10g}"/>',
                f'      <inertia ixx="{ixx:.10g}" iyy="{iyy:.10g}" izz="{izz:.10g}" ixy="0" ixz="0" iyz="0"/>',
                "    </inertial>",
            ]
        (vxyz, vrpy) = link.visual_origin
        out += [
            "    <visual>",
            f'      <origin xyz="{_fmt(vxyz)}" rpy="{_fmt(vrpy)}"/>',
            f"      <geometry>{link.visual}</geometry>",
            f'      <material name="{link.name}_color"><color rgba="{link.color}"/></material>',
            "    </visual>",
        ]
        if link.name == "platform":
            handle = (0.045, 0.0, 0.0)
            out += [
                "    <visual>",
                f'      <origin xyz="{_fmt(handle)}" rpy="0 {math.pi / 2:.10g} 0"/>',
                '      <geometry><cylinder radius="0.012" length="0.07"/></geometry>',
                '      <material name="handle_color"><color rgba="0.1 0.1 0.1 1"/></material>',
                "    </visual>",
                "    <collision>",
                f'      <origin xyz="{_fmt(handle)}" rpy="0 {math.pi / 2:.10g} 0"/>',
                '      <geometry><cylinder radius="0.012" length="0.07"/></geometry>',
                "    </collision>",
            ]
        out.append("  </link>")
    for j in joints:
        out += [
            f'  <joint name={quoteattr(j.name)} type="{j.kind}">',
            f'    <parent link="{j.parent}"/>',
            f'    <child link="{j.child}"/>',
            f'    <origin xyz="{_fmt(j.xyz)}" rpy="{_fmt(j.rpy)}"/>',
            f'    <axis xyz="{_fmt(j.axis)}"/>',
        ]
        if j.kind == "prismatic":
            out.append(f'    <limit lower="{-SLIDER_RANGE_M}" upper="{SLIDER_RANGE_M}" effort="0" velocity="100"/>')
        out += [
            '    <dynamics damping="0" friction="0"/>',
            "  </joint>",
        ]
    out.append("</robot>")
    return "\n".join(out) + "\n"


def closures_json(params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM) -> str:
    """The loop closures URDF cannot express, as JSON (points in each link's frame, m)."""
    _, _, closures = build_mechanism(params, mechanism)
    data = {
        "description": f"Point-to-point loop closures of {FILE_NAMES[mechanism][0]}; "
        "points are in each link's frame (not COM frame).",
        "closures": [
            {"name": c.name, "kind": c.kind, "link_a": c.link_a, "link_b": c.link_b}
            | (
                {"point_a_m": list(c.point_a_m), "point_b_m": list(c.point_b_m)}
                if c.kind == "point"
                else {"ratio": c.ratio, "aux_link": c.aux_link}
            )
            for c in closures
        ],
    }
    return json.dumps(data, indent=2) + "\n"


def write_description(
    out_dir: str | Path, params: DeltaParams = DEFAULT_PARAMS, mechanism: str | None = None
) -> tuple[Path, ...]:
    """Write the URDF and closures file of ``mechanism`` (None: both mechanisms) into ``out_dir``;
    returns the paths written (URDF, closures, ...)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for mech in MECHANISMS if mechanism is None else (mechanism,):
        urdf_name, clos_name = FILE_NAMES[mech]
        urdf, clos = out / urdf_name, out / clos_name
        urdf.write_text(urdf_text(params, mech))
        clos.write_text(closures_json(params, mech))
        written += [urdf, clos]
    return tuple(written)


#: The geometry file ``delta-gym urdf`` writes beside the URDF (``{"params": {DeltaParams fields}}``).
PARAMS_NAME = "delta_params.json"


def params_json(params: DeltaParams = DEFAULT_PARAMS) -> str:
    """``{"params": {...}}``: every DeltaParams field, the file that ``--params`` reads back."""
    from delta_gym.model.config import config_dict

    return json.dumps({"params": config_dict(params)}, indent=2) + "\n"


def write_params_file(out_dir: str | Path, params: DeltaParams = DEFAULT_PARAMS) -> Path:
    """Write ``delta_params.json`` for ``params`` into ``out_dir``."""
    path = Path(out_dir) / PARAMS_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(params_json(params))
    return path


def packaged_description(mechanism: str = DEFAULT_MECHANISM) -> tuple[Path, list[dict]]:
    """Path of the shipped URDF of ``mechanism`` and its closures (found with importlib.resources)."""
    if mechanism not in MECHANISMS:
        raise DeltaInputError(f"mechanism must be one of {MECHANISMS}, got {mechanism!r}")
    urdf_name, clos_name = FILE_NAMES[mechanism]
    pkg = resources.files("delta_gym.urdf")
    urdf = pkg / urdf_name
    closures = json.loads((pkg / clos_name).read_text())["closures"]
    return Path(str(urdf)), closures


def joint_positions(
    alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM
) -> dict[str, np.ndarray]:
    """Every joint's angle (rad) that puts the closed chain of ``mechanism`` at disk angles ``alpha`` (..., 3)."""
    alpha = as_vec3(alpha, "alpha")
    beta, gamma = passive_angles(alpha, params)
    theta = gamma - math.pi / 2
    q: dict[str, np.ndarray] = {}
    for k in range(3):
        i = k + 1
        q[f"disk_{i}"] = alpha[..., k]
        q[f"b_{i}"] = beta[..., k] - alpha[..., k]
        if mechanism == "reduced":
            q[f"bar_{i}"] = theta[..., k]
        else:
            q[f"ua_{i}"] = theta[..., k]
            q[f"ub_{i}"] = theta[..., k]
            q[f"la_{i}"] = -theta[..., k]
    pos = forward_kinematics(alpha, params)
    for k, axis in enumerate("xyz"):
        q[f"platform_{axis}"] = pos[..., k]
    return q


def _rot(axis: tuple[float, float, float], angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about a unit axis (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * kx + (1 - c) * (kx @ kx)


def _rpy(rpy: tuple[float, float, float]) -> np.ndarray:
    r, pch, y = rpy
    return _rot((0, 0, 1), np.array(y)) @ _rot((0, 1, 0), np.array(pch)) @ _rot((1, 0, 0), np.array(r))


def link_frames(
    alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World pose (position (..., 3), rotation (..., 3, 3)) of every link frame at ``alpha``,
    by forward kinematics of the tree with ``joint_positions``."""
    lead = np.shape(np.asarray(alpha))[:-1]
    return tree_frames(joint_positions(alpha, params, mechanism), params, mechanism, lead)


def tree_frames(
    q: dict[str, np.ndarray], params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM, lead=()
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World pose of every link frame for any joint positions ``q`` (joint name -> values of
    leading shape ``lead``), closed chain or not: the tree's forward kinematics."""
    _, joints, _ = build_mechanism(params, mechanism)
    frames = {"base": (np.zeros(tuple(lead) + (3,)), np.broadcast_to(np.eye(3), tuple(lead) + (3, 3)))}
    for j in joints:  # parents come before children in build order
        pos, rot = frames[j.parent]
        jrot = rot @ _rpy(j.rpy)
        origin = pos + np.einsum("...ij,j->...i", rot, np.asarray(j.xyz, float))
        qj = np.asarray(q[j.name], dtype=float)
        if j.kind == "prismatic":
            shift = np.einsum("...ij,j->...i", jrot, np.asarray(j.axis, float)) * qj[..., None]
            frames[j.child] = (origin + shift, jrot)
        else:
            frames[j.child] = (origin, jrot @ _rot(j.axis, qj))
    return frames


def potential_energy_truth(
    alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, mechanism: str = DEFAULT_MECHANISM
) -> np.ndarray:
    """U(alpha) (J) summed over every link's own mass at its own centre of mass."""
    links, _, _ = build_mechanism(params, mechanism)
    frames = link_frames(alpha, params, mechanism)
    u = 0.0
    for link in links:
        if link.mass_kg == 0:
            continue
        pos, rot = frames[link.name]
        com = pos + np.einsum("...ij,j->...i", rot, np.asarray(link.com_m, float))
        u = u + link.mass_kg * params.gravity_mps2 * com[..., 2]
    return np.asarray(u)


def gravity_torque_truth(
    alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, step_rad: float = 1e-6, mechanism: str = DEFAULT_MECHANISM
) -> np.ndarray:
    """dU/dalpha (N m, (..., 3)) of the full distributed-mass model: the disk torques that hold
    the mechanism still against gravity, in the compensator's sign convention. Central
    differences along each alpha_i of ``potential_energy_truth`` (closed chain re-solved each time)."""
    alpha = as_vec3(alpha, "alpha")
    forward_kinematics(alpha, params)  # raises on unreachable poses
    cols = []
    for e in np.eye(3):
        cols.append(
            (
                potential_energy_truth(alpha + step_rad * e, params, mechanism)
                - potential_energy_truth(alpha - step_rad * e, params, mechanism)
            )
            / (2 * step_rad)
        )
    return np.stack(cols, axis=-1)
