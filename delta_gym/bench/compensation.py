"""Compensation-quality benchmark: every controller on the same held-out operator motions.

Metrics (per controller; SI units, forces in N):

- ``static_force_mean_n`` / ``static_force_max_n``: the force a stiff hand must apply to hold the
  handle still, over a grid of the workspace, on the friction-free device (with friction the held
  force is anywhere inside the friction band, so it would measure the friction, not the model);
- ``torque_error_mean_mnm`` / ``_max_mnm``: |commanded torque - exact gravity torque| at the same grid
  points (mN m);
- ``free_rms_n`` / ``free_peak_n`` for slow and for fast reaches: the force the operator feels in free
  space (the nominal device, friction on); ``apparent_mass_kg``: slope of a least-squares fit of the
  felt force against the handle's acceleration;
- ``drift_mmps``: mean speed of the released handle over 1 s from rest (friction on);
- ``wall_rms_n``: RMS of felt force minus F_des while in contact with the virtual wall (the floor of
  DeltaHapticWall-v0); with ``extended``, ``wall_front/tilted/stiff_rms_n`` for other orientations and
  stiffnesses (EXTRA_WALLS), ``free_flick/long_*`` for flicks and long reaches (EXTRA_FREE) and
  ``letgo_drift_mmps``, the released handle's speed after the operator lets go mid-reach;
- ``zwidth_b<B>_npm``: the stiffest wall (N/m) rendered without buzz to a tapping hand at wall damping
  B N s/m (``bench.zwidth``, Colgate and Brown's Z-width).

Every metric has its 95 % interval in ``ci95`` (``bench.stats``): a bootstrap over the episodes (or
grid points) it is computed from; for Z-width, the bisection's bracket. ``neural_network`` says
whether the controller runs a float32 network, whose rows differ between CPUs in the last bits.
The sections of every controller are independent units (``bench.sections``), run on ``jobs``
worker processes with the same results for any ``jobs``.

Held-out seeds start at BENCH_SEED_BASE; training uses seeds below 100,000.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from delta_gym.bench import sections
from delta_gym.bench.config import BENCH_SEED_BASE, BenchConfig  # noqa: F401  (public here too)
from delta_gym.bench.parallel import run_units
from delta_gym.bench.sections import (  # noqa: F401  (the benchmark's public names, kept here)
    EXTRA_FREE,
    EXTRA_WALLS,
    LETGO_SEED_OFFSET,
    LETGO_SETTLE_S,
    STIFF_HAND,
    _free_metrics,
    grid_points,
    run_episode,
)
from delta_gym.bench.stats import bootstrap_ci
from delta_gym.bench.zwidth import ZWidthConfig, pooled_taps, tapped_wall_buzz_n, z_width_bracket
from delta_gym.control import Controller, FeedforwardController, ResidualPolicyController, StaticController
from delta_gym.control.dynamics_ff import FittedLawController, IdentifiedDynamicsController
from delta_gym.control.exported import ExportedController
from delta_gym.control.force_feedback import ForceFeedbackController
from delta_gym.errors import DeltaInputError, check_positive
from delta_gym.firmware.controller_file import is_controller_folder
from delta_gym.model.params import DeltaParams
from delta_gym.progress import ProgressHook


def section_names(cfg: BenchConfig) -> list[str]:
    """The sections every controller is scored on, in the order of the result's keys."""
    names = ["static", "free_slow", "free_fast", "drift", "wall"]
    if cfg.extended:
        names += [f"wall_{w}" for w in EXTRA_WALLS] + [f"free_{f}" for f in EXTRA_FREE] + ["letgo"]
    if cfg.zwidth is not None:
        names += [f"zwidth_b{b:g}" for b in cfg.zwidth.dampings_nspm]
    return names


def run_section(
    controller: Controller,
    name: str,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
) -> dict:
    """One section (``section_names``) of one controller: ``{"values", "ci95"[, "series"]}``."""
    args = (controller, cfg, calibration, params)
    if name == "static":
        return sections.static_section(*args)
    if name == "drift":
        return sections.drift_section(*args)
    if name == "letgo":
        return sections.letgo_section(*args)
    if name.startswith("free_"):
        return sections.free_section(*args, kind=name.removeprefix("free_"))
    if name.startswith("wall"):
        return sections.wall_section(*args, name=name.removeprefix("wall").removeprefix("_"))
    if name.startswith("zwidth_b") and cfg.zwidth is not None:
        damping = next(b for b in cfg.zwidth.dampings_nspm if f"zwidth_b{b:g}" == name)
        return sections.zwidth_section(*args, damping_nspm=damping)
    raise DeltaInputError(f"unknown benchmark section {name!r}; the sections are {section_names(cfg)}")


def section_cost_s(name: str, cfg: BenchConfig) -> float:
    """Simulated seconds of a section: what orders the work, longest first, over the workers."""
    if name == "static":
        return cfg.grid_per_axis**3 * sections.STATIC_EPISODE_S
    if name == "drift":
        return cfg.drift_points * sections.DRIFT_EPISODE_S
    if name == "letgo":
        return cfg.letgo_count * sections.LETGO_EPISODE_S
    if name.startswith("free_"):
        return cfg.episodes * cfg.episode_s
    if name.startswith("wall"):
        return cfg.wall_episodes * cfg.episode_s
    z = cfg.zwidth
    return 0.0 if z is None else (z.iterations + 2) * z.episode_s


def _header(controller: Controller) -> dict:
    return {
        "controller": controller.name,
        "compensator": controller.compensator,
        "force_sensor": bool(getattr(controller, "force_sensor", False)),
        "neural_network": getattr(controller, "model", None) is not None,
    }


def assemble(controller: Controller, parts: list[dict]) -> dict:
    """One controller's result from its sections' results, in ``section_names`` order."""
    out = _header(controller)
    ci: dict = {}
    series = None
    for part in parts:
        out.update(part["values"])
        ci.update(part["ci95"])
        series = part.get("series", series)
    out["ci95"] = ci
    out["series"] = series
    return out


def evaluate_controller(
    controller: Controller, cfg: BenchConfig, calibration: str | None = None, params: DeltaParams | None = None
) -> dict:
    """All metrics for one controller (see the module docstring), on the device of ``params``
    (default: the paper's), section after section in this process."""
    return assemble(controller, [run_section(controller, n, cfg, calibration, params) for n in section_names(cfg)])


def default_controllers(policy: str | Path | None = None, policy_only: bool = False) -> list[Controller]:
    """none, analytic, calibrated, exact-statics, calibrated+feedforward (a hand-made friction and
    inertia feed-forward at the control rate), calibrated+identified dynamics (the identified inertia
    and friction fed forward at 1 kHz, behind the contact gate), analytic+fitted law (the structured
    residual fitted on the Mix world), calibrated+force feedback (the handle's force sensor fed back at
    1 kHz) and calibrated+observer feedback (the virtual force sensor's estimate, for a device without
    one), and the given policy or every shipped one, those of ``GATED_POLICIES`` also behind the gates
    (``policy_only``: the policies alone)."""
    ctrls: list[Controller] = (
        []
        if policy_only
        else [
            StaticController(c, name)
            for c, name in (
                ("none", "none"),
                ("analytic", "analytic"),
                ("calibrated", "calibrated"),
                ("exact", "exact-statics"),
            )
        ]
    )
    if not policy_only:
        ctrls.append(FeedforwardController("calibrated"))
        ctrls.append(IdentifiedDynamicsController("calibrated", contact_gate=True))
        ctrls.append(FittedLawController())
        ctrls.append(ForceFeedbackController())
        ctrls.append(ForceFeedbackController(source="observer"))
    for path in [Path(policy)] if policy else shipped_policies():
        if is_controller_folder(path):  # an exported controller: numpy only
            ctrls.append(ExportedController.load(path))
            continue
        try:
            ctrls.append(ResidualPolicyController.load(path))
            if not policy and path.stem in GATED_POLICIES:
                tag, kwargs = GATED_POLICIES[path.stem]
                name = f"{ctrls[-1].name.removesuffix(')')}, {tag})"
                ctrls.append(ctrls[-1].with_env_kwargs(kwargs, name))
        except ImportError as exc:  # stable-baselines3 comes with the [train] extra
            warnings.warn(f"skipping the residual policy {path.name}: {exc}", stacklevel=2)
    return ctrls


#: Shipped policies that the benchmark also runs behind gates they were trained without: the row's
#: name tag and the device-controller options. The force-sensor residual behind the contact gate (kept
#: out of the observation), the hand gate and the soft boundary; the sensorless residual over observer
#: feedback behind the oscillation gate, which holds its residual down where another operator's grip
#: would ring (``firmware.gate.OscillationGate``).
GATED_POLICIES: dict[str, tuple[str, dict]] = {
    "residual_sac_forcesensor": (
        "gated",
        {"contact_gate": {"observe": False}, "hand_gate": True, "soft_boundary": True},
    ),
    "residual_sac_sensorless_feedback": ("oscillation gate", {"oscillation_gate": True}),
}


def shipped_policies() -> list[Path]:
    """The residual policies that ship with the package (``delta_gym/policies/*.zip``)."""
    from importlib import resources

    folder = Path(str(resources.files("delta_gym") / "policies"))
    return sorted(folder.glob("*.zip")) if folder.is_dir() else []


@dataclass(frozen=True)
class _Unit:
    """One section of one controller, as a worker process receives it."""

    controller: int
    section: str
    cfg: BenchConfig
    policy: str | None
    policy_only: bool
    calibration: str | None
    params: DeltaParams | None


_WORKER_CONTROLLERS: dict[tuple[str | None, bool], list[Controller]] = {}


def _run_unit(unit: _Unit) -> dict:
    key = (unit.policy, unit.policy_only)
    if key not in _WORKER_CONTROLLERS:
        _WORKER_CONTROLLERS[key] = default_controllers(unit.policy, unit.policy_only)
    ctrl = _WORKER_CONTROLLERS[key][unit.controller]
    return run_section(ctrl, unit.section, unit.cfg, unit.calibration, unit.params)


def run_compensation_benchmark(
    cfg: BenchConfig | None = None,
    policy: str | Path | None = None,
    calibration: str | None = None,
    progress: ProgressHook | None = None,
    params: DeltaParams | None = None,
    policy_only: bool = False,
    jobs: int = 1,
) -> list[dict]:
    """Evaluate every default controller (``default_controllers``; ``policy_only``: the residual
    policies alone) on the device of ``params`` (default: the paper's); one result dict each.
    ``jobs`` worker processes share the sections (``bench.parallel``); the results are the same for
    any ``jobs``."""
    cfg = cfg or BenchConfig()
    ctrls = default_controllers(policy, policy_only)
    if not ctrls:
        raise DeltaInputError("no controller to benchmark: no --policy given and no shipped policy could be loaded")
    names = section_names(cfg)
    pol = None if policy is None else str(policy)
    units = [_Unit(k, n, cfg, pol, policy_only, calibration, params) for k in range(len(ctrls)) for n in names]
    if jobs == 1:  # this process's controllers: no second load
        _WORKER_CONTROLLERS[(pol, policy_only)] = ctrls
    try:
        parts = run_units(
            _run_unit,
            units,
            jobs,
            progress,
            stage="benchmark",
            label=lambda u: f"{ctrls[u.controller].name} / {u.section}",
            cost=lambda u: section_cost_s(u.section, cfg),
        )
    finally:
        _WORKER_CONTROLLERS.pop((pol, policy_only), None)
    per = len(names)
    return [assemble(c, parts[k * per : (k + 1) * per]) for k, c in enumerate(ctrls)]


@dataclass(frozen=True)
class _ScanUnit:
    controller: str
    stiffness_npm: float
    damping_nspm: float
    cfg: ZWidthConfig


def cached_controllers() -> list[Controller]:
    """The benchmark's controllers (``default_controllers``), built once per process: for the diagnostics
    that pick them by name (the Z-width scans, the let-go by friction)."""
    key = ("by name", False)
    if key not in _WORKER_CONTROLLERS:
        _WORKER_CONTROLLERS[key] = default_controllers()
    return _WORKER_CONTROLLERS[key]


def _named_controller(name: str) -> Controller:
    return next(c for c in cached_controllers() if c.name == name)


def _check_controller_names(controllers: list[str]) -> None:
    known = [c.name for c in cached_controllers()]
    missing = [n for n in controllers if n not in known]
    if missing:
        raise DeltaInputError(f"unknown controllers {missing}; the benchmark's are {sorted(known)}")


def _run_scan_unit(unit: _ScanUnit) -> float:
    return tapped_wall_buzz_n(_named_controller(unit.controller), unit.stiffness_npm, unit.damping_nspm, unit.cfg)


def buzz_scans(
    controllers: list[str],
    stiffnesses_npm: list[float],
    cfg: ZWidthConfig,
    jobs: int = 1,
    progress: ProgressHook | None = None,
) -> dict[str, dict[float, list[float]]]:
    """``bench.zwidth.buzz_scan`` of each named benchmark controller (``default_controllers``), every
    tapped wall a unit of its own on ``jobs`` workers: ``{name: {damping: [buzz per stiffness]}}``."""
    _check_controller_names(controllers)
    ks = [check_positive(k, "stiffness") for k in stiffnesses_npm]
    units = [_ScanUnit(n, k, b, cfg) for n in controllers for b in cfg.dampings_nspm for k in ks]
    buzz = run_units(
        _run_scan_unit,
        units,
        jobs,
        progress,
        stage="buzz scan",
        label=lambda u: f"{u.controller} at {u.stiffness_npm:,.0f} N/m",
    )
    out: dict[str, dict[float, list[float]]] = {n: {b: [] for b in cfg.dampings_nspm} for n in controllers}
    for u, value in zip(units, buzz, strict=True):
        out[u.controller][u.damping_nspm].append(value)
    return out


@dataclass(frozen=True)
class _DepthUnit:
    controller: str
    damping_nspm: float
    cfg: ZWidthConfig


def _run_depth_unit(unit: _DepthUnit) -> tuple[float, float]:
    return z_width_bracket(_named_controller(unit.controller), unit.cfg, unit.damping_nspm)


#: {controller name: {damping (N s/m): {"depths": {depth (m): (lo, hi)}, "pooled": (lo, hi), "median": N/m,
#: "median_ci95": [lo, hi]}}}: the brackets of each bisection, the median over the depths of their
#: stiffest stable walls and its bootstrap interval over the depths.
DepthSpread = dict[str, dict[float, dict]]


def z_width_by_depth(
    controllers: list[str],
    depths_m: list[float],
    cfg: ZWidthConfig | None = None,
    jobs: int = 1,
    progress: ProgressHook | None = None,
) -> DepthSpread:
    """How far each named benchmark controller's Z-width hangs on where its contact equilibrium falls.

    At each wall damping of ``cfg``, the benchmark's bisection (``cfg``'s taps, its brackets (lo, hi)
    N/m) with the taps moved to each depth of ``depths_m`` (m) in turn, and once more on one episode
    that taps at every depth and pools their holds (``bench.zwidth.pooled_taps``); the median over the
    depths with its bootstrap interval (``bench.stats.bootstrap_ci``, the depths resampled). Every bisection is a
    unit of its own on ``jobs`` workers. ``cfg`` defaults to the benchmark's ``ZWidthConfig()``."""
    cfg = ZWidthConfig() if cfg is None else cfg
    _check_controller_names(controllers)
    depths = [check_positive(d, "tap depth") for d in depths_m]
    per_depth = [replace(cfg, tap_depths_m=(d,)) for d in depths]
    cfgs = [*per_depth, pooled_taps(cfg, depths)]
    units = [_DepthUnit(n, b, c) for n in controllers for b in cfg.dampings_nspm for c in cfgs]
    brackets = run_units(
        _run_depth_unit,
        units,
        jobs,
        progress,
        stage="Z-width by tap depth",
        label=lambda u: f"{u.controller}, b={u.damping_nspm:g}",
        cost=lambda u: u.cfg.episode_s,
    )
    out: DepthSpread = {}
    it = iter(brackets)
    for name in controllers:
        out[name] = {}
        for b in cfg.dampings_nspm:
            got = [next(it) for _ in cfgs]
            los = np.array([lo for lo, _ in got[:-1]])
            out[name][b] = {
                "depths": dict(zip(depths, got[:-1], strict=True)),
                "pooled": got[-1],
                "median": float(np.median(los)),
                "median_ci95": bootstrap_ci(f"zwidth-depths/{name}/{b:g}", _median, los),
            }
    return out


def _median(x: np.ndarray) -> np.ndarray:
    return np.median(x, axis=1)
