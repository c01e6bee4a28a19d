"""Films of an episode: any controller (the zero residual, a trained policy) as a GIF or an mp4.

Frames come from the env's ``rgb_array`` renderer (PyBullet's tiny renderer: no display needed).
An ``.mp4`` goes through Gymnasium's video utility (``gymnasium.utils.save_video``, on moviepy: the
``[video]`` extra); a ``.gif`` through Pillow, with one shared palette so that it stays small.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from delta_gym.bench.compensation import run_episode
from delta_gym.control.base import Controller
from delta_gym.errors import DeltaInputError

VIDEO_SUFFIXES = (".gif", ".mp4")


def film_episode(env, controller: Controller, seed: int = 0, steps: int | None = None, every: int = 1) -> list:
    """Roll out one episode of ``controller`` on ``env`` (``render_mode="rgb_array"``); every
    ``every``-th control step's frame, (height, width, 3) uint8."""
    if env.render_mode != "rgb_array":
        raise DeltaInputError("film_episode needs an env made with render_mode='rgb_array'")
    if every < 1:
        raise DeltaInputError(f"every must be >= 1, got {every}")
    frames: list[np.ndarray] = []
    count = {"k": 0}
    step = env.step

    def filmed_step(action):
        out = step(action)
        if count["k"] % every == 0:
            frames.append(env.render())
        count["k"] += 1
        return out

    env.step = filmed_step  # run_episode drives the env; each step also takes a frame
    try:
        obs = env.reset(seed=seed)
        del obs
        frames.append(env.render())
        run_episode(env, controller, seed, steps)
    finally:
        del env.step
    return frames


def write_video(frames: list, path: str | Path, fps: float) -> Path:
    """Write ``frames`` as a GIF or an mp4 (by the suffix of ``path``)."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise DeltaInputError(f"the video must end in {' or '.join(VIDEO_SUFFIXES)}, got {path.name}")
    if not frames:
        raise DeltaInputError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
        palette = images[len(images) // 2].quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        quantized = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
        quantized[0].save(
            path, save_all=True, append_images=quantized[1:], duration=int(round(1000 / fps)), loop=0, optimize=True
        )
        return path
    try:
        from gymnasium.utils.save_video import save_video
    except ImportError as exc:  # pragma: no cover - gymnasium always has it
        raise DeltaInputError(f"mp4 needs gymnasium's save_video: {exc}") from exc
    try:
        save_video(
            [np.asarray(f, dtype=np.uint8) for f in frames],
            str(path.parent),
            fps=fps,
            name_prefix=path.stem,
            episode_trigger=lambda _: True,
        )
    except ImportError as exc:
        raise DeltaInputError('mp4 needs moviepy: pip install "delta-gym[video]"') from exc
    written = path.parent / f"{path.stem}-episode-0.mp4"
    written.replace(path)
    return path
