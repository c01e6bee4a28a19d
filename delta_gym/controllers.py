"""Controllers, analytic or learned, behind one interface so that one evaluator scores them all.

A device controller has two parts, as on a real haptic device:

- ``compensator``: a static model run in the 1 kHz servo loop on the encoder angles, returning
  T = dU/dalpha + J^T F_des (N m). Every static compensator here is a ``GravityCompensator`` with
  its own lumped masses: ``none`` (all zero: the motors only render F_des), ``analytic`` (the
  paper's eq. 19), ``calibrated`` (masses identified from holding data), ``exact`` (the simulated
  device's own exact mass split: an oracle no real device has);
- ``act(observation) -> action``: the residual in [-1, 1]^3 at the control rate, scaled by the env's
  residual limit. Zero for the static controllers; a trained policy for the learned ones.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.statics import GravityCompensator, LumpedMasses

COMPENSATORS = ("none", "analytic", "calibrated", "exact")


def load_calibration(path: str | Path | None = None) -> LumpedMasses:
    """Lumped masses written by ``delta-gym calibrate`` (default: the shipped calibration)."""
    if path is None:
        from importlib import resources

        text = (resources.files("delta_gym") / "data" / "calibration.json").read_text()
    else:
        text = Path(path).read_text()
    data = json.loads(text)["masses"]
    return LumpedMasses(data["disk_moment_kgm"], data["upper_mass_kg"], data["lower_mass_kg"])


def make_compensator(
    name: str | GravityCompensator, params: DeltaParams = DEFAULT_PARAMS, calibration: str | Path | None = None
) -> GravityCompensator:
    """The static compensator called ``name`` (one of COMPENSATORS), or ``name`` itself."""
    if isinstance(name, GravityCompensator):
        return name
    if name == "none":
        return GravityCompensator(params, LumpedMasses(0.0, 0.0, 0.0))
    if name == "analytic":
        return GravityCompensator(params)
    if name == "calibrated":
        return GravityCompensator(params, load_calibration(calibration))
    if name == "exact":
        return GravityCompensator(params, LumpedMasses.exact_split(params))
    raise DeltaInputError(f"unknown compensator {name!r}; choose one of {COMPENSATORS}")


class Controller(Protocol):
    """What the evaluator needs of any controller."""

    name: str
    compensator: str
    force_sensor: bool  # the policy observes the hand force (a device with a force sensor)

    def act(self, observation: np.ndarray) -> np.ndarray:
        """Residual action in [-1, 1]^3 for one control step."""
        ...

    def reset(self) -> None: ...


@dataclass
class StaticController:
    """A static compensator with no residual (``none``, ``analytic``, ``calibrated``, ``exact``)."""

    compensator: str
    name: str = ""
    force_sensor: bool = False

    def __post_init__(self) -> None:
        if self.compensator not in COMPENSATORS:
            raise DeltaInputError(f"unknown compensator {self.compensator!r}; choose one of {COMPENSATORS}")
        self.name = self.name or self.compensator

    def act(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        pass


class ResidualPolicyController:
    """A static compensator plus a trained stable-baselines3 policy's residual (deterministic).

    ``obs_mean``/``obs_var`` are the observation normalisation the policy was trained with
    (VecNormalize's running statistics, clipped at +-10 as there), applied before ``predict``.
    """

    def __init__(
        self,
        model,
        compensator: str = "analytic",
        name: str | None = None,
        obs_mean: np.ndarray | None = None,
        obs_var: np.ndarray | None = None,
        clip_obs: float = 10.0,
        force_sensor: bool = False,
    ) -> None:
        self.model = model
        self.compensator = compensator
        self.force_sensor = force_sensor
        self.name = name or f"{compensator}+residual" + ("(force sensor)" if force_sensor else "")
        self.obs_mean, self.obs_var, self.clip_obs = obs_mean, obs_var, clip_obs

    @classmethod
    def load(
        cls, path: str | Path, compensator: str | None = None, name: str | None = None
    ) -> ResidualPolicyController:
        """Load a policy saved by ``training/train.py``: ``<name>.zip`` with ``<name>.json`` (metadata:
        algo, compensator) and ``vecnormalize.pkl`` or ``<name>_vecnormalize.pkl`` beside it."""
        import pickle

        from stable_baselines3 import SAC, TD3

        path = Path(path)
        meta_path = path.with_suffix(".json")
        if not meta_path.exists():
            meta_path = path.with_name("policy.json")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        algo = meta.get("algo", "sac").lower()
        model = {"sac": SAC, "td3": TD3}[algo].load(path, device="cpu")
        mean = var = None
        for norm in (path.with_name(path.stem + "_vecnormalize.pkl"), path.with_name("vecnormalize.pkl")):
            if norm.exists():
                with norm.open("rb") as fh:
                    vn = pickle.load(fh)
                mean, var = vn.obs_rms.mean.copy(), vn.obs_rms.var.copy()
                break
        comp = compensator or meta.get("compensator", "analytic")
        sensor = bool((meta.get("env_kwargs") or {}).get("force_sensor", False))
        name = name or f"{comp}+{algo.upper()} residual" + (" (force sensor)" if sensor else "")
        return cls(model, comp, name, mean, var, force_sensor=sensor)

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        if self.obs_mean is not None:
            obs = np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + 1e-8), -self.clip_obs, self.clip_obs)
            obs = obs.astype(np.float32)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32)

    def reset(self) -> None:
        pass


class FeedforwardController:
    """What a practitioner would add by hand: friction and inertia feed-forward from a model.

    Residual = Coulomb friction (``tanh`` of the estimated joint speed, so that it fades out at rest)
    plus viscous friction, both from the drive's datasheet values, plus ``inertia_gain`` times a
    lumped joint-space inertia M(alpha) = J^T m J + I_disk (+ rotor) applied to the estimated joint
    acceleration. Only part of the inertia can be cancelled from encoder-derived accelerations before
    the loop goes unstable (the estimate lags and is noisy), hence the gain below one: a sweep on
    training seeds 0-3 of DeltaHaptic-v0 gave free-space RMS 0.92 N (calibrated alone), 0.96 (friction
    only), 0.83 / 0.75 / 0.67 / 0.89 N at gains 0.3 / 0.6 / 0.8 / 1.0; 0.7 keeps a margin from the edge.
    """

    def __init__(
        self,
        compensator: str = "calibrated",
        inertia_gain: float = 0.7,
        residual_limit_nm: float = 0.5,
        params: DeltaParams = DEFAULT_PARAMS,
        name: str | None = None,
    ) -> None:
        from delta_gym.drive import DriveParams

        drive = DriveParams()
        self.compensator = compensator
        self.force_sensor = False
        self.inertia_gain = inertia_gain
        self.residual_limit_nm = residual_limit_nm
        self.params = params
        self.coulomb_nm = drive.joint_coulomb_nm
        self.viscous_nms = drive.joint_viscous_nms
        self.stiction_speed_radps = 0.2
        self.moving_mass_kg = params.platform_mass_kg + 3 * params.parallelogram_mass_kg / 2
        self.disk_inertia_kgm2 = params.disk_mass_kg * params.disk_radius_m**2 / 2 + drive.reflected_inertia_kgm2
        self.name = name or f"{compensator}+feedforward"

    def act(self, observation: np.ndarray) -> np.ndarray:
        from delta_gym.env import ACCEL_OBS_SCALE
        from delta_gym.kinematics import jacobian

        obs = np.asarray(observation, dtype=float)
        alpha, alpha_dot, alpha_ddot = obs[0:3], obs[3:6], obs[6:9] / ACCEL_OBS_SCALE
        tau = self.coulomb_nm * np.tanh(alpha_dot / self.stiction_speed_radps) + self.viscous_nms * alpha_dot
        jac = jacobian(alpha, self.params)
        inertia = self.moving_mass_kg * jac.T @ jac + self.disk_inertia_kgm2 * np.eye(3)
        tau = tau + self.inertia_gain * inertia @ alpha_ddot
        return np.clip(tau / self.residual_limit_nm, -1.0, 1.0).astype(np.float32)

    def reset(self) -> None:
        pass
