"""The reduced spanning tree of the delta: one rigid body per parallelogram's bar pair (the default).

Per limb i::

    base -(disk_i: y)-> disk_i -(b_i: y)-> upper_i -(bar_i: x)-> bars_i

``bars_i`` is both long bars as one rigid body on the parallelogram's centre line B_i -> C_i, the
line through the middles of the two short links (the bars' mean lies on it exactly). The platform
hangs on its three virtual sliders as in the full tree and carries the three lower short links'
mass. Each limb is closed by one point-to-point constraint between the end of ``bars_i`` (C_i) and
the platform: 3 sliders + 3 x 3 joints = 12 degrees of freedom, 9 closure rows, 3 left.

What is exact and what is not, against the full tree (both moving on the closed chain):

- the bar pair: in the full parallelogram both bars have the orientation of the centre line and
  their centres sit at +-w/2 along the upper short link's axis y_i. The upper link only ever turns
  about y_i (its angular velocity is beta_i' y_i), so the offsets never move relative to the centre
  line: the pair's kinetic energy is exactly that of one body of mass 2 m_bar at the centre line's
  middle with inertia 2 I_bar (each bar's own inertia about its centre, in the centre line's axes).
  Gravity is exact too (the pair's centre of mass is the centre line's middle). No approximation;
- the lower short links: each translates with C_i (so with P: exact for gravity and translation)
  and spins about its own axis y_i with beta_i'. That spin's inertia, 0.5 m_short r_bar^2 =
  6.8e-8 kg m^2 per link, is dropped: 7e-5 of the smallest diagonal term of M(alpha)
  (about 1e-3 kg m^2 with the rotor), i.e. M changes by < 0.01 %;
- on the platform they are point masses at C_i for its inertia; the platform only translates, so
  its inertia does no work either way.
"""

from __future__ import annotations

from delta_gym.device.links import (
    BAR_RADIUS_M,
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
from delta_gym.model.params import DEFAULT_PARAMS, LIMB_ANGLES_RAD, DeltaParams


def build_reduced_mechanism(params: DeltaParams = DEFAULT_PARAMS) -> tuple[list[Link], list[Joint], list[Closure]]:
    """Links (base first, depth-first), joints and closures of the reduced tree (module docstring)."""
    p = params
    l = p.bar_length_m
    links: list[Link] = [base_link(p)]
    joints: list[Joint] = []
    closures: list[Closure] = []
    slider_links, slider_joints = platform_sliders(p, platform_link(p, lower_links=True))
    links += slider_links
    joints += slider_joints
    ixx, iyy, izz = rod_inertia(p.long_link_mass_kg, l, 2)
    for i, phi in enumerate(LIMB_ANGLES_RAD, start=1):
        phi = float(phi)
        limb_links, limb_joints = disk_and_upper(p, i, phi)
        links += limb_links
        joints += limb_joints
        joints.append(Joint(f"bar_{i}", f"upper_{i}", f"bars_{i}", (0.0, 0.0, 0.0), (0, 0, 0), (1, 0, 0)))
        links.append(
            Link(
                f"bars_{i}",
                2 * p.long_link_mass_kg,
                (0.0, 0.0, l / 2),
                (2 * ixx, 2 * iyy, 2 * izz),
                f'<cylinder radius="{BAR_RADIUS_M}" length="{l}"/>',
                ((0.0, 0.0, l / 2), (0.0, 0.0, 0.0)),
                "0.9 0.9 0.9 1",
            )
        )
        closures.append(Closure(f"hinge_c{i}", "point", f"bars_{i}", "platform", (0.0, 0.0, l), hinge_point(p, phi)))
    return links, joints, closures
