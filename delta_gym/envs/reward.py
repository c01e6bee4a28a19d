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

from delta_gym.model.kinematics import singularity_measures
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

    def step(self, mean_sq_error_n2: float, action: np.ndarray, failed: bool) -> float:
        """Reward of one control step from the mean squared force error (N^2) over its physics steps."""
        reward = -min(mean_sq_error_n2 / self.force_scale_n**2, self.max_step_cost) - self.action_penalty * float(
            action @ action
        )
        return reward - self.failure_penalty if failed else reward


def workspace_failure(alpha_rad: np.ndarray, params: DeltaParams) -> str | None:
    """Why the true device state ends the episode, or None: joints beyond their limits by more
    than OVERTRAVEL_RAD (the operator overshot a target near the edge), or a pose near a
    singularity (J's condition number above MAX_CONDITION, or off the working branch)."""
    a, p = alpha_rad, params
    if (a < p.alpha_min_rad - OVERTRAVEL_RAD).any() or (a > p.alpha_max_rad + OVERTRAVEL_RAD).any():
        return f"workspace: joint angles {np.round(np.rad2deg(a), 1).tolist()} deg beyond the joint limits"
    m = singularity_measures(a, p)
    if not (m["condition"] < MAX_CONDITION) or (m["vw"] <= 0).any():
        return f"singularity: cond(J) = {float(m['condition']):.1f} at alpha = {np.round(a, 3).tolist()} rad"
    return None
