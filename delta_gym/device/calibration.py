"""Deprecated alias of ``delta_gym.firmware.calibration`` (the module moved there); goes in the next
release. Its ``calibrate`` keeps the old signature: without a device it builds the nominal ``DeltaSim``."""

from __future__ import annotations

from delta_gym import deprecation
from delta_gym.device.sim import DeltaSim
from delta_gym.firmware import calibration as _moved
from delta_gym.progress import ProgressHook

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)


def calibrate(
    sim: DeltaSim | None = None,
    n_poses: int = 40,
    seed: int = _moved.CALIBRATION_SEED,
    progress: ProgressHook | None = None,
) -> _moved.CalibrationResult:
    """``firmware.calibration.calibrate`` on ``sim`` (default: the nominal simulated device)."""
    device = sim or DeltaSim()
    try:
        return _moved.calibrate(device, n_poses, seed, progress)
    finally:
        if sim is None:
            device.close()
