"""Tables of the speed benchmarks: the model (``bench-model``), the device (``bench-sim``), the envs
(``bench-env``)."""

from __future__ import annotations

from rich.table import Table

from delta_gym.bench.model_speed import Measurement
from delta_gym.bench.sim_speed import BenchSimResult


def model_speed_table(results: list[Measurement], title: str = "delta_gym model benchmark") -> Table:
    """Measurement, value, unit, target, pass/fail."""
    table = Table(title=title)
    for col, justify in (
        ("measurement", "left"),
        ("value", "right"),
        ("unit", "left"),
        ("target", "right"),
        ("", "left"),
    ):
        table.add_column(col, justify=justify)
    for m in results:
        value = f"{m.value:.3g}" if m.unit in ("rad", "m", "-", "N m") else f"{m.value:.3f}"
        target = "" if m.target is None else f"<= {m.target:g}"
        verdict = {None: "", True: "[green]ok[/]", False: "[red]slow[/]"}[m.passed]
        table.add_row(m.name, value, m.unit, target, verdict)
    return table


def sim_speed_tables(result: BenchSimResult, title: str = "delta_gym simulation benchmark") -> list[Table]:
    """Speed, per-step breakdown, solver trade-off."""
    cfg = result.config
    where = f"pinned to CPU {result.cpu_affinity}" if result.cpu_affinity else "not pinned"
    load = f", load average {result.load_average[0]:.2f}" if result.load_average else ""
    speed = Table(
        title=f"{title}: speed at {cfg['physics_hz']:g} Hz ({cfg['repeats']} x {cfg['steps']} steps, "
        f"median; {where}{load})"
    )
    for col, justify in (("loop", "left"), ("steps/s", "right"), ("us/step", "right"), ("repeats (steps/s)", "left")):
        speed.add_column(col, justify=justify)
    labels = {
        "bare": "bare: torque command + stepSimulation (friction off)",
        "step_fast": "DeltaSim.step_fast + encoders (drive, friction)",
        "step": "DeltaSim.step (checks + state copy)",
    }
    for key, label in labels.items():
        r = result.speed_steps_per_s[key]
        reps = ", ".join(f"{x:,.0f}" for x in result.speed_repeats_steps_per_s[key])
        speed.add_row(label, f"{r:,.0f}", f"{1e6 / r:.1f}", reps)

    b = result.breakdown_us
    full = b["full_step_fast"]
    parts = Table(title="Where one step_fast's time goes (median us per piece)")
    for col, justify in (("piece", "left"), ("us", "right"), ("share of step_fast", "right")):
        parts.add_column(col, justify=justify)
    names = {
        "stepSimulation": "pybullet.stepSimulation",
        "torque_command": "setJointMotorControlArray (torque command)",
        "read_out": "state read-out (getJointStates + getLinkState)",
        "closure_check": "NaN + loop-closure check (FK in Python)",
        "python_drive_and_glue": "drive model + Python glue (rest)",
        "full_step_fast": "= full step_fast",
        "bare_step": "for comparison: bare step (friction off)",
        "encoder_read": "encoder read (extra, per call)",
        "state_copy": "SimState copy (the state property, incl. encoders)",
        "state_copy_and_checks_of_step": "step() minus step_fast loop, measured (noisy)",
    }
    for key, label in names.items():
        parts.add_row(label, f"{b[key]:.1f}", f"{100 * b[key] / full:.0f} %")

    trade = Table(
        title=f"Solver trade-off (dt = {1e3 / cfg['physics_hz']:g} ms; closure over {cfg['closure_duration_s']:g} s "
        f"of fast reaches, statics at {cfg['statics_poses']} poses; friction-free drive)"
    )
    for col in (
        "iterations",
        "inner",
        "closure max (mm)",
        "closure median (mm)",
        "max speed (m/s)",
        "statics max (mN m)",
        "statics median (mN m)",
        "bare steps/s",
        "",
    ):
        trade.add_column(col, justify="right" if col else "left")

    def f(x: float | None, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    for row in result.sweep:
        trade.add_row(
            str(row.iterations),
            str(row.inner_iterations),
            f(row.closure_max_mm, ".4f"),
            f(row.closure_median_mm, ".4f"),
            f(row.max_handle_speed_mps, ".2f"),
            f(row.statics_max_mnm, ".3f"),
            f(row.statics_median_mnm, ".3f"),
            f"{row.bare_steps_per_s:,.0f}",
            ("[bold green]default[/]" if row.default else "") + (f" [red]{row.note}[/]" if row.note else ""),
        )
    return [speed, parts, trade]


def env_speed_table(result: dict) -> Table:
    """Control and physics steps/s, real-time factor, overhead over the bare sim, baseline error."""
    table = Table(
        title=f"Env speed (median of {result['repeats']} x {result['steps']} control steps; bare sim "
        f"{result['sim_step_fast_steps_per_s']:,.0f} steps/s)"
    )
    for col in ("env", "control steps/s", "physics steps/s", "x real time", "overhead vs sim", "analytic RMS N"):
        table.add_column(col, justify="right")
    for env_id, r in result["envs"].items():
        table.add_row(
            env_id,
            f"{r['control_steps_per_s']:.0f}",
            f"{r['physics_steps_per_s']:,.0f}",
            f"{r['real_time_factor']:.2f}",
            f"{r['overhead_ratio']:.2f}",
            f"{r['baseline_force_error_rms_n']:.3f}",
        )
    return table
