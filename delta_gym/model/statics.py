"""Virtual-work static model and the paper's gravity compensator (eqs. 18-22).

The lumped model of the paper has four bodies: three half disks (mass m_disk, centroid E_i at r
from the pivot, perpendicular to AB), 2/3 of each parallelogram at its upper end B_i, and the
platform with the lower thirds of the parallelograms at P. Its potential energy is

    U(alpha) = g sum_i [ m_disk z(E_i) + 2/3 m_para z(B_i) ] + g (m_para + m_mov) z(P)

and the motor torque of eq. (19), T = -Td - Tp - J^T Gm + J^T F, equals dU/dalpha + J^T F, where
F is the force the handle applies to the operator's hand (N) and T is in N m at the disks.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import (
    DeltaInputError,
    SingularPoseError,
    UnreachablePoseError,
    as_float_array,
    as_vec3,
    bad_entries,
    check_nonnegative,
)
from delta_gym.model.kinematics import (
    _COS_PHI,
    _COS_PHI_F,
    _SIN_PHI_F,
    disk_centroids,
    disk_tips,
    fk_components,
    forward_kinematics,
    jacobian_t_product_floats,
    jt_det_floats,
    make_fk_floats,
)
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams


@dataclass(frozen=True)
class LumpedMasses:
    """The three lumped parameters a gravity compensator needs (what calibration identifies).

    ``disk_moment_kgm``: m_disk * r (kg m); ``upper_mass_kg``: mass at each B_i (paper: 2/3 m_para);
    ``lower_mass_kg``: mass at P (paper: m_para + m_mov, i.e. three lower thirds plus the platform).
    """

    disk_moment_kgm: float
    upper_mass_kg: float
    lower_mass_kg: float

    def __post_init__(self) -> None:
        for name in ("disk_moment_kgm", "upper_mass_kg", "lower_mass_kg"):
            check_nonnegative(getattr(self, name), f"LumpedMasses.{name}")

    @classmethod
    def from_params(cls, params: DeltaParams = DEFAULT_PARAMS) -> LumpedMasses:
        """The paper's lumping (Codourey's 2/3-1/3 split) of a device's masses."""
        m_para = params.parallelogram_mass_kg
        return cls(params.disk_mass_kg * params.r_m, 2.0 / 3.0 * m_para, m_para + params.platform_mass_kg)

    @classmethod
    def exact_split(cls, params: DeltaParams = DEFAULT_PARAMS) -> LumpedMasses:
        """The exact static lumping of uniform bars: half of each parallelogram at B_i (the upper
        short link and half of each bar), half at C_i, which moves with P. For gravity alone this
        is not an approximation: with the half disk's centroid at r, it reproduces the potential
        energy of the distributed-mass device up to a constant."""
        half = params.long_link_mass_kg + params.short_link_mass_kg
        return cls(params.disk_mass_kg * params.r_m, half, params.platform_mass_kg + 3.0 * half)

    def as_array(self) -> np.ndarray:
        return np.array([self.disk_moment_kgm, self.upper_mass_kg, self.lower_mass_kg])


def _shape(x: object) -> tuple[int, ...] | None:
    """np.shape, or None for None and for ragged input (which the array checks then report)."""
    if x is None:
        return None
    try:
        return np.shape(x)
    except ValueError:
        return ()


class GravityCompensator:
    """The paper's analytic compensator, eq. (19), for any lumped masses (default: the paper's)."""

    def __init__(self, params: DeltaParams = DEFAULT_PARAMS, masses: LumpedMasses | None = None) -> None:
        if not isinstance(params, DeltaParams):
            raise DeltaInputError(f"params must be a DeltaParams, got {type(params).__name__}")
        if masses is not None and not isinstance(masses, LumpedMasses):
            raise DeltaInputError(f"masses must be a LumpedMasses or None, got {type(masses).__name__}")
        self.params = params
        self.masses = masses if masses is not None else LumpedMasses.from_params(params)
        self._g = params.gravity_mps2
        self._R = params.disk_radius_m
        self._ab = params.base_radius_m - params.platform_radius_m
        self._det_tol = 1e-12 * params.bar_length_m**3
        self._fk = make_fk_floats(params)

    def regressor(self, alpha: ArrayLike) -> np.ndarray:
        """Y(alpha) of shape (..., 3 joints, 3 params) with torque(alpha) = Y @ masses.as_array().

        The model is linear in its lumped masses; least-squares calibration uses this.
        """
        alpha = as_vec3(alpha, "alpha")
        g = self._g
        y = np.empty(alpha.shape + (3,))
        y[..., 0] = g * _COS_PHI * np.cos(alpha)
        y[..., 1] = -g * _COS_PHI * self._R * np.sin(alpha)
        y[..., 2] = g * self._jt(alpha, np.array([0.0, 0.0, 1.0]))
        return y

    def _jt_components(self, ca, sa, f, xp):
        """J^T f on components (arrays or floats, see ``fk_components``), as three values.

        J^T = diag(v_i . w_i) V^-T, and V^-T f = (c_i . f / det V) with c_1 = v_2 x v_3 and so on
        (Cramer), which avoids a batched solve.
        """
        xyz, disc, det2 = fk_components(ca, sa, self.params, xp)
        out, det = self._jt_at(ca, sa, xyz, f)
        return out, disc, det2, det

    def _jt_at(self, ca, sa, xyz, f):
        """J^T f with the FK already done (``xyz`` the handle position): (three values, det V)."""
        x, y, z = xyz
        R, ab = self._R, self._ab
        v = []
        w = []
        for i in range(3):
            rho = ab + R * ca[i]
            v.append((x - R * sa[i], y + _SIN_PHI_F[i] * rho, z - _COS_PHI_F[i] * rho))
            w.append((R * ca[i], _SIN_PHI_F[i] * R * sa[i], -_COS_PHI_F[i] * R * sa[i]))
        out = []
        cross = []
        for i in range(3):
            (ax, ay, az), (bx, by, bz) = v[(i + 1) % 3], v[(i + 2) % 3]
            cross.append((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))
        det = v[0][0] * cross[0][0] + v[0][1] * cross[0][1] + v[0][2] * cross[0][2]
        # det = 0 only at unreachable or singular poses, which _check then reports.
        if isinstance(det, np.ndarray):
            div = np.where(det != 0, det, 1.0)
        else:
            div = det if det != 0 else 1.0
        for i in range(3):
            vw = v[i][0] * w[i][0] + v[i][1] * w[i][1] + v[i][2] * w[i][2]
            out.append(vw * (cross[i][0] * f[0] + cross[i][1] * f[1] + cross[i][2] * f[2]) / div)
        return out, det

    def _jt_at_floats(self, c0, c1, c2, s0, s1, s2, x, y, z, f0, f1, f2):
        """``_jt_at`` unrolled on floats (bit for bit the same): (t0, t1, t2, det V)."""
        return jt_det_floats(c0, c1, c2, s0, s1, s2, x, y, z, f0, f1, f2, self._R, self._ab)

    def torque_floats(self, ca, sa, xyz, disc: float, det2: float, force=(0.0, 0.0, 0.0)) -> tuple[float, ...]:
        """The scalar path for one pose, for the servo loop: cos and sin of the three disk angles
        (sequences of floats), the FK already computed (``make_fk_floats`` or ``fk_components``:
        ``xyz``, ``disc``, ``det2``) and the handle force (three floats). No input checks beyond
        reachability and singularity; returns three floats (N m). The same arithmetic as
        ``torque`` on one pose."""
        if disc < 0 or abs(det2) <= 1e-12:
            raise UnreachablePoseError(f"GravityCompensator: alpha out of reach (cos {list(ca)}, sin {list(sa)})")
        g = self._g
        m = self.masses
        c0, c1, c2 = ca
        s0, s1, s2 = sa
        t0, t1, t2, det = self._jt_at_floats(
            c0,
            c1,
            c2,
            s0,
            s1,
            s2,
            xyz[0],
            xyz[1],
            xyz[2],
            0.0 + force[0],
            0.0 + force[1],
            g * m.lower_mass_kg + force[2],
        )
        if abs(det) < self._det_tol:
            raise SingularPoseError("GravityCompensator: V is singular")
        R, md, mu = self._R, m.disk_moment_kgm, m.upper_mass_kg
        C0, C1, C2 = _COS_PHI_F
        return (
            g * C0 * (md * c0 - mu * R * s0) + t0,
            g * C1 * (md * c1 - mu * R * s1) + t1,
            g * C2 * (md * c2 - mu * R * s2) + t2,
        )

    def torque_scalar(self, a0: float, a1: float, a2: float, fx=0.0, fy=0.0, fz=0.0) -> tuple[float, ...]:
        """``torque`` of one pose on plain floats (disk angles in rad, force in N), returning three
        floats: a few microseconds, for inner loops. Raises like ``torque`` on unreachable,
        singular or non-finite input."""
        # x - x is 0.0 for every finite x and NaN for NaN or inf: one test for all six inputs
        if (a0 - a0) + (a1 - a1) + (a2 - a2) + (fx - fx) + (fy - fy) + (fz - fz) != 0.0:
            raise DeltaInputError(f"alpha and force must be finite, got {(a0, a1, a2)}, {(fx, fy, fz)}")
        cos, sin = math.cos, math.sin
        ca, sa = (cos(a0), cos(a1), cos(a2)), (sin(a0), sin(a1), sin(a2))
        x, y, z, disc, det2 = self._fk(ca[0], ca[1], ca[2], sa[0], sa[1], sa[2])
        return self.torque_floats(ca, sa, (x, y, z), disc, det2, (fx, fy, fz))

    def _check(self, disc, det2, det) -> None:
        bad = (np.asarray(disc) < 0) | (np.abs(det2) <= 1e-12)
        if np.any(bad):
            raise UnreachablePoseError(f"GravityCompensator: alpha out of reach for {bad_entries(bad)}")
        sing = np.abs(det) < 1e-12 * self.params.bar_length_m**3
        if np.any(sing):
            raise SingularPoseError(f"GravityCompensator: V is singular for {bad_entries(sing)}")

    def _jt(self, alpha: np.ndarray, force: np.ndarray) -> np.ndarray:
        at = np.moveaxis(alpha, -1, 0)
        f = np.moveaxis(np.broadcast_to(force, alpha.shape), -1, 0)
        out, disc, det2, det = self._jt_components(np.cos(at), np.sin(at), f, np)
        self._check(disc, det2, det)
        return np.stack(out, axis=-1)

    def _torque_single(self, alpha: np.ndarray, force: ArrayLike | None) -> np.ndarray:
        """The same formula on Python floats: a single pose in a few microseconds."""
        a = [float(v) for v in alpha]
        if not all(math.isfinite(v) for v in a):
            raise DeltaInputError(f"alpha has NaN or infinite values: {alpha}")
        fa = [0.0, 0.0, 0.0]
        if force is not None:
            fa = [float(v) for v in as_float_array(force, "force").reshape(-1)]
            if len(fa) != 3 or not all(math.isfinite(v) for v in fa):
                raise DeltaInputError(f"force must be 3 finite values, got {force}")
        return np.array(self.torque_scalar(a[0], a[1], a[2], fa[0], fa[1], fa[2]))

    def torque(self, alpha: ArrayLike, force: ArrayLike | None = None) -> np.ndarray:
        """Motor torques T (N m, shape (..., 3)) of eq. (19): hold the device against gravity and
        make the handle push on the hand with ``force`` (N, base frame, default zero)."""
        if isinstance(alpha, np.ndarray | list | tuple) and _shape(alpha) == (3,) and _shape(force) in ((3,), None):
            return self._torque_single(as_float_array(alpha, "alpha"), force)
        alpha = as_vec3(alpha, "alpha")
        m = self.masses
        g = self._g
        f_total = np.array([0.0, 0.0, g * m.lower_mass_kg])
        if force is not None:
            f_total = f_total + as_vec3(force, "force")
            try:
                lead = np.broadcast_shapes(alpha.shape[:-1], f_total.shape[:-1])
            except ValueError:
                raise DeltaInputError(
                    f"force's leading shape {f_total.shape[:-1]} does not broadcast with alpha's {alpha.shape[:-1]}"
                ) from None
            alpha = np.broadcast_to(alpha, lead + (3,))
        ca, sa = np.cos(alpha), np.sin(alpha)
        t_disk_bars = g * _COS_PHI * (m.disk_moment_kgm * ca - m.upper_mass_kg * self._R * sa)
        return t_disk_bars + self._jt(alpha, f_total)

    def potential_energy(self, alpha: ArrayLike) -> np.ndarray:
        """U(alpha) of the lumped model (J), shape (...); z measured from the base origin."""
        alpha = as_vec3(alpha, "alpha")
        m = self.masses
        r = self.params.r_m
        z_e = disk_centroids(alpha, self.params)[..., 2]
        z_b = disk_tips(alpha, self.params)[..., 2]
        z_p = forward_kinematics(alpha, self.params)[..., 2]
        disk_mass = m.disk_moment_kgm / r if r > 0 else 0.0
        return self._g * ((disk_mass * z_e + m.upper_mass_kg * z_b).sum(axis=-1) + m.lower_mass_kg * z_p)


# ----------------------------------------------------------------------------------------------
# The compensator factory and the calibration file format

#: Names of the static compensators ``make_compensator`` builds.
COMPENSATORS = ("none", "analytic", "calibrated", "exact")
_CALIBRATION_NOTE = "identified by `delta-gym calibrate` from static holding torques of the simulated device"


def gravity_torque_floats(ca, sa, xyz, masses: tuple[float, float, float], params: DeltaParams) -> tuple[float, ...]:
    """Y(alpha) @ masses at one pose on floats (N m): the gravity torque of lumped masses given as
    (m_disk r, mass at B_i, mass at P), any sign (a correction to a compensator's masses, say).
    ``ca``, ``sa``: cos and sin of the disk angles; ``xyz``: the FK of the pose. The arithmetic of
    ``GravityCompensator.regressor``."""
    g, R = params.gravity_mps2, params.disk_radius_m
    md, mu, ml = masses
    jz = jacobian_t_product_floats(ca, sa, xyz, (0.0, 0.0, 1.0), params)
    return tuple(g * _COS_PHI_F[i] * (md * ca[i] - mu * R * sa[i]) + g * ml * jz[i] for i in range(3))


def write_calibration_file(path: str | Path, masses: LumpedMasses, **extra: object) -> Path:
    """Write a calibration file: ``{"masses": {...}, <extra>, "note": ...}`` (LumpedMasses in
    ``extra`` are written as dicts)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {"masses": asdict(masses)}
    body.update({k: asdict(v) if isinstance(v, LumpedMasses) else v for k, v in extra.items()})
    body["note"] = _CALIBRATION_NOTE
    path.write_text(json.dumps(body, indent=2) + "\n")
    return path


def load_calibration(path: str | Path | None = None) -> LumpedMasses:
    """Lumped masses of a calibration file (default: the shipped ``delta_gym/data/calibration.json``).

    A missing or unreadable file, bad JSON, a missing key or a value that is not a finite number
    >= 0 raise DeltaInputError naming the file."""
    if path is None:
        from importlib import resources

        where = "the shipped calibration.json"
        text = (resources.files("delta_gym") / "data" / "calibration.json").read_text()
    else:
        where = f"calibration file {str(path)!r}"
        if isinstance(path, str | Path) and Path(path).is_dir():
            raise DeltaInputError(f"{where} is a directory, not a calibration JSON file")
        try:
            text = Path(path).read_text()
        except (OSError, TypeError, ValueError) as exc:
            raise DeltaInputError(f"{where} cannot be read: {exc}") from None
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DeltaInputError(f"{where} is not valid JSON: {exc}") from None
    masses = data.get("masses") if isinstance(data, dict) else None
    if not isinstance(masses, dict):
        raise DeltaInputError(f'{where} has no "masses" object (write one with `delta-gym calibrate`)')
    keys = ("disk_moment_kgm", "upper_mass_kg", "lower_mass_kg")
    missing = [k for k in keys if k not in masses]
    if missing:
        raise DeltaInputError(f'{where}: "masses" lacks {", ".join(missing)} (needs {", ".join(keys)})')
    try:
        return LumpedMasses(*(masses[k] for k in keys))
    except DeltaInputError as exc:
        raise DeltaInputError(f"{where}: {exc}") from None


def make_compensator(
    name: str | GravityCompensator, params: DeltaParams = DEFAULT_PARAMS, calibration: str | Path | None = None
) -> GravityCompensator:
    """The static compensator called ``name`` (one of COMPENSATORS), or ``name`` itself.

    ``none``: all masses zero (the motors only render F_des); ``analytic``: the paper's eq. (19);
    ``calibrated``: the masses of a calibration file; ``exact``: the simulated device's own exact
    mass split, an oracle no real device has."""
    if isinstance(name, GravityCompensator):
        return name
    if not isinstance(name, str):
        raise DeltaInputError(f"compensator must be one of {COMPENSATORS} or a GravityCompensator, got {name!r}")
    if name == "none":
        return GravityCompensator(params, LumpedMasses(0.0, 0.0, 0.0))
    if name == "analytic":
        return GravityCompensator(params)
    if name == "calibrated":
        return GravityCompensator(params, load_calibration(calibration))
    if name == "exact":
        return GravityCompensator(params, LumpedMasses.exact_split(params))
    raise DeltaInputError(f"unknown compensator {name!r}; choose one of {COMPENSATORS}")
