"""Errors raised by the public API: every one is a ``ValueError`` subclass."""

from __future__ import annotations

import numpy as np


class DeltaInputError(ValueError):
    """Bad input: wrong shape, NaN or infinite entries, impossible parameters."""


class UnreachablePoseError(DeltaInputError):
    """A joint vector or handle position that the mechanism cannot reach."""


class SingularPoseError(DeltaInputError):
    """A pose at (or numerically at) a singularity, where the Jacobian is not defined."""


class MotionGenerationError(DeltaInputError):
    """No usable target was found: the start is at the workspace edge or the ranges are too tight."""


class SimulationError(RuntimeError):
    """The physics simulation blew up (NaN state) or a loop came apart."""


def bad_entries(mask: np.ndarray, limit: int = 5) -> str:
    """Describe the leading-axis indices where ``mask`` is true, for error messages."""
    idx = np.argwhere(np.atleast_1d(mask))
    shown = ", ".join(str(tuple(int(v) for v in row)) if len(row) > 1 else str(int(row[0])) for row in idx[:limit])
    more = f" and {len(idx) - limit} more" if len(idx) > limit else ""
    return f"{len(idx)} entr{'y' if len(idx) == 1 else 'ies'} at index {shown}{more}"


def as_vec3(x: np.typing.ArrayLike, name: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (..., 3), or raise DeltaInputError."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise DeltaInputError(f"{name} must have shape (..., 3), got shape {arr.shape}")
    finite = np.isfinite(arr).all(axis=-1)
    if not finite.all():
        raise DeltaInputError(f"{name} has NaN or infinite values: {bad_entries(~finite)}")
    return arr
