"""A static compensator plus a trained stable-baselines3 policy's residual."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from delta_gym.control.base import CONTROLLER_ENV_KEYS
from delta_gym.control.force_feedback import LAW_TAGS
from delta_gym.control.policy_file import load_policy
from delta_gym.envs.privileged import DEVICE_KEY
from delta_gym.firmware.dynamics_law import make_residual_law
from delta_gym.firmware.history import ObservationStack


class ResidualPolicyController:
    """A static compensator plus a trained stable-baselines3 policy's residual (deterministic).

    ``obs_mean``/``obs_var`` are the observation normalisation the policy was trained with
    (VecNormalize's running statistics, clipped at +-10 as there), applied before ``predict``.
    ``residual_law`` (a law or its name) and ``env_kwargs`` are the rest of the device controller it
    was trained with (``control.base.CONTROLLER_ENV_KEYS``): ``load`` reads them from the metadata.
    ``observation="asymmetric"`` (an ``training.asymmetric`` policy, from its metadata): the flat
    observation is the Dict's ``"device"`` key (``obs_mean``/``obs_var`` are that key's statistics);
    the other keys, which its actor does not read, are fed as zeros. ``frame_stack`` > 1: the policy
    reads the last ``frame_stack`` observations, oldest first, zeros before the episode's first (as
    SB3's ``VecFrameStack`` stacks them in training); ``reset`` starts a new history.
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
        residual_law=None,
        env_kwargs: dict | None = None,
        observation: str = "flat",
        frame_stack: int = 1,
    ) -> None:
        self.model = model
        self.frame_stack = int(frame_stack)
        self._history = ObservationStack(self.frame_stack)
        self.observation = observation
        self._dict_template = _dict_template(model) if observation == "asymmetric" else None
        self.compensator = compensator
        self.force_sensor = force_sensor
        self.residual_law = make_residual_law(residual_law)
        self.env_kwargs = dict(env_kwargs or {})
        self.name = name or f"{compensator}+residual" + ("(force sensor)" if force_sensor else "")
        self.obs_mean, self.obs_var, self.clip_obs = obs_mean, obs_var, clip_obs

    @classmethod
    def load(
        cls, path: str | Path, compensator: str | None = None, name: str | None = None
    ) -> ResidualPolicyController:
        """Load a policy file (``delta_gym.control.policy_file``); ``with_env_kwargs`` adds options."""
        policy = load_policy(path)
        comp = compensator or policy.compensator
        sensor = policy.force_sensor
        kwargs = policy.metadata.get("env_kwargs") or {}
        law = kwargs.get("residual_law")
        extras = {k: kwargs[k] for k in CONTROLLER_ENV_KEYS if k in kwargs}
        base = comp + (f"+{LAW_TAGS.get(law, law)}" if isinstance(law, str) else "")
        tag = ""
        if sensor:
            tag = " (force sensor, asymmetric critic)" if policy.observation == "asymmetric" else " (force sensor)"
        elif policy.observation == "asymmetric":
            # a history's length says more than the critic (every asymmetric policy has one) and keeps
            # the name short enough for the benchmark's tables
            tag = (
                f" (sensorless, history {policy.frame_stack})"
                if policy.frame_stack > 1
                else " (sensorless, asymmetric critic)"
            )
        what = "gain schedule" if extras.get("action_mode") == "law-gain" else "residual"
        name = name or f"{base}+{policy.algo.upper()} {what}{tag}"
        return cls(
            policy.model,
            comp,
            name,
            policy.obs_mean,
            policy.obs_var,
            policy.clip_obs,
            sensor,
            law,
            extras,
            policy.observation,
            policy.frame_stack,
        )

    def with_env_kwargs(self, env_kwargs: dict, name: str) -> ResidualPolicyController:
        """The same policy (model and normalisation shared, not reloaded) run with more
        device-controller options: a gate around a policy trained without one, say. Its 1 kHz law,
        if any, is shared too (reset at every episode)."""
        return ResidualPolicyController(
            self.model,
            self.compensator,
            name,
            self.obs_mean,
            self.obs_var,
            self.clip_obs,
            self.force_sensor,
            self.residual_law,
            {**self.env_kwargs, **env_kwargs},
            self.observation,
            self.frame_stack,
        )

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = self._history.push(observation)
        if self.obs_mean is not None:
            obs = np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + 1e-8), -self.clip_obs, self.clip_obs)
            obs = obs.astype(np.float32)
        if self._dict_template is not None:  # asymmetric: the actor reads the device key only
            obs = {**self._dict_template, DEVICE_KEY: obs}
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32)

    def reset(self) -> None:
        self._history.reset()
        if self.residual_law is not None:
            self.residual_law.reset()


def _dict_template(model) -> dict:
    """Zeros for every key of an asymmetric policy's Dict observation but the device key."""
    space = model.observation_space
    if not hasattr(space, "spaces") or DEVICE_KEY not in space.spaces:
        raise ValueError(f"an asymmetric policy needs a Dict observation with a {DEVICE_KEY!r} key, got {space}")
    return {k: np.zeros(s.shape, dtype=np.float32) for k, s in space.spaces.items() if k != DEVICE_KEY}
