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
``residual_limit_nm``, is held over ``physics_hz / control_hz`` servo ticks (``action_mode="law-gain"``: the
action schedules the gains of the 1 kHz residual law instead); each tick the hand pulls the handle
towards its intended motion and the servo loop steps the device. The force the
hand feels is what the reward scores.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from delta_gym.device.description import DEFAULT_MECHANISM
from delta_gym.device.drive import DriveParams
from delta_gym.device.force_sensor import ForceSensor, ForceSensorModel, as_force_sensor_model
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.envs.observation import ObservationLayout
from delta_gym.envs.randomization import (
    as_randomization,
    check_observer_per_device,
    identified_coulomb_scale,
    randomize_dynamics,
)
from delta_gym.envs.rendering import EpisodeRenderer, check_render_size, display_available
from delta_gym.envs.reward import Reward, workspace_failure
from delta_gym.errors import (
    ClosedError,
    DeltaInputError,
    SimulationError,
    SingularPoseError,
    UnreachablePoseError,
    as_float_array,
    check_choice,
    check_nonnegative,
    check_number,
    check_positive,
)
from delta_gym.firmware.dither import Dither, as_dither
from delta_gym.firmware.dynamics_law import make_residual_law
from delta_gym.firmware.force_feedback import check_action_mode, law_gain_scales
from delta_gym.firmware.gate import ContactGate, HandGate, OscillationGate, as_gate, as_hand_gate, as_oscillation_gate
from delta_gym.firmware.observer import MAX_FRICTION_SCALE, identified_observer
from delta_gym.firmware.safety import SoftBoundary, as_boundary
from delta_gym.firmware.servo import ACCEL_CUTOFF_HZ, VELOCITY_CUTOFF_HZ, ResidualLaw, ServoLoop
from delta_gym.model.config import as_config, as_kwargs
from delta_gym.model.kinematics import inverse_kinematics
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import make_compensator
from delta_gym.operator.hand import DEFAULT_ARM, ArmParams, OperatorHand
from delta_gym.operator.tasks import TASKS, Episode, Task
from delta_gym.operator.world import VirtualWall

_ZERO3 = (0.0, 0.0, 0.0)

#: Longest episode (s): the task draws the whole motion at reset, a few segments per second.
MAX_EPISODE_S = 3600.0


class DeltaHapticEnv(gym.Env):
    """Residual gravity/transparency compensation on the simulated delta (see the module docstring).

    Args:
        task: "free", "hold", "wall" or a Task instance.
        compensator: the static base, "analytic" (the paper's eq. 19), "none", "calibrated", "exact".
        physics_hz, control_hz: physics (servo) and control rates; physics_hz must be a multiple of
            control_hz. The compensator and F_des run at physics rate; the residual changes at control
            rate (default 100 Hz: ten times the bandwidth of voluntary arm motion, and 400-step
            episodes an off-policy learner can assign credit over).
        episode_s: length of the operator motion drawn per episode; the env truncates itself after
            ``max_episode_steps = round(episode_s * control_hz)`` steps (the ids register no fixed limit).
        residual_limit_nm: torque of a full-scale action (N m at each disk).
        force_scale_n, action_penalty, failure_penalty, max_step_cost, release_speed_scale_mps: the
            reward (``reward.Reward``).
        randomize: draw masses, friction and drive parameters per episode: True for every range of
            ``RANDOMIZATION``, or a dict of some of its ranges (``randomization.as_randomization``).
        force_sensor: add the measured hand force to the observation.
        force_sensor_model: what that sensor reads of the true force (``device.force_sensor``): None or
            "exact" (the true force), "nano17" (an ATI Nano17's noise, offset, bandwidth and resolution),
            or a ``ForceSensorModel`` or a dict of its fields. The hand gate reads it too.
        observer: run the virtual force sensor (``firmware.observer.ForceObserver``: encoders, commands,
            M(alpha), the compensator's gravity model, the identified friction) in the servo loop and
            add its estimate of the hand force to the observation.
        observer_friction_scale: the share of the identified friction the virtual force sensor's model
            assumes (1: all of it). A model with more friction than the device has reads the excess as a
            hand pushing along the motion, which observer feedback follows: under 1 is a margin for a
            device whose friction falls.
        observer_per_device: the virtual force sensor's Coulomb friction follows each device
            ``randomize`` draws (``identified_coulomb_scale``, times ``observer_friction_scale``), as if
            identified on it; on the nominal device it changes nothing. Needs ``observer=True``.
        observe_friction: add that model's friction to the observation (``ServoState.friction_model``),
            so that a policy can tell devices apart by their identified friction. Needs ``observer=True``.
        operator: False releases the handle (no hand force): for drift measurements. A task's episode
            may also let go mid-episode (``Episode.release_s``) and bring its own operator
            (``Episode.arm``); after a release the step's cost is the handle's speed instead of the
            force error (``reward.Reward.release_speed_scale_mps``).
        velocity_cutoff_hz, accel_cutoff_hz: the servo loop's estimators.
        params, drive, arm, solver: the device's geometry, its drive, the operator's arm, the solver;
            ``params``, ``drive`` and ``arm`` also as a dict of fields or a JSON/YAML file path.
        mechanism: the device's spanning tree, "reduced" (default) or "full" (``DeltaSim``).
        calibration: calibration file of ``compensator="calibrated"`` (default: the shipped one).
        task_kwargs: keyword arguments of the named task (a dict or a JSON/YAML file path).
        residual_law: a 1 kHz residual law run in the servo loop (``delta_gym.firmware.servo.ResidualLaw``),
            or its name (``firmware.dynamics_law.RESIDUAL_LAWS``: "identified", or "fitted": the shipped
            fitted law, which expects ``observer=True``).
        action_mode: what the action is (``firmware.force_feedback.ACTION_MODES``): "torque" (default),
            the residual torque; "law-gain", the scales of the residual law's gain along x, y and z
            (``law_gain_scales``: 0 at -1, 1 at 0, 2.5 at +1), held over the control step; the law must have a
            ``schedule`` (``ForceFeedbackLaw``).
        contact_gate: scale the residual (action and law) down near virtual surfaces and to zero in
            contact (``firmware.gate.ContactGate``: True for its defaults, or a dict of its fields); the
            gate's weight and the clearance join the observation (unless ``{"observe": False}``).
        soft_boundary: keep the joints off their limits (``firmware.safety.SoftBoundary``: True for its
            defaults, or a dict of its fields): a joint past the boundary's moving edge gets its
            spring-damper instead of the residual. ``info["boundary_ticks"]`` counts the servo ticks
            of the episode on which it held a joint.
        hand_gate: switch the control-rate residual off while nobody holds the handle
            (``firmware.gate.HandGate``), judged from the force sensor (``force_sensor=True``) or the
            virtual force sensor (``observer=True``; one of the two is required).
        oscillation_gate: take the control-rate residual down while the hand's force, read as the hand
            gate reads it, rings above the operator's motion (``firmware.gate.OscillationGate``: True
            for its defaults, or a dict of its fields).
        dither: add a small periodic torque per joint against static friction
            (``firmware.dither.Dither``: True for its defaults, or a dict of its fields).
        render_mode, render_size: "rgb_array" (tiny renderer) or "human" (PyBullet's GUI; without a
            display it warns and runs headless, ``render()`` then returning None).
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
        release_speed_scale_mps: float = 0.02,
        randomize: bool | Mapping[str, tuple[float, float]] = False,
        force_sensor: bool = False,
        force_sensor_model: str | dict | ForceSensorModel | None = None,
        observer: bool = False,
        observer_friction_scale: float = 1.0,
        observer_per_device: bool = False,
        observe_friction: bool = False,
        operator: bool = True,
        velocity_cutoff_hz: float = VELOCITY_CUTOFF_HZ,
        accel_cutoff_hz: float = ACCEL_CUTOFF_HZ,
        params: DeltaParams | dict | str = DEFAULT_PARAMS,
        drive: DriveParams | dict | str | None = None,
        arm: ArmParams | dict | str = DEFAULT_ARM,
        solver: SolverSettings | None = None,
        mechanism: str = DEFAULT_MECHANISM,
        calibration: str | None = None,
        task_kwargs: dict | str | None = None,
        residual_law: ResidualLaw | str | None = None,
        action_mode: str = "torque",
        contact_gate: bool | dict | ContactGate = False,
        soft_boundary: bool | dict | SoftBoundary = False,
        hand_gate: bool | dict | HandGate = False,
        oscillation_gate: bool | dict | OscillationGate = False,
        dither: bool | dict | Dither = False,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (320, 240),
    ) -> None:
        self._init_kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        super().__init__()
        physics_hz = check_positive(physics_hz, "physics_hz")
        control_hz = check_positive(control_hz, "control_hz")
        ratio = physics_hz / control_hz
        if not (abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1):
            raise DeltaInputError(f"physics_hz ({physics_hz}) must be a positive multiple of control_hz ({control_hz})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise DeltaInputError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        gui = render_mode == "human"
        if gui and not display_available():
            # pybullet.connect(GUI) without an X server exits the interpreter: run headless instead
            # (so that Gymnasium's check_env, which makes every declared render mode, passes).
            gym.logger.warn("render_mode='human' needs a display (DISPLAY is unset): running without a window")
            gui = False
        flags = (
            ("force_sensor", force_sensor),
            ("operator", operator),
            ("observer", observer),
            ("observer_per_device", observer_per_device),
            ("observe_friction", observe_friction),
        )
        for name, flag in flags:
            if not isinstance(flag, bool | np.bool_):
                raise DeltaInputError(f"{name} must be True or False, got {flag!r}")
        params = as_config(params, DeltaParams, "params")
        drive = as_config(drive, DriveParams, "drive") if drive is not None else None
        self.nominal_drive = drive if drive is not None else DriveParams()
        arm = as_config(arm, ArmParams, "arm")
        self.render_size = check_render_size(render_size)
        self.episode_s = check_number(episode_s, "episode_s", 1.0 / control_hz, MAX_EPISODE_S)
        #: Control steps per episode, after which ``step`` reports ``truncated=True``.
        self.max_episode_steps = max(1, int(round(self.episode_s * control_hz)))
        self._elapsed_steps = 0
        self.residual_limit_nm = check_nonnegative(residual_limit_nm, "residual_limit_nm")
        self.reward = Reward(force_scale_n, action_penalty, failure_penalty, max_step_cost, release_speed_scale_mps)
        self.task = _make_task(task, params, task_kwargs)
        compensator_obj = make_compensator(compensator, params, calibration)  # before any physics client
        self.randomization = as_randomization(randomize)
        friction_scale = check_number(observer_friction_scale, "observer_friction_scale", 0.0, MAX_FRICTION_SCALE)
        if observer_per_device:
            check_observer_per_device(self.randomization, self.nominal_drive, friction_scale, bool(observer))
        gate = as_gate(contact_gate)
        hand = as_hand_gate(hand_gate)
        oscillation = as_oscillation_gate(oscillation_gate)
        self.layout = ObservationLayout(  # before any physics client: it checks the observation options
            self.nominal_drive.joint_torque_limit_nm,
            bool(force_sensor),
            bool(observer),
            gate is not None and gate.observe,
            bool(observe_friction),
        )
        for name, value, why in (
            ("hand_gate", hand, "to tell a held handle"),
            ("oscillation_gate", oscillation, "to watch the hand's force"),
        ):  # both read the hand's force: the force sensor's reading or the virtual force sensor's
            if value is not None and not (force_sensor or observer):
                raise DeltaInputError(f"{name} needs force_sensor=True or observer=True {why}")
        law = make_residual_law(residual_law, params)
        for need, have, what in (
            ("needs_force_sensor", force_sensor, "force_sensor"),
            ("needs_observer", observer, "observer"),
        ):
            if getattr(law, need, False) and not have:
                raise DeltaInputError(f"the residual law {type(law).__name__} reads the {what}: it needs {what}=True")
        self.action_mode = check_action_mode(action_mode, law)
        self.render_mode = render_mode
        # This instance's modes: without a display "human" cannot open a window, so it is not offered
        # (Gymnasium's check_env makes every mode listed here).
        headless = not display_available() and render_mode != "human"
        modes = ["rgb_array"] if headless else self.metadata["render_modes"]
        self.metadata = {**self.metadata, "render_modes": list(modes), "render_fps": int(round(control_hz))}
        self.params = params
        self.physics_hz, self.control_hz = float(physics_hz), float(control_hz)
        self.n_substeps = int(round(ratio))
        self.dt_s = 1.0 / physics_hz
        self.force_sensor = bool(force_sensor)
        self.sensor = ForceSensor(as_force_sensor_model(force_sensor_model), 1.0 / physics_hz)
        self.observer = bool(observer)
        self.observer_per_device = bool(observer_per_device)
        self.operator = bool(operator)
        self.compensator_name = compensator if isinstance(compensator, str) else "custom"
        self._closed = False
        self.sim = DeltaSim(params, self.nominal_drive, physics_hz, gui=gui, solver=solver, mechanism=mechanism)
        try:
            observer_obj = (
                identified_observer(params, compensator_obj, self.sim.drive, self.sim.dt_s, friction_scale)
                if self.observer
                else None
            )
            self.servo = ServoLoop(
                self.sim,
                compensator_obj,
                velocity_cutoff_hz,
                accel_cutoff_hz,
                law,
                observer_obj,
                gate,
                as_boundary(soft_boundary),
                hand,
                oscillation,
                as_dither(dither),
            )
        except BaseException:
            self.sim.close()
            raise
        self.arm = arm
        self.hand = OperatorHand(arm)
        self.observation_space = spaces.Box(-self.layout.bound, self.layout.bound, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.renderer = EpisodeRenderer(self.sim, render_size)
        self._episode = None
        self._world_active = False
        self._last_action = np.zeros(3)
        self._hand_force = np.zeros(3)
        self._hand_reading = np.zeros(3)
        self._release_s = math.inf
        self._boundary_ticks0 = 0
        self._dynamics: dict[str, float] = {}

    @property
    def episode(self) -> Episode | None:
        """What the task drew for the current episode (None before the first reset)."""
        return self._episode

    @property
    def compensator(self):
        """The servo loop's static compensator (a ``GravityCompensator``)."""
        return self.servo.compensator

    # -- pickling: a physics client cannot be pickled, so rebuild from the constructor's arguments
    def __getstate__(self) -> dict:
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["init_kwargs"])

    @property
    def randomize(self) -> bool:
        """Whether the device is drawn per episode (``randomization`` holds the ranges)."""
        return self.randomization is not None

    def _observation(self) -> np.ndarray:
        return self.layout.build(self.servo.state, self._last_action, self._hand_reading)

    # -- gym API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._require_open()
        if seed is not None and not (isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0):
            raise DeltaInputError(f"seed must be an integer >= 0 or None, got {seed!r}")
        super().reset(seed=seed)
        rng = self.np_random
        if self.randomize:
            self._dynamics = randomize_dynamics(self.sim, self.nominal_drive, rng, self.randomization)
            if self.observer_per_device:  # refused at construction without the observer
                self.servo.observer.set_coulomb_scale(identified_coulomb_scale(self.sim.drive, self.nominal_drive))
        episode = self.task.sample(rng, self.episode_s)
        self._episode = episode
        self._world_active = isinstance(episode.world, VirtualWall)
        self.sim.reset(inverse_kinematics(episode.start_m, self.params))
        arm = episode.arm if episode.arm is not None else self.arm
        if self.hand.params != arm:
            self.hand = OperatorHand(arm)
        self.hand.reset(episode.motion, position_m=self.sim.handle_pos_m)
        self._release_s = math.inf if episode.release_s is None else float(episode.release_s)
        self._elapsed_steps = 0
        self._last_action = np.zeros(3)
        self._hand_force = np.zeros(3)
        self._hand_reading = np.zeros(3)
        self.sensor.reset(None if self.sensor.model.exact else rng)  # the exact sensor draws nothing
        self.servo.reset(episode.world if self._world_active else None)
        self._boundary_ticks0 = self.servo.boundary_ticks
        info = {"start_m": episode.start_m.copy(), "task": self.task.name, "compensator": self.compensator_name}
        if self.randomize:
            info["dynamics"] = dict(self._dynamics)
        return self._observation(), info

    def step(self, action):
        self._require_open()
        if self._episode is None:
            raise DeltaInputError("call reset() before step()")
        v = as_float_array(action, "action").reshape(-1).tolist()
        if len(v) != 3 or (v[0] - v[0]) + (v[1] - v[1]) + (v[2] - v[2]) != 0.0:  # NaN or inf
            raise DeltaInputError(f"action must be 3 finite values, got {action!r}")
        v = [-1.0 if x < -1.0 else (1.0 if x > 1.0 else x) for x in v]
        a = np.array(v)
        lim = self.residual_limit_nm
        sim, hand, servo, dt = self.sim, self.hand, self.servo, self.dt_s
        if self.action_mode == "law-gain":  # the control-rate residual stays at its reset value, zero
            servo.residual_law.schedule(law_gain_scales(v))
        else:
            servo.set_residual((lim * v[0], lim * v[1], lim * v[2]))
        state = servo.state
        operator, world_active = self.operator, self._world_active
        err_sq = contact_sq = peak = 0.0
        contact_steps = 0
        saturated = False
        failure = None
        f_hand = _ZERO3
        speed_weight = (self.reward.force_scale_n / self.reward.release_speed_scale_mps) ** 2
        release_s = self._release_s
        holding = operator
        read = self.sensor.read_floats if self.force_sensor else None
        reading = _ZERO3
        try:
            # The 1 kHz loop on plain floats: hand, servo tick (device step included), force error.
            for _ in range(self.n_substeps):
                fd = servo.f_des_floats
                holding = operator and sim.time_s < release_s
                if holding:
                    f_hand = hand.step_floats(dt, sim.handle_pos_floats, sim.handle_vel_floats)
                    sim.apply_handle_force_floats(f_hand[0], f_hand[1], f_hand[2])
                else:
                    f_hand = _ZERO3
                if read is not None:
                    reading = read(f_hand)
                    servo.set_hand_force_reading(reading)
                servo.tick()
                if sim.any_saturated:
                    saturated = True
                if holding or not operator:
                    e0, e1, e2 = -f_hand[0] - fd[0], -f_hand[1] - fd[1], -f_hand[2] - fd[2]
                    e2 = e0 * e0 + e1 * e1 + e2 * e2
                else:  # let go: a transparent device leaves the released handle where it is
                    hv = sim.handle_vel_floats
                    e2 = speed_weight * (hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2])
                err_sq += e2
                if world_active and (fd[0] != 0.0 or fd[1] != 0.0 or fd[2] != 0.0):
                    contact_sq += e2
                    contact_steps += 1
                if e2 > peak:
                    peak = e2
        except SimulationError as exc:
            failure = f"simulation: {exc}"  # the next reset() rebuilds the world
        except (UnreachablePoseError, SingularPoseError) as exc:
            failure = f"singularity: {exc}"  # the encoders read a pose the compensator cannot handle
        self._hand_force = np.array(f_hand)
        self._hand_reading = np.array(reading) if read is not None else self._hand_force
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
            "released": bool(self.operator and not holding),  # during the last physics step
        }
        # Torques and F_des in info are the controller's current command (from the encoder reading
        # after this step), as in the observation; the felt force is the last physics step's.
        if servo.soft_boundary is not None:
            info["boundary_ticks"] = servo.boundary_ticks - self._boundary_ticks0
        if failure is not None:
            info["failure"] = failure
        if self.render_mode == "human":
            self.render()
        self._elapsed_steps += 1
        truncated = not terminated and self._elapsed_steps >= self.max_episode_steps
        return obs, float(reward), terminated, truncated, info

    # -- rendering ----------------------------------------------------------------------------------
    def render(self):
        self._require_open()
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        if self._episode is None:
            raise DeltaInputError("call reset() before render()")
        wall = float(self._episode.world.point_m[2]) if self._world_active else None
        self.renderer.update(self.hand.position_m, wall)
        if self.render_mode == "human":
            return None
        return self.renderer.frame()

    def _require_open(self) -> None:
        if getattr(self, "_closed", False):
            raise ClosedError("this DeltaHapticEnv was closed; make a new one (gym.make)")

    def close(self) -> None:
        """Close the physics client (idempotent); reset, step and render raise ClosedError after."""
        if getattr(self, "sim", None) is not None:
            self.sim.close()
        self._closed = True


def _make_task(task: str | Task, params: DeltaParams, task_kwargs: dict | str | None) -> Task:
    """The Task instance, or the named task built with ``task_kwargs`` (a dict or a JSON/YAML file)."""
    if isinstance(task, Task):
        if task_kwargs:
            raise DeltaInputError("task_kwargs only apply to a task given by name")
        return task
    cls = TASKS[check_choice(task, "task", tuple(TASKS))]
    return cls(params, **as_kwargs(task_kwargs, cls.__init__, "task_kwargs", ("self", "params")))
