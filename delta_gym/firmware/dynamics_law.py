"""The identified-dynamics law: the best a practitioner's servo loop does without learning.

``IdentifiedDynamicsLaw`` feeds the identified lumped inertia and friction (``model.dynamics``,
identified by ``delta-gym identify``) forward at 1 kHz, as a residual law in the servo loop, on the
servo's own estimates: joint speed and acceleration, and the handle's acceleration (the derivative
of its velocity estimate through a low-pass). It switches off in contact, where the rendered force
is the wall's business and a feed-forward along the motion would fight it. Only part of the inertia
can be cancelled from estimated accelerations before the coupled loop rings (the estimate lags), and
the Coulomb term stays below the identified value so that a released handle is still braked by
what friction is left; both gains were chosen on training seeds (see ``FEEDFORWARD_GAINS``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from importlib import resources
from pathlib import Path

from delta_gym.errors import DeltaInputError, check_nonnegative, check_number
from delta_gym.firmware.gate import ReleaseDetector
from delta_gym.firmware.servo import ServoState
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics
from delta_gym.model.kinematics import jacobian_inv_t_product_floats, jacobian_t_product_floats
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import gravity_torque_floats

#: Inertia and friction fractions fed forward, chosen on training seeds, never on the benchmark's: 40
#: episodes of DeltaHapticMix-v0 (seeds 20,000-20,039: drawn operators, randomised devices, let-go),
#: mean return over a grid of gains (README, "The identified-dynamics law"). An inertia gain of 0.7,
#: the best for the nominal operator, rings with some drawn operators (returns 4-6x worse on 5 of
#: the 40 episodes) and 0.6 starts to; 0.5 is the largest without. A friction gain of 0.3 leaves a
#: released handle braked (at 0.6 a let-go episode ran away) and holds quieter.
FEEDFORWARD_GAINS = {"inertia_gain": 0.5, "friction_gain": 0.3}
#: |F_des| above which the law is off (N): the handle is in contact with a virtual object.
CONTACT_FORCE_N = 1e-6
#: After the last contact the law fades back in linearly over this time (s): an impact's bounces
#: make and break contact within tens of milliseconds, and a feed-forward switched on between them
#: on the impact's acceleration estimate kicks the handle.
CONTACT_FADE_S = 0.15
#: Cutoff of the handle-acceleration estimate (Hz), that of the servo's joint acceleration.
HANDLE_ACCEL_CUTOFF_HZ = 20.0


class IdentifiedDynamicsLaw:
    """A 1 kHz residual law: ``inertia_gain`` (m_P J^T a_P + I_d alpha_ddot) + ``friction_gain``
    (F_c tanh(alpha_dot / v_s) + b alpha_dot) + Y(alpha) ``gravity_delta``, zero while the world
    renders a force and faded back in over ``CONTACT_FADE_S`` after the last contact.

    Three optional parts make the structured law that ``delta-gym fit-law`` fits (``LAW_PARAMETERS``):

    - ``gravity_delta``: corrections (m_disk r in kg m, mass at B_i, mass at P in kg) to the static
      compensator's lumped masses, as their gravity torque Y(alpha) delta (``statics.gravity_torque_floats``);
    - release detection, on the virtual force sensor (an env with ``observer=True``): while the
      estimated hand force has stayed below ``release_force_n`` for ``release_hold_s``, the inertia
      and friction terms are scaled by ``released_gain`` (a released handle keeps its friction and
      comes to rest). ``release_force_n = 0`` turns it off;
    - the push gate, also on the virtual force sensor: per joint, the friction term is scaled by the
      estimated hand torque along the joint's motion, from 0 (no hand, or a hand that brakes: friction
      then helps it) to 1 at ``push_torque_nm`` (0: no gate). A released handle sliding on keeps all
      its friction at once, before any release detection could fire (on training seeds the let-go
      drift's tail went from 8 of 260 episodes over 1 mm/s, up to 25 mm/s, to none, at most 0.26).
    """

    def __init__(
        self,
        dynamics: LumpedDynamics,
        params: DeltaParams = DEFAULT_PARAMS,
        inertia_gain: float = FEEDFORWARD_GAINS["inertia_gain"],
        friction_gain: float = FEEDFORWARD_GAINS["friction_gain"],
        gravity_delta: tuple[float, float, float] = (0.0, 0.0, 0.0),
        release_force_n: float = 0.0,
        release_hold_s: float = 0.05,
        released_gain: float = 1.0,
        push_torque_nm: float = 0.0,
    ) -> None:
        self.dynamics = dynamics
        self.params = params
        self.inertia_gain = float(inertia_gain)
        self.friction_gain = float(friction_gain)
        delta = tuple(float(v) for v in gravity_delta)
        if len(delta) != 3 or not all(math.isfinite(v) for v in delta):
            raise DeltaInputError(f"gravity_delta must be 3 finite values, got {gravity_delta!r}")
        self.gravity_delta = delta
        self.release_force_n = check_nonnegative(release_force_n, "release_force_n")
        self.release_hold_s = check_nonnegative(release_hold_s, "release_hold_s")
        self.released_gain = check_number(released_gain, "released_gain", 0.0, 1.0)
        self.push_torque_nm = check_nonnegative(push_torque_nm, "push_torque_nm")
        self.reset()

    def spec(self) -> dict:
        """The law as a controller file holds it (``make_residual_law`` reads it back)."""
        params = {k: getattr(self, k) for k in LAW_PARAMETERS}
        params["gravity_delta"] = list(params["gravity_delta"])
        return {"type": "identified_dynamics", "dynamics": dataclasses.asdict(self.dynamics), "parameters": params}

    def reset(self) -> None:
        self._prev_time_s: float | None = None
        self._prev_vel = (0.0, 0.0, 0.0)
        self._acc = (0.0, 0.0, 0.0)
        self._last_contact_s = -math.inf
        self._gain_dt = (math.nan, 0.0)  # (dt, low-pass gain at dt), cached
        self._release = ReleaseDetector(self.release_force_n, self.release_hold_s)
        #: The virtual force sensor's estimate of the hand force (N, three floats) with the gravity
        #: correction this law commanded on the previous tick (the one the estimate has seen) added
        #: back, as of the latest ``torque`` call: what the servo loop's hand gate reads when the law
        #: runs (``firmware.servo``).
        self.hand_force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._seen_correction_n = (0.0, 0.0, 0.0)

    def torque(self, state: ServoState) -> tuple[float, float, float]:
        """The law's torque (N m, three floats) for the servo's latest reading."""
        vel = _floats(state, "handle_vel_mps")
        t = state.time_s
        if self._prev_time_s is not None and t > self._prev_time_s:
            dt = t - self._prev_time_s
            if dt != self._gain_dt[0]:
                self._gain_dt = (dt, 1.0 - math.exp(-2 * math.pi * HANDLE_ACCEL_CUTOFF_HZ * dt))
            g = self._gain_dt[1]
            a, p = self._acc, self._prev_vel
            self._acc = tuple(a[k] + g * ((vel[k] - p[k]) / dt - a[k]) for k in range(3))
        self._prev_time_s, self._prev_vel = t, vel
        f = _floats(state, "f_des_n")
        if f[0] * f[0] + f[1] * f[1] + f[2] * f[2] > CONTACT_FORCE_N**2:
            self._last_contact_s = t
            self._gate_reading(_floats(state, "hand_force_est_n"), (0.0, 0.0, 0.0))
            return (0.0, 0.0, 0.0)
        fade = min(1.0, (t - self._last_contact_s) / CONTACT_FADE_S)
        if fade <= 0.0:
            self._gate_reading(_floats(state, "hand_force_est_n"), (0.0, 0.0, 0.0))
            return (0.0, 0.0, 0.0)
        d = self.dynamics
        alpha = _floats(state, "alpha_rad")
        qd = _floats(state, "alpha_dot_radps")
        qdd = _floats(state, "alpha_ddot_radps2")
        cos, sin = math.cos, math.sin
        ca = (cos(alpha[0]), cos(alpha[1]), cos(alpha[2]))
        sa = (sin(alpha[0]), sin(alpha[1]), sin(alpha[2]))
        pos = _floats(state, "handle_pos_m")
        jta = jacobian_t_product_floats(ca, sa, pos, self._acc, self.params)
        mp, idisk, gi = d.platform_mass_kg, d.disk_inertia_kgm2, self.inertia_gain
        fc, vs, b, gf = d.coulomb_nm, d.stiction_speed_radps, d.viscous_nms, self.friction_gain
        grav = None
        if self.gravity_delta != (0.0, 0.0, 0.0):
            grav = gravity_torque_floats(ca, sa, pos, self.gravity_delta, self.params)
        fh = self._hand_force(state, ca, sa, pos, grav, fade)
        raw = _floats(state, "hand_force_est_n")
        self._gate_reading(raw, (fh[0] - raw[0], fh[1] - raw[1], fh[2] - raw[2]))
        if not (self.release_force_n > 0.0 or self.push_torque_nm > 0.0):
            fh = None
        dyn = fade * (self.released_gain if fh is not None and self._released(t, fh) else 1.0)
        push = (1.0, 1.0, 1.0)
        if fh is not None and self.push_torque_nm > 0.0:
            th = jacobian_t_product_floats(ca, sa, pos, fh, self.params)
            r = 1.0 / self.push_torque_nm
            push = tuple(min(1.0, max(0.0, th[k] * math.copysign(r, qd[k]))) for k in range(3))
        out = [
            dyn * (gi * (mp * jta[k] + idisk * qdd[k]) + gf * push[k] * (fc * math.tanh(qd[k] / vs) + b * qd[k]))
            for k in range(3)
        ]
        if grav is not None:
            out = [out[k] + fade * grav[k] for k in range(3)]
        return (out[0], out[1], out[2])

    def _gate_reading(self, raw_n, correction_n) -> None:
        """``hand_force_n`` from the raw estimate and the correction the estimate has seen; keep this
        tick's correction for the next."""
        c = self._seen_correction_n
        self.hand_force_n = (raw_n[0] + c[0], raw_n[1] + c[1], raw_n[2] + c[2])
        self._seen_correction_n = correction_n

    def _released(self, t: float, hand_force_n: tuple[float, float, float]) -> bool:
        """The hand has been released: the estimated force has been small for ``release_hold_s``."""
        return self.release_force_n > 0.0 and self._release.released(t, hand_force_n)

    def _hand_force(self, state: ServoState, ca, sa, pos, grav, fade: float) -> tuple[float, float, float]:
        """The virtual force sensor's estimate with the law's own gravity correction added back.

        The observer explains the command with the static compensator's gravity model, so the law's
        own gravity correction (part of the command) shows in its estimate as a hand force of
        -J^-T Y delta: it is added back (measured: a released handle at rest then reads 1e-8 N
        instead of the 0.4 N that kept the release detection from ever firing)."""
        f = _floats(state, "hand_force_est_n")
        if grav is not None:
            g = jacobian_inv_t_product_floats(ca, sa, pos, grav, self.params)
            f = (f[0] + fade * g[0], f[1] + fade * g[1], f[2] + fade * g[2])
        return f


def _floats(state, name: str) -> tuple[float, float, float]:
    """A 3-vector of the servo state as floats (``ServoState.floats``, or any object's attribute)."""
    get = getattr(state, "floats", None)
    if get is not None:
        return get(name)
    v = getattr(state, name)
    return (float(v[0]), float(v[1]), float(v[2]))


#: Names of the residual laws ``make_residual_law`` builds (what an env's ``residual_law`` takes as a string).
RESIDUAL_LAWS = ("identified", "fitted", "force-feedback", "force-feedback-observer")


#: The ``"type"`` of each law a controller file holds (``make_residual_law`` builds them from it).
LAW_TYPES = ("identified_dynamics", "force_feedback")

#: The fitted law's parameters (``IdentifiedDynamicsLaw`` keyword arguments) that a law file holds.
LAW_PARAMETERS = (
    "inertia_gain",
    "friction_gain",
    "gravity_delta",
    "release_force_n",
    "release_hold_s",
    "released_gain",
    "push_torque_nm",
)


def write_law_file(path: str | Path, law: dict, **extra: object) -> Path:
    """A JSON file ``{"law": {...}, <extra>}`` of ``IdentifiedDynamicsLaw`` parameters (``LAW_PARAMETERS``)."""
    unknown = set(law) - set(LAW_PARAMETERS)
    if unknown:
        raise DeltaInputError(f"a law file holds {LAW_PARAMETERS}, got {sorted(unknown)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"law": law, **extra}, indent=2) + "\n")
    return path


def law_file_data(path: str | Path | None = None) -> dict:
    """The whole JSON of a law file (``law``, and what the fit recorded: ``fit``, ``env_kwargs``);
    default: the shipped ``delta_gym/data/fitted_law.json``, fitted by ``delta-gym fit-law``."""
    if path is None:
        text = (resources.files("delta_gym") / "data" / "fitted_law.json").read_text()
    else:
        text = Path(path).read_text()
    try:
        data = json.loads(text)
        law = dict(data["law"])
    except (KeyError, TypeError, ValueError) as exc:
        raise DeltaInputError(f"not a law file ({exc}): {path or 'the shipped fitted_law.json'}") from exc
    unknown = set(law) - set(LAW_PARAMETERS)
    if unknown:
        raise DeltaInputError(f"unknown law parameters {sorted(unknown)} in {path or 'fitted_law.json'}")
    if isinstance(law.get("gravity_delta"), list):
        law["gravity_delta"] = tuple(law["gravity_delta"])
    return {**data, "law": law}


def load_law_file(path: str | Path | None = None) -> dict:
    """The law parameters (``IdentifiedDynamicsLaw`` keyword arguments) of a law file."""
    return law_file_data(path)["law"]


def make_residual_law(spec, params: DeltaParams = DEFAULT_PARAMS):
    """A residual law from its name (``RESIDUAL_LAWS``: "identified" is ``IdentifiedDynamicsLaw`` on the
    shipped identified dynamics; "fitted" the same law with the parameters of the shipped fitted-law
    file; "force-feedback" ``ForceFeedbackLaw`` on the force sensor at its default gain,
    "force-feedback-observer" the same on the virtual force sensor at its default gain), from
    its controller-file dict (``{"type": "identified_dynamics", "dynamics": ..., "parameters": ...}`` or
    ``{"type": "force_feedback", "gain": ..., "source": ...}``), or ``spec`` itself when it is already a
    law or None."""
    from delta_gym.firmware.force_feedback import FEEDBACK_LAWS, ForceFeedbackLaw

    if spec is None or not isinstance(spec, str | dict):
        return spec
    if isinstance(spec, dict):
        kind = spec.get("type")
        try:
            if kind == "identified_dynamics":
                return IdentifiedDynamicsLaw(LumpedDynamics(**spec["dynamics"]), params, **spec["parameters"])
            if kind == "force_feedback":
                tau = float(spec.get("schedule_tau_s", 0.0))
                return ForceFeedbackLaw(float(spec["gain"]), params, spec.get("source", "sensor"), tau)
        except (KeyError, TypeError) as exc:
            raise DeltaInputError(f"not a {kind} law ({exc}): {spec!r}") from exc
        raise DeltaInputError(f"unknown law type {kind!r}; choose one of {LAW_TYPES}")
    if spec == "identified":
        return IdentifiedDynamicsLaw(load_dynamics(), params)
    if spec == "fitted":
        return IdentifiedDynamicsLaw(load_dynamics(), params, **load_law_file())
    if spec in FEEDBACK_LAWS:
        return ForceFeedbackLaw(params=params, source=FEEDBACK_LAWS[spec])
    raise DeltaInputError(f"unknown residual law {spec!r}; choose one of {RESIDUAL_LAWS} or pass a ResidualLaw")
