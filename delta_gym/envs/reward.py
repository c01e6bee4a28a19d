"""Reward and termination of the haptic envs: what the device should feel like, and when it fails.

Reward per control step: -mean over its physics steps of ||F_felt - F_des||^2 / force_scale_n^2,
capped at ``max_step_cost``, minus ``action_penalty * ||a||^2``; F_felt is the force the handle
applies to the hand. After the operator lets go of the handle, the squared handle speed over
``release_speed_scale_mps`` squared takes the force error's place: a released handle should stay
where it is. A failed step (workspace left, singularity, simulation error) terminates the
episode with ``failure_penalty``. The cap and the penalty make ending an episode never pay: with an
uncapped cost and a penalty of 10, a policy whose steps cost more than 1 gained by crashing at
gamma = 0.9 (a first SAC run learned exactly that); now the penalty is at least the largest
discounted cost of going on, max_step_cost / (1 - 0.9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from delta_gym.errors import check_nonnegative, check_positive
from delta_gym.model.kinematics import limb_cross_floats, make_fk_floats
from delta_gym.model.params import DeltaParams

#: Travel beyond the joint limits that ends an episode (rad).
OVERTRAVEL_RAD = math.radians(5.0)
#: Condition number of J that ends an episode (the usable workspace stays below 4.5).
MAX_CONDITION = 10.0


@dataclass(frozen=True)
class Reward:
    """The reward's constants (see the module docstring)."""

    force_scale_n: float = 1.0
    action_penalty: float = 0.01
    failure_penalty: float = 100.0
    max_step_cost: float = 10.0
    #: After the operator lets go, a handle speed of this much costs as much as 1 force_scale_n of error.
    release_speed_scale_mps: float = 0.02

    def __post_init__(self) -> None:
        for name, check in (
            ("force_scale_n", check_positive),
            ("action_penalty", check_nonnegative),
            ("failure_penalty", check_nonnegative),
            ("max_step_cost", check_positive),
            ("release_speed_scale_mps", check_positive),
        ):
            object.__setattr__(self, name, check(getattr(self, name), name))

    def step(self, mean_sq_error_n2: float, action: np.ndarray, failed: bool) -> float:
        """Reward of one control step from the mean squared force error (N^2) over its physics steps."""
        reward = -min(mean_sq_error_n2 / self.force_scale_n**2, self.max_step_cost) - self.action_penalty * float(
            action @ action
        )
        return reward - self.failure_penalty if failed else reward


def workspace_failure(alpha_rad, params: DeltaParams) -> str | None:
    """Why the true device state ends the episode, or None: joints beyond their limits by more
    than OVERTRAVEL_RAD (the operator overshot a target near the edge), or a pose near a
    singularity (J's condition number above MAX_CONDITION, or off the working branch).

    On plain floats (``alpha_rad``: any three values): the decisions of ``singularity_measures``
    (an SVD) from the closed-form eigenvalues of J^T J (``condition_floats``), in a few microseconds."""
    a0, a1, a2 = float(alpha_rad[0]), float(alpha_rad[1]), float(alpha_rad[2])
    lo, hi = params.alpha_min_rad - OVERTRAVEL_RAD, params.alpha_max_rad + OVERTRAVEL_RAD
    if not (lo <= a0 <= hi and lo <= a1 <= hi and lo <= a2 <= hi):
        deg = [round(math.degrees(v), 1) for v in (a0, a1, a2)]
        return f"workspace: joint angles {deg} deg beyond the joint limits"
    cond, vw_ok = condition_floats(a0, a1, a2, params)
    if not (cond < MAX_CONDITION) or not vw_ok:
        return f"singularity: cond(J) = {cond:.1f} at alpha = {[round(v, 3) for v in (a0, a1, a2)]} rad"
    return None


_FK_CACHE: dict[int, tuple[DeltaParams, object]] = {}


def _fk_for(params: DeltaParams):
    hit = _FK_CACHE.get(id(params))
    if hit is None or hit[0] is not params:
        hit = (params, make_fk_floats(params))
        _FK_CACHE[id(params)] = hit
    return hit[1]


def condition_floats(a0: float, a1: float, a2: float, params: DeltaParams) -> tuple[float, bool]:
    """(cond(J), all v_i . w_i > 0) of one pose on floats; cond is inf where the FK fails or V is
    singular (``jacobian_masked``'s test). J = V^-1 diag(v_i . w_i) has columns
    (v_j x v_k) (v_i . w_i) / det V, so J^T J is a Gram matrix of three cross products; cond(J) is
    the square root of the ratio of its extreme eigenvalues (trigonometric solution of the cubic)."""
    cos, sin = math.cos, math.sin
    c0, c1, c2, s0, s1, s2 = cos(a0), cos(a1), cos(a2), sin(a0), sin(a1), sin(a2)
    x, y, z, disc, det2 = _fk_for(params)(c0, c1, c2, s0, s1, s2)
    if not (disc >= 0.0 and abs(det2) > 1e-12):
        return math.inf, False
    a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, det, vw0, vw1, vw2 = limb_cross_floats(
        c0, c1, c2, s0, s1, s2, x, y, z, params.disk_radius_m, params.base_radius_m - params.platform_radius_m
    )
    vw_ok = vw0 > 0 and vw1 > 0 and vw2 > 0
    if not abs(det) > 1e-12 * params.bar_length_m**3:
        return math.inf, vw_ok
    # Gram matrix G_ij = (c_i . c_j) vw_i vw_j of the columns c_i vw_i (the 1/det^2 cancels in the ratio)
    g00 = (a0x * a0x + a0y * a0y + a0z * a0z) * vw0 * vw0
    g11 = (a1x * a1x + a1y * a1y + a1z * a1z) * vw1 * vw1
    g22 = (a2x * a2x + a2y * a2y + a2z * a2z) * vw2 * vw2
    g01 = (a0x * a1x + a0y * a1y + a0z * a1z) * vw0 * vw1
    g02 = (a0x * a2x + a0y * a2y + a0z * a2z) * vw0 * vw2
    g12 = (a1x * a2x + a1y * a2y + a1z * a2z) * vw1 * vw2
    q = (g00 + g11 + g22) / 3.0
    p1 = g01 * g01 + g02 * g02 + g12 * g12
    d0, d1, d2 = g00 - q, g11 - q, g22 - q
    p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1
    if p2 <= 1e-30 * q * q:
        return 1.0, vw_ok
    p = math.sqrt(p2 / 6.0)
    # det(B) / 2 with B = (G - q I) / p
    detb = d0 * (d1 * d2 - g12 * g12) - g01 * (g01 * d2 - g12 * g02) + g02 * (g01 * g12 - d1 * g02)
    r = max(-1.0, min(1.0, detb / (2.0 * p**3)))
    phi = math.acos(r) / 3.0
    lam_max = q + 2.0 * p * math.cos(phi)
    lam_min = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    if not lam_min > 0.0:
        return math.inf, vw_ok
    return math.sqrt(lam_max / lam_min), vw_ok
