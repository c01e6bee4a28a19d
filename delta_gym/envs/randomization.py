"""Domain randomisation: device masses and drive parameters drawn per episode."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError, check_number
from delta_gym.firmware.observer import MAX_FRICTION_SCALE

#: Ranges as (low, high) multipliers of the nominal value, drawn uniformly per episode from the
#: env's generator. Keys are ``DriveParams`` fields or the three mass groups of ``DeltaSim.set_dynamics``.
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

_MASS_KEYS = ("disk_mass_scale", "bar_mass_scale", "platform_mass_scale")
#: Largest multiplier a range may reach.
MAX_SCALE = 10.0


def as_randomization(value: object) -> dict[str, tuple[float, float]] | None:
    """The env's ``randomize`` option as the ranges it draws, or None for the nominal device.

    True draws every range of RANDOMIZATION; a mapping draws only its own keys (RANDOMIZATION's
    names, each a (low, high) multiplier with 0 < low <= high <= MAX_SCALE) and leaves the rest
    nominal, e.g. ``{"motor_coulomb_nm": (0.7, 1.0), "bearing_coulomb_nm": (0.7, 1.0)}`` for a device
    whose friction is at most the nominal one.
    """
    if isinstance(value, bool | np.bool_):
        return dict(RANDOMIZATION) if value else None
    if not isinstance(value, Mapping) or not value:
        raise DeltaInputError(f"randomize must be True, False or a non-empty dict of ranges, got {value!r}")
    unknown = sorted(map(repr, set(value) - set(RANDOMIZATION)))
    if unknown:
        raise DeltaInputError(f"randomize has unknown keys {unknown}; known: {sorted(RANDOMIZATION)}")
    ranges: dict[str, tuple[float, float]] = {}
    for key in (k for k in RANDOMIZATION if k in value):  # RANDOMIZATION's order: draws do not hang on the dict's
        bounds = value[key]
        pair = isinstance(bounds, Sequence | np.ndarray) and not isinstance(bounds, str | bytes)
        if not pair or len(bounds) != 2:
            raise DeltaInputError(f"randomize[{key!r}] must be a (low, high) pair, got {bounds!r}")
        lo, hi = (check_number(b, f"randomize[{key!r}]", 0.0, MAX_SCALE, low_open=True) for b in bounds)
        if lo > hi:
            raise DeltaInputError(f"randomize[{key!r}] must have low <= high, got {bounds!r}")
        ranges[key] = (lo, hi)
    return ranges


def randomize_dynamics(
    sim: DeltaSim,
    nominal: DriveParams,
    rng: np.random.Generator,
    ranges: Mapping[str, tuple[float, float]] = RANDOMIZATION,
) -> dict[str, float]:
    """Draw every factor of ``ranges``, apply them to ``sim`` and return the draws."""
    draws = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in ranges.items()}
    drive = nominal.replace(**{k: getattr(nominal, k) * v for k, v in draws.items() if hasattr(nominal, k)})
    sim.set_dynamics(drive, *(draws.get(k, 1.0) for k in _MASS_KEYS))
    return draws


def identified_coulomb_scale(drive: DriveParams, nominal: DriveParams) -> float:
    """The drawn device's joint Coulomb friction (motor and bearing) over the nominal device's, exactly:
    what identifying its friction finds (``delta-gym identify`` finds it within 0.04, low at low
    friction), as a share of the shipped identified model's."""
    return drive.joint_coulomb_nm / nominal.joint_coulomb_nm if nominal.joint_coulomb_nm > 0 else 1.0


def check_observer_per_device(
    ranges: Mapping[str, tuple[float, float]] | None, nominal: DriveParams, margin: float, observer: bool
) -> None:
    """The env's ``observer_per_device`` checks: it needs the virtual force sensor, and the most friction
    a draw can give it (the ranges' tops, times ``margin``) stays within its bound."""
    if not observer:
        raise DeltaInputError("observer_per_device needs observer=True (it sets the virtual force sensor's friction)")
    if ranges is None:
        return  # the nominal device: the shipped identified friction, as without the option
    top = {k: ranges[k][1] * getattr(nominal, k) for k in ("motor_coulomb_nm", "bearing_coulomb_nm") if k in ranges}
    check_number(  # the drawn scale, and that times the margin, stay within the virtual force sensor's bound
        max(1.0, margin) * identified_coulomb_scale(nominal.replace(**top), nominal),
        "the largest Coulomb friction randomize draws, times observer_friction_scale if over 1 (observer_per_device)",
        0.0,
        MAX_FRICTION_SCALE,
    )
