"""The benchmark reproduces the golden results recorded before the package redesign (issue 8).

``tests/data/golden_bench_quick.json`` is ``delta-gym bench --quick`` as it came out of the flat 0.1
package; the layered package must give the same numbers to 1e-9 (relative, and absolute near zero).
A change that moves them on purpose (a new default mechanism, say) regenerates the file in the same
commit and says why (``python tests/test_golden.py`` writes it): the identified-dynamics row was
added (issue 10), and the reduced spanning tree became the default mechanism (issue 9), which moved
the numbers; ``DeltaSim(mechanism="full")`` still reproduces the previous file to ~2e-16. Then (issue
10) the identified-dynamics row moved behind the contact gate at the gains chosen on the Mix world
(0.5 / 0.3), and the fitted law and the gated force-sensor residual joined the table; the static,
analytic, calibrated, exact, feed-forward and shipped-policy rows did not change (checked against the
previous file before regenerating). Then the fitted law's contact gate widened to 30 / 80 mm (chosen on
training walls): only its wall RMS moved, to the analytic compensator's exactly; and the fitted law got
its push gate (friction cancelled only where the hand pushes along the motion): only its row moved.
The golden run leaves out the
Z-width search and the extended world (flicks, long reaches, other walls, let-go), which have tests of
their own, to keep CI short.
"""

import dataclasses
import json
import math
from pathlib import Path

import pytest

from delta_gym.bench.compensation import BenchConfig, run_compensation_benchmark

GOLDEN = Path(__file__).parent / "data" / "golden_bench_quick.json"


def golden_config() -> BenchConfig:
    """``delta-gym bench --quick`` without the Z-width search and the extended world."""
    return dataclasses.replace(BenchConfig.quick(), zwidth=None, extended=False)


def _assert_close(expected, actual, where: str) -> None:
    if isinstance(expected, dict):
        assert expected.keys() == actual.keys(), where
        for k in expected:
            _assert_close(expected[k], actual[k], f"{where}/{k}")
    elif isinstance(expected, list):
        assert len(expected) == len(actual), where
        for i, (e, a) in enumerate(zip(expected, actual, strict=True)):
            _assert_close(e, a, f"{where}[{i}]")
    elif isinstance(expected, float) and not isinstance(actual, bool):
        if math.isnan(expected):
            assert math.isnan(actual), where
        else:
            assert actual == pytest.approx(expected, rel=1e-9, abs=1e-9), where
    else:
        assert expected == actual, where


def test_quick_benchmark_reproduces_the_golden_results():
    pytest.importorskip("stable_baselines3")  # the shipped residuals are part of the table
    golden = json.loads(GOLDEN.read_text())
    cfg = golden_config()
    assert golden["config"] == json.loads(json.dumps(dataclasses.asdict(cfg)))
    results = json.loads(json.dumps(run_compensation_benchmark(cfg)))
    assert [r["controller"] for r in results] == [r["controller"] for r in golden["results"]]
    for expected, actual in zip(golden["results"], results, strict=True):
        _assert_close(expected, actual, expected["controller"])


if __name__ == "__main__":
    cfg = golden_config()
    GOLDEN.write_text(
        json.dumps({"config": dataclasses.asdict(cfg), "results": run_compensation_benchmark(cfg)}, indent=1)
    )
    print(f"wrote {GOLDEN}")
