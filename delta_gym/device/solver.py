"""PyBullet constraint-solver settings of the simulated device, per mechanism."""

from __future__ import annotations

from dataclasses import dataclass

from delta_gym.device.description import MECHANISMS
from delta_gym.errors import DeltaInputError, check_int, check_nonnegative, check_number, check_positive


@dataclass(frozen=True)
class SolverSettings:
    """PyBullet constraint-solver settings; the trade-off of accuracy against speed is measured by
    ``delta-gym bench-sim``. ``erp`` is the global error reduction of the point-to-point closures,
    ``gear_erp`` that of the parallelogram gears (full tree only). ``residual_threshold`` is
    PyBullet's ``solverResidualThreshold``, the solver's early exit (None: PyBullet's default,
    1e-7; 0: off, a fixed number of sweeps per step).

    The class defaults are the full tree's: the cheapest measured setting that keeps the loop-closure
    error under 0.01 mm with margin during 4 s of fast reaches at up to 0.7 m/s (max 0.004 mm at 25
    iterations with 4 inner; 0.010 mm at 20, 0.034 mm at 10). ``for_mechanism`` gives each
    mechanism's default; the reduced tree's is ``REDUCED_SOLVER``."""

    iterations: int = 25
    inner_iterations: int = 4
    erp: float = 0.8
    closure_max_force_n: float = 1e5
    gear_erp: float = 0.8
    residual_threshold: float | None = None

    def __post_init__(self) -> None:
        check_int(self.iterations, "SolverSettings.iterations", 1, 10_000)
        check_int(self.inner_iterations, "SolverSettings.inner_iterations", 1, 1_000)
        check_number(self.erp, "SolverSettings.erp", 0.0, 1.0, low_open=True)
        check_positive(self.closure_max_force_n, "SolverSettings.closure_max_force_n")
        check_number(self.gear_erp, "SolverSettings.gear_erp", 0.0, 1.0, low_open=True)
        if self.residual_threshold is not None:
            check_nonnegative(self.residual_threshold, "SolverSettings.residual_threshold")

    @staticmethod
    def for_mechanism(mechanism: str) -> SolverSettings:
        """The default settings of ``mechanism`` ("reduced" or "full")."""
        if mechanism not in MECHANISMS:
            raise DeltaInputError(f"mechanism must be one of {MECHANISMS}, got {mechanism!r}")
        return REDUCED_SOLVER if mechanism == "reduced" else SolverSettings()


#: The reduced tree's default: the early exit off (fixed work per step, so the one-step response is
#: linear in the torque), few outer iterations with many inner sweeps (they converge faster than
#: outer iterations at the same number of sweeps). 32 sweeps: the cheapest measured setting that
#: keeps the loop closure under 0.01 mm in the 1M-step soak under random actions (16 sweeps reach
#: 0.033 mm there, at the workspace's edge under 1.6 N m). Measured by ``delta-gym bench-sim`` and
#: ``delta-gym validate`` (see the README, "Solver settings").
REDUCED_SOLVER = SolverSettings(iterations=2, inner_iterations=16, residual_threshold=0.0)
