"""The table of a dynamics identification (``delta-gym identify``)."""

from __future__ import annotations

from rich.table import Table

from delta_gym.firmware.identification import IdentificationResult
from delta_gym.model.dynamics import PARAMETERS

_LABELS = {
    "platform_mass_kg": "m_P, mass at the handle (kg)",
    "disk_inertia_kgm2": "I_d, inertia per joint (kg m^2)",
    "coulomb_nm": "F_c, Coulomb friction (N m)",
    "viscous_nms": "b, viscous friction (N m s/rad)",
}


def identification_table(result: IdentificationResult) -> Table:
    """The identified parameters beside what the masses and the datasheet say."""
    table = Table(
        title=f"Lumped dynamics from {result.n_samples:,} excitation samples (residual "
        f"{1e3 * result.residual_rms_nm:.1f} mN m RMS, {100 * result.explained_fraction:.1f} % of the torque explained)"
    )
    for col in ("parameter", "identified", "masses / datasheet"):
        table.add_column(col, justify="right")
    for name in PARAMETERS:
        table.add_row(_LABELS[name], f"{getattr(result.dynamics, name):.5g}", f"{result.reference[name]:.5g}")
    return table
