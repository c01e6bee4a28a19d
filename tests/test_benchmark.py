"""Known answers of the benchmark's metrics, and of the calibration fit."""

from pathlib import Path

import numpy as np
import pytest

from delta_gym.bench import compensation as benchmark
from delta_gym.bench.compensation import STIFF_HAND, BenchConfig, evaluate_controller, grid_points, run_episode
from delta_gym.control import StaticController
from delta_gym.device.drive import DriveParams
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.calibration import fit_lumped_masses
from delta_gym.model.kinematics import inverse_kinematics
from delta_gym.model.statics import GravityCompensator, LumpedMasses
from delta_gym.operator.tasks import WORKSPACE_CENTRE_M, FixedPointTask
from delta_gym.report.benchmark import BENCHMARK_COLUMNS

# Two opposite corners and the centre of the default 3x3x3 static grid.
POINTS = grid_points(BenchConfig())[[0, 13, 26]]


def _static_forces(compensator: str) -> tuple[list[float], list[float]]:
    """As evaluate_controller's static part: held force (N) and torque error (N m) per point."""
    env = DeltaHapticEnv(
        task=FixedPointTask(POINTS[0]),
        compensator=compensator,
        drive=DriveParams().ideal(),
        arm=STIFF_HAND,
        episode_s=0.6,
    )
    forces, torque_errors = [], []
    try:
        for p in POINTS:
            env.task = FixedPointTask(p)
            r = run_episode(env, StaticController(compensator), seed=BenchConfig().seed_base)
            assert r["failed"] is None
            assert len(r["felt_force_n"]) == 60
            forces.append(float(np.linalg.norm(r["felt_force_n"][-20:].mean(axis=0))))
            truth = env.sim.gravity_torque_truth(env.sim.alpha_rad)
            torque_errors.append(float(np.abs(r["total_torque_nm"][-20:].mean(axis=0) - truth).max()))
            assert np.linalg.norm(r["handle_pos_m"][-1] - p) < 1e-2  # the stiff hand held the point
    finally:
        env.close()
    return forces, torque_errors


def test_grid_points():
    cfg = BenchConfig()
    pts = grid_points(cfg)
    assert pts.shape == (27, 3)
    assert np.allclose(pts.mean(axis=0), WORKSPACE_CENTRE_M)
    assert np.allclose(pts.max(axis=0) - pts.min(axis=0), 2 * cfg.grid_half_width_m)
    assert grid_points(BenchConfig.quick()).shape == (8, 3)


def test_exact_statics_hold_with_no_force():
    forces, torque_errors = _static_forces("exact")
    assert max(forces) < 0.05
    assert max(torque_errors) < 1e-3


def test_no_compensation_leaves_the_weight():
    forces, torque_errors = _static_forces("none")
    # the moving mass (about 0.9 kg lumped at the handle, plus the disks and bars) is felt: > 5 N
    assert min(forces) > 5.0
    assert min(torque_errors) > 0.1


def test_analytic_statics_are_in_between():
    """The paper's 2/3-1/3 lumping misplaces part of the bars' mass: a few tenths of a newton."""
    forces, _ = _static_forces("analytic")
    assert 0.1 < min(forces) and max(forces) < 1.0


def test_evaluate_controller_quick():
    res = evaluate_controller(StaticController("exact", "exact-statics"), BenchConfig.quick())
    assert res["controller"] == "exact-statics" and res["compensator"] == "exact"
    keys = [k for k, _ in BENCHMARK_COLUMNS]
    for k in keys:
        assert k in res and np.isfinite(res[k]), k
    assert res["static_force_max_n"] < 0.05
    assert res["torque_error_max_mnm"] < 1.0
    assert res["free_slow_failures"] == 0 and res["free_fast_failures"] == 0
    assert 0 < res["free_slow_rms_n"] < 5 and 0 < res["free_fast_rms_n"] < 10
    assert res["drift_mmps"] < 5.0
    assert len(res["series"]["time_s"]) == len(res["series"]["felt_force_n"]) > 0


def _synthetic_rollouts(mass_kg: float, sign: float, noise_n: float, seed: int = 0, offset_n=0.4) -> list[dict]:
    """Rollouts whose felt force is sign * m * a + offset + noise, a the central difference of the
    velocity (as _free_metrics computes it); the velocities do not start or end at rest."""
    rng = np.random.default_rng(seed)
    rolls = []
    for k in range(3):
        t = 0.01 * np.arange(1, 201)
        w = 2 * np.pi * (1.0 + 0.5 * k)
        v = np.stack([0.1 * np.sin(w * t), 0.05 * np.cos(1.3 * w * t), 0.08 * np.sin(0.7 * w * t + 1)], axis=1)
        a = np.zeros_like(v)
        a[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
        f = sign * mass_kg * a + offset_n + noise_n * rng.normal(size=v.shape)
        f[0] = f[-1] = 1e3  # the end points have no central difference: ignored
        rolls.append(
            {
                "force_error_rms_n": np.full(len(t), 0.5),
                "force_error_peak_n": np.full(len(t), 0.7 + k),
                "felt_force_n": f,
                "handle_vel_mps": v,
                "time_s": t,
                "failed": None,
            }
        )
    return rolls


def test_free_metrics_fit_recovers_a_known_mass():
    """felt_force_n is the force on the hand, -m a for an apparent mass m."""
    m = 0.73
    exact = benchmark._free_metrics(_synthetic_rollouts(m, -1.0, 0.0))
    assert exact["apparent_mass_kg"] == pytest.approx(m, rel=1e-9)
    assert exact["rms_n"] == pytest.approx(0.5) and exact["peak_n"] == pytest.approx(2.7)
    assert exact["failures"] == 0
    noisy = benchmark._free_metrics(_synthetic_rollouts(m, -1.0, 0.05, seed=1))
    assert noisy["apparent_mass_kg"] == pytest.approx(m, rel=0.02)
    # a device that pushed the hand along its acceleration would have a negative apparent mass
    assert benchmark._free_metrics(_synthetic_rollouts(m, 1.0, 0.0))["apparent_mass_kg"] == pytest.approx(-m)


def test_free_metrics_fit_ignores_per_axis_offsets():
    m = 0.73
    rolls = _synthetic_rollouts(m, -1.0, 0.0, offset_n=np.array([0.3, -0.2, 8.0]))
    assert benchmark._free_metrics(rolls)["apparent_mass_kg"] == pytest.approx(m, rel=1e-6)


def test_free_metrics_apparent_mass_is_positive_for_a_real_inertia():
    m = 0.73
    felt_is_minus_m_a = _synthetic_rollouts(m, -1.0, 0.0)
    assert benchmark._free_metrics(felt_is_minus_m_a)["apparent_mass_kg"] == pytest.approx(m, rel=1e-6)


def _calibration_poses(n_per_axis: int = 3) -> np.ndarray:
    cfg = BenchConfig(grid_per_axis=n_per_axis, grid_half_width_m=0.05)
    return inverse_kinematics(grid_points(cfg))


def test_fit_lumped_masses_recovers_known_masses():
    alpha = _calibration_poses()
    truth = LumpedMasses(0.0153, 0.037, 0.81)
    comp = GravityCompensator(masses=truth)
    y = comp.regressor(alpha)
    tau = y @ truth.as_array()
    assert np.allclose(tau, comp.torque(alpha), rtol=1e-10, atol=1e-12)  # the regressor is the model
    masses, rms = fit_lumped_masses(alpha, tau)
    assert np.abs(masses.as_array() - truth.as_array()).max() < 1e-6
    assert rms < 1e-9
    noisy_tau = tau + 1e-4 * np.random.default_rng(0).normal(size=tau.shape)
    noisy, rms = fit_lumped_masses(alpha, noisy_tau)
    assert np.allclose(noisy.as_array(), truth.as_array(), rtol=2e-2)
    assert 0.5e-4 < rms < 2e-4


def test_fit_lumped_masses_rejects_bad_shapes():
    alpha = _calibration_poses(2)
    tau = np.zeros_like(alpha)
    for a, t in ((alpha, tau[:, :2]), (alpha[:, :2], tau[:, :2]), (alpha, tau[:-1]), (alpha[0], tau[0])):
        with pytest.raises(DeltaInputError):
            fit_lumped_masses(a, t)
    with pytest.raises(DeltaInputError):
        fit_lumped_masses(alpha[:1], tau[:1])  # one pose: three equations for three unknowns is not enough


def _fake_results() -> list[dict]:
    names = ["none", "analytic", "calibrated", "exact-statics", "calibrated+feedforward"]
    names += ["analytic+SAC residual", "analytic+TD3 residual", "analytic+SAC residual (force sensor)"]
    rng = np.random.default_rng(0)
    out = []
    for k, name in enumerate(names):
        row = {key: float(rng.uniform(0.01, 2.0)) * (10 if name == "none" else 1) for key, _ in BENCHMARK_COLUMNS}
        t = np.linspace(0, 1, 20)
        row.update(controller=name, series={"time_s": t.tolist(), "felt_force_n": np.outer(t, [1, k, 0]).tolist()})
        out.append(row)
    return out


def test_tables_fit_100_columns_with_full_names():
    """D7: on a 100-column terminal no controller name is cut."""
    from rich.console import Console

    from delta_gym.report.benchmark import benchmark_tables

    results = _fake_results()
    con = Console(width=100, record=True)
    for table in benchmark_tables(results, BenchConfig.quick()):
        con.print(table)
    text = con.export_text()
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "\u2026" not in text
    for r in results:
        assert r["controller"] in text


def test_plots_share_one_colour_per_controller(tmp_path):
    """D8: the bars and the time series use the same colour per controller; exact statics is a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.colors
    import matplotlib.figure

    from delta_gym.report import benchmark as rb

    results = _fake_results()
    colors = rb.controller_colors([r["controller"] for r in results])
    assert len(set(colors.values())) == len(colors)  # one colour each
    assert colors == rb.controller_colors([r["controller"] for r in results])
    shipped = [c.name for c in benchmark.default_controllers()]  # a default run: one colour each
    assert len(set(rb.controller_colors(shipped).values())) == len(shipped)
    captured = {}
    real_savefig = matplotlib.figure.Figure.savefig

    def spy(fig, path, *args, **kwargs):
        captured[Path(path).name] = fig
        return real_savefig(fig, path, *args, **kwargs)

    matplotlib.figure.Figure.savefig = spy
    try:
        rb.plot_benchmark(results, tmp_path)
    finally:
        matplotlib.figure.Figure.savefig = real_savefig
    bars = captured["benchmark_bars.png"]
    for ax in bars.axes:
        assert ax.get_ylabel().endswith(")")  # a quantity with its unit
        assert ax.get_title(loc="right") in ("log scale", "linear scale")
        assert (ax.get_yscale() == "log") == (ax.get_title(loc="right") == "log scale")
        dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        assert len(dashed) == 1  # the exact-statics bound
        heights = [p.get_height() for p in ax.patches]
        assert len(heights) == len(results) - 1  # no exact-statics bar
        assert max(heights) <= ax.get_ylim()[1] * 1.0001  # the none bar does not run off the panel
    series = captured["benchmark_timeseries.png"].axes[0]
    line_colors = {line.get_label().removesuffix(" (oracle)"): line.get_color() for line in series.get_lines()}
    for name, color in line_colors.items():
        assert matplotlib.colors.to_hex(color) == matplotlib.colors.to_hex(colors[name])
    assert (tmp_path / "benchmark_bars.png").is_file()
