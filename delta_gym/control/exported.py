"""An exported controller folder (``firmware.controller_file``) as a benchmark ``Controller``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from delta_gym.firmware.controller_file import FirmwareController, load_controller


class ExportedController:
    """A controller folder run through the ``Controller`` interface: its network's action at the
    control rate, its law in the servo loop, its compensator and device options (``env_kwargs``)."""

    def __init__(self, firmware: FirmwareController, name: str | None = None) -> None:
        self.firmware = firmware
        self.name = name or f"{firmware.name} (exported, {firmware.backend})"
        self.compensator = firmware.compensator
        self.force_sensor = firmware.force_sensor
        self.residual_law = firmware.residual_law
        self.env_kwargs = firmware.env_kwargs
        if firmware.kind == "network":
            self.env_kwargs = {**self.env_kwargs, "residual_limit_nm": firmware.residual_limit_nm}

    @classmethod
    def load(cls, folder: str | Path, backend: str = "numpy", name: str | None = None) -> ExportedController:
        return cls(load_controller(folder, backend), name)

    def act(self, observation: np.ndarray) -> np.ndarray:
        return self.firmware.action(observation)

    def reset(self) -> None:
        self.firmware.reset()
