"""Deprecated alias of ``delta_gym.firmware.identification`` (the module moved there); goes in the next
release. Its ``identify`` keeps the old signature: without a device it builds the nominal ``DeltaSim``."""

from __future__ import annotations

from delta_gym import deprecation
from delta_gym.device.sim import DeltaSim
from delta_gym.firmware import identification as _moved
from delta_gym.progress import ProgressHook

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)


def identify(
    sim: DeltaSim | None = None,
    duration_s: float = 20.0,
    seed: int = _moved.IDENTIFICATION_SEED,
    calibration: str | None = None,
    progress: ProgressHook | None = None,
) -> _moved.IdentificationResult:
    """``firmware.identification.identify`` on ``sim`` (default: the nominal simulated device)."""
    device = sim or DeltaSim()
    try:
        return _moved.identify(device, device.drive, duration_s, seed, calibration, progress)
    finally:
        if sim is None:
            device.close()
