"""Closed-form kinematics of the delta (paper Sections 2-3), vectorised over leading axes.

Conventions (see README, "Conventions"): base frame X out of the base towards the operator, Z up;
limb i lives in the frame R(phi_i), phi = 0, 120, 240 deg about X. alpha_i = 0 points the disk
arm AB radially outwards; positive alpha_i turns it about the limb's +y axis, towards +X. Each
limb constrains the handle P by ||P - B'_i|| = l with

    B'_i = R(phi_i) [R sin(alpha_i), 0, a - b + R cos(alpha_i)]^T    (paper eqs. 2, 9, 12)

Every function takes arrays of shape (..., 3) and returns arrays with the same leading axes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import SingularPoseError, UnreachablePoseError, as_vec3, bad_entries
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams, limb_rotations

_ROT = limb_rotations()  # (3 limbs, 3, 3)
_COS_PHI = _ROT[:, 2, 2]
_SIN_PHI = _ROT[:, 2, 1]
_COS_PHI_F = [float(c) for c in _COS_PHI]
_SIN_PHI_F = [float(s) for s in _SIN_PHI]

#: |det| of the FK's linear (y, z) solve, relative to (a - b + R)^2, below which the FK switches to
#: the circumcentre construction (``_fk_circumcentre``). Inside the joint limits of the paper's
#: device the relative determinant stays above 0.38, so valid poses keep the fast formula exactly.
FK_FALLBACK_DET = 0.05

#: Condition number of J above which a pose counts as near-singular.
SINGULAR_CONDITION = 1e3


def _to_world(local: np.ndarray) -> np.ndarray:
    """Rotate per-limb vectors (..., 3 limbs, 3) from limb frames to the base frame."""
    out = np.empty_like(local)
    out[..., 0] = local[..., 0]
    out[..., 1] = _COS_PHI * local[..., 1] - _SIN_PHI * local[..., 2]
    out[..., 2] = _SIN_PHI * local[..., 1] + _COS_PHI * local[..., 2]
    return out


def _to_limb(world: np.ndarray) -> np.ndarray:
    """Express base-frame points (..., 3) in each limb frame: (..., 3 limbs, 3)."""
    x, y, z = world[..., 0:1], world[..., 1:2], world[..., 2:3]
    return np.stack(
        [np.broadcast_to(x, y.shape[:-1] + (3,)), _COS_PHI * y + _SIN_PHI * z, -_SIN_PHI * y + _COS_PHI * z],
        axis=-1,
    )


def elbow_points(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """B'_i, the disk tips moved inwards by b (m), shape (..., 3 limbs, 3)."""
    alpha = np.asarray(alpha, dtype=float)
    p = params
    local = np.stack(
        [
            p.disk_radius_m * np.sin(alpha),
            np.zeros_like(alpha),
            p.base_radius_m - p.platform_radius_m + p.disk_radius_m * np.cos(alpha),
        ],
        axis=-1,
    )
    return _to_world(local)


def disk_tips(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """B_i, the points where the parallelograms hang from the disks (m), shape (..., 3, 3)."""
    alpha = np.asarray(alpha, dtype=float)
    p = params
    local = np.stack(
        [p.disk_radius_m * np.sin(alpha), np.zeros_like(alpha), p.base_radius_m + p.disk_radius_m * np.cos(alpha)],
        axis=-1,
    )
    return _to_world(local)


def disk_centroids(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """E_i, the half disks' centroids (m), perpendicular to AB at distance r: (..., 3, 3)."""
    alpha = np.asarray(alpha, dtype=float)
    r = params.r_m
    local = np.stack([-r * np.cos(alpha), np.zeros_like(alpha), params.base_radius_m + r * np.sin(alpha)], axis=-1)
    return _to_world(local)


def disk_tangents(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """w_i = dB'_i/dalpha_i (paper eq. 12, m/rad), shape (..., 3, 3)."""
    alpha = np.asarray(alpha, dtype=float)
    R = params.disk_radius_m
    local = np.stack([R * np.cos(alpha), np.zeros_like(alpha), -R * np.sin(alpha)], axis=-1)
    return _to_world(local)


def limb_vectors_floats(c0, c1, c2, s0, s1, s2, x, y, z, R: float, ab: float) -> tuple[float, ...]:
    """The limb vectors v_i = P - B'_i and v_i . w_i on floats for one pose, as (v0x, v0y, v0z, v1x,
    ..., v2z, vw0, vw1, vw2). ``R`` is the disk radius and ``ab`` = a - b; (x, y, z) the FK of the pose."""
    S0, S1, S2 = _SIN_PHI_F
    C0, C1, C2 = _COS_PHI_F
    r0, r1, r2 = ab + R * c0, ab + R * c1, ab + R * c2
    v0x, v0y, v0z = x - R * s0, y + S0 * r0, z - C0 * r0
    v1x, v1y, v1z = x - R * s1, y + S1 * r1, z - C1 * r1
    v2x, v2y, v2z = x - R * s2, y + S2 * r2, z - C2 * r2
    return (
        v0x, v0y, v0z, v1x, v1y, v1z, v2x, v2y, v2z,
        v0x * (R * c0) + v0y * (S0 * R * s0) + v0z * (-C0 * R * s0),
        v1x * (R * c1) + v1y * (S1 * R * s1) + v1z * (-C1 * R * s1),
        v2x * (R * c2) + v2y * (S2 * R * s2) + v2z * (-C2 * R * s2),
    )  # fmt: skip


def limb_cross_floats(c0, c1, c2, s0, s1, s2, x, y, z, R: float, ab: float) -> tuple[float, ...]:
    """The Jacobian's parts on floats for one pose: the columns c_i = v_{i+1} x v_{i+2} of det(V) V^-1,
    det V and v_i . w_i, as (c0x, c0y, c0z, c1x, ..., c2z, det, vw0, vw1, vw2); J = V^-1 diag(v . w).
    Arguments as in ``limb_vectors_floats``."""
    v0x, v0y, v0z, v1x, v1y, v1z, v2x, v2y, v2z, vw0, vw1, vw2 = limb_vectors_floats(
        c0, c1, c2, s0, s1, s2, x, y, z, R, ab
    )
    a0x, a0y, a0z = v1y * v2z - v1z * v2y, v1z * v2x - v1x * v2z, v1x * v2y - v1y * v2x
    a1x, a1y, a1z = v2y * v0z - v2z * v0y, v2z * v0x - v2x * v0z, v2x * v0y - v2y * v0x
    a2x, a2y, a2z = v0y * v1z - v0z * v1y, v0z * v1x - v0x * v1z, v0x * v1y - v0y * v1x
    return (
        a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z,
        v0x * a0x + v0y * a0y + v0z * a0z,
        vw0, vw1, vw2,
    )  # fmt: skip


def jt_det_floats(c0, c1, c2, s0, s1, s2, x, y, z, f0, f1, f2, R: float, ab: float) -> tuple[float, ...]:
    """J^T f and det V at one pose on floats: (t0, t1, t2, det). ``limb_cross_floats``' arguments
    plus the force; where det V = 0 it divides by 1 (the callers report singular poses)."""
    a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, det, vw0, vw1, vw2 = limb_cross_floats(
        c0, c1, c2, s0, s1, s2, x, y, z, R, ab
    )
    div = det if det != 0 else 1.0
    return (
        vw0 * (a0x * f0 + a0y * f1 + a0z * f2) / div,
        vw1 * (a1x * f0 + a1y * f1 + a1z * f2) / div,
        vw2 * (a2x * f0 + a2y * f1 + a2z * f2) / div,
        det,
    )


def jacobian_t_product_floats(ca, sa, xyz, f, params: DeltaParams) -> tuple[float, float, float]:
    """J^T f (N m for a force f in N) at one pose on floats: cos and sin of the three disk angles, the
    FK ``xyz`` of the pose and f, each three floats. The arithmetic of the compensator's J^T F term
    (``jt_det_floats``); (0, 0, 0) where V is singular (the caller's checks report those poses)."""
    t0, t1, t2, det = jt_det_floats(
        ca[0], ca[1], ca[2], sa[0], sa[1], sa[2], xyz[0], xyz[1], xyz[2], f[0], f[1], f[2],
        params.disk_radius_m, params.base_radius_m - params.platform_radius_m,
    )  # fmt: skip
    return (0.0, 0.0, 0.0) if det == 0 else (t0, t1, t2)


def jacobian_inv_t_product_floats(ca, sa, xyz, tau, params: DeltaParams) -> tuple[float, float, float]:
    """J^-T tau (N for joint torques tau in N m) at one pose on floats: with J = V^-1 diag(v_i . w_i),
    J^-T = V^T diag(1 / v_i . w_i), i.e. sum_i v_i tau_i / (v_i . w_i). Arguments as in
    ``jacobian_t_product_floats``; (0, 0, 0) at an inverse singularity (some v_i . w_i = 0)."""
    v0x, v0y, v0z, v1x, v1y, v1z, v2x, v2y, v2z, vw0, vw1, vw2 = limb_vectors_floats(
        ca[0], ca[1], ca[2], sa[0], sa[1], sa[2], xyz[0], xyz[1], xyz[2],
        params.disk_radius_m, params.base_radius_m - params.platform_radius_m,
    )  # fmt: skip
    if vw0 == 0 or vw1 == 0 or vw2 == 0:
        return (0.0, 0.0, 0.0)
    k0, k1, k2 = tau[0] / vw0, tau[1] / vw1, tau[2] / vw2
    return (v0x * k0 + v1x * k1 + v2x * k2, v0y * k0 + v1y * k1 + v2y * k2, v0z * k0 + v1z * k1 + v2z * k2)


def fk_components(ca, sa, params: DeltaParams, xp=np):
    """FK on per-limb cos/sin of alpha given as three separate values (arrays or floats).

    Written on components so that one formula serves numpy arrays (``xp=np``) and plain floats
    (``xp=math``, the fast single-pose path of the compensator). Returns ((x, y, z), disc, det2):
    the handle position, the discriminant of the quadratic in x (< 0: unreachable) and the
    determinant of the linear system in (y, z) (0: degenerate).

    Subtracting sphere 1 from spheres 2 and 3 gives two linear equations; solved for (y, z) as
    affine functions of x and put back into sphere 1, they leave a quadratic in x whose larger root
    is the handle (x > 0).
    """
    R, ab, l2 = params.disk_radius_m, params.base_radius_m - params.platform_radius_m, params.bar_length_m**2
    rho = [ab + R * c for c in ca]
    bx = [R * s for s in sa]
    by = [-_SIN_PHI_F[i] * rho[i] for i in range(3)]
    bz = [_COS_PHI_F[i] * rho[i] for i in range(3)]
    n = [bx[i] * bx[i] + by[i] * by[i] + bz[i] * bz[i] for i in range(3)]
    # 2 (B'_j - B'_1) . P = n_j - n_1, j = 2, 3, as  my_j y + mz_j z = k_j - mx_j x
    mx2, my2, mz2, k2 = bx[1] - bx[0], by[1] - by[0], bz[1] - bz[0], 0.5 * (n[1] - n[0])
    mx3, my3, mz3, k3 = bx[2] - bx[0], by[2] - by[0], bz[2] - bz[0], 0.5 * (n[2] - n[0])
    det2 = my2 * mz3 - mz2 * my3
    inv = 1.0 / xp.where(det2 != 0, det2, 1.0) if xp is np else 1.0 / (det2 if det2 != 0 else 1.0)
    # y = ey0 + ey1 x,  z = ez0 + ez1 x
    ey0, ey1 = (k2 * mz3 - mz2 * k3) * inv, (-mx2 * mz3 + mz2 * mx3) * inv
    ez0, ez1 = (my2 * k3 - k2 * my3) * inv, (-my2 * mx3 + mx2 * my3) * inv
    dy0, dz0 = ey0 - by[0], ez0 - bz[0]
    qa = 1.0 + ey1 * ey1 + ez1 * ez1
    qb = -2.0 * bx[0] + 2.0 * (ey1 * dy0 + ez1 * dz0)
    qc = bx[0] * bx[0] + dy0 * dy0 + dz0 * dz0 - l2
    disc = qb * qb - 4.0 * qa * qc
    root = xp.sqrt(xp.maximum(disc, 0.0)) if xp is np else xp.sqrt(max(disc, 0.0))
    x = (-qb + root) / (2.0 * qa)
    pos = (x, ey0 + ey1 * x, ez0 + ez1 * x)
    # Near the surface where the three elbows are collinear in the y-z plane (outside the joint
    # limits only) the affine solve loses precision: there, and only there, intersect the spheres
    # through the circumcentre of the elbows instead.
    thr = FK_FALLBACK_DET * (ab + R) ** 2
    if xp is np:
        weak = np.abs(det2) < thr
        if np.any(weak):
            fb_pos, fb_disc, fb_det = _fk_circumcentre(bx, by, bz, l2, ab + R)
            pos = tuple(np.where(weak, f, o) for f, o in zip(fb_pos, pos, strict=True))
            disc, det2 = np.where(weak, fb_disc, disc), np.where(weak, fb_det, det2)
    elif abs(det2) < thr:
        fb_pos, fb_disc, fb_det = _fk_circumcentre(
            [np.float64(v) for v in bx], [np.float64(v) for v in by], [np.float64(v) for v in bz], l2, ab + R
        )
        pos, disc, det2 = tuple(float(v) for v in fb_pos), float(fb_disc), float(fb_det)
    return pos, disc, det2


def _fk_circumcentre(bx, by, bz, l2: float, scale: float):
    """FK as the intersection of three equal spheres about B'_i: the handle lies on the normal of the
    elbows' plane through their circumcentre O, at sqrt(l^2 - |O - B'_1|^2) from it, on the side of
    larger x. Well conditioned unless the elbows are collinear in 3-D (then returned as degenerate).
    Same return convention as ``fk_components``: (pos, disc, det2), disc < 0 where unreachable,
    det2 = 0 where degenerate (1 elsewhere)."""
    c = [np.stack(np.broadcast_arrays(bx[i], by[i], bz[i]), axis=-1) for i in range(3)]
    a, b = c[1] - c[0], c[2] - c[0]
    n = np.cross(a, b)
    nn = np.einsum("...k,...k->...", n, n)
    ok = nn > (1e-9 * scale**2) ** 2
    nn_safe = np.where(ok, nn, 1.0)
    aa = np.einsum("...k,...k->...", a, a)
    bb = np.einsum("...k,...k->...", b, b)
    rel = np.cross(aa[..., None] * b - bb[..., None] * a, n) / (2.0 * nn_safe[..., None])
    h2 = l2 - np.einsum("...k,...k->...", rel, rel)
    unit = n / np.sqrt(nn_safe)[..., None]
    unit = np.where((unit[..., 0] < 0)[..., None], -unit, unit)  # the root with the larger x
    pos = c[0] + rel + np.sqrt(np.maximum(h2, 0.0))[..., None] * unit
    return (pos[..., 0], pos[..., 1], pos[..., 2]), np.where(ok, h2, -1.0), np.where(ok, 1.0, 0.0)


def make_fk_floats(params: DeltaParams):
    """A scalar FK for one pose on plain floats, with ``params``' constants bound:
    ``fk(c0, c1, c2, s0, s1, s2) -> (x, y, z, disc, det2)`` from the cosines and sines of the three
    disk angles. The arithmetic of ``fk_components`` unrolled (bit for bit the same results), about
    twice as fast: what the 1 kHz loops call."""
    R, ab, l2 = params.disk_radius_m, params.base_radius_m - params.platform_radius_m, params.bar_length_m**2
    S0, S1, S2 = _SIN_PHI_F
    C0, C1, C2 = _COS_PHI_F
    sqrt = math.sqrt

    def fk(c0: float, c1: float, c2: float, s0: float, s1: float, s2: float) -> tuple[float, ...]:
        r0, r1, r2 = ab + R * c0, ab + R * c1, ab + R * c2
        bx0, bx1, bx2 = R * s0, R * s1, R * s2
        by0, by1, by2 = -S0 * r0, -S1 * r1, -S2 * r2
        bz0, bz1, bz2 = C0 * r0, C1 * r1, C2 * r2
        n0 = bx0 * bx0 + by0 * by0 + bz0 * bz0
        mx2, my2, mz2, k2 = bx1 - bx0, by1 - by0, bz1 - bz0, 0.5 * (bx1 * bx1 + by1 * by1 + bz1 * bz1 - n0)
        mx3, my3, mz3, k3 = bx2 - bx0, by2 - by0, bz2 - bz0, 0.5 * (bx2 * bx2 + by2 * by2 + bz2 * bz2 - n0)
        det2 = my2 * mz3 - mz2 * my3
        inv = 1.0 / (det2 if det2 != 0 else 1.0)
        ey0, ey1 = (k2 * mz3 - mz2 * k3) * inv, (-mx2 * mz3 + mz2 * mx3) * inv
        ez0, ez1 = (my2 * k3 - k2 * my3) * inv, (-my2 * mx3 + mx2 * my3) * inv
        dy0, dz0 = ey0 - by0, ez0 - bz0
        qa = 1.0 + ey1 * ey1 + ez1 * ez1
        qb = -2.0 * bx0 + 2.0 * (ey1 * dy0 + ez1 * dz0)
        qc = bx0 * bx0 + dy0 * dy0 + dz0 * dz0 - l2
        disc = qb * qb - 4.0 * qa * qc
        x = (-qb + sqrt(max(disc, 0.0))) / (2.0 * qa)
        return x, ey0 + ey1 * x, ez0 + ez1 * x, disc, det2

    return fk


def forward_kinematics_masked(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> tuple[np.ndarray, np.ndarray]:
    """FK that never raises on unreachable poses: returns (P, reachable).

    P has shape (..., 3) and holds NaN exactly where ``reachable`` (shape (...)) is False; the
    workspace sweep uses this. Input is still checked for shape and NaN.
    """
    alpha = as_vec3(alpha, "alpha")
    ca, sa = np.cos(alpha), np.sin(alpha)
    (x, y, z), disc, det2 = fk_components([ca[..., i] for i in range(3)], [sa[..., i] for i in range(3)], params)
    reachable = (disc >= 0.0) & (np.abs(det2) > 1e-12)
    pos = np.stack([x, y, z], axis=-1)
    return np.where(reachable[..., None], pos, np.nan), reachable


def forward_kinematics(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """Handle position P (m), shape (..., 3), from disk angles alpha (rad), closed form.

    Intersects the three spheres of radius l about B'_i and keeps the root with the larger x
    (the handle is always in front of the base, x > 0). Raises UnreachablePoseError where the
    spheres do not meet.
    """
    pos, ok = forward_kinematics_masked(alpha, params)
    if not ok.all():
        raise UnreachablePoseError(f"forward_kinematics: the three limbs cannot close for {bad_entries(~ok)}")
    return pos


def inverse_kinematics_masked(
    position: ArrayLike, params: DeltaParams = DEFAULT_PARAMS
) -> tuple[np.ndarray, np.ndarray]:
    """IK that never raises on unreachable positions: returns (alpha, reachable)."""
    position = as_vec3(position, "position")
    p = params
    q = _to_limb(position)  # (..., 3 limbs, 3)
    qx, qy, qz = q[..., 0], q[..., 1], q[..., 2] - (p.base_radius_m - p.platform_radius_m)
    # Unreachable entries (far away: squares overflow; behind the base: B <= 0) are masked below.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        # Limb constraint as A cos(alpha) + B sin(alpha) = C.
        A, B = qz, qx
        C = (qx**2 + qy**2 + qz**2 + p.disk_radius_m**2 - p.bar_length_m**2) / (2.0 * p.disk_radius_m)
        disc = A**2 + B**2 - C**2
        ok_limb = (disc >= 0.0) & (B > 0.0)
        # Tangent half angle t = tan(alpha/2): (A + C) t^2 - 2 B t + (C - A) = 0. The working branch is
        # the root t = (B - sqrt(disc)) / (A + C), written in the form that stays finite for B > 0.
        t = (C - A) / (B + np.sqrt(np.where(ok_limb, disc, 0.0)))
        alpha = 2.0 * np.arctan(t)
    ok = ok_limb.all(axis=-1)
    return np.where(ok[..., None], alpha, np.nan), ok


def inverse_kinematics(position: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """Disk angles alpha (rad), shape (..., 3), that put the handle at ``position`` (m).

    Closed form by the tangent half angle (paper Section 2.3). Of the two roots per limb this
    returns the working branch, the one continuous with alpha = 0 at the home pose: the branch on
    which v_i . w_i > 0 (elbow pointing outwards). Raises UnreachablePoseError outside the
    reachable set (x <= 0, or a limb that cannot span the distance).
    """
    alpha, ok = inverse_kinematics_masked(position, params)
    if not ok.all():
        raise UnreachablePoseError(f"inverse_kinematics: position out of reach for {bad_entries(~ok)}")
    return alpha


def limb_vectors(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> tuple[np.ndarray, np.ndarray]:
    """v_i = P - B'_i (the direction of the bars) and w_i = dB'_i/dalpha_i, each (..., 3, 3)."""
    pos = forward_kinematics(alpha, params)
    v = pos[..., None, :] - elbow_points(alpha, params)
    return v, disk_tangents(alpha, params)


def passive_angles(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> tuple[np.ndarray, np.ndarray]:
    """The paper's passive angles (beta_i, gamma_i) in rad, each shape (..., 3).

    In limb frame i the bar vector is v = l [sin(beta) sin(gamma), cos(gamma), cos(beta) sin(gamma)]
    (paper eq. 2): beta is the pitch of the bars in the limb's x-z plane, measured from the limb's
    z axis like alpha; gamma in [0, pi] is the angle between the bars and the disk axis y_i.
    """
    v, _ = limb_vectors(alpha, params)
    vl = np.einsum("lji,...lj->...li", _ROT, v)  # R(phi_i)^T v_i
    beta = np.arctan2(vl[..., 0], vl[..., 2])
    gamma = np.arccos(np.clip(vl[..., 1] / params.bar_length_m, -1.0, 1.0))
    return beta, gamma


def _jacobian_parts(alpha: np.ndarray, params: DeltaParams) -> tuple[np.ndarray, np.ndarray]:
    v, w = limb_vectors(alpha, params)
    return v, np.einsum("...k,...k->...", v, w)


def jacobian_masked(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> tuple[np.ndarray, np.ndarray]:
    """J of shape (..., 3, 3) and a mask of the entries where V is invertible (J NaN elsewhere)."""
    alpha = as_vec3(alpha, "alpha")
    v, vw = _jacobian_parts(alpha, params)
    # V^-1 by Cramer's rule: its columns are v_2 x v_3, v_3 x v_1, v_1 x v_2 over det V (a batched
    # np.linalg.solve is three times slower on millions of 3x3 systems).
    cols = np.cross(v[..., [1, 2, 0], :], v[..., [2, 0, 1], :])  # (..., 3 columns, 3)
    det = np.einsum("...k,...k->...", v[..., 0, :], cols[..., 0, :])
    ok = np.abs(det) > 1e-12 * params.bar_length_m**3
    scale = vw / np.where(ok, det, 1.0)[..., None]
    jac = np.swapaxes(cols, -1, -2) * scale[..., None, :]
    return np.where(ok[..., None, None], jac, np.nan), ok


def jacobian(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> np.ndarray:
    """J with Xdot = J alphadot (m/rad), shape (..., 3, 3): J = V^-1 diag(v_i . w_i).

    Differentiating ||v_i||^2 = l^2 gives V Xdot = diag(v_i . w_i) alphadot (the paper's eq. 14
    carries a sign slip; finite differences of the FK settle it, see tests). Raises
    SingularPoseError where V is singular (a forward, or "direct", singularity).
    """
    jac, ok = jacobian_masked(alpha, params)
    if not ok.all():
        raise SingularPoseError(f"jacobian: V = [v_1; v_2; v_3] is singular for {bad_entries(~ok)}")
    return jac


def singularity_measures(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS) -> dict[str, np.ndarray]:
    """Distance-to-singularity measures, each with the leading shape of ``alpha``.

    - ``det_v``: det(V) (m^3); zero at forward singularities;
    - ``vw``: the diagonal terms v_i . w_i (m^2), shape (..., 3); zero at inverse singularities;
    - ``condition``: the 2-norm condition number of J (inf where singular);
    - ``alpha_minus_beta``, ``beta``, ``gamma``: the angles of conditions (15)-(17), rad, (..., 3).
    """
    alpha = as_vec3(alpha, "alpha")
    v, vw = _jacobian_parts(alpha, params)
    det = np.linalg.det(v)
    jac, ok = jacobian_masked(alpha, params)
    sv = np.linalg.svd(np.where(ok[..., None, None], jac, np.eye(3)), compute_uv=False)
    cond = np.where(ok & (sv[..., -1] > 0), sv[..., 0] / np.where(sv[..., -1] > 0, sv[..., -1], 1.0), np.inf)
    beta, gamma = passive_angles(alpha, params)
    return {"det_v": det, "vw": vw, "condition": cond, "alpha_minus_beta": alpha - beta, "beta": beta, "gamma": gamma}


def _near_multiple_of_pi(angle: np.ndarray, tol: float) -> np.ndarray:
    wrapped = np.mod(angle, np.pi)
    return np.minimum(wrapped, np.pi - wrapped) < tol


def near_singularity(
    alpha: ArrayLike,
    params: DeltaParams = DEFAULT_PARAMS,
    angle_tol_rad: float = np.deg2rad(5.0),
    max_condition: float = SINGULAR_CONDITION,
) -> np.ndarray:
    """True where a pose is within ``angle_tol_rad`` of any of the paper's conditions (15)-(17)
    (alpha_i - beta_i, beta_i or gamma_i at 0 or pi) or where cond(J) exceeds ``max_condition``.
    Shape (...)."""
    m = singularity_measures(alpha, params)
    angles = np.concatenate([m["alpha_minus_beta"], m["beta"], m["gamma"]], axis=-1)
    return _near_multiple_of_pi(angles, angle_tol_rad).any(axis=-1) | ~(m["condition"] < max_condition)
