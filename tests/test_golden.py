"""The benchmark reproduces the golden results: exactly where the numerics are exact, within a
measured tolerance where a float32 network runs.

``tests/data/golden_bench_quick.json`` is ``delta-gym bench --quick`` without the Z-width search and
the extended world (they have tests of their own), to keep CI short. Rows without a neural network
(physics, static compensators, the float64 laws) must give the same numbers to 1e-9 (relative, and
absolute near zero) on every machine. Rows with one (``neural_network``) run float32 inference in
torch, whose kernels differ between CPUs in the last bits, and a closed-loop episode amplifies that:
each of their numbers has the tolerance in the file's ``neural_tolerance``, measured by
``python tests/golden_numerics.py`` over the numerics listed in ``numerics`` (MKL's and ATen's
modes, 2-ulp perturbations of every network output, the networks run by numpy). That command also rewrites the golden
values; a change that moves them on purpose regenerates the file in the same commit and says why.
CI runs this test twice: as it is, and under ``MKL_CBWR=COMPATIBLE``, another numerics.

History of the file: the identified-dynamics row was added; the reduced spanning tree became the
default mechanism (``DeltaSim(mechanism="full")`` still reproduces the earlier file to ~2e-16); the
identified-dynamics row moved behind the contact gate at the gains chosen on the Mix world; the fitted
law and the gated force-sensor residual joined; the fitted law's contact gate widened to 30 / 80 mm
and it got its push gate; then every metric got its 95 % interval (``ci95``) and every row its
``neural_network`` flag, no value moving; then the sensorless residual joined (the file regenerated:
the rows without a network moved by ~1e-13 relative, this machine's last bits); then the sensorless
residual with a history of 4 observations joined (regenerated again: no other row moved); then the
force-sensor residual with an asymmetric critic joined (regenerated again); then force feedback at
1 kHz (on the force sensor and on the virtual force sensor) and the two residuals over it joined (no
other row's values moved; the tolerances of networks listed after the new ones moved, the
perturbations being drawn in another order); then the residual over observer feedback behind the
oscillation gate joined (regenerated again, the same way: no other row's values moved).
"""

import dataclasses
import json
import math
from pathlib import Path

import pytest

from delta_gym.bench.compensation import BenchConfig, run_compensation_benchmark

GOLDEN = Path(__file__).parent / "data" / "golden_bench_quick.json"
EXACT = 1e-9


def golden_config() -> BenchConfig:
    """``delta-gym bench --quick`` without the Z-width search and the extended world."""
    return dataclasses.replace(BenchConfig.quick(), zwidth=None, extended=False)


def _assert_close(expected, actual, where: str, path: str = "", tolerance: dict | None = None) -> None:
    """``actual`` equals ``expected``: floats to 1e-9, or, with ``tolerance``, to its entry for the
    path (list indices dropped, as ``golden_numerics.flatten`` names them)."""
    if isinstance(expected, dict):
        assert expected.keys() == actual.keys(), where
        for k in expected:
            _assert_close(expected[k], actual[k], f"{where}/{k}", f"{path}/{k}" if path else k, tolerance)
    elif isinstance(expected, list):
        assert len(expected) == len(actual), where
        for i, (e, a) in enumerate(zip(expected, actual, strict=True)):
            _assert_close(e, a, f"{where}[{i}]", path, tolerance)
    elif isinstance(expected, float) and not isinstance(actual, bool):
        if math.isnan(expected):
            assert math.isnan(actual), where
        elif tolerance is None:
            assert actual == pytest.approx(expected, rel=EXACT, abs=EXACT), where
        else:
            tol = tolerance[path]
            assert actual == expected or abs(actual - expected) <= tol, f"{where}: {actual} vs {expected} (tol {tol})"
    else:
        assert expected == actual, where


def test_quick_benchmark_reproduces_the_golden_results():
    pytest.importorskip("stable_baselines3")  # the shipped residuals are part of the table
    golden = json.loads(GOLDEN.read_text())
    cfg = golden_config()
    assert golden["config"] == json.loads(json.dumps(dataclasses.asdict(cfg)))
    results = json.loads(json.dumps(run_compensation_benchmark(cfg)))
    assert [r["controller"] for r in results] == [r["controller"] for r in golden["results"]]
    neural = golden["neural_tolerance"]
    assert set(neural) == {r["controller"] for r in golden["results"] if r["neural_network"]}
    for expected, actual in zip(golden["results"], results, strict=True):
        name = expected["controller"]
        _assert_close(expected, actual, name, tolerance=neural.get(name))


def test_golden_tolerances_are_measured_and_mostly_tight():
    """The tolerances come from several numerics, and most are far below the values they guard (a
    tolerance that admitted anything would test nothing). Where an episode's stick-slip, encoder
    counts or contacts flip under a last-bit change, the loop is chaotic and its tolerance wide: the
    TD3 residual's row is the one that is mostly so on these 1 s episodes."""
    golden = json.loads(GOLDEN.read_text())
    assert len(golden["numerics"]) >= 5
    rows = {r["controller"]: r for r in golden["results"]}
    tight = total = 0
    for name, tol in golden["neural_tolerance"].items():
        metrics = [p for p in tol if "/" not in p]
        total += len(metrics)
        tight += sum(tol[p] <= 1e-3 * max(abs(rows[name][p]), 1e-9) for p in metrics)
    assert total >= 40 and tight >= total // 2, (tight, total)


if __name__ == "__main__":
    raise SystemExit("regenerate the golden file with: python tests/golden_numerics.py")
