"""The firmware: what runs on a real device's controller at 1 kHz, apart from the hardware.

The servo loop (``servo``), its virtual force sensor (``observer``), gates (``gate``), dither
(``dither``), soft boundary (``safety``) and residual laws (``dynamics_law``), and the calibration and
identification procedures. It talks to a device only through ``protocol.DeviceProtocol``
(``BenchDevice`` for the procedures): the simulated device of ``delta_gym.device`` is one, a real
device's driver another. Imports neither PyBullet nor ``delta_gym.device``, and knows nothing of
Gymnasium or learning."""

from delta_gym.firmware.controller_file import FirmwareController, load_controller

__all__ = ["FirmwareController", "load_controller"]
