"""Identification of the lumped dynamics (inertia and friction) from excitation data, as on a real device.

What a practitioner does without learning: drive the device along fast, varied motions with a PD
on the joint angles plus the calibrated gravity compensator, record the commanded torques and the
encoder angles, smooth and differentiate the angles offline (zero-phase, so without lag), subtract
the gravity model, and fit ``model.dynamics.LumpedDynamics`` by least squares: the model is linear
in its four parameters. Only what a real device knows enters the fit: encoders and commands. The
procedure runs on any ``firmware.protocol.BenchDevice``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.firmware.protocol import BenchDevice, DriveDatasheet
from delta_gym.model.dynamics import PARAMETERS, STICTION_SPEED_RADPS, LumpedDynamics, load_dynamics, regressor
from delta_gym.model.kinematics import forward_kinematics, inverse_kinematics, jacobian
from delta_gym.model.params import DeltaParams
from delta_gym.model.statics import GravityCompensator, make_compensator
from delta_gym.model.trajectory import reaching_motion
from delta_gym.progress import ProgressHook, report

#: Seed of the excitation motions (distinct from training, calibration and benchmark seeds).
IDENTIFICATION_SEED = 555
#: Centre of the excitation motions (m): the workspace centre the tasks start around.
EXCITATION_CENTRE_M = (0.22, 0.0, 0.0)
#: Gains of the excitation PD on the joint angles.
EXCITE_KP_NM_PER_RAD = 8.0
EXCITE_KD_NMS_PER_RAD = 0.15
#: Cutoff of the offline zero-phase smoothing of the encoder angles (Hz).
SMOOTHING_CUTOFF_HZ = 12.0


@dataclass
class IdentificationResult:
    """The identified parameters, the fit's quality and what the datasheet and masses say."""

    dynamics: LumpedDynamics
    n_samples: int
    residual_rms_nm: float
    explained_fraction: float  # 1 - var(residual) / var(dynamic torque)
    reference: dict[str, float]  # the same parameters from the datasheet and the link masses

    def write(self, path) -> object:
        return self.dynamics.write(
            path,
            n_samples=self.n_samples,
            residual_rms_nm=self.residual_rms_nm,
            explained_fraction=self.explained_fraction,
            reference=self.reference,
            note="identified by `delta-gym identify` from excitation data of the simulated device",
        )


def zero_phase_lowpass(x: np.ndarray, dt_s: float, cutoff_hz: float, passes: int = 2) -> np.ndarray:
    """First-order low-pass run forwards and backwards ``passes`` times along axis 0: no lag."""
    gain = 1.0 - math.exp(-2 * math.pi * cutoff_hz * dt_s)
    y = np.array(x, dtype=float)
    for _ in range(passes):
        for direction in (1, -1):
            seq = y[::direction]
            out = np.empty_like(seq)
            acc = seq[0].copy()
            for k in range(len(seq)):
                acc += gain * (seq[k] - acc)
                out[k] = acc
            y = out[::direction]
    return y


def record_excitation(
    device: BenchDevice,
    gravity: GravityCompensator,
    duration_s: float = 20.0,
    seed: int = IDENTIFICATION_SEED,
    progress: ProgressHook | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Track fast random reaches (2-10 cm in 0.25-0.8 s) with a PD plus ``gravity``; returns the
    encoder angles (n, 3) and the torques delivered at the disks (n, 3), one row per physics step."""
    rng = np.random.default_rng(seed)
    params, dt = device.params, device.dt_s
    path = reaching_motion(rng, EXCITATION_CENTRE_M, duration_s, params, (0.02, 0.10), (0.25, 0.8), pause_s=(0.0, 0.2))
    n = round(duration_s / dt)
    t = np.arange(n) * dt
    pos, vel, _ = path.sample_many(t)
    alpha_ref = inverse_kinematics(pos, params)
    alpha_dot_ref = np.linalg.solve(jacobian(alpha_ref, params), vel[..., None])[..., 0]
    device.reset(alpha_ref[0])
    enc = np.empty((n, 3))
    tau = np.empty((n, 3))
    prev = np.array(device.read_encoders())
    speed = np.zeros(3)
    smooth = 1.0 - math.exp(-2 * math.pi * 50.0 * dt)
    lim = device.torque_limit_nm
    for k in range(n):
        if k % 2000 == 0:
            report(progress, "excitation", k, n)
        a = np.array(device.read_encoders())
        speed += smooth * ((a - prev) / dt - speed)
        prev = a
        cmd = (
            gravity.torque(a)
            + EXCITE_KP_NM_PER_RAD * (alpha_ref[k] - a)
            + EXCITE_KD_NMS_PER_RAD * (alpha_dot_ref[k] - speed)
        )
        device.command_torques(cmd)
        device.advance()
        enc[k] = a
        tau[k] = np.clip(cmd, -lim, lim)  # what the amplifier delivers
    report(progress, "excitation", n, n)
    return enc, tau


def fit_dynamics(
    encoder_alpha_rad: np.ndarray,
    torque_nm: np.ndarray,
    gravity: GravityCompensator,
    dt_s: float,
    params: DeltaParams,
    stiction_speed_radps: float = STICTION_SPEED_RADPS,
    trim_s: float = 0.2,
) -> tuple[LumpedDynamics, float, float, int]:
    """Least-squares ``LumpedDynamics`` from encoder angles and delivered torques (both (n, 3)).

    Returns the parameters, the RMS residual (N m), the explained fraction of the dynamic torque's
    variance and the number of samples used (the filter's ends are trimmed)."""
    alpha_enc = np.asarray(encoder_alpha_rad, dtype=float)
    tau = np.asarray(torque_nm, dtype=float)
    if alpha_enc.shape != tau.shape or alpha_enc.ndim != 2 or alpha_enc.shape[1] != 3:
        raise DeltaInputError(f"encoder angles and torques must both be (n, 3), got {alpha_enc.shape}, {tau.shape}")
    trim = round(trim_s / dt_s)
    if len(alpha_enc) <= 2 * trim + 10:
        raise DeltaInputError(f"too few samples to identify: {len(alpha_enc)} (need > {2 * trim + 10})")
    alpha = zero_phase_lowpass(alpha_enc, dt_s, SMOOTHING_CUTOFF_HZ)
    alpha_dot = np.gradient(alpha, dt_s, axis=0)
    alpha_ddot = np.gradient(alpha_dot, dt_s, axis=0)
    handle = forward_kinematics(alpha, params)
    acc = np.gradient(np.gradient(handle, dt_s, axis=0), dt_s, axis=0)
    keep = slice(trim, len(alpha) - trim)
    y_mat = regressor(alpha[keep], alpha_dot[keep], alpha_ddot[keep], acc[keep], stiction_speed_radps, params)
    target = tau[keep] - gravity.torque(alpha[keep])
    theta, *_ = np.linalg.lstsq(y_mat.reshape(-1, len(PARAMETERS)), target.reshape(-1), rcond=None)
    resid = y_mat.reshape(-1, len(PARAMETERS)) @ theta - target.reshape(-1)
    explained = 1.0 - float(np.var(resid) / np.var(target))
    dyn = LumpedDynamics(*(max(0.0, float(v)) for v in theta), stiction_speed_radps=stiction_speed_radps)
    return dyn, float(np.sqrt(np.mean(resid**2))), explained, int(target.shape[0])


def reference_dynamics(params: DeltaParams, drive: DriveDatasheet) -> dict[str, float]:
    """What the masses and the datasheet say of the four parameters: the platform plus half the bars
    at P, each half disk (a thin half plate about its pivot) plus the reflected rotor inertia, and the
    drive's joint friction."""
    return {
        "platform_mass_kg": params.platform_mass_kg + 3 * params.parallelogram_mass_kg / 2,
        "disk_inertia_kgm2": params.disk_mass_kg * params.disk_radius_m**2 / 2 + drive.reflected_inertia_kgm2,
        "coulomb_nm": drive.joint_coulomb_nm,
        "viscous_nms": drive.joint_viscous_nms,
    }


def identify(
    device: BenchDevice,
    datasheet: DriveDatasheet,
    duration_s: float = 20.0,
    seed: int = IDENTIFICATION_SEED,
    calibration: str | None = None,
    progress: ProgressHook | None = None,
) -> IdentificationResult:
    """Record excitation data on ``device`` (e.g. the nominal simulated device, friction on) and fit;
    ``datasheet`` (its drive's figures, e.g. a ``DriveParams``) gives the reference to compare with."""
    params = device.params
    gravity = make_compensator("calibrated", params, calibration)
    enc, tau = record_excitation(device, gravity, duration_s, seed, progress)
    dyn, rms, explained, n = fit_dynamics(enc, tau, gravity, device.dt_s, params)
    return IdentificationResult(dyn, n, rms, explained, reference_dynamics(params, datasheet))


def observer_friction_scale(identified: LumpedDynamics, model: LumpedDynamics | None = None) -> float:
    """The ``observer_friction_scale`` that gives the virtual force sensor the Coulomb friction identified
    on a device: ``identified``'s Coulomb friction over ``model``'s, the friction the sensor's model
    holds (default: the shipped ``dynamics.json``). Below 1 on a device with less friction than that."""
    model = load_dynamics() if model is None else model
    if not model.coulomb_nm > 0.0:
        raise DeltaInputError(f"the model's Coulomb friction must be > 0 N m to scale it, got {model.coulomb_nm:g}")
    return identified.coulomb_nm / model.coulomb_nm
