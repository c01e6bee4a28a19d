"""Domain randomisation: device masses and drive parameters drawn per episode."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError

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


def as_randomization(value: object) -> dict[str, tuple[float, float]] | None:
    """The env's ``randomize`` option as the ranges it draws, or None for the nominal device.

    True draws every range of RANDOMIZATION; a mapping draws only its own keys (RANDOMIZATION's
    names, each a (low, high) multiplier with 0 < low <= high) and leaves the rest nominal, e.g.
    ``{"motor_coulomb_nm": (0.7, 1.0), "bearing_coulomb_nm": (0.7, 1.0)}`` for a device whose friction
    is at most the nominal one.
    """
    if isinstance(value, bool | np.bool_):
        return dict(RANDOMIZATION) if value else None
    if not isinstance(value, Mapping):
        raise DeltaInputError(f"randomize must be True, False or a dict of ranges, got {value!r}")
    ranges: dict[str, tuple[float, float]] = {}
    for key in RANDOMIZATION:  # RANDOMIZATION's order, so a draw does not depend on the dict's order
        if key not in value:
            continue
        bounds = value[key]
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise DeltaInputError(f"randomize[{key!r}] must be a (low, high) pair, got {bounds!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise DeltaInputError(f"randomize[{key!r}] must have 0 < low <= high, got {bounds!r}")
        ranges[key] = (lo, hi)
    unknown = sorted(set(value) - set(RANDOMIZATION))
    if unknown:
        raise DeltaInputError(f"randomize has unknown keys {unknown}; known: {sorted(RANDOMIZATION)}")
    return ranges or None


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
