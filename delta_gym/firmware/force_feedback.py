"""Force feedback at 1 kHz: the handle's force sensor closes a loop around the device.

``ForceFeedbackLaw`` adds J^T (gain F_s), where F_s is the force sensor's reading of the hand's force
on the handle, every servo tick (``source="observer"``: the virtual force sensor's estimate instead,
for a device without a sensor). The hand then moves the device as if the device's own friction,
inertia and gravity error were 1 / (1 + gain) of what they are: the classical closed-loop force
control of haptic devices (Carignan and Cleary, "Closed-loop force control for haptic simulation of
virtual environments", Haptics-e 1(2), 2000). It runs behind the hand gate (a released handle gets no
push from the sensor's offset and noise) and, as every residual law, behind the contact gate (a wall is
the rendering's business).

``FORCE_FEEDBACK_GAIN`` is chosen on training seeds (docs, "Force feedback at 1 kHz"). The simulated
device has no structural modes between the sensor and the motors (links and handle are rigid, the
cable is rigid by default), which on a real device bound the gain that stays stable; the default stays
well inside the range found stable here for that reason.
"""

from __future__ import annotations

import math

from delta_gym.errors import DeltaInputError, check_choice, check_nonnegative, check_positive
from delta_gym.firmware.servo import ServoState
from delta_gym.model.kinematics import jacobian_t_product_floats
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

#: The default feedback gain (dimensionless: motor force per newton the hand puts on the handle).
FORCE_FEEDBACK_GAIN = 4.0
#: The gain on the virtual force sensor's estimate ("force-feedback-observer"): it also feeds back the
#: estimate's errors (the compensator's gravity error on a released handle), which at 4 let released
#: handles creep over 1 mm/s on training seeds; 2 keeps them near 0.1 mm/s.
OBSERVER_FEEDBACK_GAIN = 2.0


#: Where the fed-back force comes from: the ``ServoState`` attribute of each source.
FORCE_SOURCES = {"sensor": "hand_force_reading_n", "observer": "hand_force_est_n"}
#: Each source's default gain.
DEFAULT_GAINS = {"sensor": FORCE_FEEDBACK_GAIN, "observer": OBSERVER_FEEDBACK_GAIN}
#: The laws' names (``firmware.dynamics_law.RESIDUAL_LAWS``) and the source each feeds back.
FEEDBACK_LAWS = {"force-feedback": "sensor", "force-feedback-observer": "observer"}

#: What the control-rate action is (an env's and an exported controller's ``action_mode``):
#: ``"torque"``, a residual joint torque in [-1, 1]^3 times the residual limit; ``"law-gain"``, the
#: 1 kHz law's gain along the base frame's x, y and z, scheduled by the policy (``law_gain_scales``).
ACTION_MODES = ("torque", "law-gain")
#: The law's gain scales a law-gain action spans, from no feedback (action -1) to 2.5 times the law's
#: gain (action 1), linear on either side of a zero action (a residual policy's start), which is the
#: law at its own gain. On training seeds, fixed gains over 2 lighten free space for the nominal and the
#: relaxed operator down to the top of this range, but from 4 let a released handle run, and a firm grip
#: rings from 3 (docs, "A learned 1 kHz law"): the gain that holds depends on the hand.
GAIN_SCALE_RANGE = (0.0, 2.5)


def check_action_mode(mode: object, law: object) -> str:
    """``mode`` checked against ``ACTION_MODES`` and the 1 kHz law it would drive: "law-gain" needs a law
    with gains to schedule (``schedule``)."""
    mode = check_choice(mode, "action_mode", ACTION_MODES)
    if mode == "law-gain" and not callable(getattr(law, "schedule", None)):
        raise DeltaInputError(
            "action_mode 'law-gain' schedules the residual law's gains: it needs a law with schedule(), such as "
            f"'force-feedback-observer', got {type(law).__name__ if law is not None else None}"
        )
    return mode


def law_gain_scales(action) -> tuple[float, float, float]:
    """The gain scales along x, y and z (``GAIN_SCALE_RANGE``) of a law-gain action in [-1, 1]^3."""
    lo, hi = GAIN_SCALE_RANGE
    out = []
    for k in range(3):
        a = min(1.0, max(-1.0, float(action[k])))
        out.append(1.0 + a * ((hi - 1.0) if a > 0.0 else (1.0 - lo)))
    return (out[0], out[1], out[2])


class ForceFeedbackLaw:
    """A 1 kHz residual law: J^T (``gain`` F), F the force sensor's latest reading (N; ``source=
    "observer"``: the virtual force sensor's estimate), zero while the hand gate says the handle is
    released; ``gain`` None is the source's default (``DEFAULT_GAINS``). The sensor needs an env with
    ``force_sensor=True``, the observer one with ``observer=True``.

    ``schedule(scales)`` multiplies the gain along the base frame's x, y and z until the next call or
    ``reset``: a policy at the control rate schedules the 1 kHz loop (``action_mode="law-gain"``). With
    ``schedule_tau_s`` > 0 the gains follow the schedule through a first-order low-pass of that time
    constant, tick by tick, instead of stepping at each control step."""

    def __init__(
        self,
        gain: float | None = None,
        params: DeltaParams = DEFAULT_PARAMS,
        source: str = "sensor",
        schedule_tau_s: float = 0.0,
    ) -> None:
        if source not in FORCE_SOURCES:
            raise DeltaInputError(f"unknown force source {source!r}; choose one of {tuple(FORCE_SOURCES)}")
        self.gain = check_positive(DEFAULT_GAINS[source] if gain is None else gain, "ForceFeedbackLaw.gain")
        self.params = params
        self.source = source
        self._field = FORCE_SOURCES[source]
        #: The env checks these: what the law reads.
        self.needs_force_sensor = source == "sensor"
        self.needs_observer = source == "observer"
        self.schedule_tau_s = check_nonnegative(schedule_tau_s, "ForceFeedbackLaw.schedule_tau_s")
        self.reset()

    def reset(self) -> None:
        self._target = (1.0, 1.0, 1.0)
        self._set_scales(self._target)
        self._prev_time_s: float | None = None
        self._lp = (math.nan, 1.0)  # (dt, low-pass gain at dt), cached

    def schedule(self, scales) -> None:
        """Scale the gain along x, y and z (three floats >= 0) from the next tick on."""
        s = (float(scales[0]), float(scales[1]), float(scales[2]))
        if not all(v >= 0.0 and math.isfinite(v) for v in s):
            raise DeltaInputError(f"gain scales must be 3 finite values >= 0, got {scales!r}")
        self._target = s
        if self.schedule_tau_s == 0.0:
            self._set_scales(s)

    def _set_scales(self, s: tuple[float, float, float]) -> None:
        """The scales now, and the gains they give (kept, so that a tick reads them without arithmetic)."""
        k = self.gain
        self._scales = s
        #: The gain along x, y and z now (the law's gain times the scheduled scales).
        self.gains: tuple[float, float, float] = (k * s[0], k * s[1], k * s[2])

    def torque(self, state: ServoState) -> tuple[float, float, float]:
        if self.schedule_tau_s > 0.0:
            self._follow_schedule(state.time_s)
        if state.hand_gate_weight == 0.0:
            return (0.0, 0.0, 0.0)
        f = state.floats(self._field)
        a = state.floats("alpha_rad")
        ca = (math.cos(a[0]), math.cos(a[1]), math.cos(a[2]))
        sa = (math.sin(a[0]), math.sin(a[1]), math.sin(a[2]))
        k = self.gains
        push = (k[0] * f[0], k[1] * f[1], k[2] * f[2])
        return jacobian_t_product_floats(ca, sa, state.floats("handle_pos_m"), push, self.params)

    def _follow_schedule(self, t: float) -> None:
        """One tick of the scheduled gains' low-pass towards the latest schedule."""
        prev, self._prev_time_s = self._prev_time_s, t
        if prev is None or t <= prev:
            return
        dt = t - prev
        if dt != self._lp[0]:
            self._lp = (dt, 1.0 - math.exp(-dt / self.schedule_tau_s))
        g, s, w = self._lp[1], self._scales, self._target
        self._set_scales((s[0] + g * (w[0] - s[0]), s[1] + g * (w[1] - s[1]), s[2] + g * (w[2] - s[2])))

    def spec(self) -> dict:
        """The law as a controller file holds it (``make_residual_law`` reads it back)."""
        out = {"type": "force_feedback", "gain": self.gain, "source": self.source}
        if self.schedule_tau_s > 0.0:
            out["schedule_tau_s"] = self.schedule_tau_s
        return out
