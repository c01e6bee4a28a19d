"""How well the operator's grip can be told from what a device without a force sensor observes.

    python training/grip_identifiability.py [--episodes 300] [--episode-s 1] [--histories 1,4,16,32]
        [--targets grip_stiffness_npm,mass_kg] [--force-sensor] [--probe-n 0.3 --probe-hz 11,13,17]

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

``--probe-n A`` makes the device probe the hand: the servo loop adds a force of amplitude A (N) along
x, y and z, each a sinusoid at its own frequency (``--probe-hz``), from the start of every episode, and
demodulates the handle's velocity estimate and the virtual force sensor's estimate against each
(a lock-in with a time constant of ``--probe-tau-s``); the 12 demodulated values join the
observation. ``--skip-s`` leaves each episode's first seconds out of the fits (the lock-in settling).
The printed felt force is the RMS of the force error over every step, probe included: run with
``--probe-n 0`` for the same episodes without one.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


class ProbedLaw:
    """Observer feedback (the sensorless residuals' law) plus a probe force J^T F_p, F_p along x, y
    and z a sinusoid of ``amplitude_n`` at ``freqs_hz[k]``, and a lock-in of the handle's velocity
    estimate and the virtual force sensor's estimate against each (``features``: per axis, the
    velocity's sine and cosine parts, then the force's, low-passed with ``tau_s``)."""

    needs_observer = True

    def __init__(self, amplitude_n: float, freqs_hz: tuple[float, float, float], tau_s: float) -> None:
        from delta_gym.firmware.force_feedback import ForceFeedbackLaw

        self.law = ForceFeedbackLaw(source="observer")
        self.amplitude_n, self.freqs_hz, self.tau_s = amplitude_n, freqs_hz, tau_s
        self.reset()

    def reset(self) -> None:
        self.law.reset()
        self.features = [0.0] * 12
        self._t0: float | None = None
        self._prev_t: float | None = None

    def torque(self, state) -> tuple[float, float, float]:
        from delta_gym.model.kinematics import jacobian_t_product_floats

        law = self.law.torque(state)
        t = state.time_s
        if self._t0 is None:
            self._t0 = t
        dt = 0.0 if self._prev_t is None else t - self._prev_t
        self._prev_t = t
        t -= self._t0
        g = dt / self.tau_s
        v, f, a = state.floats("handle_vel_mps"), state.floats("hand_force_est_n"), self.features
        push = []
        for k in range(3):
            w = 2.0 * math.pi * self.freqs_hz[k] * t
            s, c = math.sin(w), math.cos(w)
            for j, x in enumerate((2.0 * v[k] * s, 2.0 * v[k] * c, 2.0 * f[k] * s, 2.0 * f[k] * c)):
                a[4 * k + j] += g * (x - a[4 * k + j])
            push.append(self.amplitude_n * s)
        alpha = state.floats("alpha_rad")
        ca = (math.cos(alpha[0]), math.cos(alpha[1]), math.cos(alpha[2]))
        sa = (math.sin(alpha[0]), math.sin(alpha[1]), math.sin(alpha[2]))
        p = jacobian_t_product_floats(ca, sa, state.floats("handle_pos_m"), push, self.law.params)
        return (law[0] + p[0], law[1] + p[1], law[2] + p[2])


def collect(
    episodes: int,
    episode_s: float,
    force_sensor: bool = False,
    seed_base: int = 60_000,
    probe: ProbedLaw | None = None,
) -> tuple[list[np.ndarray], list, float]:
    """Per episode, the observations (steps x size; with a probe, its lock-in's 12 values appended) and
    the operator (``ArmParams``); and the felt force error's RMS over every step (N)."""
    from delta_gym.control.force_feedback import OBSERVER_FEEDBACK_ENV_KWARGS
    from delta_gym.envs.haptic_env import DeltaHapticEnv

    env = DeltaHapticEnv(
        task="mix",
        episode_s=episode_s,
        compensator="calibrated",
        residual_law=probe or "force-feedback-observer",
        task_kwargs={"weights": {"free": 0.5, "flick": 0.25, "long": 0.25}, "let_go_probability": 0.0},
        **OBSERVER_FEEDBACK_ENV_KWARGS,
        force_sensor=force_sensor,
        force_sensor_model="nano17" if force_sensor else None,
    )
    obs_list, arms, err_sq = [], [], []
    zero = np.zeros(3, dtype=np.float32)

    def row(obs: np.ndarray) -> np.ndarray:
        return obs if probe is None else np.concatenate([obs, np.array(probe.features, dtype=np.float32)])

    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=seed_base + k)
            rows = [row(obs)]
            while True:
                obs, _, term, trunc, info = env.step(zero)
                rows.append(row(obs))
                err_sq.append(info["force_error_rms_n"] ** 2)
                if term or trunc:
                    break
            obs_list.append(np.array(rows, dtype=np.float32))
            arms.append(env.hand.params)
    finally:
        env.close()
    return obs_list, arms, math.sqrt(float(np.mean(err_sq)))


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
    parser.add_argument("--probe-n", type=float, default=0.0, help="amplitude of a probe force along x, y, z (N)")
    parser.add_argument("--probe-hz", default="11,13,17", help="the probe's frequencies along x, y, z (Hz)")
    parser.add_argument("--probe-tau-s", type=float, default=0.2, help="time constant of the probe's lock-in (s)")
    parser.add_argument("--skip-s", type=float, default=0.0, help="leave each episode's first seconds out of the fits")
    args = parser.parse_args(argv)
    if args.episodes < 10:
        parser.error("--episodes must be at least 10: the validation and test fifths need two grips each")
    try:
        freqs = tuple(float(v) for v in args.probe_hz.split(","))
    except ValueError:
        parser.error(f"--probe-hz takes three frequencies, got {args.probe_hz!r}")
    if len(freqs) != 3 or not all(0.0 < f < 500.0 for f in freqs):
        parser.error(f"--probe-hz takes three frequencies in (0, 500) Hz, got {args.probe_hz!r}")
    if not (math.isfinite(args.probe_n) and args.probe_n >= 0.0):
        parser.error(f"--probe-n must be a force >= 0, got {args.probe_n}")
    if not (math.isfinite(args.probe_tau_s) and args.probe_tau_s > 0.0):
        parser.error(f"--probe-tau-s must be > 0, got {args.probe_tau_s}")
    if not (math.isfinite(args.skip_s) and 0.0 <= args.skip_s < args.episode_s):
        parser.error(f"--skip-s must be in [0, --episode-s), got {args.skip_s}")
    import torch

    torch.set_num_threads(1)
    from delta_gym.operator.hand import ARM_RANGES

    targets = args.targets.split(",")
    unknown = set(targets) - set(ARM_RANGES)
    if unknown:
        parser.error(f"--targets: {sorted(unknown)} are not drawn per episode; choose from {tuple(ARM_RANGES)}")
    probe = ProbedLaw(args.probe_n, freqs, args.probe_tau_s) if args.probe_n > 0.0 else None
    obs_list, arms, felt_n = collect(args.episodes, args.episode_s, args.force_sensor, probe=probe)
    n = len(obs_list)
    cuts = (0, (3 * n) // 5, (4 * n) // 5, n)
    skip = int(round(args.skip_s * 100))  # control steps at 100 Hz
    print(
        f"{n} episodes of {args.episode_s:g} s (fit / validation / test:"
        f" {cuts[1]} / {cuts[2] - cuts[1]} / {n - cuts[2]})"
        + (", with a force sensor" if args.force_sensor else "")
        + (f", probed with {args.probe_n:g} N at {args.probe_hz} Hz" if probe else "")
        + f"; felt force error {felt_n:.3f} N RMS"
    )
    for h in (int(v) for v in args.histories.split(",")):
        xs = [windows(o, h)[skip:] for o in obs_list]
        for target in targets:
            values = np.array([getattr(arm, target) for arm in arms])
            ys = [np.full(len(x), v) for x, v in zip(xs, values, strict=True)]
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
