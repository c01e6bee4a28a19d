"""Gymnasium environments: the simulated device, the operator's hand and a virtual world.

Every physics step (1 kHz by default, the haptic servo loop) the device's controller reads the
encoders, estimates velocities, evaluates the virtual world's F_des at the estimated handle state
and commands T = compensator(alpha, F_des) + residual, the residual being the agent's last action
held over the control period. The hand (``OperatorHand``) pulls the handle towards its intended
motion through a compliant grip; the force it feels is what the reward scores.

Observation (float32, 24 values; 27 with ``force_sensor=True``), all a real device's controller can
know: encoder angles (rad, 3), their velocity estimate (rad/s, 3) and acceleration estimate (rad/s^2,
3, scaled by 0.01 to the order of the other entries), handle position from the FK of the encoder
angles (m, 3), its velocity estimate (m/s, 3), the compensator's torque (N m, 3), F_des (N, 3), the
last action (3); with ``force_sensor`` also the measured hand force on the handle (N, 3). Velocities
are backward differences through a 50 Hz first-order low-pass, the acceleration the same of the
velocity estimate through a 20 Hz one: the encoders' 0.26 mrad counts make raw differences useless.

Action: the residual joint torque in [-1, 1]^3, scaled by ``residual_limit_nm`` (default 0.5 N m).

Reward per control step: -mean over its physics steps of ||F_felt - F_des||^2 / force_scale_n^2,
capped at ``max_step_cost`` (10), minus ``action_penalty * ||a||^2``; F_felt is the force the handle
applies to the hand. A failed step (workspace left, singularity, simulation error) terminates the
episode with ``failure_penalty`` (100). The cap and the penalty make ending an episode never pay: with
an uncapped cost and a penalty of 10, a policy whose steps cost more than 1 gained by crashing at
gamma = 0.9 (a first SAC run learned exactly that); now the penalty is at least the largest
discounted cost of going on, max_step_cost / (1 - 0.9).
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from delta_gym.controllers import make_compensator
from delta_gym.drive import DriveParams
from delta_gym.errors import DeltaInputError, SimulationError
from delta_gym.kinematics import fk_components, inverse_kinematics, singularity_measures
from delta_gym.operator import DEFAULT_ARM, ArmParams, OperatorHand
from delta_gym.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.sim import DeltaSim, SolverSettings
from delta_gym.tasks import FreeSpaceTask, HoldTask, Task, WallTask
from delta_gym.world import VirtualWall

#: Travel beyond the joint limits that ends an episode (rad).
OVERTRAVEL_RAD = math.radians(5.0)
#: Condition number of J that ends an episode (the usable workspace stays below 4.5).
MAX_CONDITION = 10.0
#: Where the hand is drawn relative to the point it holds (the end of the handle), m.
HAND_VISUAL_OFFSET_M = np.array([0.08, 0.0, 0.0])
#: Scale of the acceleration estimate in the observation.
ACCEL_OBS_SCALE = 0.01

TASKS: dict[str, type[Task]] = {"free": FreeSpaceTask, "hold": HoldTask, "wall": WallTask}

#: Domain randomisation ranges, as (low, high) multipliers of the nominal value, drawn uniformly per
#: episode from the env's generator.
RANDOMIZATION = {
    "disk_mass_scale": (0.85, 1.15),
    "bar_mass_scale": (0.85, 1.15),
    "platform_mass_scale": (0.85, 1.15),
    "motor_coulomb_nm": (0.5, 1.5),
    "bearing_coulomb_nm": (0.5, 1.5),
    "motor_viscous_nms": (0.5, 1.5),
    "bearing_viscous_nms": (0.5, 1.5),
    "rotor_inertia_kgm2": (0.8, 1.2),
    "motor_torque_limit_nm": (0.9, 1.1),
}


class VelocityEstimator:
    """Backward difference of a quantised signal through a first-order low-pass (cutoff in Hz)."""

    def __init__(self, dt_s: float, cutoff_hz: float) -> None:
        self.dt_s = dt_s
        self.gain = 1.0 - math.exp(-2 * math.pi * cutoff_hz * dt_s)
        self.prev = np.zeros(3)
        self.value = np.zeros(3)

    def reset(self, x: np.ndarray) -> None:
        self.prev = np.array(x, dtype=float)
        self.value = np.zeros(3)

    def update(self, x: np.ndarray) -> np.ndarray:
        raw = (x - self.prev) / self.dt_s
        self.prev = x
        self.value = self.value + self.gain * (raw - self.value)
        return self.value


class DeltaHapticEnv(gym.Env):
    """Residual gravity/transparency compensation on the simulated delta (see the module docstring).

    Args:
        task: "free", "hold", "wall" or a Task instance.
        compensator: the static base, "analytic" (the paper's eq. 19), "none", "calibrated", "exact".
        physics_hz, control_hz: physics and control rates; physics_hz must be a multiple of
            control_hz. The compensator and F_des run at physics rate (the servo loop); the residual
            changes at control rate (default 100 Hz: ten times the bandwidth of voluntary arm
            motion, and 400-step episodes an off-policy learner can assign credit over).
        episode_s: length of the operator motion drawn per episode (the registered time limit).
        residual_limit_nm: torque of a full-scale action (N m at each disk).
        randomize: draw masses, friction and drive parameters per episode (RANDOMIZATION).
        force_sensor: add the measured hand force to the observation.
        operator: False releases the handle (no hand force): for drift measurements.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}

    def __init__(
        self,
        task: str | Task = "free",
        compensator: str = "analytic",
        physics_hz: float = 1000.0,
        control_hz: float = 100.0,
        episode_s: float = 4.0,
        residual_limit_nm: float = 0.5,
        force_scale_n: float = 1.0,
        action_penalty: float = 0.01,
        failure_penalty: float = 100.0,
        max_step_cost: float = 10.0,
        randomize: bool = False,
        force_sensor: bool = False,
        operator: bool = True,
        velocity_cutoff_hz: float = 50.0,
        accel_cutoff_hz: float = 20.0,
        params: DeltaParams = DEFAULT_PARAMS,
        drive: DriveParams | None = None,
        arm: ArmParams = DEFAULT_ARM,
        solver: SolverSettings | None = None,
        calibration: str | None = None,
        task_kwargs: dict | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (320, 240),
    ) -> None:
        self._init_kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        super().__init__()
        rates_ok = all(isinstance(v, int | float) and math.isfinite(v) and v > 0 for v in (physics_hz, control_hz))
        ratio = physics_hz / control_hz if rates_ok else 0.0
        if not (rates_ok and abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1):
            raise DeltaInputError(f"physics_hz ({physics_hz}) must be a positive multiple of control_hz ({control_hz})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise DeltaInputError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        if render_mode == "human" and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
            # pybullet.connect(GUI) without an X server exits the interpreter: refuse instead.
            raise DeltaInputError("render_mode='human' needs a display (DISPLAY is unset); use 'rgb_array'")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(control_hz))}
        self.params = params
        self.physics_hz, self.control_hz = float(physics_hz), float(control_hz)
        self.n_substeps = int(round(ratio))
        self.dt_s = 1.0 / physics_hz
        self.episode_s = float(episode_s)
        self.residual_limit_nm = float(residual_limit_nm)
        self.force_scale_n = float(force_scale_n)
        self.action_penalty = float(action_penalty)
        self.failure_penalty = float(failure_penalty)
        self.max_step_cost = float(max_step_cost)
        self.randomize = bool(randomize)
        self.force_sensor = bool(force_sensor)
        self.operator = bool(operator)
        self.nominal_drive = drive if drive is not None else DriveParams()
        self.task = task if isinstance(task, Task) else TASKS[task](params, **(task_kwargs or {}))
        self.compensator_name = compensator if isinstance(compensator, str) else "custom"
        self.compensator = make_compensator(compensator, params, calibration)
        self.sim = DeltaSim(params, self.nominal_drive, physics_hz, gui=render_mode == "human", solver=solver)
        self.hand = OperatorHand(arm)
        self.alpha_filter = VelocityEstimator(self.dt_s, velocity_cutoff_hz)
        self.pos_filter = VelocityEstimator(self.dt_s, velocity_cutoff_hz)
        self.accel_filter = VelocityEstimator(self.dt_s, accel_cutoff_hz)
        self.render_size = render_size
        n_obs = 27 if self.force_sensor else 24
        bound = self._observation_bounds()
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float32)
        self._obs_bound = bound
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._visuals: dict[str, int] = {}
        self._episode = None
        self._last_action = np.zeros(3)
        self._zero_obs = np.zeros(n_obs, dtype=np.float32)

    # -- pickling: a physics client cannot be pickled, so rebuild from the constructor's arguments
    def __getstate__(self) -> dict:
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["init_kwargs"])

    # -- sensing ------------------------------------------------------------------------------
    def _encoder_fk(self, a: np.ndarray) -> np.ndarray:
        """Handle position (m) from encoder angles: the scalar closed-form FK (a few microseconds)."""
        ca = [math.cos(a[0]), math.cos(a[1]), math.cos(a[2])]
        sa = [math.sin(a[0]), math.sin(a[1]), math.sin(a[2])]
        (x, y, z), _, _ = fk_components(ca, sa, self.params, math)
        return np.array([x, y, z])

    def _sense(self) -> None:
        """Encoder angles, velocity estimates, handle estimate from the FK, F_des, base torque."""
        a = self.sim.encoder_alpha_rad()
        pos = self._encoder_fk(a)
        self._alpha_enc = a
        self._alpha_dot_est = self.alpha_filter.update(a)
        self._alpha_ddot_est = self.accel_filter.update(self._alpha_dot_est)
        self._pos_est = pos
        self._vel_est = self.pos_filter.update(pos)
        self._f_des = self._world.force(pos, self._vel_est) if self._world_active else np.zeros(3)
        self._tau_base = self.compensator.torque(a, self._f_des)

    def _observation_bounds(self) -> np.ndarray:
        """Symmetric physical bounds of each observation entry; observations are clipped into them."""
        torque = self.nominal_drive.joint_torque_limit_nm * 2.0
        parts = [
            [math.pi] * 3,  # joint angles, rad
            [50.0] * 3,  # joint speeds, rad/s
            [100.0] * 3,  # 0.01 x joint accelerations, rad/s^2
            [1.0] * 3,  # handle position, m
            [10.0] * 3,  # handle speed, m/s
            [torque] * 3,  # compensator torque, N m
            [100.0] * 3,  # F_des, N
            [1.0] * 3,  # last action
        ]
        if self.force_sensor:
            parts.append([100.0] * 3)  # hand force, N
        return np.asarray(sum(parts, []), dtype=np.float32)

    def _observation(self) -> np.ndarray:
        parts = [
            self._alpha_enc,
            self._alpha_dot_est,
            ACCEL_OBS_SCALE * self._alpha_ddot_est,
            self._pos_est,
            self._vel_est,
            self._tau_base,
            self._f_des,
            self._last_action,
        ]
        if self.force_sensor:
            parts.append(self._hand_force)
        obs = np.concatenate(parts).astype(np.float32)
        return np.clip(obs, -self._obs_bound, self._obs_bound)

    # -- gym API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        if self.randomize:
            self._draw_dynamics(rng)
        episode = self.task.sample(rng, self.episode_s)
        self._episode = episode
        self._world = episode.world
        self._world_active = isinstance(episode.world, VirtualWall)
        alpha0 = inverse_kinematics(episode.start_m, self.params)
        self.sim.reset(alpha0)
        self.hand.reset(episode.motion, position_m=self.sim.handle_pos_m)
        self.accel_filter.reset(np.zeros(3))
        self._last_action = np.zeros(3)
        self._hand_force = np.zeros(3)
        a = self.sim.encoder_alpha_rad()
        self.alpha_filter.reset(a)
        self.pos_filter.reset(self._encoder_fk(a))
        self._sense()
        info = {"start_m": episode.start_m.copy(), "task": self.task.name, "compensator": self.compensator_name}
        if self.randomize:
            info["dynamics"] = dict(self._dynamics)
        return self._observation(), info

    def _draw_dynamics(self, rng: np.random.Generator) -> None:
        draws = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in RANDOMIZATION.items()}
        d = self.nominal_drive
        drive = d.replace(**{k: getattr(d, k) * draws[k] for k in draws if hasattr(d, k)})
        self.sim.set_dynamics(drive, draws["disk_mass_scale"], draws["bar_mass_scale"], draws["platform_mass_scale"])
        self._dynamics = draws

    def step(self, action):
        if self._episode is None:
            raise DeltaInputError("call reset() before step()")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (3,) or not np.isfinite(a).all():
            raise DeltaInputError(f"action must be 3 finite values, got {action!r}")
        a = np.clip(a, -1.0, 1.0)
        residual = self.residual_limit_nm * a
        sim, hand, dt = self.sim, self.hand, self.dt_s
        err_sq = 0.0
        contact_sq = 0.0
        contact_steps = 0
        peak = 0.0
        saturated = False
        failure = None
        f_felt = np.zeros(3)
        try:
            for _ in range(self.n_substeps):
                tau = self._tau_base + residual
                f_hand = hand.step(dt, sim.handle_pos_m, sim.handle_vel_mps) if self.operator else np.zeros(3)
                if self.operator:
                    sim.apply_handle_force(f_hand)
                sim.step_fast(tau)
                saturated |= bool(sim.saturated.any())
                f_felt = -f_hand
                e = f_felt - self._f_des
                e2 = float(e @ e)
                err_sq += e2
                if self._world_active and self._f_des.any():
                    contact_sq += e2
                    contact_steps += 1
                peak = max(peak, e2)
                self._hand_force = f_hand
                self._sense()
        except SimulationError as exc:
            failure = f"simulation: {exc}"
        self._last_action = a
        mean_sq = err_sq / self.n_substeps
        reward = -min(mean_sq / self.force_scale_n**2, self.max_step_cost) - self.action_penalty * float(a @ a)
        if failure is None:
            failure = self._workspace_failure()
        terminated = failure is not None
        if terminated:
            reward -= self.failure_penalty
        obs = self._observation() if failure is None or not failure.startswith("simulation") else self._zero_obs
        info = {
            "felt_force_n": f_felt,
            "f_des_n": self._f_des.copy(),
            "force_error_n": f_felt - self._f_des,
            "force_error_rms_n": math.sqrt(mean_sq),
            "force_error_peak_n": math.sqrt(peak),
            "compensator_torque_nm": self._tau_base.copy(),
            "residual_torque_nm": residual,
            "total_torque_nm": self._tau_base + residual,
            "torque_limit_hit": saturated,
            "handle_pos_m": sim.handle_pos_m.copy(),
            "handle_vel_mps": sim.handle_vel_mps.copy(),
            "intended_pos_m": hand.intended[0],
            "in_contact": bool(self._world_active and self._world.in_contact(self._pos_est)),
            "contact_error_sq_sum": contact_sq,
            "contact_steps": contact_steps,
            "time_s": sim.time_s,
        }
        # Torques and F_des in info are the controller's current command (from the encoder reading
        # after this step), as in the observation; the felt force is the last physics step's.
        if failure is not None:
            info["failure"] = failure
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, False, info

    def _workspace_failure(self) -> str | None:
        """Why the true device state ends the episode, or None: joints beyond their limits by more
        than OVERTRAVEL_RAD (the operator overshot a target near the edge), or a pose near a
        singularity (J's condition number above MAX_CONDITION, or off the working branch)."""
        a = self.sim.alpha_rad
        p = self.params
        if (a < p.alpha_min_rad - OVERTRAVEL_RAD).any() or (a > p.alpha_max_rad + OVERTRAVEL_RAD).any():
            return f"workspace: joint angles {np.round(np.rad2deg(a), 1).tolist()} deg beyond the joint limits"
        m = singularity_measures(a, p)
        if not (m["condition"] < MAX_CONDITION) or (m["vw"] <= 0).any():
            return f"singularity: cond(J) = {float(m['condition']):.1f} at alpha = {np.round(a, 3).tolist()} rad"
        return None

    # -- rendering ----------------------------------------------------------------------------------
    def _ensure_visuals(self) -> None:
        import pybullet as pb

        cid = self.sim.client_id
        if "hand" not in self._visuals:
            shape = pb.createVisualShape(
                pb.GEOM_SPHERE, radius=0.025, rgbaColor=[0.95, 0.75, 0.6, 1.0], physicsClientId=cid
            )
            self._visuals["hand"] = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
        if self._world_active and "wall" not in self._visuals:
            shape = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=[0.06, 0.08, 0.001], rgbaColor=[0.4, 0.6, 0.9, 0.6], physicsClientId=cid
            )
            self._visuals["wall"] = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
        if "wall" in self._visuals:
            z = float(self._world.point_m[2]) if self._world_active else -10.0
            x, y = (float(v) for v in self.sim.handle_pos_m[:2])
            pb.resetBasePositionAndOrientation(self._visuals["wall"], [x, y, z], [0, 0, 0, 1], physicsClientId=cid)
        # The hand grasps the end of the handle, HAND_VISUAL_OFFSET_M in front of the point P it drives.
        pb.resetBasePositionAndOrientation(
            self._visuals["hand"],
            (self.hand.position_m + HAND_VISUAL_OFFSET_M).tolist(),
            [0, 0, 0, 1],
            physicsClientId=cid,
        )

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        import pybullet as pb

        self._ensure_visuals()
        cid = self.sim.client_id
        if self.render_mode == "human":
            return None
        w, h = self.render_size
        view = pb.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[0.12, 0, 0],
            distance=0.9,
            yaw=50,
            pitch=-25,
            roll=0,
            upAxisIndex=2,
            physicsClientId=cid,
        )
        proj = pb.computeProjectionMatrixFOV(fov=50, aspect=w / h, nearVal=0.05, farVal=3.0, physicsClientId=cid)
        img = pb.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=cid)
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[:, :, :3].copy()

    def close(self) -> None:
        if getattr(self, "sim", None) is not None:
            self.sim.close()
