"""Export a controller to a folder that runs without torch (``firmware.controller_file``).

A ``ResidualPolicyController`` exports its actor network (SAC's and TQC's mean head squashed by tanh,
TD3's tanh-ended MLP) with the observation normalisation it was trained with; an identified or fitted
law exports its parameters; every controller exports its base compensator, device-controller
options, observation layout, action scale and rates, read off an env built with its options.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from delta_gym.control.base import Controller, controller_env_kwargs
from delta_gym.control.feedforward import FeedforwardController
from delta_gym.control.residual import ResidualPolicyController
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.controller_file import NORM_EPS, Network, write_controller
from delta_gym.model.params import DEFAULT_PARAMS


def _linear_layers(modules) -> tuple[list[np.ndarray], list[np.ndarray], str]:
    """The (in x out) weights and biases of a torch Sequential of Linear and activation layers."""
    weights, biases, hidden = [], [], "relu"
    for m in modules:
        kind = type(m).__name__
        if kind == "Linear":
            weights.append(m.weight.detach().cpu().numpy().T.astype(np.float32))
            biases.append(m.bias.detach().cpu().numpy().astype(np.float32))
        elif kind in ("ReLU", "Tanh"):
            hidden = kind.lower()
        else:
            raise DeltaInputError(f"cannot export a {kind} layer: only Linear, ReLU and Tanh")
    return weights, biases, hidden


def policy_network(controller: ResidualPolicyController) -> Network:
    """The deterministic actor of an SB3 policy, with its normalisation, as plain arrays."""
    actor = getattr(controller.model.policy, "actor", None)
    # An asymmetric actor's DeviceExtractor flattens the device key, which is the flat observation.
    if actor is None or type(actor.features_extractor).__name__ not in ("FlattenExtractor", "DeviceExtractor"):
        raise DeltaInputError("only SB3 actors on flat observations (SAC, TQC, TD3) export")
    if hasattr(actor, "latent_pi"):  # SAC / TQC: tanh(mu(latent_pi(x)))
        weights, biases, hidden = _linear_layers(actor.latent_pi)
        w, b, _ = _linear_layers([actor.mu])
        weights, biases = weights + w, biases + b
    else:  # TD3: mu is the whole MLP, Tanh last
        modules = list(actor.mu)
        if type(modules[-1]).__name__ != "Tanh":
            raise DeltaInputError("a TD3 actor must end in Tanh to export")
        weights, biases, hidden = _linear_layers(modules[:-1])
    mean, var = controller.obs_mean, controller.obs_var
    std = None if mean is None else np.sqrt(np.asarray(var, dtype=np.float64) + NORM_EPS)
    return Network(
        None if mean is None else np.asarray(mean, dtype=np.float64),
        std,
        float(controller.clip_obs),
        weights,
        biases,
        hidden,
        "tanh",
    )


def law_spec(law) -> dict | None:
    """A 1 kHz law as a controller file holds it (the law's own ``spec()``), or None for no law."""
    if law is None:
        return None
    if not callable(getattr(law, "spec", None)):
        raise DeltaInputError(f"a {type(law).__name__} does not export: it has no spec() a controller file holds")
    if law.params != DEFAULT_PARAMS:
        raise DeltaInputError("a law exports on the paper's device only (its geometry is not in the folder)")
    return law.spec()


def _json_option(value):
    if isinstance(value, dict):
        return {k: _json_option(v) for k, v in value.items()}
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    if dataclasses.is_dataclass(value):
        return _json_option(dataclasses.asdict(value))
    raise DeltaInputError(f"cannot export the device option {value!r}")


def _kind(controller: Controller, law) -> str:
    if getattr(controller, "model", None) is not None:
        return "network"
    if isinstance(controller, FeedforwardController):
        return "feedforward"
    if law is not None:
        return "law"
    if type(controller).__name__ != "StaticController":
        raise DeltaInputError(f"cannot export a {type(controller).__name__}: no export for its residual")
    return "static"


def _feedforward_spec(c: FeedforwardController) -> dict:
    if c.params != DEFAULT_PARAMS:
        raise DeltaInputError("a feed-forward exports on the paper's device only (its geometry is not in the folder)")
    keys = ("coulomb_nm", "viscous_nms", "stiction_speed_radps", "moving_mass_kg", "disk_inertia_kgm2")
    return {k: float(getattr(c, k)) for k in (*keys, "inertia_gain", "residual_limit_nm")}


def controller_spec(controller: Controller) -> dict:
    """Everything of ``controller`` but its network: ``controller.json``'s content."""
    kwargs = controller_env_kwargs(controller)
    law = kwargs.pop("residual_law", None)
    env = DeltaHapticEnv(**kwargs, residual_law=law)
    try:
        layout = env.layout
        fields = [
            {
                "name": f.name,
                "start": layout.slices[f.name].start,
                "stop": layout.slices[f.name].stop,
                "unit": f.unit,
                "scale": f.scale,
                "bound": f.bound,
                "doc": f.doc,
            }
            for f in layout.fields
        ]
        spec = {
            "name": controller.name,
            "kind": _kind(controller, law),
            "compensator": kwargs.pop("compensator"),
            "force_sensor": bool(kwargs.pop("force_sensor")),
            "env_kwargs": _json_option(kwargs),
            "observation": {
                "size": layout.size,
                "dtype": "float32",
                "fields": fields,
                "frame_stack": int(getattr(controller, "frame_stack", 1)),
            },
            "action": {"residual_limit_nm": env.residual_limit_nm, "range": [-1.0, 1.0]},
            "rates": {"control_hz": env.control_hz, "physics_hz": env.physics_hz},
            "law": law_spec(law),
        }
        if isinstance(controller, FeedforwardController):
            spec["feedforward"] = _feedforward_spec(controller)
    finally:
        env.close()
    return spec


def export_controller(controller: Controller, folder: str | Path, onnx: bool = True) -> list[Path]:
    """Write ``controller`` as a controller folder (``firmware.controller_file``); the files written."""
    spec = controller_spec(controller)
    network = policy_network(controller) if isinstance(controller, ResidualPolicyController) else None
    return write_controller(folder, spec, network, onnx=onnx)
