"""The Gymnasium environment: the simulated device and its servo loop, the operator's hand and a task.

``DeltaHapticEnv`` composes its parts, as panda-gym composes a robot and a task, and holds only the
Gymnasium glue:

- the device (``DeltaSim``) and its 1 kHz servo loop (``ServoLoop``: encoders, estimates, FK, F_des,
  the static compensator, the residual), in ``delta_gym.device``;
- the operator's hand (``OperatorHand``) and the task that draws each episode's start, intended
  motion and virtual world, in ``delta_gym.operator``;
- the observation layout (``observation.py``), reward and termination (``reward.py``), domain
  randomisation (``randomization.py``) and rendering (``rendering.py``), beside this module.

One env step is one control step: the action, a residual joint torque in [-1, 1]^3 times
``residual_limit_nm``, is held over ``physics_hz / control_hz`` servo ticks; each tick the hand
pulls the handle towards its intended motion and the servo loop steps the device. The force the
hand feels is what the reward scores.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from delta_gym.device.description import DEFAULT_MECHANISM
from delta_gym.device.drive import DriveParams
from delta_gym.device.servo import ACCEL_CUTOFF_HZ, VELOCITY_CUTOFF_HZ, ResidualLaw, ServoLoop
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.envs.observation import ObservationLayout
from delta_gym.envs.randomization import randomize_dynamics
from delta_gym.envs.rendering import EpisodeRenderer
from delta_gym.envs.reward import Reward, workspace_failure
from delta_gym.errors import DeltaInputError, SimulationError
from delta_gym.model.kinematics import inverse_kinematics
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import make_compensator
from delta_gym.operator.hand import DEFAULT_ARM, ArmParams, OperatorHand
from delta_gym.operator.tasks import TASKS, Task
from delta_gym.operator.world import VirtualWall


class DeltaHapticEnv(gym.Env):
    """Residual gravity/transparency compensation on the simulated delta (see the module docstring).

    Args:
        task: "free", "hold", "wall" or a Task instance.
        compensator: the static base, "analytic" (the paper's eq. 19), "none", "calibrated", "exact".
        physics_hz, control_hz: physics (servo) and control rates; physics_hz must be a multiple of
            control_hz. The compensator and F_des run at physics rate; the residual changes at control
            rate (default 100 Hz: ten times the bandwidth of voluntary arm motion, and 400-step
            episodes an off-policy learner can assign credit over).
        episode_s: length of the operator motion drawn per episode (the registered time limit).
        residual_limit_nm: torque of a full-scale action (N m at each disk).
        force_scale_n, action_penalty, failure_penalty, max_step_cost: the reward (``reward.Reward``).
        randomize: draw masses, friction and drive parameters per episode (``RANDOMIZATION``).
        force_sensor: add the measured hand force to the observation.
        operator: False releases the handle (no hand force): for drift measurements.
        velocity_cutoff_hz, accel_cutoff_hz: the servo loop's estimators.
        params, drive, arm, solver: the device's geometry, its drive, the operator's arm, the solver.
        mechanism: the device's spanning tree, "reduced" (default) or "full" (``DeltaSim``).
        calibration: calibration file of ``compensator="calibrated"`` (default: the shipped one).
        task_kwargs: keyword arguments of the named task.
        residual_law: a 1 kHz residual law run in the servo loop (``delta_gym.device.servo.ResidualLaw``).
        render_mode, render_size: "rgb_array" (tiny renderer) or "human" (PyBullet's GUI).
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
        velocity_cutoff_hz: float = VELOCITY_CUTOFF_HZ,
        accel_cutoff_hz: float = ACCEL_CUTOFF_HZ,
        params: DeltaParams = DEFAULT_PARAMS,
        drive: DriveParams | None = None,
        arm: ArmParams = DEFAULT_ARM,
        solver: SolverSettings | None = None,
        mechanism: str = DEFAULT_MECHANISM,
        calibration: str | None = None,
        task_kwargs: dict | None = None,
        residual_law: ResidualLaw | None = None,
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
        self.reward = Reward(float(force_scale_n), float(action_penalty), float(failure_penalty), float(max_step_cost))
        self.randomize = bool(randomize)
        self.force_sensor = bool(force_sensor)
        self.operator = bool(operator)
        self.nominal_drive = drive if drive is not None else DriveParams()
        self.task = task if isinstance(task, Task) else TASKS[task](params, **(task_kwargs or {}))
        self.compensator_name = compensator if isinstance(compensator, str) else "custom"
        self.sim = DeltaSim(
            params, self.nominal_drive, physics_hz, gui=render_mode == "human", solver=solver, mechanism=mechanism
        )
        self.servo = ServoLoop(
            self.sim,
            make_compensator(compensator, params, calibration),
            velocity_cutoff_hz,
            accel_cutoff_hz,
            residual_law,
        )
        self.hand = OperatorHand(arm)
        self.layout = ObservationLayout(self.nominal_drive.joint_torque_limit_nm, self.force_sensor)
        self.observation_space = spaces.Box(-self.layout.bound, self.layout.bound, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.render_size = render_size
        self.renderer = EpisodeRenderer(self.sim, render_size)
        self._episode = None
        self._world_active = False
        self._last_action = np.zeros(3)
        self._hand_force = np.zeros(3)
        self._dynamics: dict[str, float] = {}

    @property
    def compensator(self):
        """The servo loop's static compensator (a ``GravityCompensator``)."""
        return self.servo.compensator

    # -- pickling: a physics client cannot be pickled, so rebuild from the constructor's arguments
    def __getstate__(self) -> dict:
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["init_kwargs"])

    def _observation(self) -> np.ndarray:
        return self.layout.build(self.servo.state, self._last_action, self._hand_force)

    # -- gym API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        if self.randomize:
            self._dynamics = randomize_dynamics(self.sim, self.nominal_drive, rng)
        episode = self.task.sample(rng, self.episode_s)
        self._episode = episode
        self._world_active = isinstance(episode.world, VirtualWall)
        self.sim.reset(inverse_kinematics(episode.start_m, self.params))
        self.hand.reset(episode.motion, position_m=self.sim.handle_pos_m)
        self._last_action = np.zeros(3)
        self._hand_force = np.zeros(3)
        self.servo.reset(episode.world if self._world_active else None)
        info = {"start_m": episode.start_m.copy(), "task": self.task.name, "compensator": self.compensator_name}
        if self.randomize:
            info["dynamics"] = dict(self._dynamics)
        return self._observation(), info

    def step(self, action):
        if self._episode is None:
            raise DeltaInputError("call reset() before step()")
        v = np.asarray(action, dtype=float).reshape(-1).tolist()
        if len(v) != 3 or (v[0] - v[0]) + (v[1] - v[1]) + (v[2] - v[2]) != 0.0:  # NaN or inf
            raise DeltaInputError(f"action must be 3 finite values, got {action!r}")
        v = [-1.0 if x < -1.0 else (1.0 if x > 1.0 else x) for x in v]
        a = np.array(v)
        lim = self.residual_limit_nm
        sim, hand, servo, dt = self.sim, self.hand, self.servo, self.dt_s
        servo.set_residual((lim * v[0], lim * v[1], lim * v[2]))
        state = servo.state
        operator, world_active = self.operator, self._world_active
        err_sq = contact_sq = peak = 0.0
        contact_steps = 0
        saturated = False
        failure = None
        f_hand = (0.0, 0.0, 0.0)
        try:
            # The 1 kHz loop on plain floats: hand, servo tick (device step included), force error.
            for _ in range(self.n_substeps):
                fd = servo.f_des_floats
                if operator:
                    f_hand = hand.step_floats(dt, sim.handle_pos_floats, sim.handle_vel_floats)
                    sim.apply_handle_force_floats(f_hand[0], f_hand[1], f_hand[2])
                servo.tick()
                if sim.any_saturated:
                    saturated = True
                e0, e1, e2 = -f_hand[0] - fd[0], -f_hand[1] - fd[1], -f_hand[2] - fd[2]
                e2 = e0 * e0 + e1 * e1 + e2 * e2
                err_sq += e2
                if world_active and (fd[0] != 0.0 or fd[1] != 0.0 or fd[2] != 0.0):
                    contact_sq += e2
                    contact_steps += 1
                if e2 > peak:
                    peak = e2
        except SimulationError as exc:
            failure = f"simulation: {exc}"
        self._hand_force = np.array(f_hand)
        f_felt = -self._hand_force
        self._last_action = a
        mean_sq = err_sq / self.n_substeps
        if failure is None:
            failure = workspace_failure(sim.alpha_floats, self.params)
        terminated = failure is not None
        reward = self.reward.step(mean_sq, a, terminated)
        blown_up = failure is not None and failure.startswith("simulation")
        obs = self.layout.zeros() if blown_up else self._observation()
        f_des = state.f_des_n
        info = {
            "felt_force_n": f_felt,
            "f_des_n": f_des,
            "force_error_n": f_felt - f_des,
            "force_error_rms_n": math.sqrt(mean_sq),
            "force_error_peak_n": math.sqrt(peak),
            "compensator_torque_nm": state.compensator_torque_nm,
            "residual_torque_nm": state.residual_torque_nm,
            "total_torque_nm": state.command_torque_nm,
            "torque_limit_hit": saturated,
            "handle_pos_m": sim.handle_pos_m,
            "handle_vel_mps": sim.handle_vel_mps,
            "intended_pos_m": hand.intended_position_m,
            "in_contact": bool(world_active and self._episode.world.in_contact(state.handle_pos_m)),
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

    # -- rendering ----------------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        wall = float(self._episode.world.point_m[2]) if self._world_active else None
        self.renderer.update(self.hand.position_m, wall)
        if self.render_mode == "human":
            return None
        return self.renderer.frame()

    def close(self) -> None:
        if getattr(self, "sim", None) is not None:
            self.sim.close()
