"""The benchmark's worker processes change nothing but the wall time, and its intervals are
bootstrap intervals that behave like intervals."""

import dataclasses
import json

import numpy as np
import pytest

from delta_gym.bench import stats
from delta_gym.bench.compensation import (
    BenchConfig,
    evaluate_controller,
    run_compensation_benchmark,
    section_names,
    shipped_policies,
)
from delta_gym.bench.parallel import check_jobs, run_units
from delta_gym.control.base import StaticController
from delta_gym.errors import DeltaInputError


def _square(x: int) -> int:
    return x * x


def test_run_units_keeps_the_order_of_the_units_for_any_job_count():
    units = list(range(7))
    seen = []
    got = run_units(_square, units, jobs=2, progress=lambda s, d, t: seen.append((s, d, t)), cost=lambda u: u)
    assert got == [u * u for u in units] == run_units(_square, units, jobs=1)
    assert seen[-1][1:] == (7, 7) and all(s.startswith("work") for s, _, _ in seen)


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True, "2"])
def test_bad_job_counts_are_refused(jobs):
    with pytest.raises(DeltaInputError):
        check_jobs(jobs)


def test_benchmark_json_is_identical_for_one_and_two_jobs():
    """A neural row (torch on one thread either way) and a physics row, every section."""
    pytest.importorskip("stable_baselines3")
    td3 = next(p for p in shipped_policies() if p.stem == "residual_td3")
    cfg = dataclasses.replace(BenchConfig.quick(), letgo_episodes=2)
    one = run_compensation_benchmark(cfg, policy=td3, policy_only=True, jobs=1)
    two = run_compensation_benchmark(cfg, policy=td3, policy_only=True, jobs=2)
    assert json.dumps(one) == json.dumps(two)
    assert set(one[0]["ci95"]) == {k for k in one[0] if k.endswith(("_n", "_kg", "_mmps", "_mnm", "_npm", "failures"))}
    assert len(section_names(cfg)) == 12  # 5 + 3 walls + 2 free classes + let-go + 1 damping


def test_every_metric_has_an_interval_that_contains_it():
    """The analytic row: the sections a benchmark row is assembled from, run in this process."""
    cfg = dataclasses.replace(BenchConfig.quick(), episodes=3, zwidth=None, extended=False)
    res = evaluate_controller(StaticController("analytic", "analytic"), cfg)
    metrics = [k for k, v in res.items() if isinstance(v, float | int) and k not in ("force_sensor", "neural_network")]
    assert set(res["ci95"]) == set(metrics)
    for k in metrics:
        lo, hi = res["ci95"][k]
        assert lo <= res[k] <= hi or np.isnan(res[k]), k


def test_bootstrap_interval_of_a_mean_covers_it_and_shrinks_with_more_samples():
    rng = np.random.default_rng(0)
    small, large = rng.normal(1.0, 0.5, 8), rng.normal(1.0, 0.5, 200)
    lo_s, hi_s = stats.bootstrap_ci("x", stats.mean, small)
    lo_l, hi_l = stats.bootstrap_ci("x", stats.mean, large)
    assert lo_s < small.mean() < hi_s and lo_l < large.mean() < hi_l
    assert hi_l - lo_l < 0.5 * (hi_s - lo_s)
    # about 1.96 standard errors each side for a normal mean
    assert hi_l - lo_l == pytest.approx(2 * 1.96 * large.std(ddof=1) / np.sqrt(200), rel=0.15)
    assert stats.bootstrap_ci("x", stats.mean, small) == [lo_s, hi_s]  # seeded by the name
    assert stats.bootstrap_ci("x", stats.mean, small[:1]) == [small[0], small[0]]


def test_an_infinite_episode_keeps_the_upper_bound_infinite():
    lo, hi = stats.bootstrap_ci("letgo", stats.mean, np.array([0.1, 0.2, np.inf, 0.1]))
    assert np.isfinite(lo) and hi == np.inf


def test_the_fitted_mass_from_sums_matches_the_direct_fit():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3, 50, 3))
    f = -0.7 * a + 0.3 + 0.01 * rng.normal(size=a.shape)
    per_episode = [(50, e.sum(0), g.sum(0), (e * e).sum(0), (e * g).sum(0)) for e, g in zip(a, f, strict=True)]
    sums = [np.array(x) for x in zip(*per_episode, strict=True)]
    mass = stats.fitted_mass(*(s[None] for s in sums))[0]
    A, F = a.reshape(-1, 3), f.reshape(-1, 3)
    ac, fc = (A - A.mean(0)).ravel(), (F - F.mean(0)).ravel()
    assert mass == pytest.approx(-(ac @ fc) / (ac @ ac), rel=1e-12)


def test_bench_compare_lists_what_moved(tmp_path, capsys):
    from delta_gym.cli import main

    row = {"controller": "c", "x_n": 1.0, "y_n": 2.0, "ci95": {"x_n": [0.9, 1.1], "y_n": [2.0, 2.0]}}
    moved = {**row, "x_n": 1.05}
    (tmp_path / "a.json").write_text(json.dumps({"results": [row]}))
    (tmp_path / "b.json").write_text(json.dumps({"results": [moved]}))
    assert main(["bench-compare", str(tmp_path / "a.json"), str(tmp_path / "b.json")]) == 0
    out = capsys.readouterr().out
    assert "1 metrics differ, 1 are identical" in out and "x_n" in out and "4.8e-02" in out
    (tmp_path / "c.json").write_text("{ not json")
    assert main(["bench-compare", str(tmp_path / "a.json"), str(tmp_path / "c.json")]) == 2
