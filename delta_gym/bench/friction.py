"""The let-go guard on devices with other friction than the controllers' models hold.

A controller without a force sensor reads the hand through the virtual force sensor, whose model
holds the identified friction. Friction the model has and the device lacks reads as a hand pushing
along the motion, and a released handle may run on (``docs/controllers.md``, "Its friction margin").
``letgo_by_friction`` runs the benchmark's let-go section on devices whose Coulomb friction, motor and
bearing, is scaled, every controller's models left as they are: how much friction error each one
tolerates before it lets a released handle run. With ``identify``, each device's friction is first
identified on it (``firmware.identification``, as on a real device before any hand holds it) and every
controller's friction models hold that friction: what identifying on the device buys.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

from delta_gym.bench.compensation import cached_controllers
from delta_gym.bench.config import (
    BENCH_SEED_BASE,
    DIAGNOSE_SEED_BASE,
    FRICTION_LETGO_EPISODES,
    FRICTION_SCALES,
    BenchConfig,
)
from delta_gym.bench.parallel import run_units
from delta_gym.bench.sections import letgo_section
from delta_gym.control import Controller, ResidualPolicyController
from delta_gym.control.base import controller_env_kwargs
from delta_gym.control.exported import ExportedController
from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError, check_number
from delta_gym.firmware import identification
from delta_gym.firmware.controller_file import is_controller_folder
from delta_gym.firmware.dynamics_law import IdentifiedDynamicsLaw, make_residual_law
from delta_gym.firmware.identification import IDENTIFICATION_SEED, IdentificationResult, observer_friction_scale
from delta_gym.firmware.observer import MAX_FRICTION_SCALE
from delta_gym.progress import ProgressHook

#: The let-go guard (mm/s): a released handle moving slower is left where it came to rest.
LETGO_GUARD_MMPS = 1.0


def _check_scale(scale: object) -> float:
    return check_number(scale, "friction scale", 0.0, 10.0, low_open=True)


def scaled_coulomb(drive: DriveParams, scale: float) -> DriveParams:
    """``drive`` with its motor and bearing Coulomb friction times ``scale``."""
    scale = _check_scale(scale)
    return drive.replace(
        motor_coulomb_nm=drive.motor_coulomb_nm * scale, bearing_coulomb_nm=drive.bearing_coulomb_nm * scale
    )


def sensorless_controllers() -> list[str]:
    """The benchmark's controllers that read the virtual force sensor and no force sensor: those whose
    let-go rests on the identified friction."""
    out = []
    for c in cached_controllers():
        kwargs = controller_env_kwargs(c)
        if kwargs.get("observer") and not kwargs["force_sensor"]:
            out.append(c.name)
    return out


def letgo_config(episodes: int = FRICTION_LETGO_EPISODES, held_out: bool = False) -> BenchConfig:
    """The sweep's let-go episodes: on the diagnostics' training seeds (``DIAGNOSE_SEED_BASE``), or on
    the benchmark's held-out ones."""
    return BenchConfig(seed_base=BENCH_SEED_BASE if held_out else DIAGNOSE_SEED_BASE, letgo_episodes=episodes)


_LOADED: dict[str, Controller] = {}


def resolve_controller(spec: str) -> Controller:
    """A controller by a path on disk (a policy zip, a run folder or an exported controller folder),
    else by the benchmark's name for it. Loaded once per process."""
    if spec in _LOADED:
        return _LOADED[spec]
    path = Path(spec)
    if path.exists():
        ctrl = ExportedController.load(path) if is_controller_folder(path) else ResidualPolicyController.load(path)
    else:
        named = {c.name: c for c in cached_controllers()}
        if spec not in named:
            raise DeltaInputError(
                f"{spec!r} is neither a benchmark controller nor a policy or controller on disk: {sorted(named)}"
            )
        ctrl = named[spec]
    _LOADED[spec] = ctrl
    return ctrl


def identify_scaled_device(
    scale: float,
    duration_s: float = 20.0,
    seed: int = IDENTIFICATION_SEED,
    calibration: str | None = None,
    progress: ProgressHook | None = None,
) -> IdentificationResult:
    """The firmware's identification on the simulated device whose Coulomb friction is ``scale`` times
    the nominal one."""
    sim = DeltaSim(drive=scaled_coulomb(DriveParams(), scale))
    try:
        return identification.identify(sim, sim.drive, duration_s, seed, calibration, progress)
    finally:
        sim.close()


def identified_friction_scale(scale: float) -> float:
    """The ``observer_friction_scale`` identified on that device (``identify_scaled_device``, its
    default excitation): the identified Coulomb friction over the shipped model's."""
    return observer_friction_scale(identify_scaled_device(scale).dynamics)


def with_identified_friction(controller: Controller, scale: float) -> Controller:
    """A copy of ``controller`` whose friction models hold ``scale`` times the friction they held: its
    virtual force sensor's (its own ``observer_friction_scale``, a margin, kept in the product) and its
    1 kHz law's Coulomb friction, if the law feeds the identified friction forward (an
    ``IdentifiedDynamicsLaw``). ``controller`` itself if it has neither. Refuses a sensor's scale over
    ``MAX_FRICTION_SCALE``, as the env does."""
    kwargs = controller_env_kwargs(controller)
    law = getattr(controller, "residual_law", None)
    feeds_friction = isinstance(law, IdentifiedDynamicsLaw)
    if not kwargs.get("observer") and not feeds_friction:
        return controller
    out = copy.copy(controller)
    if kwargs.get("observer"):
        held = scale * float(kwargs.get("observer_friction_scale", 1.0))
        check_number(
            held, f"{controller.name}'s observer_friction_scale on the identified device", 0.0, MAX_FRICTION_SCALE
        )
        out.env_kwargs = {**(getattr(controller, "env_kwargs", None) or {}), "observer_friction_scale": held}
    if feeds_friction:
        spec = law.spec()
        spec["dynamics"]["coulomb_nm"] *= scale  # the identified Coulomb friction; nothing else was scaled
        out.residual_law = make_residual_law(spec, law.params)
    return out


@dataclass(frozen=True)
class _Unit:
    controller: str
    scale: float
    cfg: BenchConfig
    identified_scale: float | None = None  # None: the controller's models as they are


def _run_unit(unit: _Unit) -> dict:
    drive = scaled_coulomb(DriveParams(), unit.scale)
    ctrl = resolve_controller(unit.controller)
    if unit.identified_scale is not None:
        ctrl = with_identified_friction(ctrl, unit.identified_scale)
    got = letgo_section(ctrl, unit.cfg, drive=drive)
    kwargs = controller_env_kwargs(ctrl)
    held = float(kwargs.get("observer_friction_scale", 1.0)) if kwargs.get("observer") else None
    key = "letgo_drift_mmps"
    mean = got["values"][key]
    scales = {"observer_friction_scale": held, "identified_friction_scale": unit.identified_scale}
    if math.isinf(mean):  # an episode failed (or never released): no speed to average
        return {"letgo_mmps": None, "ci95": None, "failed": True, **scales}
    return {"letgo_mmps": mean, "ci95": [float(v) for v in got["ci95"][key]], "failed": False, **scales}


def letgo_by_friction(
    controllers: list[str],
    scales: tuple[float, ...] | list[float] = FRICTION_SCALES,
    cfg: BenchConfig | None = None,
    jobs: int = 1,
    progress: ProgressHook | None = None,
    identify: bool = False,
) -> dict[str, dict[float, dict]]:
    """``{controller: {scale: {"letgo_mmps", "ci95", "failed", "observer_friction_scale",
    "identified_friction_scale"}}}``: the benchmark's let-go section of each controller
    (``resolve_controller``) on a device whose Coulomb friction is each of ``scales`` times the nominal
    one. ``letgo_mmps`` and ``ci95`` are None where an episode failed; ``observer_friction_scale`` is the
    share of the shipped friction the virtual force sensor held (None without one). With ``identify``
    the friction is first identified on each device (``identified_friction_scale``, else None) and
    each controller's friction models hold it (``with_identified_friction``).
    ``cfg`` defaults to ``letgo_config()``. One unit per controller and scale on ``jobs`` workers."""
    controllers = list(dict.fromkeys(controllers))
    scales = sorted(dict.fromkeys(_check_scale(s) for s in scales))
    if not controllers:
        raise DeltaInputError("no controller given")
    if not scales:
        raise DeltaInputError("no friction scale given")
    for spec in controllers:
        resolve_controller(spec)  # a bad name fails here, before any worker starts
    cfg = letgo_config() if cfg is None else cfg
    identified: dict[float, float | None] = dict.fromkeys(scales)
    if identify:
        got = run_units(
            identified_friction_scale, scales, jobs, progress, stage="identify", label=lambda s: f"the device at x{s:g}"
        )
        identified = dict(zip(scales, got, strict=True))
        for spec in controllers:  # a scale the env would refuse fails here, not in a worker
            for s in scales:
                with_identified_friction(resolve_controller(spec), identified[s])
    units = [_Unit(c, s, cfg, identified[s]) for c in controllers for s in scales]
    got = run_units(
        _run_unit, units, jobs, progress, stage="let-go by friction", label=lambda u: f"{u.controller} at x{u.scale:g}"
    )
    out: dict[str, dict[float, dict]] = {c: {} for c in controllers}
    for u, r in zip(units, got, strict=True):
        out[u.controller][u.scale] = r
    return out
