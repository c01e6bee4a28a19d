"""The simulated operator: intended minimum-jerk motions and a compliant hand that holds the handle.

Pure numpy: this module knows nothing of PyBullet or Gymnasium. Base frame as everywhere in the
package (X from the device towards the operator, Z up), SI units.

The hand model is an arm impedance (mass-damper-spring about the intended motion x_d) in series
with a compliant grip between the hand and the handle:

    M xdd_h = M xdd_d + B (xd_d - xd_h) + K (x_d - x_h) - F_grip
    F_grip  = k_g (x_h - x_handle) + b_g (xd_h - xd_handle)

F_grip is the force the hand applies to the handle; the operator feels -F_grip. With no interaction
(F_grip = 0) the hand follows the intended path exactly. A handle held still while the intended
point moves a distance d away settles at the force of the two springs in series,
F = k_g K / (k_g + K) d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError, as_vec3, check_positive
from delta_gym.model.trajectory import MinimumJerkPath

# ----------------------------------------------------------------------------------------------
# Arm parameters


@dataclass(frozen=True)
class ArmParams:
    """Impedance of the operator's arm and grip (SI units), all positive and finite.

    Arm: M = 0.554 kg, B = 6.45 N s/m, K = 135 N/m, the mass-damper-spring fit of human arms on a
    HapticMaster (Scientific Reports 5, 18004, 2015, "srep18004").

    Grip: the compliant coupling between hand and handle. Hasser and Cutkosky (grasp of a haptic
    knob) and Fu and Cavusoglu found grip impedance rising with grip force, so there is no single
    value. k_g = 400 N/m and b_g = 4 N s/m are an assumption, not a fit: a light, relaxed grip
    (hundreds of N/m), stiffer than the arm's 135 N/m so that at low frequency the arm dominates the
    series stiffness (k_g K / (k_g + K) ~ 101 N/m) while the grip shapes the high-frequency coupling
    to the handle; raise both for a firm grip. The hand's natural frequency against a fixed handle,
    sqrt((K + k_g) / M) ~ 31 rad/s (5 Hz), is far below a 1 kHz loop, so explicit stepping is safe.
    """

    mass_kg: float = 0.554
    damping_nspm: float = 6.45
    stiffness_npm: float = 135.0
    grip_stiffness_npm: float = 400.0
    grip_damping_nspm: float = 4.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                ok = math.isfinite(float(value)) and float(value) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise DeltaInputError(f"ArmParams.{f.name} must be positive and finite, got {value!r}")

    @property
    def series_stiffness_npm(self) -> float:
        """Static stiffness of arm and grip in series, k_g K / (k_g + K) (N/m): what a still handle feels."""
        k, kg = self.stiffness_npm, self.grip_stiffness_npm
        return k * kg / (k + kg)


DEFAULT_ARM = ArmParams()

#: Ranges of the operators ``draw_arm`` draws, (low, high) per ArmParams field: lighter and heavier
#: arms around the HapticMaster fit, and grips from relaxed to firm (grip impedance rises with grip
#: force, Hasser and Cutkosky).
ARM_RANGES: dict[str, tuple[float, float]] = {
    "mass_kg": (0.4, 1.2),
    "damping_nspm": (4.0, 12.0),
    "stiffness_npm": (90.0, 250.0),
    "grip_stiffness_npm": (250.0, 1500.0),
    "grip_damping_nspm": (2.5, 12.0),
}


def draw_arm(rng: np.random.Generator, ranges: dict[str, tuple[float, float]] | None = None) -> ArmParams:
    """An operator drawn uniformly from ``ranges`` (default ARM_RANGES; missing fields keep DEFAULT_ARM's)."""
    ranges = ARM_RANGES if ranges is None else ranges
    unknown = set(ranges) - {f.name for f in fields(ArmParams)}
    if unknown:
        raise DeltaInputError(f"unknown ArmParams fields in ranges: {sorted(unknown)}")
    return ArmParams(**{name: float(rng.uniform(lo, hi)) for name, (lo, hi) in ranges.items()})


# ----------------------------------------------------------------------------------------------
# The hand


@dataclass(frozen=True)
class HandState:
    """Snapshot of an OperatorHand (see ``OperatorHand.get_state``)."""

    time_s: float
    error_m: tuple[float, float, float]
    error_rate_mps: tuple[float, float, float]
    last_force_n: tuple[float, float, float]
    segment_hint: int
    motion: MinimumJerkPath | None


class OperatorHand:
    """The operator's hand: arm impedance about an intended ``MinimumJerkPath`` plus a compliant grip.

    The state is kept as the deviation e = x_h - x_d from the intended motion and its rate, so the
    equation of motion reads M e'' = -B e' - K e - F_grip. Stepping it (semi-implicit Euler) and
    adding the analytic x_d(t) keeps the hand exactly on the intended path whenever the grip force
    is zero, with no discretisation drift. Inner loop on plain floats: a step costs a few us.
    """

    def __init__(self, params: ArmParams = DEFAULT_ARM) -> None:
        if not isinstance(params, ArmParams):
            raise DeltaInputError(f"params must be an ArmParams, got {type(params).__name__}")
        self.params = params
        self._m = params.mass_kg
        self._b = params.damping_nspm
        self._k = params.stiffness_npm
        self._kg = params.grip_stiffness_npm
        self._bg = params.grip_damping_nspm
        self._motion: MinimumJerkPath | None = None
        self._t = 0.0
        self._e = [0.0, 0.0, 0.0]
        self._ed = [0.0, 0.0, 0.0]
        self._f = (0.0, 0.0, 0.0)
        self._hint = 0

    # -- setup
    def reset(
        self, motion: MinimumJerkPath, position_m: ArrayLike | None = None, velocity_mps: ArrayLike | None = None
    ) -> None:
        """Start ``motion`` at t = 0. By default the hand is on the intended motion (its state at t = 0);
        ``position_m``/``velocity_mps`` (3,) put it elsewhere (velocity 0 if only a position is given)."""
        if not isinstance(motion, MinimumJerkPath):
            raise DeltaInputError(f"motion must be a MinimumJerkPath, got {type(motion).__name__}")
        self._motion = motion
        self._t = 0.0
        self._hint = 0
        s, self._hint = motion.sample_floats(0.0)
        if position_m is None:
            self._e = [0.0, 0.0, 0.0]
        else:
            p = as_vec3(position_m, "position_m").reshape(3)
            self._e = [float(p[i]) - s[i] for i in range(3)]
        if velocity_mps is None:
            self._ed = [0.0, 0.0, 0.0] if position_m is None else [-s[3], -s[4], -s[5]]
        else:
            v = as_vec3(velocity_mps, "velocity_mps").reshape(3)
            self._ed = [float(v[i]) - s[3 + i] for i in range(3)]
        self._f = (0.0, 0.0, 0.0)

    def _require_motion(self) -> MinimumJerkPath:
        if self._motion is None:
            raise DeltaInputError("OperatorHand.reset(motion) must be called first")
        return self._motion

    def _hand_floats(self) -> tuple[float, ...]:
        """(x, y, z, vx, vy, vz) of the hand now."""
        s, self._hint = self._require_motion().sample_floats(self._t, self._hint)
        e, ed = self._e, self._ed
        return (s[0] + e[0], s[1] + e[1], s[2] + e[2], s[3] + ed[0], s[4] + ed[1], s[5] + ed[2])

    # -- forces
    def force_on_handle(self, handle_pos: ArrayLike, handle_vel: ArrayLike) -> np.ndarray:
        """Grip force (N, (3,)) the hand would apply to a handle at ``handle_pos`` (m) moving at
        ``handle_vel`` (m/s), from the current hand state; changes nothing."""
        h = self._hand_floats()
        px, py, pz = as_vec3(handle_pos, "handle_pos").reshape(3).tolist()
        vx, vy, vz = as_vec3(handle_vel, "handle_vel").reshape(3).tolist()
        kg, bg = self._kg, self._bg
        return np.array(
            [
                kg * (h[0] - px) + bg * (h[3] - vx),
                kg * (h[1] - py) + bg * (h[4] - vy),
                kg * (h[2] - pz) + bg * (h[5] - vz),
            ]
        )

    def step(self, dt_s: float, handle_pos: ArrayLike, handle_vel: ArrayLike) -> np.ndarray:
        """Advance the hand by ``dt_s`` against a handle at ``handle_pos``/``handle_vel`` (held fixed
        over the step) and return the grip force (N, (3,)) it applied to the handle during the step
        (evaluated at the start of the step, as a zero-order hold)."""
        check_positive(dt_s, "dt_s")
        for name, value in (("handle_pos", handle_pos), ("handle_vel", handle_vel)):
            if as_vec3(value, name).size != 3:
                raise DeltaInputError(f"{name} must hold one 3-vector, got shape {np.shape(value)}")
        self._require_motion()
        p = np.asarray(handle_pos, dtype=float).ravel().tolist()
        v = np.asarray(handle_vel, dtype=float).ravel().tolist()
        if not all(math.isfinite(x) for x in p + v):
            raise DeltaInputError(f"OperatorHand.step: non-finite handle state {p}, {v}")
        return np.array(self.step_floats(dt_s, p, v))

    def step_floats(self, dt_s: float, p, v) -> tuple[float, float, float]:
        """``step`` on plain floats for inner loops: ``p``, ``v`` are three floats each; no checks
        (``reset`` must have been called, ``dt_s`` > 0); returns the grip force as three floats."""
        s, self._hint = self._motion.sample_floats(self._t, self._hint)
        e, ed = self._e, self._ed
        kg, bg = self._kg, self._bg
        f0 = kg * (s[0] + e[0] - p[0]) + bg * (s[3] + ed[0] - v[0])
        f1 = kg * (s[1] + e[1] - p[1]) + bg * (s[4] + ed[1] - v[1])
        f2 = kg * (s[2] + e[2] - p[2]) + bg * (s[5] + ed[2] - v[2])
        k, b, inv_m = self._k, self._b, 1.0 / self._m
        edi = ed[0] + dt_s * (-b * ed[0] - k * e[0] - f0) * inv_m
        ed[0] = edi
        e[0] += dt_s * edi
        edi = ed[1] + dt_s * (-b * ed[1] - k * e[1] - f1) * inv_m
        ed[1] = edi
        e[1] += dt_s * edi
        edi = ed[2] + dt_s * (-b * ed[2] - k * e[2] - f2) * inv_m
        ed[2] = edi
        e[2] += dt_s * edi
        self._t += dt_s
        f = (f0, f1, f2)
        self._f = f
        return f

    # -- state
    @property
    def motion(self) -> MinimumJerkPath | None:
        return self._motion

    @property
    def time_s(self) -> float:
        """Time since ``reset`` (s)."""
        return self._t

    @property
    def position_m(self) -> np.ndarray:
        """Hand position (m), (3,)."""
        return np.array(self._hand_floats()[0:3])

    @property
    def velocity_mps(self) -> np.ndarray:
        """Hand velocity (m/s), (3,)."""
        return np.array(self._hand_floats()[3:6])

    @property
    def intended_position_m(self) -> np.ndarray:
        """Intended position now (m), (3,)."""
        return np.array(self._require_motion().sample_floats(self._t, self._hint)[0][0:3])

    @property
    def intended(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Intended (position, velocity, acceleration) now, each (3,)."""
        return self._require_motion().sample(self._t)

    @property
    def deviation_m(self) -> np.ndarray:
        """Hand position minus intended position (m), (3,)."""
        return np.array(self._e)

    @property
    def last_force_on_handle_n(self) -> np.ndarray:
        """Grip force the hand applied to the handle in the last ``step`` (N), (3,); 0 after reset."""
        return np.array(self._f)

    @property
    def felt_force_n(self) -> np.ndarray:
        """Force the handle applied to the hand in the last ``step`` (N): what the operator feels,
        -last_force_on_handle_n."""
        f = self._f
        return np.array([-f[0], -f[1], -f[2]])

    def get_state(self) -> HandState:
        """An immutable snapshot; ``set_state`` restores it exactly (motion included)."""
        return HandState(self._t, tuple(self._e), tuple(self._ed), self._f, self._hint, self._motion)

    def set_state(self, state: HandState) -> None:
        """Restore a snapshot from ``get_state``."""
        if not isinstance(state, HandState):
            raise DeltaInputError(f"state must be a HandState, got {type(state).__name__}")
        self._t = float(state.time_s)
        self._e = list(state.error_m)
        self._ed = list(state.error_rate_mps)
        self._f = tuple(state.last_force_n)
        self._hint = int(state.segment_hint)
        self._motion = state.motion
