"""Privileged learning: a Dict observation with what the device knows and what only the simulator knows.

``PrivilegedObservation`` wraps a ``DeltaHapticEnv`` (built with ``observer=True`` and
``force_sensor=False`` for a sensorless learner) and returns ``{"device": ..., "privileged": ...}``:

- ``"device"``: the env's own observation, unchanged (``envs.observation.ObservationLayout``): what a
  device's controller can compute from its encoders, its commands and the virtual force sensor. A
  deployed actor reads only this key; ``control.residual.ResidualPolicyController`` feeds it the flat
  observation of an unwrapped env.
- ``"privileged"``: what the simulator knows and a device does not (``PRIVILEGED_FIELDS``, SI units,
  each 3-vector stored times its scale and clipped to +-bound like the device fields). An asymmetric
  critic (``training.asymmetric``) reads it beside the device key.

The wrapper reads only public state: the step's ``info`` (the felt force), the simulator's true joint
and handle velocities, the operator hand's intended motion and arm, and the servo loop's rendered
force. It keeps no physics client of its own, so it pickles with its env (``SubprocVecEnv``), and
``VecNormalize`` normalises both keys.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from delta_gym.envs.observation import ObsField

__all__ = ["DEVICE_KEY", "PRIVILEGED_FIELDS", "PRIVILEGED_KEY", "PrivilegedObservation"]

DEVICE_KEY = "device"
PRIVILEGED_KEY = "privileged"

#: The privileged part, in order: each a 3-vector (value * scale is stored, clipped to +-bound).
PRIVILEGED_FIELDS: tuple[ObsField, ...] = (
    ObsField("hand_force_n", 100.0, "N", "true force of the hand on the handle, last physics step (0 once released)"),
    ObsField("alpha_dot_true_radps", 50.0, "rad/s", "true joint speeds (the simulator's, not the estimate)"),
    ObsField("handle_vel_true_mps", 10.0, "m/s", "true handle velocity"),
    ObsField(
        "handle_acc_true_mps2",
        100.0,
        "m/s^2",
        "true handle acceleration, the difference of true velocities over one control step, stored x0.1",
        0.1,
    ),
    ObsField("target_offset_m", 1.0, "m", "the operator's intended position minus the true handle position", 1.0),
    ObsField("target_vel_mps", 10.0, "m/s", "the operator's intended velocity"),
    ObsField("world_force_n", 100.0, "N", "the force the virtual world renders (F_des, at the servo)"),
    ObsField(
        "operator",
        100.0,
        "",
        "1 while the hand holds the handle (0 released); arm mass (kg); grip stiffness (kN/m)",
    ),
)


class PrivilegedObservation(gym.ObservationWrapper):
    """``{"device": env observation, "privileged": simulator-only state}`` (module docstring).

    Args:
        env: a ``DeltaHapticEnv`` (possibly under other wrappers that keep its Box observation).
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        if not isinstance(env.observation_space, spaces.Box):
            raise TypeError(f"PrivilegedObservation wraps a Box observation, got {env.observation_space}")
        self.fields = PRIVILEGED_FIELDS
        bound = np.asarray([f.bound for f in self.fields for _ in range(3)], dtype=np.float32)
        self._bound = bound
        self.slices = {f.name: slice(3 * k, 3 * k + 3) for k, f in enumerate(self.fields)}
        self.observation_space = spaces.Dict(
            {
                DEVICE_KEY: env.observation_space,
                PRIVILEGED_KEY: spaces.Box(-bound, bound, dtype=np.float32),
            }
        )
        self._hand_force = np.zeros(3)
        self._holding = True
        self._prev_vel: np.ndarray | None = None

    # -- the privileged vector -------------------------------------------------------------------
    def _privileged(self) -> np.ndarray:
        base = self.env.unwrapped
        sim, hand = base.sim, base.hand
        vel = np.asarray(sim.handle_vel_mps, dtype=float)
        ctrl_dt = 1.0 / float(base.control_hz)
        acc = np.zeros(3) if self._prev_vel is None else (vel - self._prev_vel) / ctrl_dt
        self._prev_vel = vel
        try:
            pos_i, vel_i, _ = hand.intended
        except Exception:  # noqa: BLE001 - no motion yet (before the first reset)
            pos_i, vel_i = np.asarray(sim.handle_pos_m), np.zeros(3)
        arm = hand.params
        values = {
            "hand_force_n": self._hand_force,
            "alpha_dot_true_radps": np.asarray(sim.alpha_dot_radps, dtype=float),
            "handle_vel_true_mps": vel,
            "handle_acc_true_mps2": acc,
            "target_offset_m": np.asarray(pos_i, dtype=float) - np.asarray(sim.handle_pos_m, dtype=float),
            "target_vel_mps": np.asarray(vel_i, dtype=float),
            "world_force_n": np.asarray(base.servo.state.f_des_n, dtype=float),
            "operator": np.array([float(self._holding), float(arm.mass_kg), 1e-3 * float(arm.grip_stiffness_npm)]),
        }
        out = np.concatenate([values[f.name] * f.scale for f in self.fields]).astype(np.float32)
        out = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(out, -self._bound, self._bound)

    def decode(self, privileged: np.ndarray) -> dict[str, np.ndarray]:
        """Each privileged field of one vector (or a batch) by name, in its SI unit."""
        p = np.asarray(privileged, dtype=float)
        return {f.name: p[..., self.slices[f.name]] / f.scale for f in self.fields}

    def observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {DEVICE_KEY: np.asarray(observation, dtype=np.float32), PRIVILEGED_KEY: self._privileged()}

    # -- gym API ---------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._hand_force = np.zeros(3)
        self._holding = bool(self.env.unwrapped.operator)
        self._prev_vel = None
        return self.observation(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._hand_force = -np.asarray(info.get("felt_force_n", np.zeros(3)), dtype=float)
        self._holding = bool(self.env.unwrapped.operator) and not bool(info.get("released", False))
        return self.observation(obs), reward, terminated, truncated, info
