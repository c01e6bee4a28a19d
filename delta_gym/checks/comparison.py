"""The reduced tree against the full tree and the analytic inertia: what ``delta-gym validate`` adds
for the choice of mechanism and solver (issue 9).

- ``response_figures``: the 1 ms response-inertia error (Frobenius, against ``mass_matrix``) at two
  torque steps (linearity) and the 20 ms error, over a few workspace poses;
- ``open_loop_run``: the handle path under the same open-loop torques (the exact gravity torque of
  the start pose plus three sinusoids) with a spring hand holding the handle towards its start;
  ``mechanism_comparison`` runs it on the default reduced tree, the default full tree and a converged
  full tree (the reference), and compares statics and closure of the two defaults.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from delta_gym.checks.validation import closure_in_motion, statics_check
from delta_gym.device.drive import DriveParams
from delta_gym.device.dynamics import response_check
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.model.workspace import random_workspace_poses
from delta_gym.progress import ProgressHook, report

#: Start pose of the open-loop runs (rad): off the symmetric home, three different loads.
OPEN_LOOP_START_RAD = (0.2, -0.1, 0.35)
#: Torque sinusoids of the open-loop runs: amplitude (N m), frequencies (Hz) and phases per joint.
OPEN_LOOP_AMPLITUDE_NM = 0.5
OPEN_LOOP_FREQ_HZ = (1.3, 1.9, 2.6)
OPEN_LOOP_PHASE_RAD = (0.0, 2.1, 4.2)
#: The spring hand of the open-loop runs (N/m, N s/m), pulling the handle towards its start.
SPRING_HAND_NPM = 200.0
SPRING_HAND_NSPM = 2.0
#: A converged full tree: the reference of the open-loop comparison.
CONVERGED_FULL = SolverSettings(iterations=100, inner_iterations=8, residual_threshold=0.0)


def open_loop_torques(t_s: float, hold: np.ndarray) -> np.ndarray:
    """The open-loop torque (N m) at time ``t_s`` (``hold``: the start pose's gravity torque)."""
    w = [2 * math.pi * f for f in OPEN_LOOP_FREQ_HZ]
    return hold + OPEN_LOOP_AMPLITUDE_NM * np.sin(np.multiply(w, t_s) + OPEN_LOOP_PHASE_RAD)


def open_loop_run(sim: DeltaSim, duration_s: float = 0.5) -> np.ndarray:
    """Handle positions (n, 3) (m) after each physics step of the open-loop run (module docstring)."""
    start = np.asarray(OPEN_LOOP_START_RAD)
    sim.reset(start)
    hold = sim.gravity_torque_truth(start)
    home = sim.handle_pos_m
    n = round(duration_s / sim.dt_s)
    out = np.empty((n, 3))
    for k in range(n):
        p, v = sim.handle_pos_m, sim.handle_vel_mps
        sim.apply_handle_force(SPRING_HAND_NPM * (home - p) - SPRING_HAND_NSPM * v)
        sim.step_fast(open_loop_torques(k * sim.dt_s, hold))
        out[k] = sim.handle_pos_m
    return out


@dataclass
class ResponseFigures:
    """Response-inertia errors (relative Frobenius, against M(alpha)) over ``n_poses`` poses."""

    mechanism: str
    solver: dict
    n_poses: int
    one_ms_max: float
    one_ms_median: float
    one_ms_large_step_max: float  # the same at a 20x larger torque step (linearity)
    linearity_max_diff: float  # largest |error(small) - error(large)| over the poses
    twenty_ms_max: float


def response_figures(
    sim: DeltaSim, n_poses: int = 8, seed: int = 3, small_nm: float = 0.005, large_nm: float = 0.1
) -> ResponseFigures:
    """1 ms and 20 ms response errors of ``sim`` (use a friction-free drive)."""
    poses = np.vstack([np.asarray(OPEN_LOOP_START_RAD), random_workspace_poses(n_poses - 1, seed, sim.params)])
    small = [response_check(sim, a, 1, small_nm).frobenius_error for a in poses]
    large = [response_check(sim, a, 1, large_nm).frobenius_error for a in poses]
    slow = [response_check(sim, a, 20, 0.01).frobenius_error for a in poses]
    return ResponseFigures(
        sim.mechanism,
        asdict(sim.solver),
        len(poses),
        float(np.max(small)),
        float(np.median(small)),
        float(np.max(large)),
        float(np.max(np.abs(np.subtract(small, large)))),
        float(np.max(slow)),
    )


def mechanism_comparison(quick: bool = False, progress: ProgressHook | None = None) -> dict:
    """Full tree against reduced tree, friction-free: response figures, statics, closure in motion
    and the open-loop run against the converged full tree (distances in m)."""
    ideal = DriveParams().ideal()
    sims = {
        "reduced": DeltaSim(drive=ideal, mechanism="reduced"),
        "full": DeltaSim(drive=ideal, mechanism="full"),
    }
    ref = DeltaSim(drive=ideal, mechanism="full", solver=CONVERGED_FULL)
    out: dict = {"converged_reference": asdict(CONVERGED_FULL)}
    try:
        ref_path = open_loop_run(ref, 0.5)
        out["open_loop_travel_m"] = float(np.linalg.norm(ref_path - ref_path[0], axis=1).max())
        for k, (name, sim) in enumerate(sims.items()):
            report(progress, f"compare mechanisms: {name}", k, len(sims))
            path = open_loop_run(sim, 0.5)
            dev = np.linalg.norm(path - ref_path, axis=1)
            statics = statics_check(sim, n_poses=4 if quick else 12, settle_s=0.4 if quick else 0.6)
            closure = closure_in_motion(sim, duration_s=1.0 if quick else 2.0)
            out[name] = {
                "solver": asdict(sim.solver),
                "open_loop_vs_converged_full_at_0p5s_m": float(dev[-1]),
                "open_loop_vs_converged_full_max_m": float(dev.max()),
                "statics_max_error_nm": statics.max_error_nm,
                "closure_max_m": closure.max_closure_error_m,
                "response": asdict(response_figures(sim, n_poses=3 if quick else 8)),
            }
            out[name]["_path"] = path
        gap = np.linalg.norm(out["reduced"]["_path"] - out["full"]["_path"], axis=1)
        out["reduced_vs_full_open_loop_max_m"] = float(gap.max())
        for name in sims:
            del out[name]["_path"]
        report(progress, "compare mechanisms", len(sims), len(sims))
    finally:
        for sim in [*sims.values(), ref]:
            sim.close()
    return out
