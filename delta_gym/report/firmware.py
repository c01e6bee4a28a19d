"""Tables of the firmware's timing: ``bench-firmware`` (one servo tick) and ``realtime`` (the loop at
wall-clock 1 kHz against the device process)."""

from __future__ import annotations

from rich.table import Table

from delta_gym.bench.firmware_speed import TARGET_P99_US, FirmwareBenchResult
from delta_gym.bench.realtime import TARGET_MISS_PERCENT, RealtimeResult


def _load(load) -> str:
    return "" if not load else f"load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}"


def firmware_bench_table(result: FirmwareBenchResult) -> Table:
    """Case, ticks, p50 / p99 / max (us), p99 of the ticks that ran the controller, target."""
    cfg = result.config
    table = Table(
        title=f"delta_gym firmware tick budget ({cfg['ticks']:,} ticks per case, replay device; "
        f"{result.cpu_count} CPUs, {_load(result.load_average)})"
    )
    for col in (
        "case",
        "p50 us",
        "p99 us",
        "max us",
        "mean us",
        "p99 us, control ticks",
        f"p99 <= {TARGET_P99_US:g} us",
    ):
        table.add_column(col, justify="left" if col == "case" else "right")
    for c in result.cases:
        ctrl = "" if c.control_ticks_p99_us is None else f"{c.control_ticks_p99_us:.1f}"
        verdict = "[green]ok[/]" if c.within_target else "[red]over[/]"
        table.add_row(
            c.name, f"{c.p50_us:.1f}", f"{c.p99_us:.1f}", f"{c.max_us:.0f}", f"{c.mean_us:.1f}", ctrl, verdict
        )
    return table


def _us(stats: dict) -> tuple[str, str, str]:
    return tuple("-" if stats[k] is None else f"{stats[k]:.1f}" for k in ("p50", "p99", "max"))


def realtime_table(result: RealtimeResult) -> Table:
    """Ticks, misses, jitter, tick time and latency (p50 / p99 / max, us), how it stopped."""
    table = Table(
        title=f"delta_gym realtime: firmware at 1 kHz, device in its own process ({_load(result.load_before)} before, "
        f"{_load(result.load_after)} after)"
    )
    table.add_column("measurement")
    for col in ("value", "p50 us", "p99 us", "max us"):
        table.add_column(col, justify="right")
    miss_ok = "[green]ok[/]" if result.miss_percent <= TARGET_MISS_PERCENT else "[red]over[/]"
    table.add_row("ticks run / asked", f"{result.ticks:,} / {result.ticks_asked:,}", "", "", "")
    table.add_row(
        f"deadline misses (target <= {TARGET_MISS_PERCENT:g} %)",
        f"{result.misses:,} ({result.miss_percent:.2f} %) {miss_ok}",
        "",
        "",
        "",
    )
    table.add_row("longest streak of misses", str(result.longest_streak), "", "", "")
    table.add_row("schedule re-anchored (a start a whole period late)", str(result.resyncs), "", "", "")
    table.add_row("jitter of the tick start |actual - scheduled|", "", *_us(result.jitter_us))
    table.add_row("tick (servo + round trip to the device)", "", *_us(result.duration_us))
    table.add_row("latency: encoder reading to torque applied", "", *_us(result.latency_us))
    dev = result.device
    table.add_row(
        "torques clipped / commands rejected by the device",
        f"{dev.get('clipped', '-')} / {dev.get('rejected', '-')}",
        "",
        "",
        "",
    )
    stop = f"{result.reason}" + (f" ({result.detail})" if result.detail else "")
    table.add_row("stopped", stop, "", "", "")
    table.add_row(
        "safe stop: zero torque confirmed / device's last torque / device exit code",
        f"{result.stop_confirmed} / {dev.get('last_torque_nm', '-')} / {result.device_exitcode}",
        "",
        "",
        "",
    )
    table.add_row("device's reason", str(dev.get("reason", "-")), "", "", "")
    return table
