"""The let-go guard on devices with other friction than the controllers' models hold.

A controller without a force sensor reads the hand through the virtual force sensor, whose model
holds the identified friction. Friction the model has and the device lacks reads as a hand pushing
along the motion, and a released handle may run on (``docs/controllers.md``, "Its friction margin").
``letgo_by_friction`` runs the benchmark's let-go section on devices whose Coulomb friction, motor and
bearing, is scaled, every controller's models left as they are: how much friction error each one
tolerates before it lets a released handle run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from delta_gym.bench.compensation import cached_controllers
from delta_gym.bench.config import BenchConfig
from delta_gym.bench.parallel import run_units
from delta_gym.bench.sections import letgo_section
from delta_gym.control import Controller, ResidualPolicyController
from delta_gym.control.exported import ExportedController
from delta_gym.device.drive import DriveParams
from delta_gym.errors import DeltaInputError, check_number
from delta_gym.firmware.controller_file import is_controller_folder
from delta_gym.progress import ProgressHook

#: Scales of the device's Coulomb friction swept by default: from half the nominal one to 15 % more.
FRICTION_SCALES = (0.5, 0.6, 0.7, 0.75, 0.85, 1.0, 1.15)
#: The benchmark's sensorless controllers: the ones whose let-go rests on the identified friction.
SENSORLESS_CONTROLLERS = (
    "analytic+fitted law (1 kHz, observer)",
    "calibrated+observer feedback (1 kHz, gain 2)",
    "calibrated+SAC residual (sensorless, asymmetric critic)",
    "calibrated+observer feedback+SAC residual (sensorless, asymmetric critic)",
    "calibrated+SAC residual (sensorless, history 4)",
)
#: Let-go episodes per controller and friction (the benchmark's section runs 16).
LETGO_EPISODES = 8
#: The let-go guard (mm/s): a released handle moving slower is left where it came to rest.
LETGO_GUARD_MMPS = 1.0


def scaled_coulomb(drive: DriveParams, scale: float) -> DriveParams:
    """``drive`` with its motor and bearing Coulomb friction times ``scale``."""
    scale = check_number(scale, "friction scale", 0.0, 10.0, low_open=True)
    return drive.replace(
        motor_coulomb_nm=drive.motor_coulomb_nm * scale, bearing_coulomb_nm=drive.bearing_coulomb_nm * scale
    )


def resolve_controller(spec: str) -> Controller:
    """A controller by the benchmark's name for it, or a policy zip, a run folder or an exported
    controller folder on disk."""
    for c in cached_controllers():
        if c.name == spec:
            return c
    path = Path(spec)
    if path.exists():
        return ExportedController.load(path) if is_controller_folder(path) else ResidualPolicyController.load(path)
    known = sorted(c.name for c in cached_controllers())
    raise DeltaInputError(f"{spec!r} is neither a benchmark controller nor a policy or controller on disk: {known}")


@dataclass(frozen=True)
class _Unit:
    controller: str
    scale: float
    cfg: BenchConfig


def _run_unit(unit: _Unit) -> dict:
    drive = scaled_coulomb(DriveParams(), unit.scale)
    got = letgo_section(resolve_controller(unit.controller), unit.cfg, drive=drive)
    key = "letgo_drift_mmps"
    return {"letgo_mmps": got["values"][key], "ci95": list(got["ci95"][key])}


def letgo_by_friction(
    controllers: list[str],
    scales: tuple[float, ...] | list[float] = FRICTION_SCALES,
    cfg: BenchConfig | None = None,
    jobs: int = 1,
    progress: ProgressHook | None = None,
) -> dict[str, dict[float, dict]]:
    """``{controller: {scale: {"letgo_mmps", "ci95"}}}``: the benchmark's let-go section (``cfg``'s
    seeds; default the benchmark's, ``LETGO_EPISODES`` episodes) of each controller (``resolve_controller``)
    on a device whose Coulomb friction is each of ``scales`` times the nominal one. One unit per
    controller and scale on ``jobs`` workers."""
    if not controllers:
        raise DeltaInputError("no controller given")
    if not scales:
        raise DeltaInputError("no friction scale given")
    scales = [check_number(s, "friction scale", 0.0, 10.0, low_open=True) for s in scales]
    for spec in dict.fromkeys(controllers):
        resolve_controller(spec)  # a bad name fails here, before any worker starts
    cfg = BenchConfig(letgo_episodes=LETGO_EPISODES) if cfg is None else cfg
    units = [_Unit(c, s, cfg) for c in controllers for s in scales]
    got = run_units(
        _run_unit, units, jobs, progress, stage="let-go by friction", label=lambda u: f"{u.controller} at x{u.scale:g}"
    )
    out: dict[str, dict[float, dict]] = {c: {} for c in controllers}
    for u, r in zip(units, got, strict=True):
        out[u.controller][u.scale] = r
    return out
