"""Building blocks of the device description: links, joints, loop closures and the shapes' inertias.

Shared by the full spanning tree (``description``) and the reduced one (``reduced``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from delta_gym.model.params import DeltaParams

#: Cross-section radius of the bars and short links, m (visual and axial inertia only).
BAR_RADIUS_M = 0.004
#: Half disk thickness, m.
DISK_THICKNESS_M = 0.006
#: Mass of each of the two virtual slider links that carry the platform (kg): negligible against the
#: platform's 0.77 kg, nonzero because a Featherstone link needs mass.
SLIDER_MASS_KG = 1e-4
#: Travel of the virtual sliders (m), far outside the workspace.
SLIDER_RANGE_M = 1.0
#: URDF cylinders lie on z; this rpy turns one onto y.
ROD_RPY_Y = (math.pi / 2, 0.0, 0.0)
#: Colours of the three disks.
DISK_COLORS = ("0.8 0.2 0.2 1", "0.2 0.7 0.2 1", "0.2 0.3 0.8 1")


@dataclass(frozen=True)
class Link:
    """One rigid link: mass (kg), centre of mass and inertia (kg m^2, about the COM, link axes)."""

    name: str
    mass_kg: float
    com_m: tuple[float, float, float]
    inertia: tuple[float, float, float]  # ixx, iyy, izz (principal axes along the link axes)
    visual: str  # an URDF <geometry> body
    visual_origin: tuple[tuple[float, float, float], tuple[float, float, float]]
    color: str


@dataclass(frozen=True)
class Joint:
    """A revolute joint: its frame in the parent link (xyz in m, rpy in rad) and axis."""

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    kind: str = "continuous"  # or "prismatic"


@dataclass(frozen=True)
class Closure:
    """A loop closure. ``kind="point"``: the same point on two links, given in each link frame (m).
    ``kind="gear"``: the joint angles of the two links' own (inboard) joints obey
    q_a + ratio * q_b = 0, the closure of a parallelogram written in joint space."""

    name: str
    kind: str
    link_a: str
    link_b: str
    point_a_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    point_b_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ratio: float = 0.0
    aux_link: str | None = None


def rod_inertia(mass: float, length: float, axis: int) -> tuple[float, float, float]:
    """Inertia of a slender solid cylinder along ``axis`` (0, 1, 2) about its centre."""
    transverse = mass * (3 * BAR_RADIUS_M**2 + length**2) / 12.0
    axial = 0.5 * mass * BAR_RADIUS_M**2
    out = [transverse] * 3
    out[axis] = axial
    return tuple(out)  # type: ignore[return-value]


def half_disk_inertia(params: DeltaParams) -> tuple[float, float, float]:
    """Homogeneous half disk of radius R in its frame's x-z plane, straight edge on z, arc on -x,
    about its centroid (which lies at x = -r). Thin plate of thickness DISK_THICKNESS_M."""
    m, R, r, t = params.disk_mass_kg, params.disk_radius_m, params.r_m, DISK_THICKNESS_M
    i_about_centre = (m * (R**2 / 4 + t**2 / 12), m * R**2 / 2, m * (R**2 / 4 + t**2 / 12))
    return (i_about_centre[0], i_about_centre[1] - m * r**2, i_about_centre[2] - m * r**2)


def platform_link(p: DeltaParams, lower_links: bool = False) -> Link:
    """Platform with handle, a disc of radius b in the Y-Z plane; frame and COM at the handle point P.

    ``lower_links``: the three lower short links ride on it (the reduced tree): their mass joins the
    platform's, as point masses at the hinges C_i for the inertia (the platform never turns)."""
    m, b, t = p.platform_mass_kg, p.platform_radius_m, 0.02
    inertia = [m * b**2 / 2, m * (3 * b**2 + t**2) / 12, m * (3 * b**2 + t**2) / 12]
    if lower_links:
        ms = p.short_link_mass_kg
        m += 3 * ms
        # sum over the three C_i = b (0, -sin phi, cos phi) of ms (|c|^2 I - c c^T) = 3 ms b^2 diag(1, 1/2, 1/2)
        inertia = [inertia[0] + 3 * ms * b**2, inertia[1] + 1.5 * ms * b**2, inertia[2] + 1.5 * ms * b**2]
    return Link(
        "platform",
        m,
        (0.0, 0.0, 0.0),
        (inertia[0], inertia[1], inertia[2]),
        f'<cylinder radius="{b}" length="{t}"/>',
        ((0.0, 0.0, 0.0), (0.0, math.pi / 2, 0.0)),
        "0.9 0.6 0.1 1",
    )


def base_link(p: DeltaParams) -> Link:
    """The fixed base (no mass; a visual plate)."""
    return Link(
        "base",
        0.0,
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        f'<cylinder radius="{p.base_radius_m + 0.03}" length="0.01"/>',
        ((-0.02, 0.0, 0.0), (0.0, math.pi / 2, 0.0)),
        "0.3 0.3 0.3 1",
    )


def platform_sliders(p: DeltaParams, platform: Link) -> tuple[list[Link], list[Joint]]:
    """The platform on its three virtual prismatic joints (two light slider links, then ``platform``)."""
    links: list[Link] = []
    joints: list[Joint] = []
    for name, parent, axis in (
        ("slider_x", "base", (1, 0, 0)),
        ("slider_y", "slider_x", (0, 1, 0)),
        ("platform", "slider_y", (0, 0, 1)),
    ):
        joints.append(Joint(f"platform_{'xyz'[axis.index(1)]}", parent, name, (0, 0, 0), (0, 0, 0), axis, "prismatic"))
        if name == "platform":
            links.append(platform)
        else:
            links.append(
                Link(
                    name,
                    SLIDER_MASS_KG,
                    (0, 0, 0),
                    (1e-8, 1e-8, 1e-8),
                    '<sphere radius="0.001"/>',
                    ((0, 0, 0), (0, 0, 0)),
                    "0 0 0 0",
                )
            )
    return links, joints


def disk_and_upper(p: DeltaParams, i: int, phi: float) -> tuple[list[Link], list[Joint]]:
    """Limb i's half disk (joint ``disk_i`` at A_i) and upper short link (joint ``b_i`` at B_i, along y_i)."""
    a, w = p.base_radius_m, p.parallelogram_width_m
    joints = [
        Joint(f"disk_{i}", "base", f"disk_{i}", (0.0, -a * math.sin(phi), a * math.cos(phi)), (phi, 0, 0), (0, 1, 0)),
        Joint(f"b_{i}", f"disk_{i}", f"upper_{i}", (0.0, 0.0, p.disk_radius_m), (0, 0, 0), (0, 1, 0)),
    ]
    links = [
        Link(
            f"disk_{i}",
            p.disk_mass_kg,
            (-p.r_m, 0.0, 0.0),
            half_disk_inertia(p),
            f'<cylinder radius="{p.disk_radius_m}" length="{DISK_THICKNESS_M}"/>',
            ((0.0, 0.0, 0.0), ROD_RPY_Y),
            DISK_COLORS[i - 1],
        ),
        Link(
            f"upper_{i}",
            p.short_link_mass_kg,
            (0.0, 0.0, 0.0),
            rod_inertia(p.short_link_mass_kg, w, 1),
            f'<cylinder radius="{BAR_RADIUS_M}" length="{w}"/>',
            ((0.0, 0.0, 0.0), ROD_RPY_Y),
            "0.7 0.7 0.7 1",
        ),
    ]
    return links, joints


def hinge_point(p: DeltaParams, phi: float) -> tuple[float, float, float]:
    """C_i in the platform frame (at P, level): R(phi_i)[0, 0, b]."""
    return (0.0, -p.platform_radius_m * math.sin(phi), p.platform_radius_m * math.cos(phi))
