"""PyBullet simulation of the closed-chain delta with its capstan drive, friction and encoders.

``DeltaSim`` owns one physics client. It loads the URDF spanning tree of its mechanism once (the
reduced tree by default, ``mechanism="full"`` for every parallelogram link; see
``delta_gym.device.description``), closes the loops from the closures file, switches off default
motors, damping and the joint speed clamp, and steps physics at ``physics_hz`` with disk torques that
pass through the drive model (saturation, friction, optional cable compliance). It knows nothing of
Gymnasium. The per-step path (``step_fast``) runs on plain floats.
"""

from __future__ import annotations

import contextlib
import json
import math
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.device.bullet import pb
from delta_gym.device.description import (
    DEFAULT_MECHANISM,
    MECHANISMS,
    joint_positions,
    packaged_description,
    write_description,
)
from delta_gym.device.drive import CableRotor, DriveParams, Encoders
from delta_gym.device.sim_types import SimState
from delta_gym.device.sim_world import SimWorld
from delta_gym.device.solver import REDUCED_SOLVER, SolverSettings
from delta_gym.errors import (
    ClosedError,
    DeltaInputError,
    SimulationError,
    as_float_array,
    as_vec3,
    check_positive,
)
from delta_gym.model.config import as_config
from delta_gym.model.kinematics import forward_kinematics, make_fk_floats
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

__all__ = ["REDUCED_SOLVER", "DeltaSim", "SimState", "SolverSettings"]


def _one_vec3(x: ArrayLike, name: str) -> np.ndarray:
    """One finite 3-vector (any shape with 3 entries, e.g. (3,) or (1, 3)) as shape (3,)."""
    arr = as_vec3(x, name)
    if arr.size != 3:
        raise DeltaInputError(f"{name} must hold one 3-vector, got shape {arr.shape}")
    return arr.reshape(3)


#: What a closed DeltaSim forgets: the joint state, time, torques, saturation flags, the rotor and
#: the encoders, so that every state read after ``close()`` raises ClosedError, not a stale value.
_STATE_ATTRIBUTES = frozenset(
    {"_a", "_ad", "_p", "_v", "_time_s", "_last_torque", "_saturated", "_command_nm", "rotor", "encoders"}
)


class DeltaSim(SimWorld):
    """The simulated device. Entry point for tests, envs and benchmarks.

    Args:
        params: geometry and masses; the URDF is the shipped one for the defaults, else generated.
        drive: capstan drive, friction, torque limit and encoders.
        physics_hz: physics rate (default 1 kHz, a haptic servo rate).
        gui: open PyBullet's GUI instead of DIRECT.
        solver: constraint solver settings.
        closure_tol_m: largest tolerated loop-closure error before SimulationError.
        urdf_dir: where to write the generated description for non-default ``params``.
        mechanism: "reduced" (default: one body per bar pair) or "full" (every parallelogram link).
    """

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        drive: DriveParams | None = None,
        physics_hz: float = 1000.0,
        gui: bool = False,
        solver: SolverSettings | None = None,
        closure_tol_m: float = 1e-3,
        urdf_dir: str | None = None,
        mechanism: str = DEFAULT_MECHANISM,
    ) -> None:
        self.client_id: int | None = None  # set first: close() and __del__ rely on it
        self._closed = False
        params = as_config(params, DeltaParams, "params")
        if drive is not None:
            drive = as_config(drive, DriveParams, "drive")
        if solver is not None and not isinstance(solver, SolverSettings):
            raise DeltaInputError(f"solver must be a SolverSettings or None, got {type(solver).__name__}")
        physics_hz = check_positive(physics_hz, "physics_hz")
        if mechanism not in MECHANISMS:
            raise DeltaInputError(f"mechanism must be one of {MECHANISMS}, got {mechanism!r}")
        self.mechanism = mechanism
        self.params = params
        self.drive = drive if drive is not None else DriveParams()
        self.solver = solver if solver is not None else SolverSettings.for_mechanism(mechanism)
        self.dt_s = 1.0 / physics_hz
        self.closure_tol_m = check_positive(closure_tol_m, "closure_tol_m")
        self._urdf_dir = urdf_dir
        self._mass_scales = {"disk": 1.0, "bars": 1.0, "platform": 1.0}
        self._saved_states: set[int] = set()
        self._needs_rebuild = False
        #: Incremented each time ``reset`` rebuilds the world after a blow-up: bodies added to the
        #: client by others (rendering visuals) are gone then.
        self.generation = 0
        #: Running loop-closure statistics of every step since construction (or since you reset them):
        #: the largest error (m) and the number of steps above ``closure_count_above_m`` (0.01 mm).
        self.closure_max_m = 0.0
        self.closure_count = 0
        self.closure_count_above_m = 1e-5
        self._fk = make_fk_floats(params)
        self.client_id = pb.connect(pb.GUI if gui else pb.DIRECT)
        try:
            self._build()
            self.encoders = Encoders(self.drive)
            self.rotor = CableRotor(self.drive) if self.drive.cable_stiffness_nm_per_rad is not None else None
            self._ext_force: tuple[float, float, float] | None = None
            self._time_s = 0.0
            self._last_torque = (0.0, 0.0, 0.0)
            self._saturated = (False, False, False)
            self.reset(np.zeros(3))
        except BaseException:
            self.close()  # a failed construction leaves no physics client behind
            raise

    # -- construction -------------------------------------------------------------------------
    def _build(self) -> None:
        """Load the world into the client: engine settings, the URDF, masses, friction, loop closures."""
        cid = self.client_id
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0, 0, -self.params.gravity_mps2, physicsClientId=cid)
        pb.setTimeStep(self.dt_s, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            numSolverIterations=self.solver.iterations,
            numNonContactInnerIterations=self.solver.inner_iterations,
            erp=self.solver.erp,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        if self.solver.residual_threshold is not None:
            pb.setPhysicsEngineParameter(solverResidualThreshold=self.solver.residual_threshold, physicsClientId=cid)
        with self._description() as (urdf_path, closures):
            self.body_id = pb.loadURDF(
                str(urdf_path),
                basePosition=[0, 0, 0],
                useFixedBase=True,
                flags=pb.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=cid,
            )
        self._index_links()
        self._setup_dynamics()
        self._close_loops(closures)

    @contextlib.contextmanager
    def _description(self) -> Iterator[tuple[Path, list[dict]]]:
        """The URDF and closures of ``mechanism`` to load: the shipped files for the default geometry,
        else files generated into ``urdf_dir`` (kept) or into a temporary folder removed right after
        loading."""
        if self._urdf_dir is None and self.params == DEFAULT_PARAMS:
            yield packaged_description(self.mechanism)
            return
        with contextlib.ExitStack() as stack:
            out = self._urdf_dir or stack.enter_context(tempfile.TemporaryDirectory(prefix="delta_gym_urdf_"))
            urdf, clos = write_description(out, self.params, self.mechanism)
            yield urdf, json.loads(clos.read_text())["closures"]

    def _rebuild(self) -> None:
        """Reload the whole world after a blow-up (NaN or torn loops survive a joint reset)."""
        self._build()
        self._saved_states.clear()
        self._needs_rebuild = False
        self.generation += 1

    # -- state --------------------------------------------------------------------------------
    def reset(self, alpha: ArrayLike, alpha_dot: ArrayLike | None = None) -> SimState:
        """Place the whole mechanism exactly at disk angles ``alpha`` (rad), every passive joint
        consistent with the closed chain, at rest (or with disk speeds ``alpha_dot``, rad/s, the
        passive joints then moving consistently).

        After a blow-up (a SimulationError from ``step``) this rebuilds the world first, so the
        next episode starts clean; bodies others added to the client are then gone (see
        ``generation``)."""
        self._require_open()
        alpha = _one_vec3(alpha, "alpha")
        forward_kinematics(alpha, self.params)  # raises on unreachable
        if alpha_dot is not None:
            alpha_dot = _one_vec3(alpha_dot, "alpha_dot")
        if self._needs_rebuild:
            self._rebuild()
        self._place(alpha, alpha_dot)
        if (sum(self._a) + sum(self._ad) + sum(self._p) + sum(self._v)) * 0.0 != 0.0:
            self._rebuild()  # the world was corrupted some other way (a restored state, a user's body)
            self._place(alpha, alpha_dot)
        return self.state

    def _place(self, alpha: np.ndarray, alpha_dot: np.ndarray | None) -> None:
        """Set every joint of the closed chain for disk angles ``alpha`` (and speeds), at t = 0."""
        q = joint_positions(alpha, self.params, self.mechanism)
        qd = {name: 0.0 for name in q}
        if alpha_dot is not None:
            h = 1e-7
            qp, qm = (
                joint_positions(alpha + h * alpha_dot, self.params, self.mechanism),
                joint_positions(alpha - h * alpha_dot, self.params, self.mechanism),
            )
            qd = {name: float((qp[name] - qm[name]) / (2 * h)) for name in q}
        cid = self.client_id
        for name, value in q.items():
            pb.resetJointState(self.body_id, self.joint_index[name], float(value), qd[name], physicsClientId=cid)
        if self.rotor is not None:
            self.rotor.reset(alpha, np.zeros(3) if alpha_dot is None else alpha_dot)
        self._ext_force = None
        self._time_s = 0.0
        self._last_torque = (0.0, 0.0, 0.0)
        self._command_nm = (0.0, 0.0, 0.0)
        self._saturated = (False, False, False)
        self._read()

    def _read(self) -> None:
        js = pb.getJointStates(self.body_id, self._read_joints, physicsClientId=self.client_id)
        self._a = (js[0][0], js[1][0], js[2][0])
        self._ad = (js[0][1], js[1][1], js[2][1])
        self._p = (js[3][0], js[4][0], js[5][0])
        self._v = (js[3][1], js[4][1], js[5][1])

    @property
    def state(self) -> SimState:
        motor_side = self.alpha_rad if self.rotor is None else self.rotor.theta
        return SimState(
            time_s=self._time_s,
            alpha_rad=self.alpha_rad,
            alpha_dot_radps=self.alpha_dot_radps,
            encoder_alpha_rad=self.encoders.read(motor_side),
            handle_pos_m=self.handle_pos_m,
            handle_vel_mps=self.handle_vel_mps,
            joint_torque_nm=np.array(self._last_torque),
            saturated=self.saturated,
        )

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def alpha_rad(self) -> np.ndarray:
        """True disk angles (rad), a new (3,) array (``alpha_floats`` for the floats)."""
        return np.array(self._a)

    @property
    def saturated(self) -> np.ndarray:
        """Per joint: the last step's command was clipped at the drive's limit."""
        return np.array(self._saturated, dtype=bool)

    @property
    def any_saturated(self) -> bool:
        """The last step clipped at least one command."""
        s = self._saturated
        return s[0] or s[1] or s[2]

    @property
    def alpha_dot_radps(self) -> np.ndarray:
        return np.array(self._ad)

    @property
    def handle_pos_m(self) -> np.ndarray:
        return np.array(self._p)

    @property
    def handle_vel_mps(self) -> np.ndarray:
        return np.array(self._v)

    @property
    def alpha_floats(self) -> tuple[float, float, float]:
        """True disk angles (rad) as three floats."""
        return self._a

    @property
    def alpha_dot_floats(self) -> tuple[float, float, float]:
        return self._ad

    @property
    def handle_pos_floats(self) -> tuple[float, float, float]:
        """Handle position (m) as three floats."""
        return self._p

    @property
    def handle_vel_floats(self) -> tuple[float, float, float]:
        return self._v

    def encoder_alpha_rad(self) -> np.ndarray:
        """Disk angles as the encoders report them now (rad)."""
        return self.encoders.read(self.alpha_rad if self.rotor is None else self.rotor.theta)

    def encoder_floats(self) -> tuple[float, float, float]:
        """``encoder_alpha_rad`` as three floats (the servo loop's path)."""
        res = self.encoders.res
        a = self._a if self.rotor is None else self.rotor.theta.tolist()
        floor = math.floor
        return (floor(a[0] / res) * res, floor(a[1] / res) * res, floor(a[2] / res) * res)

    #: The firmware's reading of the encoders (``firmware.protocol.DeviceProtocol``).
    read_encoders = encoder_floats

    @property
    def torque_limit_nm(self) -> float:
        """The drive's torque limit at a disk (N m)."""
        return self.drive.joint_torque_limit_nm

    # -- stepping -----------------------------------------------------------------------------
    def command_torques(self, torque_nm) -> None:
        """The disk torques (N m, three floats) that ``advance`` steps with, as a motor driver holds
        its last command (zero after ``reset``); no checks, as ``step_fast``."""
        self._command_nm = torque_nm

    def advance(self) -> None:
        """One physics step with the torques of ``command_torques`` (``step_fast`` of them)."""
        self.step_fast(self._command_nm)

    def apply_handle_force(self, force_n: ArrayLike) -> None:
        """An external force (N, base frame) on the handle point P during the next step only."""
        self._require_open()
        f = _one_vec3(force_n, "force_n")
        self._ext_force = (float(f[0]), float(f[1]), float(f[2]))

    def apply_handle_force_floats(self, fx: float, fy: float, fz: float) -> None:
        """``apply_handle_force`` without checks, on three finite floats, for inner loops."""
        self._ext_force = (fx, fy, fz)

    def step(self, joint_torque_nm: ArrayLike) -> SimState:
        """One physics step with commanded disk torques (N m, at the disks)."""
        self._require_open()
        tau = as_float_array(joint_torque_nm, "joint_torque_nm").reshape(-1)
        if tau.shape != (3,) or not np.isfinite(tau).all():
            raise DeltaInputError(f"joint_torque_nm must be 3 finite values, got {joint_torque_nm!r}")
        self.step_fast(tau)
        return self.state

    def step_fast(self, tau) -> None:
        """``step`` without input checks or a state copy, for the inner loop of envs and benchmarks:
        ``tau`` is any sequence of three floats (N m). Read ``alpha_floats``, ``handle_pos_floats``
        (or the array properties) afterwards."""
        lim = self._lim
        t0, t1, t2 = float(tau[0]), float(tau[1]), float(tau[2])
        d0 = lim if t0 > lim else (-lim if t0 < -lim else t0)
        d1 = lim if t1 > lim else (-lim if t1 < -lim else t1)
        d2 = lim if t2 > lim else (-lim if t2 < -lim else t2)
        self._saturated = (d0 != t0, d1 != t1, d2 != t2)
        self._last_torque = (d0, d1, d2)
        ad = self._ad
        if self.rotor is None:
            c = self._visc
            applied = [d0 - c * ad[0], d1 - c * ad[1], d2 - c * ad[2]]
        else:
            alpha, alpha_dot, delivered = np.array(self._a), np.array(ad), np.array(self._last_torque)
            torque = self.rotor.cable_torque(alpha, alpha_dot)
            if self.drive.friction:
                torque = torque - self.drive.bearing_viscous_nms * alpha_dot
            self.rotor.step(delivered, alpha, alpha_dot, self.dt_s)
            applied = torque.tolist()
        cid, body = self.client_id, self.body_id
        try:  # free in CPython 3.11+; turns use after close() into a clear error
            pb.setJointMotorControlArray(body, self.disk_joints, pb.TORQUE_CONTROL, forces=applied, physicsClientId=cid)
            f = self._ext_force
            if f is not None:
                if f[0] != 0.0 or f[1] != 0.0 or f[2] != 0.0:
                    pb.applyExternalForce(body, self.platform_link, f, self._p, pb.WORLD_FRAME, physicsClientId=cid)
                self._ext_force = None
            pb.stepSimulation(physicsClientId=cid)
        except (TypeError, pb.error):
            self._require_open()
            raise
        self._time_s += self.dt_s
        self._read()
        self._check()

    def closure_error_m(self) -> float:
        """Distance between the simulated handle and the FK of the simulated disk angles (m)."""
        a0, a1, a2 = self._a
        cos, sin = math.cos, math.sin
        x, y, z, disc, _ = self._fk(cos(a0), cos(a1), cos(a2), sin(a0), sin(a1), sin(a2))
        if disc < 0:
            return math.inf
        p = self._p
        return math.sqrt((p[0] - x) ** 2 + (p[1] - y) ** 2 + (p[2] - z) ** 2)

    def _check(self) -> None:
        a, p, v = self._a, self._p, self._v
        # x - x == 0 exactly for finite x and is NaN for inf or NaN: one test for all nine values
        if (a[0] + a[1] + a[2] + p[0] + p[1] + p[2] + v[0] + v[1] + v[2]) * 0.0 != 0.0:
            self._needs_rebuild = True
            raise SimulationError(f"simulation produced NaN at t = {self._time_s:.4f} s")
        err = self.closure_error_m()
        if err > self.closure_max_m:
            self.closure_max_m = err
        if err > self.closure_count_above_m:
            self.closure_count += 1
        if err > self.closure_tol_m:
            self._needs_rebuild = True
            raise SimulationError(
                f"loop closure error {err * 1e3:.3f} mm exceeds {self.closure_tol_m * 1e3:.3f} mm at "
                f"t = {self._time_s:.4f} s (alpha = {np.round(self.alpha_rad, 4).tolist()} rad)"
            )

    # -- models and snapshots -----------------------------------------------------------------
    def gravity_torque_truth(self, alpha: ArrayLike) -> np.ndarray:
        """Exact static torque (N m) of this simulation's mass model: dU/dalpha with U over every
        link's own mass and COM, from the model (not from stepping physics).

        Evaluated in closed form through ``LumpedMasses.exact_split`` (microseconds, usable in the
        1 kHz loop); ``delta_gym.description.gravity_torque_truth`` computes the same from the link
        table and tree kinematics, and the tests check that the two agree."""
        return self._truth.torque(alpha)

    def save_state(self) -> int:
        """A PyBullet snapshot id (``restore_state`` brings it back; the drive rotor is not in it)."""
        self._require_open()
        state_id = pb.saveState(physicsClientId=self.client_id)
        self._saved_states.add(state_id)
        return state_id

    def restore_state(self, state_id: int) -> None:
        """Bring back a snapshot of ``save_state`` (of this world: a rebuild after a blow-up drops them)."""
        self._require_open()
        if not (isinstance(state_id, int | np.integer) and int(state_id) in self._saved_states):
            known = sorted(self._saved_states)
            raise DeltaInputError(
                f"state_id must be an id returned by this DeltaSim's save_state() (known: {known}), got {state_id!r}"
            )
        pb.restoreState(stateId=int(state_id), physicsClientId=self.client_id)
        self._read()

    # -- lifetime -----------------------------------------------------------------------------
    def _require_open(self) -> None:
        if self._closed:
            raise ClosedError("this DeltaSim was closed; make a new DeltaSim")

    @property
    def closed(self) -> bool:
        """Whether ``close()`` was called."""
        return self._closed

    def close(self) -> None:
        """Disconnect the physics client (idempotent); every later call that needs physics, and every
        read of the state (``state``, ``alpha_rad``, ``handle_pos_m``, the encoders ...), raises
        ClosedError."""
        cid = getattr(self, "client_id", None)
        if cid is not None and pb.isConnected(cid):
            pb.disconnect(physicsClientId=cid)
        self.client_id = None
        self._closed = True
        self._saved_states = set()
        for name in _STATE_ATTRIBUTES:  # later reads go to __getattr__, which raises
            self.__dict__.pop(name, None)

    def __getattr__(self, name: str) -> object:
        """Only called for a missing attribute: the state of a closed sim is gone (no cost on the
        per-step path, whose attributes are found before this is consulted)."""
        if name in _STATE_ATTRIBUTES and self.__dict__.get("_closed", False):
            raise ClosedError(f"this DeltaSim was closed; its state ({name}) is gone; make a new DeltaSim")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __reduce_ex__(self, protocol: object) -> object:
        """A DeltaSim owns a physics client, which cannot be shared or pickled: refuse clearly
        instead of handing out a copy whose garbage collection disconnects the original."""
        raise DeltaInputError(
            "a DeltaSim cannot be copied or pickled (it owns a PyBullet physics client); make a new "
            "DeltaSim(params, drive, physics_hz, solver=...) and reset it to the state you need"
        )

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
