"""The simulated device: its description (URDF and loop closures), capstan drive and encoders, and the
PyBullet simulation (``sim.DeltaSim``, which serves the firmware's ``DeviceProtocol``). Knows nothing of
Gymnasium, of the operator or of learning. The modules of the firmware and of the checks that once
lived here are deprecated aliases of ``delta_gym.firmware`` and ``delta_gym.checks``."""
