"""The Z-width search: the tapping task, the buzz measure and the stable/unstable verdicts."""

import math

import numpy as np

from delta_gym.bench.zwidth import ZWidthConfig, wall_buzz_n, wall_is_stable, z_width
from delta_gym.control import StaticController
from delta_gym.operator.tasks import TapTask


def test_tap_task_presses_into_its_wall_and_is_deterministic():
    task = TapTask(stiffness_npm=3000.0, gap_m=0.01, depth_m=0.01)
    a, b = (task.sample(np.random.default_rng(s), 2.0) for s in (0, 1))
    t = np.linspace(0.0, 2.0, 401)
    pa, pb = a.motion.sample_many(t)[0], b.motion.sample_many(t)[0]
    assert np.array_equal(pa, pb)
    assert a.world.stiffness_npm == 3000.0
    assert pa[:, 2].min() == np.float64(task.wall_z_m - 0.01)  # the hand intends 10 mm into the wall
    assert pa[0, 2] == task.start_m[2]


def test_taps_go_to_each_depth_in_turn_and_the_benchmark_holds_both_of_its_taps():
    task = TapTask(depth_m=(0.008, 0.012), hold_s=0.5)
    cycle = 2 * task.press_s + task.hold_s + task.pause_s
    episode = task.sample(np.random.default_rng(0), 3 * cycle)
    mid_hold = np.array([task.press_s + 0.5 * task.hold_s + i * cycle for i in range(3)])
    z = episode.motion.sample_many(mid_hold)[0][:, 2] - task.wall_z_m
    assert np.allclose(z, [-0.008, -0.012, -0.008])
    cfg = ZWidthConfig()  # the benchmark's: two taps, 10 mm deep, both held to the end
    bench = TapTask(depth_m=cfg.tap_depths_m, hold_s=cfg.hold_s)
    bench_cycle = 2 * bench.press_s + bench.hold_s + bench.pause_s
    assert cfg.tap_depths_m == (0.010,) and bench_cycle + bench.press_s + bench.hold_s <= cfg.episode_s


def test_a_tap_depth_must_be_positive():
    import pytest

    from delta_gym.errors import DeltaInputError

    for bad in (0.0, -0.01, (), (0.01, float("nan"))):
        with pytest.raises(DeltaInputError):
            TapTask(depth_m=bad)


def test_buzz_is_zero_for_a_steady_force_and_large_for_chatter():
    dt = 1e-3
    t = np.arange(1000) * dt
    window = (t > 0.3) & (t < 0.7)
    steady = np.full_like(t, 1.5)
    chatter = 1.5 + 0.5 * np.sign(np.sin(2 * np.pi * 80.0 * t))
    off_wall = np.where(t < 0.5, 1.5, 0.0)
    assert wall_buzz_n(steady, window, 0.5, dt) < 1e-9
    assert wall_buzz_n(chatter, window, 0.5, dt) > 0.3
    assert wall_buzz_n(off_wall * (t < 0.35), window, 0.5, dt) == math.inf


def test_a_soft_wall_is_stable_and_a_very_stiff_one_is_not():
    analytic = StaticController("analytic")
    cfg = ZWidthConfig(tap_depths_m=(0.010,), episode_s=1.2)
    assert wall_is_stable(analytic, 2000.0, 0.0, cfg)
    assert not wall_is_stable(analytic, 128_000.0, 0.0, cfg)


def test_z_width_reports_each_damping_within_its_range():
    cfg = ZWidthConfig(
        dampings_nspm=(0.0,), k_min_npm=1000.0, k_max_npm=128_000.0, iterations=1, tap_depths_m=(0.010,), episode_s=1.2
    )
    out = z_width(StaticController("exact"), cfg)
    assert set(out) == {0.0} and 1000.0 <= out[0.0] < 128_000.0


def test_buzz_scan_gives_the_buzz_behind_each_verdict():
    from delta_gym.bench.zwidth import buzz_scan

    analytic = StaticController("analytic")
    cfg = ZWidthConfig(dampings_nspm=(0.0,), tap_depths_m=(0.010,), episode_s=1.2)
    scan = buzz_scan(analytic, [2000.0, 128_000.0], cfg)
    assert list(scan) == [0.0] and len(scan[0.0]) == 2
    soft, stiff = scan[0.0]
    assert soft <= cfg.buzz_limit_n < stiff  # the verdicts of the test above, as numbers


def test_zwidth_scan_cli_refuses_unknown_controllers(tmp_path, capsys):
    from delta_gym.cli import main

    assert main(["zwidth-scan", "--controllers", "no-such", "--out", str(tmp_path)]) == 2
    assert "unknown controllers" in capsys.readouterr().err


def test_pooled_taps_tap_once_at_every_depth_within_the_episode():
    from delta_gym.bench.zwidth import pooled_taps

    cfg = pooled_taps(ZWidthConfig(), [0.008, 0.010, 0.012])
    task = TapTask(depth_m=cfg.tap_depths_m, hold_s=cfg.hold_s)
    cycle = 2 * task.press_s + task.hold_s + task.pause_s
    assert cfg.tap_depths_m == (0.008, 0.010, 0.012)
    assert 3 * cycle <= cfg.episode_s < 4 * cycle - task.pause_s  # three whole taps, not a fourth hold


def test_pooled_taps_refuse_no_depth_and_a_negative_one():
    import pytest

    from delta_gym.bench.zwidth import pooled_taps
    from delta_gym.errors import DeltaInputError

    for bad in ([], [0.01, -0.01]):
        with pytest.raises(DeltaInputError):
            pooled_taps(ZWidthConfig(), bad)


def test_z_width_by_depth_at_the_benchmark_depth_is_the_benchmark_z_width():
    """The column at 10 mm repeats the benchmark's own bisection exactly; every bracket is ordered."""
    from delta_gym.bench.compensation import z_width_by_depth
    from delta_gym.bench.zwidth import z_width_bracket

    cfg = ZWidthConfig.quick()
    spread = z_width_by_depth(["analytic"], [0.009, 0.010], cfg)
    got = spread["analytic"][0.0]
    assert list(got["depths"]) == [0.009, 0.010]
    assert got["depths"][0.010] == z_width_bracket(StaticController("analytic"), cfg, 0.0)
    for lo, hi in [*got["depths"].values(), got["pooled"]]:
        assert lo < hi
    assert got["median"] == float(np.median([lo for lo, _ in got["depths"].values()]))
    assert got["median_ci95"][0] <= got["median"] <= got["median_ci95"][1]


def test_zwidth_depths_cli_refuses_unknown_controllers_and_bad_depths(tmp_path, capsys):
    from delta_gym.cli import main

    assert main(["zwidth-depths", "--controllers", "no-such", "--out", str(tmp_path)]) == 2
    assert "unknown controllers" in capsys.readouterr().err
    assert main(["zwidth-depths", "--depths-mm", "-1", "--out", str(tmp_path)]) == 2
    assert "tap depth" in capsys.readouterr().err


def test_taps_up_press_into_a_ceiling_and_the_probe_reads_its_push():
    import pytest

    from delta_gym.bench.zwidth import tapped_wall_buzz_n
    from delta_gym.errors import DeltaInputError

    task = TapTask(direction="up", gap_m=0.01, depth_m=0.01)
    path = task.sample(np.random.default_rng(0), 1.2).motion.sample_many(np.linspace(0.0, 1.2, 241))[0]
    assert task.wall_z_m == pytest.approx(task.start_m[2] + 0.01)
    assert np.isclose(path[:, 2].max(), task.wall_z_m + 0.01) and task.wall_normal[2] == -1.0
    # A soft ceiling pressed from below holds: the probe reads the wall's push along its normal.
    cfg = ZWidthConfig(tap_direction="up", episode_s=1.2)
    assert tapped_wall_buzz_n(StaticController("calibrated"), 2000.0, 0.0, cfg) <= cfg.buzz_limit_n
    with pytest.raises(DeltaInputError):
        TapTask(direction="sideways")


def test_zwidth_depths_cli_writes_its_table_figure_and_json(tmp_path, capsys):
    import json

    from delta_gym.cli import main

    args = ["zwidth-depths", "--controllers", "analytic", "--depths-mm", "10", "--dampings", "0"]
    assert main([*args, "--direction", "up", "--no-progress", "--out", str(tmp_path)]) == 0
    assert "into a ceiling" in " ".join(capsys.readouterr().out.split())  # the title, however it wraps
    data = json.loads((tmp_path / "zwidth_depths.json").read_text())
    got = data["controllers"]["analytic"]["0"]
    assert data["direction"] == "up" and list(got["depths_m"]) == ["0.01"]
    lo, hi = got["depths_m"]["0.01"]
    assert 0.0 <= lo < hi and got["median"] == lo and (tmp_path / "zwidth_depths.png").stat().st_size > 0
