"""The scripts under ``training/`` as modules, for the tests that run them in-process."""

import importlib.util
from pathlib import Path
from types import ModuleType

TRAINING = Path(__file__).resolve().parents[1] / "training"


def training_script(name: str) -> ModuleType:
    """``training/<name>.py``, loaded as a fresh module."""
    spec = importlib.util.spec_from_file_location(f"delta_gym_training_{name}", TRAINING / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
