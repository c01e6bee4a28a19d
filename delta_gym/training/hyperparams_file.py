"""The shipped hyperparameter files (rl-baselines3-zoo format) and the zoo keys they use.

A file maps env ids to entries; an entry holds the algorithm's constructor arguments plus the zoo's
own keys: ``n_timesteps``, ``n_envs``, ``normalize`` (bool or VecNormalize keyword arguments),
``policy_kwargs``, ``env_kwargs``, ``env_wrapper``, ``frame_stack``, ``callback``, ``noise_type``
and ``noise_std``. ``delta-gym train`` interprets them as the zoo does (``delta_gym.training.train``).
"""

from __future__ import annotations

import copy
import importlib
from importlib import resources
from pathlib import Path
from typing import Any

from delta_gym.errors import DeltaInputError

#: Seeds of the evaluation episodes during training; the benchmark's held-out seeds are others.
EVAL_SEED_BASE = 10_000
#: Algorithms with a shipped hyperparameter file.
ALGORITHMS = ("sac", "td3", "tqc")  # tqc: sb3-contrib's TQC (the [train] extra installs it)
#: Shipped recipes beyond the per-algorithm files: name -> (algorithm, file stem).
RECIPES = {
    "asymmetric": ("sac", "sac_asymmetric"),
    "asymmetric-law": ("sac", "sac_asymmetric_law"),
    "asymmetric-free": ("sac", "sac_asymmetric_free"),
    "sensorless": ("sac", "sac_sensorless"),
    "sensorless-robust": ("sac", "sac_sensorless_robust"),
    "forcesensor-mix": ("sac", "sac_forcesensor_mix"),
    "forcesensor-free": ("sac", "sac_forcesensor_free"),
    "forcesensor-asymmetric": ("sac", "sac_forcesensor_asymmetric"),
    "forcesensor-feedback": ("sac", "sac_forcesensor_feedback"),
    "sensorless-feedback": ("sac", "sac_sensorless_feedback"),
    "sensorless-feedback-robust": ("sac", "sac_sensorless_feedback_robust"),
    "sensorless-feedback-friction": ("sac", "sac_sensorless_feedback_friction"),
    "sensorless-feedback-devices": ("sac", "sac_sensorless_feedback_devices"),
    "sensorless-feedback-devices-aware": ("sac", "sac_sensorless_feedback_devices_aware"),
    "sensorless-gain": ("sac", "sac_sensorless_gain"),
}
#: Keys of an entry that are the zoo's, not the algorithm constructor's.
ZOO_KEYS = (
    "n_timesteps",
    "n_envs",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "frame_stack",
    "callback",
    "noise_type",
    "noise_std",
)


def hyperparams_path(algo: str, recipe: str | None = None) -> Path:
    """Path of the shipped ``<algo>.yml`` (inside the installed package), or of a recipe's file
    (``RECIPES``: ``asymmetric`` is ``sac_asymmetric.yml``, for ``algo="sac"``)."""
    if recipe is not None:
        if recipe not in RECIPES:
            raise DeltaInputError(f"no shipped recipe {recipe!r}; choose one of {tuple(RECIPES)}")
        want, stem = RECIPES[recipe]
        if algo != want:
            raise DeltaInputError(f"the {recipe!r} recipe is for --algo {want}, got {algo!r}")
        return Path(str(resources.files("delta_gym.training") / "hyperparams" / f"{stem}.yml"))
    if algo not in ALGORITHMS:
        raise DeltaInputError(f"no shipped hyperparameters for algo {algo!r}; choose one of {ALGORITHMS}")
    return Path(str(resources.files("delta_gym.training") / "hyperparams" / f"{algo}.yml"))


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """A copy of the entry for ``env_id`` (with or without ``delta_gym:``) in ``path`` (default:
    the shipped file of ``algo``)."""
    import yaml

    file = Path(path) if path is not None else hyperparams_path(algo)
    if not file.is_file():
        kind = "a directory, not a file" if file.is_dir() else "no such file"
        raise DeltaInputError(f"{file}: {kind} (a hyperparameter file)")
    try:
        table = yaml.safe_load(file.read_text()) or {}
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise DeltaInputError(f"{file}: not valid YAML{where}") from None
    except yaml.YAMLError:
        raise DeltaInputError(f"{file}: not valid YAML") from None
    except UnicodeDecodeError:
        raise DeltaInputError(f"{file}: not a text file") from None
    except OSError as exc:
        raise DeltaInputError(f"{file}: cannot read it ({exc.strerror or exc})") from None
    if not isinstance(table, dict):
        raise DeltaInputError(f"{file}: not a mapping of env ids to hyperparameters")
    for key in (env_id, env_id.removeprefix("delta_gym:"), f"delta_gym:{env_id}", "default"):
        if key in table:
            if not isinstance(table[key], dict):
                raise DeltaInputError(f"{file}: the entry {key!r} is not a mapping of hyperparameters")
            return copy.deepcopy(dict(table[key]))
    raise DeltaInputError(f"no hyperparameters for {env_id} in {file} (have: {', '.join(map(str, table))})")


def import_object(dotted: str) -> Any:
    """``package.module.Name`` -> the object."""
    module, _, name = dotted.rpartition(".")
    if not module:
        raise DeltaInputError(f"{dotted!r} is not a dotted path module.Name")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise DeltaInputError(f"cannot import {dotted!r}: {exc}") from exc


def named_objects(spec: Any) -> list[tuple[Any, dict[str, Any]]]:
    """The zoo's ``callback`` / ``env_wrapper`` value (a name, ``{name: kwargs}`` or a list of
    these; None for none) as ``[(class, kwargs), ...]``."""
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out = []
    for item in items:
        kwargs: dict[str, Any] = {}
        if isinstance(item, dict):
            if len(item) != 1:
                raise DeltaInputError(f"expected one 'name: kwargs' pair, got {item!r}")
            ((item, kwargs),) = item.items()
            kwargs = dict(kwargs or {})
        out.append((import_object(item) if isinstance(item, str) else item, kwargs))
    return out


def literal_kwargs(value: Any, key: str) -> dict[str, Any]:
    """A dict, or the zoo's string form ``"dict(a=1, b=[2, 3])"`` (evaluated with nothing but
    ``dict`` and ``torch.nn`` in scope), as a dict."""
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        scope: dict[str, Any] = {"__builtins__": {}, "dict": dict}
        try:
            import torch.nn as nn

            scope["nn"] = nn
        except ImportError:
            pass
        try:
            result = eval(value, scope)  # noqa: S307 - the zoo's own format for these keys
        except Exception as exc:
            raise DeltaInputError(f"{key}: cannot read {value!r}: {exc}") from exc
        if isinstance(result, dict):
            return result
    raise DeltaInputError(f"{key} must be a mapping, got {value!r}")


#: Numeric hyperparameters: (integer?, lowest value, the lowest excluded?). ``learning_rate`` may
#: also be the zoo's ``lin_<x>``; ``ent_coef`` also ``auto`` or ``auto_<x>``; ``train_freq`` also
#: a pair ``[n, "step"|"episode"]``.
NUMERIC_KEYS: dict[str, tuple[bool, float, bool]] = {
    "n_timesteps": (True, 1, False),
    "n_envs": (True, 1, False),
    "learning_rate": (False, 0.0, True),
    "gamma": (False, 0.0, False),
    "tau": (False, 0.0, False),
    "batch_size": (True, 1, False),
    "buffer_size": (True, 1, False),
    "learning_starts": (True, 0, False),
    "train_freq": (True, 1, False),
    "gradient_steps": (True, -1, False),
    "ent_coef": (False, 0.0, False),
    "target_update_interval": (True, 1, False),
    "policy_delay": (True, 1, False),
    "target_policy_noise": (False, 0.0, False),
    "target_noise_clip": (False, 0.0, False),
    "noise_std": (False, 0.0, False),
    "frame_stack": (True, 1, False),
    "top_quantiles_to_drop_per_net": (True, 0, False),
}
#: Hyperparameters that are at most 1.
AT_MOST_ONE = ("gamma", "tau")


def _number_ok(value: Any, integer: bool, low: float, low_open: bool) -> bool:
    import math

    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    if integer and not isinstance(value, int):
        return False
    if not math.isfinite(value):
        return False
    return value > low if low_open else value >= low


def check_hyperparam(key: str, value: Any) -> None:
    """Raise DeltaInputError if ``value`` cannot be the hyperparameter ``key`` (the numeric ones of
    ``NUMERIC_KEYS``; others are left to the algorithm), with a message naming the key and the range."""
    if key not in NUMERIC_KEYS or value is None:
        return
    integer, low, low_open = NUMERIC_KEYS[key]
    kind = "an integer" if integer else "a number"
    bound = f"> {low:g}" if low_open else f">= {low:g}"
    if key in AT_MOST_ONE:
        bound += " and <= 1"
    ok = _number_ok(value, integer, low, low_open) and not (key in AT_MOST_ONE and value > 1)
    extra = ""
    if key == "learning_rate":
        extra = " or lin_<x>"
        if isinstance(value, str) and value.startswith("lin_"):
            ok = _number_ok(_float_or_none(value[4:]), False, 0.0, True)
    elif key == "ent_coef":
        extra = ", auto or auto_<x>"
        if isinstance(value, str) and (value == "auto" or value.startswith("auto_")):
            ok = value == "auto" or _number_ok(_float_or_none(value[5:]), False, 0.0, True)
    elif key == "train_freq" and isinstance(value, list | tuple):
        extra = ' or [n, "step" or "episode"]'
        ok = len(value) == 2 and _number_ok(value[0], True, 1, False) and value[1] in ("step", "episode")
    if not ok:
        raise DeltaInputError(f"{key} must be {kind} {bound}{extra}, got {value!r}")


def _float_or_none(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def check_hyperparams(hp: dict[str, Any]) -> None:
    """``check_hyperparam`` on every entry of ``hp``."""
    for key, value in hp.items():
        check_hyperparam(str(key), value)
