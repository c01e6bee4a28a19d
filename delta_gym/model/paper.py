"""The analytic half of the paper's Figs. 7-9: gravity-compensation torques along a symmetric path.

The paper's Table 1: alpha_1 = alpha_2 = alpha_3 swept from 0 to 10 deg, with a desired force
F = 0, 3 and 5 N "in the Z direction". Here F is the force the handle applies to the operator's hand
(the convention of ``GravityCompensator.torque``) and "along Z" means the +Z force vector [0, 0, F]
in the base frame (Z up): the handle pushes the hand upwards. The torques are eq. (19) of the paper,
T = dU/dalpha + J^T F, in N m.

The table is a structured numpy array with columns ``force_n, alpha_deg, tau1_nm, tau2_nm, tau3_nm``;
``delta_gym.report.paper`` writes it as CSV and draws the figures.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses

#: The paper's forces (Table 1), N, applied along +Z.
PAPER_FORCES_N = (0.0, 3.0, 5.0)
#: The paper's symmetric joint path, deg.
PAPER_ALPHA_RANGE_DEG = (0.0, 10.0)
#: Column names of a torque table.
TABLE_COLUMNS = ("force_n", "alpha_deg", "tau1_nm", "tau2_nm", "tau3_nm")
TABLE_DTYPE = np.dtype([(name, float) for name in TABLE_COLUMNS])


def torque_table(
    params: DeltaParams = DEFAULT_PARAMS,
    masses: LumpedMasses | None = None,
    forces_n: Sequence[float] = PAPER_FORCES_N,
    alpha_range_deg: tuple[float, float] = PAPER_ALPHA_RANGE_DEG,
    n_alpha: int = 101,
) -> np.ndarray:
    """Compensator torques on alpha_1 = alpha_2 = alpha_3 for each force [0, 0, F]: one vectorised call.

    Returns a structured array (``TABLE_DTYPE``), rows ordered by force then alpha.
    """
    comp = GravityCompensator(params, masses)
    alpha_deg = np.linspace(*alpha_range_deg, n_alpha)
    force_col, alpha_col = (g.ravel() for g in np.meshgrid(np.asarray(forces_n, float), alpha_deg, indexing="ij"))
    alpha = np.repeat(np.deg2rad(alpha_col)[:, None], 3, axis=1)
    force = np.zeros((len(force_col), 3))
    force[:, 2] = force_col
    tau = comp.torque(alpha, force)
    table = np.empty(len(force_col), dtype=TABLE_DTYPE)
    table["force_n"], table["alpha_deg"] = force_col, alpha_col
    table["tau1_nm"], table["tau2_nm"], table["tau3_nm"] = tau[:, 0], tau[:, 1], tau[:, 2]
    return table


def table_at(table: np.ndarray, force_n: float, alpha_deg: float) -> np.ndarray:
    """The three torques (N m) of the row nearest (force_n, alpha_deg)."""
    rows = table[np.isclose(table["force_n"], force_n)]
    if len(rows) == 0:
        raise DeltaInputError(f"no rows with force_n = {force_n}")
    row = rows[np.argmin(np.abs(rows["alpha_deg"] - alpha_deg))]
    return np.array([row["tau1_nm"], row["tau2_nm"], row["tau3_nm"]])
