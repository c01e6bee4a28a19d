"""Dither: a small periodic torque that keeps the joints out of static friction.

A held handle that stops is held by static friction with whatever force the hand left on it, and a
device without a force sensor cannot see that force: at rest the hand's force and the stiction that
balances it cancel in the virtual force sensor. Dither is the classical remedy for stiction in
servomechanisms: a zero-mean torque per joint, above the operator's motion, whose peaks carry the
joint past its breakaway torque, so that static friction acts as a smaller, smoother friction. The
servo loop adds ``amplitude_nm sin(2 pi frequency_hz t + 2 pi k / 3)`` to joint k (the three phases
apart, so that the handle's force circles rather than beats), on top of the static compensator and
the residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from delta_gym.errors import check_nonnegative, check_number
from delta_gym.model.config import as_option


@dataclass(frozen=True)
class Dither:
    """The dither's amplitude per joint (N m) and frequency (Hz). The defaults are the one setting of a
    grid (0.015-0.06 N m, 25-200 Hz) that lightened slow reaches on training seeds (docs, "Dither
    against static friction"); above 60 Hz the drive's inertia filters it out."""

    amplitude_nm: float = 0.03
    frequency_hz: float = 40.0
    #: scale it by the hand gate's and the contact gate's weights (off on a released handle and at a wall)
    gated: bool = True

    def __post_init__(self) -> None:
        check_nonnegative(self.amplitude_nm, "Dither.amplitude_nm")
        check_number(self.frequency_hz, "Dither.frequency_hz", 0.0, 500.0, low_open=True)


def as_dither(spec) -> Dither | None:
    """A ``Dither`` from True (the defaults), False/None (none), a dict of fields or a dither."""
    return as_option(spec, Dither, "dither")


class DitherSource:
    """The dither's torque at each servo tick, on plain floats."""

    def __init__(self, dither: Dither) -> None:
        self.dither = dither
        self._w = 2.0 * math.pi * dither.frequency_hz
        self._phases = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)

    def torque(self, t_s: float) -> tuple[float, float, float]:
        """Per joint (N m), ``t_s`` after the servo loop's reset."""
        a, wt, p = self.dither.amplitude_nm, self._w * t_s, self._phases
        return (a * math.sin(wt + p[0]), a * math.sin(wt + p[1]), a * math.sin(wt + p[2]))
