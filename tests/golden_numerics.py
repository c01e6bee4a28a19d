"""Measure how far the golden benchmark's neural rows move under other float32 numerics.

``python tests/golden_numerics.py`` runs the golden configuration (``test_golden.golden_config``)
once as it is, which becomes the golden file, and then under other numerics of this machine, each
in a fresh process:

- MKL's reproducibility modes (``MKL_CBWR=COMPATIBLE``, ``AVX2``, ``SSE4_2``) and ATen's scalar
  kernels (``ATEN_CPU_CAPABILITY=default``), as another CPU would pick other kernels;
- ``PERTURB_SEEDS`` runs in which every network output moves by ``PERTURB_ULPS`` float32 ulps in a
  seeded random direction: the size of the difference between two CPUs' kernels, in more draws
  than the real modes give (they give two or three distinct numerics here);
- the networks run by numpy instead of torch (the exported controllers' path,
  ``control.export.policy_network``): other kernels, other summation orders.

Physics rows must not move at all (they are checked to 1e-12 here). For each neural row and each
number in it (a metric, an interval end, a time series), the tolerance is ``MARGIN`` times the
largest deviation any numerics gave, and at least ``FLOOR_REL`` of the value. A closed-loop episode
amplifies the last bits chaotically where a stick-slip, an encoder count or a contact flips, so some
of these tolerances are wide: they say how reproducible the neural rows are, no more.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from test_golden import GOLDEN, golden_config  # noqa: E402

PERTURB_SEEDS = 8
PERTURB_ULPS = 2
MARGIN = 3.0
FLOOR_REL = 1e-6
ENV_VARIANTS = {
    "MKL_CBWR=COMPATIBLE": {"MKL_CBWR": "COMPATIBLE"},
    "MKL_CBWR=AVX2": {"MKL_CBWR": "AVX2"},
    "MKL_CBWR=SSE4_2": {"MKL_CBWR": "SSE4_2"},
    "ATEN_CPU_CAPABILITY=default": {"ATEN_CPU_CAPABILITY": "default"},
}


def _run_one(out: str, perturb_seed: int | None, numpy_networks: bool = False) -> None:
    """Worker: the golden benchmark, optionally with every network output moved by a few ulps, or
    with the networks run by numpy."""
    import numpy as np

    from delta_gym.bench.compensation import run_compensation_benchmark
    from delta_gym.control import ResidualPolicyController
    from delta_gym.control.export import policy_network

    if perturb_seed is not None:
        rng = np.random.default_rng(perturb_seed)
        act = ResidualPolicyController.act

        def perturbed(self, observation):
            a = act(self, observation)
            direction = np.where(rng.random(a.shape) < 0.5, -np.inf, np.inf).astype(np.float32)
            for _ in range(PERTURB_ULPS):
                a = np.nextafter(a, direction).astype(np.float32)
            return a

        ResidualPolicyController.act = perturbed
    if numpy_networks:
        nets: dict[int, object] = {}

        def by_numpy(self, observation):
            if id(self.model) not in nets:
                nets[id(self.model)] = policy_network(self)
            return nets[id(self.model)].forward(self._history.push(observation))  # the controller's history

        ResidualPolicyController.act = by_numpy
    Path(out).write_text(json.dumps(run_compensation_benchmark(golden_config())))


def flatten(value, path: str = "") -> dict[str, list[float]]:
    """Every float under ``value`` by path, list indices dropped (a series is one path)."""
    out: dict[str, list[float]] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            for p, xs in flatten(v, f"{path}/{k}" if path else k).items():
                out.setdefault(p, []).extend(xs)
    elif isinstance(value, list):
        for v in value:
            for p, xs in flatten(v, path).items():
                out.setdefault(p, []).extend(xs)
    elif isinstance(value, float) and not isinstance(value, bool):
        out[path] = [value]
    return out


def _deviation(a: float, b: float) -> float:
    if math.isnan(a) and math.isnan(b) or a == b:
        return 0.0
    return abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf


def _scale(xs: list[float]) -> float:
    finite = [abs(x) for x in xs if math.isfinite(x)]
    return max(finite, default=0.0)


def main() -> None:
    tmp = HERE / "data" / ".numerics"
    tmp.mkdir(exist_ok=True)
    runs = {"default": {}} | {n: {"env": e} for n, e in ENV_VARIANTS.items()}
    runs |= {f"{PERTURB_ULPS}-ulp perturbation, seed {s}": {"perturb": s} for s in range(PERTURB_SEEDS)}
    runs["networks by numpy"] = {"numpy": True}
    procs = {}
    for k, (name, spec) in enumerate(runs.items()):
        out = tmp / f"run{k}.json"
        seed = spec.get("perturb")
        code = f"import golden_numerics as g; g._run_one({str(out)!r}, {seed!r}, {spec.get('numpy', False)!r})"
        env = {**os.environ, **spec.get("env", {}), "PYTHONPATH": str(HERE)}
        procs[name] = (subprocess.Popen([sys.executable, "-c", code], env=env), out)
        if len([p for p, _ in procs.values() if p.poll() is None]) >= (os.cpu_count() or 1):
            for p, _ in procs.values():
                p.wait()
    results = {}
    for name, (p, out) in procs.items():
        if p.wait() != 0:
            raise SystemExit(f"{name}: exit {p.returncode}")
        results[name] = json.loads(out.read_text())
        out.unlink()
    tmp.rmdir()
    base = results["default"]
    tolerance: dict[str, dict[str, float]] = {}
    spread: dict[str, dict[str, float]] = {}
    for k, row in enumerate(base):
        ref = flatten(row)
        worst = {p: 0.0 for p in ref}
        for res in results.values():
            for p, xs in flatten(res[k]).items():
                worst[p] = max([worst[p], *(_deviation(a, b) for a, b in zip(ref[p], xs, strict=True))])
        if not row["neural_network"]:
            moved = {p: d for p, d in worst.items() if d > 1e-12 * max(1.0, max(abs(x) for x in ref[p]))}
            if moved:
                raise SystemExit(f"{row['controller']}: a physics row moved under other numerics: {moved}")
            continue
        spread[row["controller"]] = worst
        tolerance[row["controller"]] = {p: max(MARGIN * d, FLOOR_REL * _scale(ref[p])) for p, d in worst.items()}
    GOLDEN.write_text(
        json.dumps(
            {
                "config": dataclasses.asdict(golden_config()),
                "numerics": list(results),
                "neural_tolerance": tolerance,
                "neural_spread": spread,
                "results": base,
            },
            indent=1,
        )
    )
    print(f"wrote {GOLDEN}: {len(results)} numerics")
    for ctrl, worst in spread.items():
        top = sorted(worst.items(), key=lambda kv: -kv[1])[:4]
        print(f"  {ctrl}: " + ", ".join(f"{p} {d:.2g}" for p, d in top))


if __name__ == "__main__":
    main()
