"""Checks of the simulated device: against the analytic model (``validation``), the reduced tree
against the full tree (``comparison``), an independent MuJoCo model (``mujoco_model``), and all of
them in one run (``suite``, ``delta-gym validate``)."""
