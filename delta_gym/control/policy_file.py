"""The policy file format: how a trained residual is saved, and how it is read back.

A policy is three files side by side:

- ``<name>.zip``: the stable-baselines3 model (``model.save``);
- ``<name>.json``: metadata: ``algo`` (sac, td3), ``compensator``, ``env_id``, ``env_kwargs`` (so
  ``force_sensor``), training steps, seed, wall time, the command and hyperparameters;
- ``<name>_vecnormalize.pkl``: the observation normalisation (SB3's ``VecNormalize``) it was
  trained with.

``training/train.py`` writes ``policy.zip``, ``policy.json`` and ``vecnormalize.pkl`` into its run
folder; the reader also takes those names (``policy.json`` and ``vecnormalize.pkl`` beside any zip).
"""

from __future__ import annotations

import json
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from delta_gym.errors import DeltaInputError

#: SB3 algorithms a policy file may name.
ALGORITHMS = ("sac", "td3")


@dataclass
class PolicyFile:
    """What ``load_policy`` returns."""

    model: Any
    metadata: dict = field(default_factory=dict)
    obs_mean: np.ndarray | None = None
    obs_var: np.ndarray | None = None

    @property
    def algo(self) -> str:
        return str(self.metadata.get("algo", "sac")).lower()

    @property
    def compensator(self) -> str:
        return str(self.metadata.get("compensator", "analytic"))

    @property
    def force_sensor(self) -> bool:
        return bool((self.metadata.get("env_kwargs") or {}).get("force_sensor", False))


def _algorithm_class(algo: str):
    from stable_baselines3 import SAC, TD3

    return {"sac": SAC, "td3": TD3}[algo]


def save_policy(model, path: str | Path, metadata: dict, vecnormalize=None) -> Path:
    """Write ``path`` (a .zip), its metadata JSON and, if given, the VecNormalize statistics.

    The metadata goes to ``<stem>.json``; the statistics to ``vecnormalize.pkl`` when the stem is
    ``policy`` (a training run's folder), else to ``<stem>_vecnormalize.pkl``."""
    path = Path(path).with_suffix(".zip")
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    if vecnormalize is not None:
        own, run_folder = _normalization_paths(path)
        vecnormalize.save(str(run_folder if path.stem == "policy" else own))
    path.with_suffix(".json").write_text(json.dumps(metadata, indent=2, default=str))
    return path


def _normalization_paths(path: Path) -> tuple[Path, Path]:
    """Where a policy's normalisation may lie: ``<stem>_vecnormalize.pkl``, then ``vecnormalize.pkl``."""
    return path.with_name(path.stem + "_vecnormalize.pkl"), path.with_name("vecnormalize.pkl")


def load_policy(path: str | Path) -> PolicyFile:
    """Read a policy written by ``save_policy`` (or by ``training/train.py``); a missing or unreadable
    file raises DeltaInputError naming the path as given."""
    given = path
    path = Path(path)
    if not path.is_file() and path.suffix != ".zip" and path.with_name(path.name + ".zip").is_file():
        path = path.with_name(path.name + ".zip")
    if not path.is_file():
        raise DeltaInputError(f"policy file {str(given)!r} does not exist or is not a file")
    meta_path = path.with_suffix(".json")
    if not meta_path.exists():
        meta_path = path.with_name("policy.json")
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    out = PolicyFile(model=None, metadata=meta)
    if out.algo not in ALGORITHMS:
        raise DeltaInputError(f"policy metadata {str(meta_path)!r}: algo must be one of {ALGORITHMS}, got {out.algo!r}")
    try:
        out.model = _algorithm_class(out.algo).load(path, device="cpu")
    except (zipfile.BadZipFile, KeyError, EOFError) as exc:
        raise DeltaInputError(f"policy file {str(given)!r} is not a stable-baselines3 model: {exc}") from None
    for norm in _normalization_paths(path):
        if norm.exists():
            with norm.open("rb") as fh:
                vn = pickle.load(fh)
            out.obs_mean, out.obs_var = vn.obs_rms.mean.copy(), vn.obs_rms.var.copy()
            break
    return out
