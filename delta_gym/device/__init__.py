"""The simulated device: its description (URDF and loop closures), capstan drive and encoders, the
PyBullet simulation, the 1 kHz servo loop, and its validation and calibration against the model.
Knows nothing of Gymnasium, of the operator or of learning."""
