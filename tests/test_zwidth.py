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
    cfg = ZWidthConfig(episode_s=1.2)
    assert wall_is_stable(analytic, 2000.0, 0.0, cfg)
    assert not wall_is_stable(analytic, 128_000.0, 0.0, cfg)


def test_z_width_reports_each_damping_within_its_range():
    cfg = ZWidthConfig(dampings_nspm=(0.0,), k_min_npm=1000.0, k_max_npm=128_000.0, iterations=1, episode_s=1.2)
    out = z_width(StaticController("exact"), cfg)
    assert set(out) == {0.0} and 1000.0 <= out[0.0] < 128_000.0


def test_buzz_scan_gives_the_buzz_behind_each_verdict():
    from delta_gym.bench.zwidth import buzz_scan

    analytic = StaticController("analytic")
    cfg = ZWidthConfig(dampings_nspm=(0.0,), episode_s=1.2)
    scan = buzz_scan(analytic, [2000.0, 128_000.0], cfg)
    assert list(scan) == [0.0] and len(scan[0.0]) == 2
    soft, stiff = scan[0.0]
    assert soft <= cfg.buzz_limit_n < stiff  # the verdicts of the test above, as numbers


def test_zwidth_scan_cli_refuses_unknown_controllers(tmp_path, capsys):
    from delta_gym.cli import main

    assert main(["zwidth-scan", "--controllers", "no-such", "--out", str(tmp_path)]) == 2
    assert "unknown controllers" in capsys.readouterr().err
