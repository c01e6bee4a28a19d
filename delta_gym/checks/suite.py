"""The whole validation of ``delta-gym validate``: the checks of ``checks.validation`` on one
device, then the reduced tree against the full tree (``checks.comparison``) and, where MuJoCo is
installed, the independent model (``checks.mujoco_model``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from delta_gym.checks.comparison import mechanism_comparison
from delta_gym.checks.mujoco_model import mujoco_comparison
from delta_gym.checks.validation import (
    ClosureResult,
    PaperComparison,
    StaticsResult,
    closure_in_motion,
    paper_comparison,
    statics_check,
    workspace_gap,
)
from delta_gym.device.description import DEFAULT_MECHANISM
from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.progress import ProgressHook, report


@dataclass
class ValidationResult:
    """Everything ``run_validation`` measures; ``summary()`` is its JSON-able figures."""

    closure: ClosureResult
    statics: StaticsResult
    paper: PaperComparison
    gap: dict[str, np.ndarray]
    mechanism: str = "reduced"
    solver: dict = field(default_factory=dict)
    mechanisms: dict | None = None  # ``comparison.mechanism_comparison``: full vs reduced, responses

    def summary(self) -> dict:
        return {
            "mechanism": self.mechanism,
            "solver": self.solver,
            "closure": asdict(self.closure),
            "statics": asdict(self.statics),
            "paper_max_diff_per_joint_nm": self.paper.max_diff_per_joint_nm,
            "workspace_gap_nm": {
                "model_max_abs": float(np.abs(self.gap["model_gap_nm"]).max()),
                "model_median_abs": float(np.median(np.abs(self.gap["model_gap_nm"]))),
                "sim_max_abs": float(np.abs(self.gap["sim_gap_nm"]).max()),
            },
            "mechanisms": self.mechanisms,
        }


def run_validation(
    quick: bool = False,
    solver: SolverSettings | None = None,
    progress: ProgressHook | None = None,
    params: DeltaParams = DEFAULT_PARAMS,
    mechanism: str = DEFAULT_MECHANISM,
    compare: bool = True,
) -> ValidationResult:
    """Closure in motion, statics, the paper's Figs. 7-9 and the workspace gap on the friction-free
    device of ``params`` (``quick``: small sizes, a smoke run of about 10 s); with ``compare``, the
    full tree against the reduced tree and both one-step responses (``comparison.mechanism_comparison``)."""
    sim = DeltaSim(params, drive=DriveParams().ideal(), solver=solver, mechanism=mechanism)
    try:
        report(progress, "validate", 0, 4)
        closure = closure_in_motion(sim, duration_s=1.0 if quick else 4.0)
        report(progress, "validate", 1, 4)
        statics = statics_check(sim, n_poses=8 if quick else 50, settle_s=0.4 if quick else 0.6)
        report(progress, "validate", 2, 4)
        paper = paper_comparison(sim, np.linspace(0, 10, 3 if quick else 11))
        report(progress, "validate", 3, 4)
        gap = workspace_gap(sim, n_sim=5 if quick else 100, n_model=2000 if quick else 20000, params=sim.params)
        report(progress, "validate", 4, 4)
        used = asdict(sim.solver)
    finally:
        sim.close()
    mechanisms = None
    if compare:
        mechanisms = mechanism_comparison(quick=quick, progress=progress)
        try:
            import mujoco  # noqa: F401 - optional: the independent model
        except ImportError:
            mechanisms["mujoco"] = None
        else:
            mechanisms["mujoco"] = mujoco_comparison(n_poses=3 if quick else 8)
    return ValidationResult(closure, statics, paper, gap, mechanism, used, mechanisms)
