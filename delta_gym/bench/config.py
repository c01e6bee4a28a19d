"""The compensation benchmark's sizes and seeds (``delta-gym bench``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from delta_gym.bench.zwidth import ZWidthConfig

#: Held-out seeds start here; training uses seeds below 100,000.
BENCH_SEED_BASE = 1_000_000
#: Training seeds of the diagnostics (``training/diagnose.py``, ``delta-gym letgo-friction``): choices
#: made on what they print do not tune on the benchmark's held-out seeds.
DIAGNOSE_SEED_BASE = 50_000
#: The device's Coulomb friction over the nominal one, swept by ``delta-gym letgo-friction``.
FRICTION_SCALES = (0.5, 0.6, 0.7, 0.75, 0.85, 1.0, 1.15)
#: Let-go episodes per controller and friction in that sweep.
FRICTION_LETGO_EPISODES = 8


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
    extended: bool = True  # flicks, long reaches, the other walls and let-go drift
    letgo_episodes: int | None = 16  # None: ``episodes``; a release is chaotic, so more than the others

    @classmethod
    def quick(cls) -> BenchConfig:
        return cls(
            episodes=1,
            wall_episodes=1,
            grid_per_axis=2,
            drift_points=2,
            episode_s=1.0,
            zwidth=ZWidthConfig.quick(),
            letgo_episodes=None,
        )

    @property
    def letgo_count(self) -> int:
        """Let-go episodes: ``letgo_episodes``, else ``episodes``."""
        return self.episodes if self.letgo_episodes is None else self.letgo_episodes
