"""The table of a calibration (``delta-gym calibrate``)."""

from __future__ import annotations

from rich.table import Table

from delta_gym.firmware.calibration import CalibrationResult


def calibration_table(result: CalibrationResult) -> Table:
    """The identified lumped masses beside the paper's and the exact split."""
    rms = 1e3 * result.residual_rms_nm
    table = Table(title=f"Lumped masses from {result.n_poses} holding poses (residual {rms:.1f} mN m RMS)")
    for col in ("parameter", "paper (2/3-1/3)", "calibrated", "exact split"):
        table.add_column(col, justify="right")
    for field, label in (
        ("disk_moment_kgm", "m_disk r (kg m)"),
        ("upper_mass_kg", "mass at B_i (kg)"),
        ("lower_mass_kg", "mass at P (kg)"),
    ):
        table.add_row(
            label, *(f"{getattr(m, field):.5f}" for m in (result.paper_masses, result.masses, result.exact_masses))
        )
    return table
