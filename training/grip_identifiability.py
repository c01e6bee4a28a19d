"""How well the operator's grip can be told from what a device without a force sensor observes.

    python training/grip_identifiability.py [--episodes 300] [--episode-s 1] [--histories 1,4,16,32]
        [--targets grip_stiffness_npm,mass_kg] [--force-sensor]

Runs observer feedback alone (the sensorless residuals' law and gates) on the Mix world's free-space
classes with an operator drawn per episode, on training seeds (60,000+), records the device's
observation (``ObservationLayout``: what the actor of a sensorless policy reads) and the operator's
parameters (``ArmParams``: the grip's stiffness, the arm's mass, ...), and fits a ridge regression and a
small network from the last H observations to each of ``--targets``, for each history length H.
Episodes are split 3:1:1 into fit, validation (the network stops where it does best there, and the
ridge takes its penalty there) and test; the printed R^2 are on the test episodes' steps. A policy
that schedules a gain by the grip can do no better than what this regression can tell; R^2 <= 0 is no
better than the mean. ``--force-sensor`` adds a Nano17's reading of the hand force to the
observation, as a device with a sensor in its handle has it.
"""

from __future__ import annotations

import argparse

import numpy as np


def collect(
    episodes: int, episode_s: float, force_sensor: bool = False, seed_base: int = 60_000
) -> tuple[list[np.ndarray], list]:
    """Per episode, the observations (steps x size) and the operator (``ArmParams``)."""
    from delta_gym.control.force_feedback import OBSERVER_FEEDBACK_ENV_KWARGS
    from delta_gym.envs.haptic_env import DeltaHapticEnv

    env = DeltaHapticEnv(
        task="mix",
        episode_s=episode_s,
        compensator="calibrated",
        residual_law="force-feedback-observer",
        task_kwargs={"weights": {"free": 0.5, "flick": 0.25, "long": 0.25}, "let_go_probability": 0.0},
        **OBSERVER_FEEDBACK_ENV_KWARGS,
        force_sensor=force_sensor,
        force_sensor_model="nano17" if force_sensor else None,
    )
    obs_list, arms = [], []
    zero = np.zeros(3, dtype=np.float32)
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed_base + k)
            rows = [obs]
            while True:
                obs, _, term, trunc, _ = env.step(zero)
                rows.append(obs)
                if term or trunc:
                    break
            obs_list.append(np.array(rows, dtype=np.float32))
            arms.append(env.hand.params)
    finally:
        env.close()
    return obs_list, arms


def windows(obs: np.ndarray, history: int) -> np.ndarray:
    """Each step's last ``history`` observations, oldest first, zeros before the first."""
    pad = np.concatenate([np.zeros((history - 1, obs.shape[1]), dtype=obs.dtype), obs])
    return np.stack([pad[i : i + history].reshape(-1) for i in range(len(obs))])


def r2(pred: np.ndarray, y: np.ndarray) -> float:
    """The coefficient of determination (NaN when ``y`` does not vary: one test episode, one grip)."""
    if np.ptp(y) == 0.0:
        return float("nan")
    return float(1.0 - np.sum((pred - y) ** 2) / np.sum((y - y.mean()) ** 2))


def ridge_r2(fit, val, test) -> float:
    """Test R^2 of a ridge regression on standardised inputs, its penalty chosen on ``val``."""
    (xf, yf), (xv, yv), (xt, yt) = fit, val, test
    mu, sd, ym = xf.mean(0), xf.std(0) + 1e-6, yf.mean()
    a, av, at = (xf - mu) / sd, (xv - mu) / sd, (xt - mu) / sd
    best = (-np.inf, None)
    for lam in (1e-2, 1e0, 1e2, 1e4):
        w = np.linalg.solve(a.T @ a + lam * len(a) * np.eye(a.shape[1]), a.T @ (yf - ym))
        score = r2(av @ w + ym, yv)
        if best[1] is None or score > best[0]:
            best = (score, w)
    return r2(at @ best[1] + ym, yt)


def network_r2(fit, val, test, seed: int = 0, iters: int = 1500, every: int = 50) -> float:
    """Test R^2 of a [128, 128] ReLU network fitted by Adam (full batch) on standardised inputs, at the
    iteration that does best on ``val``."""
    import torch

    (xf, yf), (xv, yv), (xt, yt) = fit, val, test
    torch.manual_seed(seed)
    mu, sd = xf.mean(0), xf.std(0) + 1e-6
    ym, ys = yf.mean(), yf.std()
    xft, xvt, xtt = (torch.tensor((x - mu) / sd, dtype=torch.float32) for x in (xf, xv, xt))
    yft = torch.tensor((yf - ym) / ys, dtype=torch.float32)
    nn = torch.nn
    net = nn.Sequential(nn.Linear(xft.shape[1], 128), nn.ReLU(), nn.Linear(128, 128), nn.ReLU(), nn.Linear(128, 1))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
    best = (-np.inf, -np.inf)
    for k in range(iters):
        opt.zero_grad()
        loss = torch.mean((net(xft).squeeze(-1) - yft) ** 2)
        loss.backward()
        opt.step()
        if k % every == every - 1:
            with torch.no_grad():
                score = r2(net(xvt).squeeze(-1).numpy() * ys + ym, yv)
                if score > best[0]:
                    best = (score, r2(net(xtt).squeeze(-1).numpy() * ys + ym, yt))
    return best[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--episode-s", type=float, default=1.0, help="length of each episode (s)")
    parser.add_argument("--histories", default="1,4,16,32", help="history lengths H to fit, in control steps")
    parser.add_argument("--force-sensor", action="store_true", help="observe a Nano17's reading of the hand force")
    parser.add_argument("--targets", default="grip_stiffness_npm,mass_kg", help="ArmParams fields to regress")
    args = parser.parse_args(argv)
    if args.episodes < 10:
        parser.error("--episodes must be at least 10: the validation and test fifths need two grips each")
    import torch

    torch.set_num_threads(1)
    from delta_gym.operator.hand import ARM_RANGES

    targets = args.targets.split(",")
    unknown = set(targets) - set(ARM_RANGES)
    if unknown:
        parser.error(f"--targets: {sorted(unknown)} are not drawn per episode; choose from {tuple(ARM_RANGES)}")
    obs_list, arms = collect(args.episodes, args.episode_s, args.force_sensor)
    n = len(obs_list)
    cuts = (0, (3 * n) // 5, (4 * n) // 5, n)
    print(
        f"{n} episodes of {args.episode_s:g} s (fit / validation / test:"
        f" {cuts[1]} / {cuts[2] - cuts[1]} / {n - cuts[2]})" + (", with a force sensor" if args.force_sensor else "")
    )
    for h in (int(v) for v in args.histories.split(",")):
        xs = [windows(o, h) for o in obs_list]
        for target in targets:
            values = np.array([getattr(arm, target) for arm in arms])
            ys = [np.full(len(o), v) for o, v in zip(obs_list, values, strict=True)]
            parts = [
                (np.concatenate(xs[a:b]), np.concatenate(ys[a:b])) for a, b in zip(cuts[:-1], cuts[1:], strict=True)
            ]
            print(
                f"history {h:3d} ({10 * h} ms at 100 Hz), {target} ({values.min():.3g}-{values.max():.3g}):"
                f" test R^2 ridge {ridge_r2(*parts):.3f}, network {network_r2(*parts):.3f}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
