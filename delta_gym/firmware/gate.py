"""The device's gates: when the servo loop takes authority from the residual.

The contact gate: near a virtual object the residual hands its authority over to the rendering.

A feed-forward along the motion (a learned residual or the identified dynamics) makes free space
lighter, but at a wall it fights the rendered force: it brings the handle in faster, so the impact is
harder, and on a stiff wall its estimates of the bounce feed energy back in (the Z-width falls). A
real haptic renderer knows where its virtual objects are, so the servo loop scales the residual
(the control-rate action and the 1 kHz law together) by a weight that is 1 far from every surface,
falls linearly to 0 from ``on_m`` to ``off_m`` of clearance, and is 0 in contact. Free space is
untouched (infinite clearance); what the wall renders is the static compensator's alone.

The hand gate (``HandGate``) switches the control-rate residual off on a released handle; the
oscillation gate (``OscillationGate``) takes it down while the hand and the device ring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from delta_gym.errors import DeltaInputError, check_nonnegative, check_number, check_positive
from delta_gym.model.config import as_option


@dataclass(frozen=True)
class ContactGate:
    """Weight of the residual against the handle's clearance to the nearest virtual surface (m)."""

    #: Chosen on training seeds (walls 50,500-50,801; README, "The contact gate"): 10 / 40 mm kept
    #: every wall at or below the ungated static compensator's error but the tilted one (+0.6 %).
    off_m: float = 0.01
    on_m: float = 0.04
    #: put the weight and the clearance in the env's observation (off: a policy trained without the gate)
    observe: bool = True

    def __post_init__(self) -> None:
        check_nonnegative(self.off_m, "ContactGate.off_m")
        check_nonnegative(self.on_m, "ContactGate.on_m")
        if not self.on_m > self.off_m:
            raise DeltaInputError(f"ContactGate.on_m ({self.on_m}) must exceed off_m ({self.off_m})")

    def weight(self, clearance_m: float, in_contact: bool) -> float:
        """1 beyond ``on_m``, 0 within ``off_m`` or in contact, linear between."""
        if in_contact or clearance_m <= self.off_m:
            return 0.0
        if clearance_m >= self.on_m:  # free space: inf
            return 1.0
        return (clearance_m - self.off_m) / (self.on_m - self.off_m)


def as_gate(spec) -> ContactGate | None:
    """A ``ContactGate`` from True (the defaults), False/None (no gate), a dict of fields or a gate."""
    return as_option(spec, ContactGate, "contact_gate")


@dataclass(frozen=True)
class HandGate:
    """Switches the control-rate residual off while nobody holds the handle.

    Transparency is for a hand: on a released handle a residual trained to lighten the device pushes it
    away (36-53 mm/s of drift, measured on the free-space policies). The servo loop reads the hand's
    force every tick (the force sensor where the device has one, else the virtual force sensor's
    estimate); once its magnitude has stayed below ``release_force_n`` for ``hold_s`` the residual's
    weight is 0, and it is 1 again as soon as the force comes back. The 1 kHz law keeps its own
    release detection (``firmware.dynamics_law``)."""

    release_force_n: float = 0.05
    hold_s: float = 0.02
    #: Start every episode released: the residual is off until a hand's force is felt (a device is
    #: switched on with nobody holding it).
    start_released: bool = False
    #: With ``start_released``: the estimate is ignored (the residual stays off) for this long after a
    #: reset, while the estimators settle (s); the virtual force sensor reads a transient of a few
    #: tenths of a newton over its first tens of milliseconds.
    settle_s: float = 0.1
    #: Judge the virtual force sensor's estimate with the residual's own push taken out as well: a
    #: residual pushing a joint that static friction holds reads, to the observer, as a hand force of
    #: -J^-T tau (its model has no stiction), which would keep the gate open on a released handle. The
    #: handle counts as released when either the estimate or the estimate plus J^-T tau is small.
    explain_residual: bool = False

    def __post_init__(self) -> None:
        check_nonnegative(self.release_force_n, "HandGate.release_force_n")
        check_nonnegative(self.hold_s, "HandGate.hold_s")
        check_nonnegative(self.settle_s, "HandGate.settle_s")
        for name in ("start_released", "explain_residual"):
            if not isinstance(getattr(self, name), bool):
                raise DeltaInputError(f"HandGate.{name} must be True or False, got {getattr(self, name)!r}")


def as_hand_gate(spec) -> HandGate | None:
    """A ``HandGate`` from True (the defaults), False/None (none), a dict of fields or a gate."""
    return as_option(spec, HandGate, "hand_gate")


class ReleaseDetector:
    """Tells a released handle from a reading of the hand's force: released once the force's
    magnitude has stayed below ``release_force_n`` for ``hold_s``, held again as soon as it comes
    back. The hand gate and the fitted law's release detection both run one."""

    def __init__(self, release_force_n: float, hold_s: float) -> None:
        self.release_force_n = float(release_force_n)
        self.hold_s = float(hold_s)
        self.reset()

    def reset(self, released: bool = False) -> None:
        """Forget the past; ``released``: start as released (quiet since forever)."""
        self._quiet_since_s: float | None = -math.inf if released else None

    def released(
        self, time_s: float, force_n: tuple[float, float, float], other_n: tuple[float, float, float] | None = None
    ) -> bool:
        """Released once the force (or ``other_n``, if given and smaller) has stayed small for ``hold_s``."""
        f = force_n
        limit = self.release_force_n**2
        if f[0] * f[0] + f[1] * f[1] + f[2] * f[2] >= limit and (
            other_n is None or other_n[0] * other_n[0] + other_n[1] * other_n[1] + other_n[2] * other_n[2] >= limit
        ):
            self._quiet_since_s = None
            return False
        if self._quiet_since_s is None:
            self._quiet_since_s = time_s
        return time_s - self._quiet_since_s >= self.hold_s


@dataclass(frozen=True)
class OscillationGate:
    """Takes the control-rate residual down while the hand's force rings.

    A residual learned for one operator can make another one's grip resonate with the device: with the
    heavy arm and the firm grip at the corners of the Mix world's ranges (grip 1,500 N/m), the shipped
    residual over observer feedback drives a limit cycle at 13.5-13.7 Hz, 6-9 N in the virtual force
    sensor's estimate. Operators move the handle below about 5 Hz, so the servo loop watches the force
    it reads (the force sensor's reading where there is one, else the estimate) above the motion:
    through two first-order high-passes at ``highpass_hz``, its mean square through a low-pass at
    ``envelope_hz``, as the amplitude sqrt(2 e) of a sinusoid. While that amplitude exceeds
    ``threshold_n`` the held residual's weight falls by 1 per ``fall_s`` (down to ``min_weight``); below
    it, the weight climbs back by 1 per ``rise_s``. The 1 kHz law is not gated: observer feedback at its
    default gain holds every operator of the Mix world's ranges on its own.

    Defaults chosen on training seeds (docs, "The oscillation gate"): with the nominal operator the
    amplitude stays under 2 N on every free-space class, so the gate never acts; the slow recovery
    keeps a ringing hand's residual down for the rest of an episode instead of letting it ring again.
    """

    threshold_n: float = 2.0
    highpass_hz: float = 8.0
    envelope_hz: float = 10.0
    fall_s: float = 0.05
    rise_s: float = 30.0
    min_weight: float = 0.0

    def __post_init__(self) -> None:
        for name in ("threshold_n", "highpass_hz", "envelope_hz", "fall_s", "rise_s"):
            check_positive(getattr(self, name), f"OscillationGate.{name}")
        check_number(self.min_weight, "OscillationGate.min_weight", 0.0, 1.0)


def as_oscillation_gate(spec) -> OscillationGate | None:
    """An ``OscillationGate`` from True (the defaults), False/None (none), a dict of fields or a gate."""
    return as_option(spec, OscillationGate, "oscillation_gate")


class OscillationDetector:
    """The running state of an ``OscillationGate`` at a servo period ``dt_s``, on plain floats:
    ``weight(f)`` once per tick with the force read (three floats) gives the residual's weight."""

    def __init__(self, gate: OscillationGate, dt_s: float) -> None:
        self.gate = gate
        self._hp = math.exp(-2.0 * math.pi * gate.highpass_hz * dt_s)
        self._lp = 1.0 - math.exp(-2.0 * math.pi * gate.envelope_hz * dt_s)
        self._threshold_sq = 0.5 * gate.threshold_n**2  # on the mean square: amplitude^2 / 2
        self._fall = dt_s / gate.fall_s
        self._rise = dt_s / gate.rise_s
        self.reset()

    def reset(self) -> None:
        self._prev: tuple[float, float, float] | None = None
        self._y1 = self._y2 = (0.0, 0.0, 0.0)
        self._energy = 0.0
        #: The residual's weight now, in [min_weight, 1].
        self.value = 1.0

    @property
    def amplitude_n(self) -> float:
        """The envelope now: the amplitude (N) of a sinusoid with the filtered force's mean square."""
        return math.sqrt(2.0 * self._energy)

    def weight(self, f: tuple[float, float, float]) -> float:
        """Advance one tick with the force ``f`` (N) and return the weight."""
        p = self._prev
        self._prev = f
        if p is None:  # the first reading: nothing to difference yet
            return self.value
        a, y1, y2 = self._hp, self._y1, self._y2
        n0 = a * (y1[0] + f[0] - p[0])
        n1 = a * (y1[1] + f[1] - p[1])
        n2 = a * (y1[2] + f[2] - p[2])
        m0 = a * (y2[0] + n0 - y1[0])
        m1 = a * (y2[1] + n1 - y1[1])
        m2 = a * (y2[2] + n2 - y1[2])
        self._y1, self._y2 = (n0, n1, n2), (m0, m1, m2)
        self._energy += self._lp * (m0 * m0 + m1 * m1 + m2 * m2 - self._energy)
        w = self.value
        if self._energy > self._threshold_sq:
            w = max(self.gate.min_weight, w - self._fall)
        elif w < 1.0:
            w = min(1.0, w + self._rise)
        self.value = w
        return w
