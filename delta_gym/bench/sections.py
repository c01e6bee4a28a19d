"""The benchmark's sections: what one controller is scored on, one independent unit each.

Every section builds its own envs from the controller and the config, resets the controller at
every episode and returns its metrics with their 95 % bootstrap intervals over its episodes (or
grid points): ``{"values": {...}, "ci95": {...}}``, plus ``"series"`` for the fast reaches. A
section's result depends on nothing but its inputs, so sections run in any order and process
(``bench.parallel``). The metrics are described in ``bench.compensation``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from delta_gym.bench import stats
from delta_gym.bench.config import BenchConfig
from delta_gym.bench.zwidth import z_width_bracket
from delta_gym.control import Controller
from delta_gym.control.base import controller_env_kwargs
from delta_gym.device.drive import DriveParams
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.model.params import DeltaParams
from delta_gym.operator.hand import ArmParams
from delta_gym.operator.tasks import WORKSPACE_CENTRE_M, FixedPointTask, FreeSpaceTask, MixTask, WallTask

#: A stiff, well-damped hand that holds the handle still for the static measurements.
STIFF_HAND = ArmParams(
    mass_kg=0.554, damping_nspm=80.0, stiffness_npm=3000.0, grip_stiffness_npm=3000.0, grip_damping_nspm=40.0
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
#: The floor of DeltaHapticWall-v0 and its seed offset.
FLOOR_WALL: tuple[dict, int] = ({}, 500)
#: Let-go: the operator reaches freely and lets go 1-2 s in; drift is the mean speed 0.5-1.5 s later.
LETGO_SEED_OFFSET = 900
LETGO_SETTLE_S = 0.5
LETGO_EPISODE_S = 2.0 + LETGO_SETTLE_S + 1.0
STATIC_EPISODE_S = 0.6
DRIFT_EPISODE_S = 1.0

#: Keys of the per-control-step info entries the metrics use.
ROLLOUT_KEYS = (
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


def grid_points(cfg: BenchConfig) -> np.ndarray:
    """The static grid: a cube of grid_per_axis^3 points around the workspace centre (m)."""
    s = np.linspace(-cfg.grid_half_width_m, cfg.grid_half_width_m, cfg.grid_per_axis)
    g = np.stack(np.meshgrid(s, s, s, indexing="ij"), -1).reshape(-1, 3)
    return WORKSPACE_CENTRE_M + g


def drift_points(cfg: BenchConfig) -> np.ndarray:
    """The grid points the released handle starts from (``cfg.drift_points`` of them)."""
    g = grid_points(cfg)
    return g[:: max(1, len(g) // cfg.drift_points)][: cfg.drift_points]


def run_episode(
    env: DeltaHapticEnv, controller: Controller, seed: int, steps: int | None = None
) -> dict[str, np.ndarray]:
    """Roll out one episode; returns per-control-step arrays of the info entries the metrics use."""
    obs, _ = env.reset(seed=seed)
    controller.reset()
    n = steps or int(round(env.episode_s * env.control_hz))
    out: dict[str, list] = {k: [] for k in ROLLOUT_KEYS}
    failed = None
    for _ in range(n):
        obs, _, term, trunc, info = env.step(controller.act(obs))
        for k in ROLLOUT_KEYS:
            out[k].append(info[k])
        if term:
            failed = info.get("failure")
            break
    res = {k: np.asarray(v, dtype=float) for k, v in out.items()}
    res["failed"] = failed  # type: ignore[assignment]
    return res


def _mass_data(r: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """Felt force and handle acceleration (central differences) of one rollout, or None if too short."""
    v, t = r["handle_vel_mps"], r["time_s"]
    if len(v) < 3:
        return None
    return r["felt_force_n"][1:-1], (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]


def _free_metrics(rollouts: list[dict]) -> dict[str, float]:
    rms = np.concatenate([r["force_error_rms_n"] for r in rollouts])
    peak = max(float(r["force_error_peak_n"].max()) for r in rollouts)
    pairs = [d for d in map(_mass_data, rollouts) if d is not None]
    f, a = np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])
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


def _free_intervals(rollouts: list[dict], prefix: str) -> dict[str, list[float]]:
    """Bootstrap intervals of ``_free_metrics`` over the episodes, from per-episode sums."""
    sq = [float(np.sum(r["force_error_rms_n"] ** 2)) for r in rollouts]
    count = [len(r["force_error_rms_n"]) for r in rollouts]
    peak = [float(r["force_error_peak_n"].max()) for r in rollouts]
    failed = [float(r["failed"] is not None) for r in rollouts]
    sums = []
    for d in map(_mass_data, rollouts):
        f, a = d if d is not None else (np.zeros((0, 3)), np.zeros((0, 3)))
        sums.append((len(a), a.sum(0), f.sum(0), (a * a).sum(0), (a * f).sum(0)))
    n, s_a, s_f, s_aa, s_af = (np.array(x) for x in zip(*sums, strict=True))
    return {
        f"{prefix}_rms_n": stats.bootstrap_ci(f"{prefix}_rms_n", stats.pooled_rms, np.array(sq), np.array(count)),
        f"{prefix}_peak_n": stats.bootstrap_ci(f"{prefix}_peak_n", stats.maximum, np.array(peak)),
        f"{prefix}_apparent_mass_kg": stats.bootstrap_ci(
            f"{prefix}_apparent_mass_kg", stats.fitted_mass, n, s_a, s_f, s_aa, s_af
        ),
        f"{prefix}_failures": stats.bootstrap_ci(f"{prefix}_failures", stats.total, np.array(failed)),
    }


def _env(
    controller: Controller,
    calibration: str | None,
    params: DeltaParams | None,
    drive: DriveParams | None = None,
    **kwargs,
) -> DeltaHapticEnv:
    """An env of this controller (its compensator, sensor and 1 kHz law) on the device of ``params``
    and ``drive`` (None: the nominal ones)."""
    common = {**controller_env_kwargs(controller), "calibration": calibration}
    if params is not None:
        common["params"] = params
    if drive is not None:
        common["drive"] = drive
    return DeltaHapticEnv(**kwargs, **common)


def _one_metric(key: str, value: float, statistic: stats.Statistic, *samples) -> dict:
    """A section's result of one metric: its value and its bootstrap interval over ``samples``."""
    return {"values": {key: value}, "ci95": {key: stats.bootstrap_ci(key, statistic, *map(np.asarray, samples))}}


def _task_params(params: DeltaParams | None) -> dict:
    return {} if params is None else {"params": params}


def static_section(
    controller: Controller, cfg: BenchConfig, calibration: str | None = None, params: DeltaParams | None = None
) -> dict:
    """The static grid on the friction-free device, held by a stiff hand."""
    tp = _task_params(params)
    env = _env(
        controller,
        calibration,
        params,
        task=FixedPointTask(WORKSPACE_CENTRE_M, **tp),
        drive=DriveParams().ideal(),
        arm=STIFF_HAND,
        episode_s=STATIC_EPISODE_S,
    )
    forces, terr = [], []
    for p in grid_points(cfg):
        env.task = FixedPointTask(p, **tp)
        r = run_episode(env, controller, seed=cfg.seed_base)
        tail = slice(-20, None)
        forces.append(np.linalg.norm(r["felt_force_n"][tail].mean(axis=0)))
        alpha = env.sim.alpha_rad
        terr.append(np.abs(r["total_torque_nm"][tail].mean(axis=0) - env.sim.gravity_torque_truth(alpha)).max())
    env.close()
    f, t = np.array(forces), 1e3 * np.array(terr)
    values = {
        "static_force_mean_n": float(np.mean(forces)),
        "static_force_max_n": float(np.max(forces)),
        "torque_error_mean_mnm": 1e3 * float(np.mean(terr)),
        "torque_error_max_mnm": 1e3 * float(np.max(terr)),
    }
    ci = {
        "static_force_mean_n": stats.bootstrap_ci("static_force_mean_n", stats.mean, f),
        "static_force_max_n": stats.bootstrap_ci("static_force_max_n", stats.maximum, f),
        "torque_error_mean_mnm": stats.bootstrap_ci("torque_error_mean_mnm", stats.mean, t),
        "torque_error_max_mnm": stats.bootstrap_ci("torque_error_max_mnm", stats.maximum, t),
    }
    return {"values": values, "ci95": ci}


def free_section(
    controller: Controller,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
    kind: str = "slow",
    arm: ArmParams | None = None,
) -> dict:
    """Free-space reaches of one class: ``slow`` or ``fast`` (FreeSpaceTask's speeds) or one of EXTRA_FREE;
    ``arm``: another operator than the env's default."""
    return free_scores(free_rollouts(controller, cfg, calibration, params, kind, arm), kind)


def free_scores(rolls: list[dict[str, np.ndarray]], kind: str) -> dict:
    """``free_section``'s result from its episodes (``free_rollouts``)."""
    prefix = f"free_{kind}"
    out: dict = {
        "values": {f"{prefix}_{k}": v for k, v in _free_metrics(rolls).items()},
        "ci95": _free_intervals(rolls, prefix),
    }
    if kind == "fast":
        out["series"] = {"time_s": rolls[0]["time_s"].tolist(), "felt_force_n": rolls[0]["felt_force_n"].tolist()}
    return out


def free_rollouts(
    controller: Controller,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
    kind: str = "slow",
    arm: ArmParams | None = None,
    drive: DriveParams | None = None,
) -> list[dict[str, np.ndarray]]:
    """The episodes of ``free_section`` (``run_episode``'s arrays), for a closer look than its metrics;
    ``arm`` and ``drive`` put another operator or another drive in them."""
    tp = _task_params(params)
    if kind in EXTRA_FREE:
        kwargs, offset = EXTRA_FREE[kind]
        task = FreeSpaceTask(**kwargs, **tp)
    else:
        task, offset = FreeSpaceTask(speed=kind, **tp), 0
    extra = {} if arm is None else {"arm": arm}
    env = _env(controller, calibration, params, drive, task=task, episode_s=cfg.episode_s, **extra)
    try:
        return [run_episode(env, controller, cfg.seed_base + offset + k) for k in range(cfg.episodes)]
    finally:
        env.close()


#: Handle-speed bands of ``felt_force_by_speed`` (m/s): still (stiction holds it), breaking away or
#: stopping, and moving.
SPEED_EDGES_MPS = (0.0, 0.005, 0.02, 0.05, 0.1, math.inf)


def felt_force_by_speed(
    rollouts: list[dict[str, np.ndarray]], edges_mps: tuple[float, ...] = SPEED_EDGES_MPS
) -> list[dict[str, float]]:
    """Where free space's force error is felt: per band of handle speed, the share of the control
    steps, the force error's RMS there (N) and the band's share of the squared error. On a device
    with static friction a still handle holds whatever force the hand left on it."""
    err = np.concatenate([r["force_error_rms_n"] for r in rollouts])
    speed = np.concatenate([np.linalg.norm(r["handle_vel_mps"], axis=1) for r in rollouts])
    total = float(np.sum(err**2))
    bands = []
    for lo, hi in zip(edges_mps[:-1], edges_mps[1:], strict=True):
        m = (speed >= lo) & (speed < hi)
        sq = float(np.sum(err[m] ** 2))
        bands.append(
            {
                "lo_mps": lo,
                "hi_mps": hi,
                "time_share": float(m.mean()),
                "rms_n": math.sqrt(sq / m.sum()) if m.any() else math.nan,
                "error_share": sq / total if total > 0 else math.nan,
            }
        )
    return bands


def drift_section(
    controller: Controller,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
    drive: DriveParams | None = None,
) -> dict:
    """The released handle's drift from rest at ``drift_points``."""
    tp = _task_params(params)
    env = _env(
        controller,
        calibration,
        params,
        drive,
        task=FixedPointTask(WORKSPACE_CENTRE_M, **tp),
        operator=False,
        episode_s=DRIFT_EPISODE_S,
    )
    drifts = []
    for p in drift_points(cfg):
        env.task = FixedPointTask(p, **tp)
        r = run_episode(env, controller, seed=cfg.seed_base)
        drifts.append(1e3 * np.linalg.norm(r["handle_pos_m"][-1] - p) / max(r["time_s"][-1], 1e-9))
    env.close()
    return _one_metric("drift_mmps", float(np.mean(drifts)), stats.mean, drifts)


def wall_section(
    controller: Controller,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
    name: str = "",
    drive: DriveParams | None = None,
) -> dict:
    """RMS of the force error in contact with a wall: the floor (``name=""``) or one of EXTRA_WALLS."""
    kwargs, offset = EXTRA_WALLS[name] if name else FLOOR_WALL
    task = WallTask(**kwargs, **_task_params(params))
    env = _env(controller, calibration, params, drive, task=task, episode_s=cfg.episode_s)
    sq, steps = [], []
    for k in range(cfg.wall_episodes):
        r = run_episode(env, controller, cfg.seed_base + offset + k)
        sq.append(r["contact_error_sq_sum"].sum())
        steps.append(r["contact_steps"].sum())
    env.close()
    key = f"wall_{name + '_' if name else ''}rms_n"
    total_steps = sum(steps)
    value = float(math.sqrt(sum(sq) / total_steps)) if total_steps else float("nan")
    return _one_metric(key, value, stats.pooled_rms, sq, steps)


def letgo_section(
    controller: Controller,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
    drive: DriveParams | None = None,
) -> dict:
    """Mean handle speed (mm/s) from LETGO_SETTLE_S to LETGO_SETTLE_S + 1 s after the operator lets go
    mid-reach: a transparent device leaves a released handle where it comes to rest."""
    tp = _task_params(params)
    task = MixTask(weights={"free": 1.0}, let_go_probability=1.0, let_go_s=(1.0, 2.0), arm_ranges=None, **tp)
    env = _env(controller, calibration, params, drive, task=task, episode_s=LETGO_EPISODE_S)
    speeds = []
    for k in range(cfg.letgo_count):
        r = run_episode(env, controller, cfg.seed_base + LETGO_SEED_OFFSET + k)
        release = env.episode.release_s
        t = r["time_s"]
        window = (t >= release + LETGO_SETTLE_S) & (t <= release + LETGO_SETTLE_S + 1.0)
        if r["failed"] is not None or not window.any():
            speeds.append(math.inf)
            continue
        speeds.append(1e3 * float(np.linalg.norm(r["handle_vel_mps"][window], axis=1).mean()))
    env.close()
    return _one_metric("letgo_drift_mmps", float(np.mean(speeds)), stats.mean, speeds)


def zwidth_section(
    controller: Controller,
    cfg: BenchConfig,
    calibration: str | None = None,
    params: DeltaParams | None = None,
    damping_nspm: float = 0.0,
) -> dict:
    """Z-width at one wall damping; its interval is the bisection's bracket (the stiffest wall that
    held and the first that buzzed), not a bootstrap: one tapping episode per stiffness."""
    key = f"zwidth_b{damping_nspm:g}_npm"
    zcfg = replace(cfg.zwidth, dampings_nspm=(damping_nspm,))
    lo, hi = z_width_bracket(controller, zcfg, damping_nspm, calibration)
    return {"values": {key: lo}, "ci95": {key: [lo, hi]}}
