"""The loading half of ``DeltaSim``: index the loaded URDF's links, push masses, the drive and
friction to PyBullet, and close the kinematic loops. A mixin of ``DeltaSim`` (kept apart to keep
sim.py short); it relies on ``DeltaSim``'s attributes (``client_id``, ``body_id``, ``drive``,
``params``, ``mechanism``, ``solver``, ``_mass_scales``, ``_require_open``)."""

from __future__ import annotations

import numpy as np

from delta_gym.device.bullet import pb
from delta_gym.device.drive import CableRotor, DriveParams, Encoders
from delta_gym.errors import DeltaInputError, check_positive
from delta_gym.model.statics import GravityCompensator, LumpedMasses


class SimWorld:
    """Link indexing, dynamics and loop closures of a loaded device (see the module docstring)."""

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
        # The platform's sliders: their joint positions and velocities are P and Pdot exactly (the
        # platform frame and COM sit at P), so one getJointStates call reads the whole state.
        self._read_joints = self.disk_joints + [self.joint_index[f"platform_{a}"] for a in "xyz"]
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
        if name.startswith(("upper", "lower", "long", "bars")):
            return "bars"
        return "platform" if name == "platform" else None

    def _apply_dynamics(self) -> None:
        """Push masses (scaled), the rotor's reflected inertia and the friction motors to PyBullet."""
        cid, body = self.client_id, self.body_id
        self._lim = self.drive.joint_torque_limit_nm
        self._visc = self.drive.joint_viscous_nms
        rigid = self.drive.cable_stiffness_nm_per_rad is None
        for name, j in self.link_index.items():
            group = self._link_group(name)
            if j < 0 or group is None:
                continue
            mass, inertia = self._nominal_dynamics[j]
            scale = self._mass_scales[group]
            if name == "platform" and self.mechanism == "reduced":
                # The reduced platform carries the three lower short links: they scale with the bars.
                lower = 3 * self.params.short_link_mass_kg
                scale = (scale * (mass - lower) + self._mass_scales["bars"] * lower) / mass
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
