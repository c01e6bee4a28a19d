"""How well the operator's grip can be told from what a device without a force sensor observes.

    python training/grip_identifiability.py [--episodes 80] [--histories 1,4,16,32]

Runs observer feedback alone (the sensorless residuals' law and gates) on the Mix world's free-space
classes with an operator drawn per episode, on training seeds (60,000+), records the device's
observation (``ObservationLayout``: what the actor of a sensorless policy reads) and the operator's grip
stiffness, and fits a small network from the last H observations to the grip, for each history length
H. Episodes are split 3:1 into fit and test; the printed R^2 is on the test episodes' steps. A policy
that schedules a gain by the grip can do no better than what this regression can tell.
"""

from __future__ import annotations

import argparse

import numpy as np


def collect(episodes: int, seed_base: int = 60_000) -> tuple[list[np.ndarray], np.ndarray]:
    """Per episode, the observations (steps x size) and the grip stiffness (N/m)."""
    from delta_gym.control.force_feedback import OBSERVER_FEEDBACK_ENV_KWARGS
    from delta_gym.envs.haptic_env import DeltaHapticEnv

    env = DeltaHapticEnv(
        task="mix",
        compensator="calibrated",
        residual_law="force-feedback-observer",
        task_kwargs={"weights": {"free": 0.5, "flick": 0.25, "long": 0.25}, "let_go_probability": 0.0},
        **OBSERVER_FEEDBACK_ENV_KWARGS,
    )
    obs_list, grips = [], []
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
            grips.append(env.hand.params.grip_stiffness_npm)
    finally:
        env.close()
    return obs_list, np.array(grips)


def windows(obs: np.ndarray, history: int) -> np.ndarray:
    """Each step's last ``history`` observations, oldest first, zeros before the first."""
    pad = np.concatenate([np.zeros((history - 1, obs.shape[1]), dtype=obs.dtype), obs])
    return np.stack([pad[i : i + history].reshape(-1) for i in range(len(obs))])


def fit_r2(x_fit, y_fit, x_test, y_test, seed: int = 0, iters: int = 1500) -> float:
    """Test R^2 of a [128, 128] ReLU network fitted by Adam (full batch) on standardised inputs."""
    import torch

    torch.manual_seed(seed)
    mu, sd = x_fit.mean(0), x_fit.std(0) + 1e-6
    ym, ys = y_fit.mean(), y_fit.std()
    xf = torch.tensor((x_fit - mu) / sd, dtype=torch.float32)
    yf = torch.tensor((y_fit - ym) / ys, dtype=torch.float32)
    nn = torch.nn
    net = nn.Sequential(nn.Linear(xf.shape[1], 128), nn.ReLU(), nn.Linear(128, 128), nn.ReLU(), nn.Linear(128, 1))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
    for _ in range(iters):
        opt.zero_grad()
        loss = torch.mean((net(xf).squeeze(-1) - yf) ** 2)
        loss.backward()
        opt.step()
    with torch.no_grad():
        pred = net(torch.tensor((x_test - mu) / sd, dtype=torch.float32)).squeeze(-1).numpy() * ys + ym
    return float(1.0 - np.sum((pred - y_test) ** 2) / np.sum((y_test - y_test.mean()) ** 2))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=80)
    parser.add_argument("--histories", default="1,4,16,32", help="history lengths H to fit, in control steps")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    obs_list, grips = collect(args.episodes)
    n_fit = (3 * len(obs_list)) // 4
    n_test = len(obs_list) - n_fit
    print(f"{len(obs_list)} episodes ({n_fit} fit, {n_test} test), grip {grips.min():.0f}-{grips.max():.0f} N/m")
    for h in (int(v) for v in args.histories.split(",")):
        xs = [windows(o, h) for o in obs_list]
        ys = [np.full(len(o), g) for o, g in zip(obs_list, grips, strict=True)]
        fit = np.concatenate(xs[:n_fit]), np.concatenate(ys[:n_fit])
        r2 = fit_r2(*fit, np.concatenate(xs[n_fit:]), np.concatenate(ys[n_fit:]))
        print(f"history {h:3d} ({10 * h} ms at 100 Hz): test R^2 of the grip stiffness {r2:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
