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

Held-out seeds start at BENCH_SEED_BASE; training uses seeds below 100,000.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from delta_gym.bench.zwidth import ZWidthConfig, z_width
from delta_gym.control import Controller, FeedforwardController, ResidualPolicyController, StaticController
from delta_gym.control.base import controller_env_kwargs
from delta_gym.control.dynamics_ff import FittedLawController, IdentifiedDynamicsController
from delta_gym.device.drive import DriveParams
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.model.params import DeltaParams
from delta_gym.operator.hand import ArmParams
from delta_gym.operator.tasks import WORKSPACE_CENTRE_M, FixedPointTask, FreeSpaceTask, MixTask, WallTask
from delta_gym.progress import ProgressHook, report

BENCH_SEED_BASE = 1_000_000
#: A stiff, well-damped hand that holds the handle still for the static measurements.
STIFF_HAND = ArmParams(
    mass_kg=0.554, damping_nspm=80.0, stiffness_npm=3000.0, grip_stiffness_npm=3000.0, grip_damping_nspm=40.0
)


@dataclass
class BenchConfig:
    episodes: int = 4  # per speed class
    wall_episodes: int = 3
    grid_per_axis: int = 3
    grid_half_width_m: float = 0.04
    drift_points: int = 8
    episode_s: float = 4.0
    seed_base: int = BENCH_SEED_BASE
    zwidth: ZWidthConfig | None = field(default_factory=ZWidthConfig)  # None: skip the Z-width search
    extended: bool = True  # flicks, long reaches, the other walls and let-go drift (issue 10's world)

    @classmethod
    def quick(cls) -> BenchConfig:
        return cls(
            episodes=1, wall_episodes=1, grid_per_axis=2, drift_points=2, episode_s=1.0, zwidth=ZWidthConfig.quick()
        )


#: Free-space classes beyond slow and fast: FreeSpaceTask keyword arguments and seed offset.
EXTRA_FREE: dict[str, tuple[dict, int]] = {
    "flick": ({"amplitude_m": (0.01, 0.04), "reach_time_s": (0.15, 0.3), "pause_s": (0.1, 0.4)}, 200),
    "long": ({"amplitude_m": (0.08, 0.12), "reach_time_s": (0.5, 1.5)}, 300),
}
#: Walls beyond the floor of DeltaHapticWall-v0: WallTask keyword arguments and seed offset.
EXTRA_WALLS: dict[str, tuple[dict, int]] = {
    "front": ({"normal": (1.0, 0.0, 0.0), "stiffness_npm": 3000.0}, 600),  # the hand pushes towards the base
    "tilted": ({"normal": (0.0, 0.7071, 0.7071)}, 700),
    "stiff": ({"stiffness_npm": 4000.0, "damping_nspm": 5.0}, 800),
}
#: Let-go: the operator reaches freely and lets go 1-2 s in; drift is the mean speed 0.5-1.5 s later.
LETGO_SEED_OFFSET = 900
LETGO_SETTLE_S = 0.5


def grid_points(cfg: BenchConfig) -> np.ndarray:
    """The static grid: a cube of grid_per_axis^3 points around the workspace centre (m)."""
    s = np.linspace(-cfg.grid_half_width_m, cfg.grid_half_width_m, cfg.grid_per_axis)
    g = np.stack(np.meshgrid(s, s, s, indexing="ij"), -1).reshape(-1, 3)
    return WORKSPACE_CENTRE_M + g


def run_episode(
    env: DeltaHapticEnv, controller: Controller, seed: int, steps: int | None = None
) -> dict[str, np.ndarray]:
    """Roll out one episode; returns per-control-step arrays of the info entries the metrics use."""
    obs, _ = env.reset(seed=seed)
    controller.reset()
    n = steps or int(round(env.episode_s * env.control_hz))
    keys = (
        "force_error_rms_n",
        "force_error_peak_n",
        "felt_force_n",
        "f_des_n",
        "handle_pos_m",
        "handle_vel_mps",
        "total_torque_nm",
        "contact_error_sq_sum",
        "contact_steps",
        "time_s",
    )
    out: dict[str, list] = {k: [] for k in keys}
    failed = None
    for _ in range(n):
        obs, _, term, trunc, info = env.step(controller.act(obs))
        for k in keys:
            out[k].append(info[k])
        if term:
            failed = info.get("failure")
            break
    res = {k: np.asarray(v, dtype=float) for k, v in out.items()}
    res["failed"] = failed  # type: ignore[assignment]
    return res


def _free_metrics(rollouts: list[dict]) -> dict[str, float]:
    rms = np.concatenate([r["force_error_rms_n"] for r in rollouts])
    peak = max(float(r["force_error_peak_n"].max()) for r in rollouts)
    forces, accs = [], []
    for r in rollouts:
        v, t = r["handle_vel_mps"], r["time_s"]
        if len(v) < 3:
            continue
        a = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
        forces.append(r["felt_force_n"][1:-1])
        accs.append(a)
    f, a = np.concatenate(forces), np.concatenate(accs)
    # Per-axis offsets (a static error, mostly along Z) removed; the felt force is the force on the
    # hand, -m a for a device of apparent mass m.
    a_c, f_c = (a - a.mean(axis=0)).ravel(), (f - f.mean(axis=0)).ravel()
    mass = float(-(a_c @ f_c) / (a_c @ a_c)) if a_c @ a_c > 0 else float("nan")
    return {
        "rms_n": float(np.sqrt(np.mean(rms**2))),
        "peak_n": peak,
        "apparent_mass_kg": mass,
        "failures": sum(r["failed"] is not None for r in rollouts),
    }


def evaluate_controller(
    controller: Controller, cfg: BenchConfig, calibration: str | None = None, params: DeltaParams | None = None
) -> dict:
    """All metrics for one controller (see the module docstring), on the device of ``params``
    (default: the paper's)."""
    comp = controller.compensator
    sensor = bool(getattr(controller, "force_sensor", False))
    out: dict = {"controller": controller.name, "compensator": comp, "force_sensor": sensor}
    # What every env of this controller shares: its compensator, sensor and 1 kHz law.
    common = {**controller_env_kwargs(controller), "calibration": calibration}
    if params is not None:
        common["params"] = params
    task_params = {} if params is None else {"params": params}
    # Static grid on the friction-free device, held by a stiff hand.
    env = DeltaHapticEnv(
        task=FixedPointTask(WORKSPACE_CENTRE_M, **task_params),
        drive=DriveParams().ideal(),
        arm=STIFF_HAND,
        episode_s=0.6,
        **common,
    )
    forces, terr = [], []
    for p in grid_points(cfg):
        env.task = FixedPointTask(p, **task_params)
        r = run_episode(env, controller, seed=cfg.seed_base)
        tail = slice(-20, None)
        forces.append(np.linalg.norm(r["felt_force_n"][tail].mean(axis=0)))
        alpha = env.sim.alpha_rad
        terr.append(np.abs(r["total_torque_nm"][tail].mean(axis=0) - env.sim.gravity_torque_truth(alpha)).max())
    env.close()
    out["static_force_mean_n"] = float(np.mean(forces))
    out["static_force_max_n"] = float(np.max(forces))
    out["torque_error_mean_mnm"] = 1e3 * float(np.mean(terr))
    out["torque_error_max_mnm"] = 1e3 * float(np.max(terr))
    # Free space, slow and fast reaches, nominal device.
    series = None
    for speed in ("slow", "fast"):
        env = DeltaHapticEnv(task=FreeSpaceTask(speed=speed, **task_params), episode_s=cfg.episode_s, **common)
        rolls = [run_episode(env, controller, cfg.seed_base + k) for k in range(cfg.episodes)]
        env.close()
        for k, v in _free_metrics(rolls).items():
            out[f"free_{speed}_{k}"] = v
        if speed == "fast":
            series = {"time_s": rolls[0]["time_s"].tolist(), "felt_force_n": rolls[0]["felt_force_n"].tolist()}
    # Drift of the released handle from rest.
    env = DeltaHapticEnv(
        task=FixedPointTask(WORKSPACE_CENTRE_M, **task_params), operator=False, episode_s=1.0, **common
    )
    drifts = []
    for p in grid_points(cfg)[:: max(1, len(grid_points(cfg)) // cfg.drift_points)][: cfg.drift_points]:
        env.task = FixedPointTask(p, **task_params)
        r = run_episode(env, controller, seed=cfg.seed_base)
        drifts.append(1e3 * np.linalg.norm(r["handle_pos_m"][-1] - p) / max(r["time_s"][-1], 1e-9))
    env.close()
    out["drift_mmps"] = float(np.mean(drifts))
    # Virtual walls: the floor of DeltaHapticWall-v0, then (extended) other orientations and stiffnesses.
    walls = {"": ({}, 500)} | (EXTRA_WALLS if cfg.extended else {})
    for name, (kwargs, offset) in walls.items():
        env = DeltaHapticEnv(task=WallTask(**kwargs, **task_params), episode_s=cfg.episode_s, **common)
        sq = steps = 0.0
        for k in range(cfg.wall_episodes):
            r = run_episode(env, controller, cfg.seed_base + offset + k)
            sq += r["contact_error_sq_sum"].sum()
            steps += r["contact_steps"].sum()
        env.close()
        out[f"wall_{name + '_' if name else ''}rms_n"] = float(math.sqrt(sq / steps)) if steps else float("nan")
    if cfg.extended:
        for name, (kwargs, offset) in EXTRA_FREE.items():
            env = DeltaHapticEnv(task=FreeSpaceTask(**kwargs, **task_params), episode_s=cfg.episode_s, **common)
            rolls = [run_episode(env, controller, cfg.seed_base + offset + k) for k in range(cfg.episodes)]
            env.close()
            for k, v in _free_metrics(rolls).items():
                out[f"free_{name}_{k}"] = v
        out["letgo_drift_mmps"] = _letgo_drift_mmps(controller, cfg, common)
    if cfg.zwidth is not None:
        for damping, stiffness in z_width(controller, cfg.zwidth, calibration).items():
            out[f"zwidth_b{damping:g}_npm"] = stiffness
    out["series"] = series
    return out


def _letgo_drift_mmps(controller: Controller, cfg: BenchConfig, common: dict) -> float:
    """Mean handle speed (mm/s) from LETGO_SETTLE_S to LETGO_SETTLE_S + 1 s after the operator lets go
    mid-reach: a transparent device leaves a released handle where it comes to rest."""
    task_params = {"params": common["params"]} if "params" in common else {}
    task = MixTask(weights={"free": 1.0}, let_go_probability=1.0, let_go_s=(1.0, 2.0), arm_ranges=None, **task_params)
    episode_s = 2.0 + LETGO_SETTLE_S + 1.0
    env = DeltaHapticEnv(task=task, episode_s=episode_s, **common)
    speeds = []
    for k in range(cfg.episodes):
        r = run_episode(env, controller, cfg.seed_base + LETGO_SEED_OFFSET + k)
        release = env.episode.release_s
        t = r["time_s"]
        window = (t >= release + LETGO_SETTLE_S) & (t <= release + LETGO_SETTLE_S + 1.0)
        if r["failed"] is not None or not window.any():
            speeds.append(math.inf)
            continue
        speeds.append(1e3 * float(np.linalg.norm(r["handle_vel_mps"][window], axis=1).mean()))
    env.close()
    return float(np.mean(speeds))


def default_controllers(policy: str | Path | None = None, policy_only: bool = False) -> list[Controller]:
    """none, analytic, calibrated, exact-statics, calibrated+feedforward (a hand-made friction and
    inertia feed-forward at the control rate), calibrated+identified dynamics (the identified inertia
    and friction fed forward at 1 kHz, behind the contact gate), analytic+fitted law (the structured
    residual fitted on the Mix world) and the given policy or every shipped one, those of
    ``GATED_POLICIES`` also behind the gates (``policy_only``: the policies alone)."""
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
    for path in [Path(policy)] if policy else shipped_policies():
        try:
            ctrls.append(ResidualPolicyController.load(path))
            if not policy and path.stem in GATED_POLICIES:
                name = f"{ctrls[-1].name.removesuffix(')')}, gated)"
                ctrls.append(ctrls[-1].with_env_kwargs(GATED_POLICIES[path.stem], name))
        except ImportError as exc:  # stable-baselines3 comes with the [train] extra
            import warnings

            warnings.warn(f"skipping the residual policy {path.name}: {exc}", stacklevel=2)
    return ctrls


#: Shipped policies that the benchmark also runs behind the device's gates (trained without them):
#: the contact gate (kept out of the observation), the hand gate and the soft boundary.
GATED_POLICIES: dict[str, dict] = {
    "residual_sac_forcesensor": {"contact_gate": {"observe": False}, "hand_gate": True, "soft_boundary": True},
}


def shipped_policies() -> list[Path]:
    """The residual policies that ship with the package (``delta_gym/policies/*.zip``)."""
    from importlib import resources

    folder = Path(str(resources.files("delta_gym") / "policies"))
    return sorted(folder.glob("*.zip")) if folder.is_dir() else []


def run_compensation_benchmark(
    cfg: BenchConfig | None = None,
    policy: str | Path | None = None,
    calibration: str | None = None,
    progress: ProgressHook | None = None,
    params: DeltaParams | None = None,
    policy_only: bool = False,
) -> list[dict]:
    """Evaluate every default controller (``default_controllers``; ``policy_only``: the residual
    policies alone) on the device of ``params`` (default: the paper's); one result dict each."""
    cfg = cfg or BenchConfig()
    ctrls = default_controllers(policy, policy_only)
    if not ctrls:
        raise DeltaInputError("no controller to benchmark: no --policy given and no shipped policy could be loaded")
    results = []
    for k, c in enumerate(ctrls):
        report(progress, f"benchmark: {c.name}", k, len(ctrls))
        results.append(evaluate_controller(c, cfg, calibration, params))
    report(progress, "benchmark", len(ctrls), len(ctrls))
    return results
