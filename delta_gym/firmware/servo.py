"""The device controller's 1 kHz servo loop: what runs on a real haptic device between the encoders
and the motor drivers.

It talks to the device only through ``firmware.protocol.DeviceProtocol``. Each tick (one physics
step of a simulated device) the loop commands the drive with the torque it computed at the last
reading, advances the device one tick, and reads it again:

1. read the encoders (quantised disk angles, rad);
2. estimate joint velocity and acceleration: backward differences through first-order low-passes
   (the encoders' 0.26 mrad counts make raw differences useless);
3. the handle position from the FK of the encoder angles and its velocity estimate;
4. F_des, the force the virtual world renders at that estimated handle state (zero without one);
5. the static compensator T = dU/dalpha + J^T F_des;
6. the command: compensator + the held residual (the control-rate action, N m) + the 1 kHz
   residual law's torque, if there is a law. Optional guards shape the residual part: the hand gate
   (no action on a released handle), the oscillation gate (less while the hand's force rings), the
   contact gate (none near and in contact with a virtual object: ``firmware.gate``) and the soft
   boundary (a joint past its moving edge gets a spring-damper instead: ``firmware.safety``).

A *residual law* is any object with ``reset()`` and ``torque(state) -> (3,) N m``, called once per
tick with the loop's ``ServoState``: a structured feed-forward or an observer-based controller lives
there, as on a real device. The loop knows nothing of Gymnasium, of the operator or of learning.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from delta_gym.errors import DeltaInputError, check_number
from delta_gym.firmware.dither import Dither, DitherSource
from delta_gym.firmware.gate import ContactGate, HandGate, OscillationDetector, OscillationGate, ReleaseDetector
from delta_gym.firmware.observer import ForceObserver
from delta_gym.firmware.protocol import DeviceProtocol
from delta_gym.firmware.safety import SoftBoundary
from delta_gym.model.kinematics import fk_components, jacobian_inv_t_product_floats, make_fk_floats
from delta_gym.model.params import DeltaParams
from delta_gym.model.statics import GravityCompensator

#: Default cutoff of the velocity estimates (Hz).
VELOCITY_CUTOFF_HZ = 50.0
#: Default cutoff of the acceleration estimate (Hz).
ACCEL_CUTOFF_HZ = 20.0


class ForceField(Protocol):
    """A virtual world as the servo loop sees it: F_des (N) at an estimated handle state.

    Optional, on plain floats (used when present): ``force_floats(x, y, z, vx, vy, vz)`` (F_des as
    three floats) and ``clearance_floats(x, y, z)`` (distance to the nearest surface, m; for the
    contact gate, which otherwise takes a rendered force as contact and anything else as far)."""

    def force(self, position_m: np.ndarray, velocity_mps: np.ndarray) -> np.ndarray: ...


class ServoState:
    """What the device controller knows after its latest reading (SI units, base frame).

    A live view of its ``ServoLoop``: every attribute is read from the loop's current values (the
    loop itself runs on plain floats), as a new (3,) array; keep what you read, it does not change.

    Attributes: ``time_s``; ``alpha_rad`` (encoder angles), ``alpha_dot_radps``,
    ``alpha_ddot_radps2`` (velocity and acceleration estimates); ``handle_pos_m`` (FK of the encoder
    angles), ``handle_vel_mps`` (its velocity estimate); ``f_des_n`` (the force the virtual world
    renders on the operator's hand); ``compensator_torque_nm``; ``residual_torque_nm`` (the held
    control-rate residual); ``law_torque_nm`` (the 1 kHz residual law's share); ``command_torque_nm``
    (what the next tick sends to the drive); ``hand_force_est_n`` (the virtual force sensor's);
    ``hand_force_reading_n`` (the force sensor's latest reading, zero without one). Floats:
    ``clearance_m`` (to the nearest virtual surface, inf in free space), ``contact_gate_weight`` (the
    residual's share, 1 without a gate), ``hand_gate_weight`` (0 while the hand gate says the handle
    is released, else 1) and ``oscillation_gate_weight`` (the held residual's share the oscillation
    gate leaves, 1 without one); ``friction_model`` (the virtual force sensor's identified joint
    friction: Coulomb, viscous, 0)."""

    __slots__ = ("_loop",)

    #: attribute name -> the loop's float tuple behind it
    FLOATS = {
        "alpha_rad": "_enc",
        "alpha_dot_radps": "_ad",
        "alpha_ddot_radps2": "_add",
        "handle_pos_m": "_pos",
        "handle_vel_mps": "_pv",
        "f_des_n": "_fdes",
        "compensator_torque_nm": "_comp",
        "residual_torque_nm": "_res",
        "law_torque_nm": "_law",
        "command_torque_nm": "_cmd",
        "hand_force_est_n": "_fhat",
        "hand_force_reading_n": "_hread",
    }

    def __init__(self, loop: ServoLoop) -> None:
        self._loop = loop

    def floats(self, name: str) -> tuple[float, float, float]:
        """The 3-vector attribute ``name`` as three floats (no array made)."""
        return getattr(self._loop, self.FLOATS[name])

    @property
    def time_s(self) -> float:
        return self._loop.device.time_s if self._loop._read_once else 0.0

    alpha_rad = property(lambda self: np.array(self._loop._enc))
    alpha_dot_radps = property(lambda self: np.array(self._loop._ad))
    alpha_ddot_radps2 = property(lambda self: np.array(self._loop._add))
    handle_pos_m = property(lambda self: np.array(self._loop._pos))
    handle_vel_mps = property(lambda self: np.array(self._loop._pv))
    f_des_n = property(lambda self: np.array(self._loop._fdes))
    compensator_torque_nm = property(lambda self: np.array(self._loop._comp))
    residual_torque_nm = property(lambda self: np.array(self._loop._res))
    law_torque_nm = property(lambda self: np.array(self._loop._law))
    command_torque_nm = property(lambda self: np.array(self._loop._cmd))
    hand_force_est_n = property(lambda self: np.array(self._loop._fhat))  # the observer's, zero without one
    hand_force_reading_n = property(lambda self: np.array(self._loop._hread))
    clearance_m = property(lambda self: self._loop._clear)
    contact_gate_weight = property(lambda self: self._loop._gate_w)
    hand_gate_weight = property(lambda self: self._loop._hand_w)
    oscillation_gate_weight = property(lambda self: self._loop._osc_w)

    @property
    def friction_model(self) -> tuple[float, float, float]:
        """The virtual force sensor's joint friction model, as identified: (Coulomb N m, viscous N m s,
        0); zeros without one."""
        observer = self._loop.observer
        if observer is None:
            return (0.0, 0.0, 0.0)
        return (observer.friction.coulomb_nm, observer.friction.viscous_nms, 0.0)


class ResidualLaw(Protocol):
    """A residual torque computed at the servo rate from the loop's state."""

    def reset(self) -> None: ...

    def torque(self, state: ServoState) -> np.ndarray: ...


class VelocityEstimator:
    """Backward difference of a quantised signal through a first-order low-pass (cutoff in Hz).

    The array form of the estimator that ``ServoLoop`` runs on floats (the same arithmetic)."""

    def __init__(self, dt_s: float, cutoff_hz: float) -> None:
        self.dt_s = dt_s
        self.gain = low_pass_gain(dt_s, cutoff_hz)
        self.prev = np.zeros(3)
        self.value = np.zeros(3)

    def reset(self, x: np.ndarray) -> None:
        self.prev = np.array(x, dtype=float)
        self.value = np.zeros(3)

    def update(self, x: np.ndarray) -> np.ndarray:
        raw = (x - self.prev) / self.dt_s
        self.prev = x
        self.value = self.value + self.gain * (raw - self.value)
        return self.value


def low_pass_gain(dt_s: float, cutoff_hz: float) -> float:
    """Gain of a first-order discrete low-pass at ``cutoff_hz`` sampled every ``dt_s``."""
    return 1.0 - math.exp(-2 * math.pi * cutoff_hz * dt_s)


def encoder_fk(alpha, params: DeltaParams) -> np.ndarray:
    """Handle position (m) of three disk angles: the scalar closed-form FK (a few microseconds)."""
    return np.array(encoder_fk_floats(float(alpha[0]), float(alpha[1]), float(alpha[2]), params))


def encoder_fk_floats(a0: float, a1: float, a2: float, params: DeltaParams) -> tuple[float, float, float]:
    """``encoder_fk`` on three floats, returning three floats."""
    cos, sin = math.cos, math.sin
    (x, y, z), _, _ = fk_components([cos(a0), cos(a1), cos(a2)], [sin(a0), sin(a1), sin(a2)], params, math)
    return (x, y, z)


_ZERO3 = (0.0, 0.0, 0.0)


class ServoLoop:
    """The device controller around one device (see the module docstring), on plain floats.

    Args:
        device: the device (a ``DeviceProtocol``, e.g. a ``DeltaSim``); one tick is one of its ticks
            (for a simulator, one physics step: the servo rate is its physics rate).
        compensator: the static compensator of step 5.
        velocity_cutoff_hz, accel_cutoff_hz: cutoffs of the velocity and acceleration estimates.
        residual_law: an optional 1 kHz residual law (see ``ResidualLaw``).
        observer: an optional virtual force sensor (``firmware.observer.ForceObserver``) updated every
            tick before the reading, its estimate in ``ServoState.hand_force_est_n``.
        contact_gate: an optional ``firmware.gate.ContactGate`` scaling the residual (held action and
            law together) down near the virtual world's surfaces and to zero in contact.
        soft_boundary: an optional ``firmware.safety.SoftBoundary``: a joint past its (moving) edge
            gets the boundary's torque instead of the residual.
        hand_gate: an optional ``firmware.gate.HandGate``: the held residual is off while the hand's
            force (``set_hand_force_reading``, else the observer's estimate) says nobody holds the handle.
        oscillation_gate: an optional ``firmware.gate.OscillationGate``: the held residual is taken down
            while that force rings above the operator's motion.
        dither: an optional ``firmware.dither.Dither``: a small periodic torque per joint against
            static friction, added to the command (scaled by the hand and contact gates if ``gated``).
    """

    def __init__(
        self,
        device: DeviceProtocol,
        compensator: GravityCompensator,
        velocity_cutoff_hz: float = VELOCITY_CUTOFF_HZ,
        accel_cutoff_hz: float = ACCEL_CUTOFF_HZ,
        residual_law: ResidualLaw | None = None,
        observer: ForceObserver | None = None,
        contact_gate: ContactGate | None = None,
        soft_boundary: SoftBoundary | None = None,
        hand_gate: HandGate | None = None,
        oscillation_gate: OscillationGate | None = None,
        dither: Dither | None = None,
    ) -> None:
        if not isinstance(device, DeviceProtocol):
            raise DeltaInputError(f"device must provide the firmware's DeviceProtocol, got {type(device).__name__}")
        if not isinstance(compensator, GravityCompensator):
            raise DeltaInputError(f"compensator must be a GravityCompensator, got {type(compensator).__name__}")
        nyquist = 0.5 / device.dt_s
        for name, value in (("velocity_cutoff_hz", velocity_cutoff_hz), ("accel_cutoff_hz", accel_cutoff_hz)):
            check_number(value, name, 0.0, nyquist, low_open=True)
        if residual_law is not None and not (
            callable(getattr(residual_law, "torque", None)) and callable(getattr(residual_law, "reset", None))
        ):
            raise DeltaInputError(f"residual_law needs reset() and torque(state), got {type(residual_law).__name__}")
        self.device = device
        self.compensator = compensator
        self.residual_law = residual_law
        self.observer = observer
        for name, value, cls in (
            ("contact_gate", contact_gate, ContactGate),
            ("soft_boundary", soft_boundary, SoftBoundary),
            ("hand_gate", hand_gate, HandGate),
            ("oscillation_gate", oscillation_gate, OscillationGate),
            ("dither", dither, Dither),
        ):
            if value is not None and not isinstance(value, cls):
                raise DeltaInputError(f"{name} must be a {cls.__name__} or None, got {type(value).__name__}")
        self.contact_gate = contact_gate
        self.soft_boundary = soft_boundary
        self.hand_gate = hand_gate
        self._release = None if hand_gate is None else ReleaseDetector(hand_gate.release_force_n, hand_gate.hold_s)
        self._hand_reading: tuple[float, float, float] | None = None
        self._hand_w = 1.0
        self.oscillation_gate = oscillation_gate
        self._osc = None if oscillation_gate is None else OscillationDetector(oscillation_gate, device.dt_s)
        self._osc_w = 1.0
        self.dither = dither
        self._dither = None if dither is None else DitherSource(dither)
        self._dth = _ZERO3
        self._reset_time_s = 0.0
        self._bound = (None, None, None)
        #: Servo ticks on which the soft boundary held at least one joint (since construction).
        self.boundary_ticks = 0
        self._clear = math.inf
        self._gate_w = 1.0
        self._fhat = _ZERO3
        dt = device.dt_s
        self._dt = dt
        self._fk = make_fk_floats(device.params)
        self._gv = low_pass_gain(dt, velocity_cutoff_hz)
        self._ga = low_pass_gain(dt, accel_cutoff_hz)
        self.force_field = None
        self._read_once = False
        self._enc = self._enc_prev = self._ad = self._add = _ZERO3
        self._pos = self._pv = self._fdes = _ZERO3
        self._comp = self._res = self._law = self._cmd = _ZERO3
        self.state = ServoState(self)

    @property
    def dt_s(self) -> float:
        return self.device.dt_s

    @property
    def sim(self) -> DeviceProtocol:
        """The device (its name in earlier releases)."""
        return self.device

    @property
    def force_field(self) -> ForceField | None:
        """The virtual world that renders F_des (None: F_des = 0)."""
        return self._field

    @force_field.setter
    def force_field(self, field: ForceField | None) -> None:
        self._field = field
        # Its float paths, looked up once here rather than every tick.
        self._force_floats = getattr(field, "force_floats", None)
        self._clearance_floats = getattr(field, "clearance_floats", None)

    # -- float views for inner loops
    @property
    def f_des_floats(self) -> tuple[float, float, float]:
        """F_des (N) of the latest reading, three floats."""
        return self._fdes

    @property
    def command_floats(self) -> tuple[float, float, float]:
        return self._cmd

    @property
    def _hread(self) -> tuple[float, float, float]:
        """The force sensor's latest reading, zero before the first (``ServoState.hand_force_reading_n``)."""
        return self._hand_reading or _ZERO3

    def reset(self, force_field: ForceField | None = None) -> ServoState:
        """Start from the device's current (just reset) state: filters at rest, no residual.
        ``force_field`` renders F_des from now on (None: F_des = 0)."""
        self.force_field = force_field
        a = self.device.read_encoders()
        self._enc_prev = a
        self._fhat = _ZERO3
        if self.observer is not None:
            self.observer.reset(a)
        self._pos = encoder_fk_floats(a[0], a[1], a[2], self.device.params)
        self._ad = self._add = self._pv = _ZERO3
        self._res = self._law = self._dth = _ZERO3
        self._hand_reading = None
        self._hand_w = 1.0
        self._osc_w = 1.0
        if self._osc is not None:
            self._osc.reset()
        self._reset_time_s = self.device.time_s
        if self._release is not None:
            self._release.reset(self.hand_gate.start_released)
            self._hand_w = 0.0 if self.hand_gate.start_released else 1.0
        if self.residual_law is not None:
            self.residual_law.reset()
        self._sense()
        self._read_once = True
        return self.state

    def set_hand_force_reading(self, force_n: tuple[float, float, float]) -> None:
        """The force sensor's reading of the hand's force (N, three floats), for the hand gate and the
        1 kHz law (``ServoState.hand_force_reading_n``); without readings the gate uses the observer's
        estimate."""
        self._hand_reading = force_n

    def set_residual(self, torque_nm) -> None:
        """Hold ``torque_nm`` (3 values, N m) as the control-rate residual from the next tick on."""
        self._res = (float(torque_nm[0]), float(torque_nm[1]), float(torque_nm[2]))
        self._command()

    def tick(self) -> None:
        """Command the drive, advance the device one tick, read it and compute the next command."""
        cmd = self._cmd
        device = self.device
        device.command_torques(cmd)
        device.advance()
        if self.observer is not None:
            self._fhat = self.observer.update_floats(device.read_encoders(), cmd)
        self._sense()

    def _command(self) -> None:
        c, r = self._comp, self._res
        h = self._hand_w * self._osc_w
        if h != 1.0:
            r = (h * r[0], h * r[1], h * r[2])
        if self.residual_law is not None:
            w = self._law
            r = (r[0] + w[0], r[1] + w[1], r[2] + w[2])
        g = self._gate_w
        if g != 1.0:
            r = (g * r[0], g * r[1], g * r[2])
        d = self._dth
        if d is not _ZERO3:
            k = self._hand_w * g if self.dither.gated else 1.0
            r = (r[0] + k * d[0], r[1] + k * d[1], r[2] + k * d[2])
        b = self._bound
        if b[0] is not None or b[1] is not None or b[2] is not None:
            # The closed chain couples the joints: a residual left on the others drives the held one on.
            r = tuple(0.0 if b[k] is None else b[k] for k in range(3))
        self._cmd = (c[0] + r[0], c[1] + r[1], c[2] + r[2])

    def _update_hand_gate(self, ca, sa) -> None:
        gate = self.hand_gate
        if gate.start_released and self.device.time_s - self._reset_time_s < gate.settle_s:
            self._hand_w = 0.0
            return
        # The force sensor's reading if there is one; else the virtual force sensor's estimate, as the
        # 1 kHz law corrects it (a law's gravity correction, part of the command, would otherwise read
        # as a hand force of the same size and keep the gate open on a released handle).
        f = self._hand_reading
        other = None
        if f is None:
            f = getattr(self.residual_law, "hand_force_n", None) or self._fhat
            r, w = self._res, self._osc_w  # the residual as the oscillation gate lets it push
            if w != 1.0:
                r = (w * r[0], w * r[1], w * r[2])
            if gate.explain_residual and self._hand_w != 0.0 and r != _ZERO3:
                push = jacobian_inv_t_product_floats(ca, sa, self._pos, r, self.device.params)
                other = (f[0] + push[0], f[1] + push[1], f[2] + push[2])
        self._hand_w = 0.0 if self._release.released(self.device.time_s, f, other) else 1.0

    def _sense(self) -> None:
        device = self.device
        dt, gv, ga = self._dt, self._gv, self._ga
        a = device.read_encoders()
        a0, a1, a2 = a
        cos, sin = math.cos, math.sin
        ca = (cos(a0), cos(a1), cos(a2))
        sa = (sin(a0), sin(a1), sin(a2))
        x, y, z, disc, det2 = self._fk(ca[0], ca[1], ca[2], sa[0], sa[1], sa[2])
        # Backward differences through first-order low-passes (the arithmetic of VelocityEstimator).
        p, v = self._enc_prev, self._ad
        ad0 = v[0] + gv * ((a0 - p[0]) / dt - v[0])
        ad1 = v[1] + gv * ((a1 - p[1]) / dt - v[1])
        ad2 = v[2] + gv * ((a2 - p[2]) / dt - v[2])
        p, v = self._ad, self._add
        self._add = (
            v[0] + ga * ((ad0 - p[0]) / dt - v[0]),
            v[1] + ga * ((ad1 - p[1]) / dt - v[1]),
            v[2] + ga * ((ad2 - p[2]) / dt - v[2]),
        )
        p, v = self._pos, self._pv
        pv = (
            v[0] + gv * ((x - p[0]) / dt - v[0]),
            v[1] + gv * ((y - p[1]) / dt - v[1]),
            v[2] + gv * ((z - p[2]) / dt - v[2]),
        )
        pos = (x, y, z)
        self._enc = self._enc_prev = a
        self._ad = (ad0, ad1, ad2)
        self._pos = pos
        self._pv = pv
        field = self.force_field
        if field is None:
            f = _ZERO3
            self._clear = math.inf
        else:
            force_floats = self._force_floats
            if force_floats is not None:
                f = force_floats(x, y, z, pv[0], pv[1], pv[2])
            else:
                fa = field.force(np.array(pos), np.array(pv))
                f = (float(fa[0]), float(fa[1]), float(fa[2]))
            clearance = self._clearance_floats
            if clearance is not None:
                self._clear = clearance(x, y, z)
            else:
                self._clear = 0.0 if f != _ZERO3 else math.inf
        self._fdes = f
        if self.soft_boundary is not None:
            self._bound = self.soft_boundary.torque_floats(a, self._ad, device.params)
            if self._bound != (None, None, None):
                self.boundary_ticks += 1
        gate = self.contact_gate
        if gate is not None:
            self._gate_w = gate.weight(self._clear, f[0] != 0.0 or f[1] != 0.0 or f[2] != 0.0)
        self._comp = self.compensator.torque_floats(ca, sa, pos, disc, det2, f)
        if self.residual_law is not None:
            law = self.residual_law.torque(self.state)  # an array or three floats
            self._law = (float(law[0]), float(law[1]), float(law[2]))
        if self._release is not None:
            self._update_hand_gate(ca, sa)
        if self._osc is not None:
            self._osc_w = self._osc.weight(self._hand_reading or self._fhat)
        if self._dither is not None:
            self._dth = self._dither.torque(device.time_s - self._reset_time_s)
        self._command()
