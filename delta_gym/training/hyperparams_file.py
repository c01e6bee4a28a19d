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


def hyperparams_path(algo: str) -> Path:
    """Path of the shipped ``<algo>.yml`` (inside the installed package)."""
    if algo not in ALGORITHMS:
        raise DeltaInputError(f"no shipped hyperparameters for algo {algo!r}; choose one of {ALGORITHMS}")
    return Path(str(resources.files("delta_gym.training") / "hyperparams" / f"{algo}.yml"))


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """A copy of the entry for ``env_id`` (with or without ``delta_gym:``) in ``path`` (default:
    the shipped file of ``algo``)."""
    import yaml

    file = Path(path) if path is not None else hyperparams_path(algo)
    if not file.is_file():
        raise DeltaInputError(f"hyperparameter file {file} does not exist")
    table = yaml.safe_load(file.read_text()) or {}
    for key in (env_id, env_id.removeprefix("delta_gym:"), f"delta_gym:{env_id}", "default"):
        if key in table:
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
