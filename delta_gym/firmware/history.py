"""The observation history a frame-stacked policy reads, on the device as in training."""

from __future__ import annotations

import numpy as np


class ObservationStack:
    """The last ``n`` observations, oldest first, zeros before an episode's first: how SB3's
    ``VecFrameStack`` stacks them in training, so a stacked policy reads the same off the device."""

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self._stack: np.ndarray | None = None

    def reset(self) -> None:
        """A new episode: the next ``push`` starts from zeros."""
        self._stack = None

    def push(self, obs: np.ndarray) -> np.ndarray:
        """Add ``obs`` and return a copy of the stack (for ``n`` = 1, ``obs`` itself as float32)."""
        obs = np.asarray(obs, dtype=np.float32)
        if self.n == 1:
            return obs
        d = obs.shape[-1]
        if self._stack is None:
            self._stack = np.zeros(self.n * d, dtype=np.float32)
        self._stack[:-d] = self._stack[d:]
        self._stack[-d:] = obs
        return self._stack.copy()
