"""Domain randomisation: device masses and drive parameters drawn per episode."""

from __future__ import annotations

import numpy as np

from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim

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


def randomize_dynamics(sim: DeltaSim, nominal: DriveParams, rng: np.random.Generator) -> dict[str, float]:
    """Draw every factor of RANDOMIZATION, apply them to ``sim`` and return the draws."""
    draws = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in RANDOMIZATION.items()}
    drive = nominal.replace(**{k: getattr(nominal, k) * draws[k] for k in draws if hasattr(nominal, k)})
    sim.set_dynamics(drive, draws["disk_mass_scale"], draws["bar_mass_scale"], draws["platform_mass_scale"])
    return draws
