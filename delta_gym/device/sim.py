"""PyBullet simulation of the closed-chain delta with its capstan drive, friction and encoders.

``DeltaSim`` owns one physics client. It loads the URDF spanning tree once, closes the loops with
point-to-point constraints from the closures file, switches off default motors, damping and the
joint speed clamp, and steps physics at ``physics_hz`` with disk torques that pass through the
drive model (saturation, friction, optional cable compliance). It knows nothing of Gymnasium.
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
from delta_gym.device.description import joint_positions, packaged_description, write_description
from delta_gym.device.drive import CableRotor, DriveParams, Encoders
from delta_gym.device.sim_types import SimState, SolverSettings
from delta_gym.errors import (
    ClosedError,
    DeltaInputError,
    SimulationError,
    as_float_array,
    as_vec3,
    check_positive,
)
from delta_gym.model.config import as_config
from delta_gym.model.kinematics import fk_components, forward_kinematics
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses

__all__ = ["DeltaSim", "SimState", "SolverSettings"]


def _one_vec3(x: ArrayLike, name: str) -> np.ndarray:
    """One finite 3-vector (any shape with 3 entries, e.g. (3,) or (1, 3)) as shape (3,)."""
    arr = as_vec3(x, name)
    if arr.size != 3:
        raise DeltaInputError(f"{name} must hold one 3-vector, got shape {arr.shape}")
    return arr.reshape(3)


class DeltaSim:
    """The simulated device. Entry point for tests, envs and benchmarks.

    Args:
        params: geometry and masses; the URDF is the shipped one for the defaults, else generated.
        drive: capstan drive, friction, torque limit and encoders.
        physics_hz: physics rate (default 1 kHz, a haptic servo rate).
        gui: open PyBullet's GUI instead of DIRECT.
        solver: constraint solver settings.
        closure_tol_m: largest tolerated loop-closure error before SimulationError.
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
    ) -> None:
        self.client_id: int | None = None  # set first: close() and __del__ rely on it
        self._closed = False
        params = as_config(params, DeltaParams, "params")
        if drive is not None:
            drive = as_config(drive, DriveParams, "drive")
        if solver is not None and not isinstance(solver, SolverSettings):
            raise DeltaInputError(f"solver must be a SolverSettings or None, got {type(solver).__name__}")
        physics_hz = check_positive(physics_hz, "physics_hz")
        self.params = params
        self.drive = drive if drive is not None else DriveParams()
        self.solver = solver if solver is not None else SolverSettings()
        self.dt_s = 1.0 / physics_hz
        self.closure_tol_m = check_positive(closure_tol_m, "closure_tol_m")
        self._urdf_dir = urdf_dir
        self._mass_scales = {"disk": 1.0, "bars": 1.0, "platform": 1.0}
        self._saved_states: set[int] = set()
        self._needs_rebuild = False
        #: Incremented each time ``reset`` rebuilds the world after a blow-up: bodies added to the
        #: client by others (rendering visuals) are gone then.
        self.generation = 0
        self.client_id = pb.connect(pb.GUI if gui else pb.DIRECT)
        try:
            self._build()
            self.encoders = Encoders(self.drive)
            self.rotor = CableRotor(self.drive) if self.drive.cable_stiffness_nm_per_rad is not None else None
            self._ext_force = np.zeros(3)
            self._time_s = 0.0
            self._last_torque = np.zeros(3)
            self._saturated = np.zeros(3, dtype=bool)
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
        """The URDF and closures to load: the shipped files for the default geometry, else files
        generated into ``urdf_dir`` (kept) or into a temporary folder removed right after loading."""
        if self._urdf_dir is None and self.params == DEFAULT_PARAMS:
            yield packaged_description()
            return
        with contextlib.ExitStack() as stack:
            out = self._urdf_dir or stack.enter_context(tempfile.TemporaryDirectory(prefix="delta_gym_urdf_"))
            urdf, clos = write_description(out, self.params)
            yield urdf, json.loads(clos.read_text())["closures"]

    def _rebuild(self) -> None:
        """Reload the whole world after a blow-up (NaN or torn loops survive a joint reset)."""
        self._build()
        self._saved_states.clear()
        self._needs_rebuild = False
        self.generation += 1

    def _index_links(self) -> None:
        cid = self.client_id
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {"base": -1}
        for j in range(pb.getNumJoints(self.body_id, physicsClientId=cid)):
            info = pb.getJointInfo(self.body_id, j, physicsClientId=cid)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.disk_joints = [self.joint_index[f"disk_{i}"] for i in (1, 2, 3)]
        self.platform_link = self.link_index["platform"]
        self._com_offset = {
            name: np.array(pb.getDynamicsInfo(self.body_id, idx, physicsClientId=cid)[3]) if idx >= 0 else np.zeros(3)
            for name, idx in self.link_index.items()
        }

    def _setup_dynamics(self) -> None:
        cid, body = self.client_id, self.body_id
        pb.changeDynamics(body, -1, linearDamping=0, angularDamping=0, physicsClientId=cid)
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            pb.changeDynamics(
                body, j, linearDamping=0, angularDamping=0, jointDamping=0, maxJointVelocity=1e4, physicsClientId=cid
            )
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=cid)
        self._nominal_dynamics = {
            j: pb.getDynamicsInfo(body, j, physicsClientId=cid)[:3:2]
            for j in range(pb.getNumJoints(body, physicsClientId=cid))
        }  # link index -> (mass, local inertia diagonal) as loaded from the URDF
        self._apply_dynamics()

    def _link_group(self, name: str) -> str | None:
        if name.startswith("disk"):
            return "disk"
        if name.startswith(("upper", "lower", "long")):
            return "bars"
        return "platform" if name == "platform" else None

    def _apply_dynamics(self) -> None:
        """Push masses (scaled), the rotor's reflected inertia and the friction motors to PyBullet."""
        cid, body = self.client_id, self.body_id
        rigid = self.drive.cable_stiffness_nm_per_rad is None
        for name, j in self.link_index.items():
            group = self._link_group(name)
            if j < 0 or group is None:
                continue
            mass, inertia = self._nominal_dynamics[j]
            scale = self._mass_scales[group]
            inertia = [scale * v for v in inertia]
            if group == "disk" and rigid:
                # A rigid cable: the rotor's reflected inertia rides on the disk's axis.
                inertia[1] += self.drive.reflected_inertia_kgm2
            pb.changeDynamics(body, j, mass=scale * mass, localInertiaDiagonal=inertia, physicsClientId=cid)
        # Coulomb friction at the disk as a velocity motor with target 0 and a torque cap: the
        # implicit, stick-slip-correct way in PyBullet (an explicit sign(omega) torque chatters).
        coulomb = self.drive.joint_coulomb_nm
        if not rigid:
            coulomb = self.drive.bearing_coulomb_nm if self.drive.friction else 0.0
        for j in self.disk_joints:
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, targetVelocity=0, force=coulomb, physicsClientId=cid)
        p = self.params
        s = self._mass_scales
        half = p.long_link_mass_kg + p.short_link_mass_kg
        self._truth = GravityCompensator(
            p,
            LumpedMasses(
                s["disk"] * p.disk_mass_kg * p.r_m,
                s["bars"] * half,
                s["platform"] * p.platform_mass_kg + 3 * s["bars"] * half,
            ),
        )

    def set_dynamics(
        self,
        drive: DriveParams | None = None,
        disk_mass_scale: float = 1.0,
        bar_mass_scale: float = 1.0,
        platform_mass_scale: float = 1.0,
    ) -> None:
        """Change the drive and scale the link masses and inertias (per group) without reloading the
        URDF: what domain randomisation draws per episode. ``gravity_torque_truth`` follows."""
        self._require_open()
        for name, value in (
            ("disk_mass_scale", disk_mass_scale),
            ("bar_mass_scale", bar_mass_scale),
            ("platform_mass_scale", platform_mass_scale),
        ):
            check_positive(value, name)
        if drive is not None:
            if not isinstance(drive, DriveParams):
                raise DeltaInputError(f"drive must be a DriveParams or None, got {type(drive).__name__}")
            if (drive.cable_stiffness_nm_per_rad is None) != (self.drive.cable_stiffness_nm_per_rad is None):
                raise DeltaInputError("set_dynamics cannot switch cable compliance on or off; make a new DeltaSim")
            self.drive = drive
            self.encoders = Encoders(drive)
            if self.rotor is not None:
                self.rotor = CableRotor(drive)
        self._mass_scales = {"disk": disk_mass_scale, "bars": bar_mass_scale, "platform": platform_mass_scale}
        self._apply_dynamics()

    def _close_loops(self, closures: list[dict]) -> None:
        cid, body = self.client_id, self.body_id
        self.constraint_ids = []
        for c in closures:
            ia, ib = self.link_index[c["link_a"]], self.link_index[c["link_b"]]
            if c["kind"] == "gear":
                cons = pb.createConstraint(
                    body, ia, body, ib, pb.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0], physicsClientId=cid
                )
                pb.changeConstraint(
                    cons,
                    gearRatio=c["ratio"],
                    maxForce=self.solver.closure_max_force_n,
                    erp=self.solver.gear_erp,
                    physicsClientId=cid,
                )
                self.constraint_ids.append(cons)
                continue
            # createConstraint pivots are relative to each link's centre-of-mass frame.
            pa = np.asarray(c["point_a_m"]) - self._com_offset[c["link_a"]]
            pb_ = np.asarray(c["point_b_m"]) - self._com_offset[c["link_b"]]
            cons = pb.createConstraint(
                body, ia, body, ib, pb.JOINT_POINT2POINT, [0, 0, 0], pa.tolist(), pb_.tolist(), physicsClientId=cid
            )
            pb.changeConstraint(cons, maxForce=self.solver.closure_max_force_n, physicsClientId=cid)
            self.constraint_ids.append(cons)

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
        if not (np.isfinite(self._pos).all() and np.isfinite(self._vel).all() and np.isfinite(self._alpha).all()):
            self._rebuild()  # the world was corrupted some other way (a restored state, a user's body)
            self._place(alpha, alpha_dot)
        return self.state

    def _place(self, alpha: np.ndarray, alpha_dot: np.ndarray | None) -> None:
        """Set every joint of the closed chain for disk angles ``alpha`` (and speeds), at t = 0."""
        q = joint_positions(alpha, self.params)
        qd = {name: 0.0 for name in q}
        if alpha_dot is not None:
            h = 1e-7
            qp, qm = (
                joint_positions(alpha + h * alpha_dot, self.params),
                joint_positions(alpha - h * alpha_dot, self.params),
            )
            qd = {name: float((qp[name] - qm[name]) / (2 * h)) for name in q}
        cid = self.client_id
        for name, value in q.items():
            pb.resetJointState(self.body_id, self.joint_index[name], float(value), qd[name], physicsClientId=cid)
        if self.rotor is not None:
            self.rotor.reset(alpha, np.zeros(3) if alpha_dot is None else alpha_dot)
        self._ext_force = np.zeros(3)
        self._time_s = 0.0
        self._last_torque = np.zeros(3)
        self._saturated = np.zeros(3, dtype=bool)
        self._read()

    def _read(self) -> None:
        cid = self.client_id
        js = pb.getJointStates(self.body_id, self.disk_joints, physicsClientId=cid)
        self._alpha = np.array([js[0][0], js[1][0], js[2][0]])
        self._alpha_dot = np.array([js[0][1], js[1][1], js[2][1]])
        ls = pb.getLinkState(
            self.body_id, self.platform_link, computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId=cid
        )
        self._pos = np.array(ls[0])
        self._vel = np.array(ls[6])

    @property
    def state(self) -> SimState:
        motor_side = self._alpha if self.rotor is None else self.rotor.theta
        return SimState(
            time_s=self._time_s,
            alpha_rad=self._alpha.copy(),
            alpha_dot_radps=self._alpha_dot.copy(),
            encoder_alpha_rad=self.encoders.read(motor_side),
            handle_pos_m=self._pos.copy(),
            handle_vel_mps=self._vel.copy(),
            joint_torque_nm=self._last_torque.copy(),
            saturated=self._saturated.copy(),
        )

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def alpha_rad(self) -> np.ndarray:
        return self._alpha

    @property
    def saturated(self) -> np.ndarray:
        """Per joint: the last step's command was clipped at the drive's limit."""
        return self._saturated

    @property
    def alpha_dot_radps(self) -> np.ndarray:
        return self._alpha_dot

    @property
    def handle_pos_m(self) -> np.ndarray:
        return self._pos

    @property
    def handle_vel_mps(self) -> np.ndarray:
        return self._vel

    def encoder_alpha_rad(self) -> np.ndarray:
        """Disk angles as the encoders report them now (rad)."""
        return self.encoders.read(self._alpha if self.rotor is None else self.rotor.theta)

    # -- stepping -----------------------------------------------------------------------------
    def apply_handle_force(self, force_n: ArrayLike) -> None:
        """An external force (N, base frame) on the handle point P during the next step only."""
        self._require_open()
        self._ext_force = _one_vec3(force_n, "force_n")

    def apply_handle_force_fast(self, force_n: np.ndarray) -> None:
        """``apply_handle_force`` without checks, for inner loops: a finite float array (3,) that
        the caller does not change before the step."""
        self._ext_force = force_n

    def step(self, joint_torque_nm: ArrayLike) -> SimState:
        """One physics step with commanded disk torques (N m, at the disks)."""
        self._require_open()
        tau = as_float_array(joint_torque_nm, "joint_torque_nm").reshape(-1)
        if tau.shape != (3,) or not np.isfinite(tau).all():
            raise DeltaInputError(f"joint_torque_nm must be 3 finite values, got {joint_torque_nm!r}")
        self.step_fast(tau)
        return self.state

    def step_fast(self, tau: np.ndarray) -> None:
        """``step`` without input checks or a state copy, for the inner loop of envs and benchmarks;
        read ``alpha_rad``, ``handle_pos_m`` etc. afterwards."""
        cid, body = self.client_id, self.body_id
        lim = self.drive.joint_torque_limit_nm
        delivered = np.minimum(np.maximum(tau, -lim), lim)
        self._saturated = delivered != tau
        self._last_torque = delivered
        if self.rotor is None:
            applied = delivered - self.drive.joint_viscous_nms * self._alpha_dot
        else:
            applied = self.rotor.cable_torque(self._alpha, self._alpha_dot)
            if self.drive.friction:
                applied = applied - self.drive.bearing_viscous_nms * self._alpha_dot
            self.rotor.step(delivered, self._alpha, self._alpha_dot, self.dt_s)
        try:  # free in CPython 3.11+; turns use after close() into a clear error
            pb.setJointMotorControlArray(
                body, self.disk_joints, pb.TORQUE_CONTROL, forces=applied.tolist(), physicsClientId=cid
            )
            f = self._ext_force
            if f[0] != 0.0 or f[1] != 0.0 or f[2] != 0.0:
                pb.applyExternalForce(
                    body, self.platform_link, f.tolist(), self._pos.tolist(), pb.WORLD_FRAME, physicsClientId=cid
                )
                self._ext_force = np.zeros(3)
            pb.stepSimulation(physicsClientId=cid)
        except (TypeError, pb.error):
            self._require_open()
            raise
        self._time_s += self.dt_s
        self._read()
        self._check()

    def closure_error_m(self) -> float:
        """Distance between the simulated handle and the FK of the simulated disk angles (m)."""
        a = self._alpha
        (x, y, z), disc, _ = fk_components(
            [math.cos(a[0]), math.cos(a[1]), math.cos(a[2])],
            [math.sin(a[0]), math.sin(a[1]), math.sin(a[2])],
            self.params,
            math,
        )
        if disc < 0:
            return math.inf
        p = self._pos
        return math.sqrt((p[0] - x) ** 2 + (p[1] - y) ** 2 + (p[2] - z) ** 2)

    def _check(self) -> None:
        if not (np.isfinite(self._alpha).all() and np.isfinite(self._pos).all() and np.isfinite(self._vel).all()):
            self._needs_rebuild = True
            raise SimulationError(f"simulation produced NaN at t = {self._time_s:.4f} s")
        err = self.closure_error_m()
        if err > self.closure_tol_m:
            self._needs_rebuild = True
            raise SimulationError(
                f"loop closure error {err * 1e3:.3f} mm exceeds {self.closure_tol_m * 1e3:.3f} mm at "
                f"t = {self._time_s:.4f} s (alpha = {np.round(self._alpha, 4).tolist()} rad)"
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
        """Disconnect the physics client (idempotent); every later call that needs physics raises
        ClosedError."""
        cid = getattr(self, "client_id", None)
        if cid is not None and pb.isConnected(cid):
            pb.disconnect(physicsClientId=cid)
        self.client_id = None
        self._closed = True
        self._saved_states = set()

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
