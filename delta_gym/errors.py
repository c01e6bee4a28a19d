"""Errors raised by the public API, and the input checks that raise them.

Every bad input raises a ``DeltaInputError`` (a ``ValueError``) or one of its subclasses, with a
message that names the argument and the allowed range; a simulation that blows up raises
``SimulationError``. The helpers below are the one place where numbers and arrays are checked, so
that every layer words its errors the same way.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from collections.abc import Sequence

import numpy as np


class DeltaInputError(ValueError):
    """Bad input: wrong shape, NaN or infinite entries, impossible parameters."""


class UnreachablePoseError(DeltaInputError):
    """A joint vector or handle position that the mechanism cannot reach."""


class SingularPoseError(DeltaInputError):
    """A pose at (or numerically at) a singularity, where the Jacobian is not defined."""


class MotionGenerationError(DeltaInputError):
    """No usable target was found: the start is at the workspace edge or the ranges are too tight."""


class ClosedError(DeltaInputError):
    """A simulation or env used after ``close()``."""


class SimulationError(RuntimeError):
    """The physics simulation blew up (NaN state) or a loop came apart."""


_URL_PASSWORD = re.compile(r"(?P<head>[A-Za-z][A-Za-z0-9+.-]*://[^/:@\s]*:)[^@\s]*@")


def redact_url(text: object) -> str:
    """``text`` with the password of every URL in it replaced by ``***``
    (``postgresql://user:***@host/db``): what logs, files and error messages may show of a
    storage URL."""
    return _URL_PASSWORD.sub(lambda m: f"{m['head']}***@", str(text))


def bad_entries(mask: np.ndarray, limit: int = 5) -> str:
    """Describe the leading-axis indices where ``mask`` is true, for error messages."""
    idx = np.argwhere(np.atleast_1d(mask))
    shown = ", ".join(str(tuple(int(v) for v in row)) if len(row) > 1 else str(int(row[0])) for row in idx[:limit])
    more = f" and {len(idx) - limit} more" if len(idx) > limit else ""
    return f"{len(idx)} entr{'y' if len(idx) == 1 else 'ies'} at index {shown}{more}"


def as_float_array(x: object, name: str) -> np.ndarray:
    """``x`` as a float64 array; strings, ragged nesting, complex and object arrays raise DeltaInputError
    (numpy would raise its own ValueError, or silently drop an imaginary part)."""
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError) as exc:
        raise DeltaInputError(f"{name} must be a real numeric array, got {type(x).__name__} ({exc})") from None
    if arr.dtype.kind not in "fiub":
        raise DeltaInputError(f"{name} must be a real numeric array, got dtype {arr.dtype} ({type(x).__name__})")
    return arr if arr.dtype == np.float64 else arr.astype(np.float64)


def as_vec3(x: np.typing.ArrayLike, name: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (..., 3), or raise DeltaInputError."""
    arr = as_float_array(x, name)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise DeltaInputError(f"{name} must have shape (..., 3), got shape {arr.shape}")
    finite = np.isfinite(arr).all(axis=-1)
    if not finite.all():
        raise DeltaInputError(f"{name} has NaN or infinite values: {bad_entries(~finite)}")
    return arr


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"


def check_number(
    value: object,
    name: str,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite float inside [low, high] (an end is excluded when ``*_open``), else a
    DeltaInputError that names ``name`` and the interval. Booleans, strings and complex numbers are
    not numbers here."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
    v = float(value) if ok else math.nan  # type: ignore[arg-type]
    if ok and math.isfinite(v):
        ok = (low is None or (v > low if low_open else v >= low)) and (
            high is None or (v < high if high_open else v <= high)
        )
    else:
        ok = False
    if not ok:
        raise DeltaInputError(
            f"{name} must be a finite number in {_interval(low, high, low_open, high_open)}, got {value!r}"
        )
    return v


def check_positive(value: object, name: str) -> float:
    """A finite number > 0."""
    return check_number(value, name, 0.0, low_open=True)


def check_nonnegative(value: object, name: str) -> float:
    """A finite number >= 0."""
    return check_number(value, name, 0.0)


def check_int(value: object, name: str, low: int | None = None, high: int | None = None) -> int:
    """An integer (not a bool, not a float) inside [low, high]."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)
    if ok:
        v = int(value)  # type: ignore[arg-type]
        ok = (low is None or v >= low) and (high is None or v <= high)
    if not ok:
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise DeltaInputError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return v


def check_choice(value: object, name: str, choices: Sequence[str]) -> str:
    """One of ``choices`` (strings); the error names the closest choice."""
    if not (isinstance(value, str) and value in choices):
        close = difflib.get_close_matches(str(value), list(choices), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise DeltaInputError(f"unknown {name} {value!r}{hint}; {name} must be one of {', '.join(map(repr, choices))}")
    return value


def check_range(value: object, name: str, low: float = 0.0) -> tuple[float, float]:
    """A (lo, hi) pair of finite numbers with low <= lo <= hi (the ranges tasks draw from)."""
    try:
        lo, hi = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise DeltaInputError(f"{name} must be a pair (lo, hi) with {low:g} <= lo <= hi, got {value!r}") from None
    lo_f = check_number(lo, f"{name}[0]", low)
    hi_f = check_number(hi, f"{name}[1]", lo_f)
    return lo_f, hi_f
