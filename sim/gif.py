"""Headless rendering of an activation sequence: PNG frames and an animated GIF.

Uses PyBullet's TinyRenderer (software, works in DIRECT mode). Frames are captured at the
control rate every ``every`` ticks while the activations run.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image

from sim.env import QuadrupedDedsEnv
from sim.kinematics import Measurement


@dataclass(frozen=True)
class RenderResult:
    frames: int
    png_paths: tuple[str, ...]
    gif_path: str | None


def record_frames(
    env: QuadrupedDedsEnv,
    actions: Sequence[int],
    every: int = 4,
    width: int = 320,
    height: int = 240,
) -> list[np.ndarray]:
    """Run ``actions`` through ``env.step`` on a reset env (pybullet backend) and capture
    an RGB frame every ``every`` control ticks and at the end of each activation."""
    world = env._world
    if world is None:
        raise RuntimeError("rendering needs the pybullet backend")
    frames = [world.render(width, height)]
    ticks = 0

    def on_tick(m: Measurement) -> None:
        nonlocal ticks
        ticks += 1
        if ticks % every == 0:
            frames.append(world.render(width, height))

    with env.watching_ticks(on_tick):
        for a in actions:
            _, _, terminated, _, _ = env.step(a)
            frames.append(world.render(width, height))
            if terminated:
                break
    return frames


def save_frames(
    frames: Sequence[np.ndarray], directory: str, prefix: str = "frame"
) -> tuple[str, ...]:
    os.makedirs(directory, exist_ok=True)
    paths = []
    for i, f in enumerate(frames):
        path = os.path.join(directory, f"{prefix}_{i:04d}.png")
        Image.fromarray(f).save(path)
        paths.append(path)
    return tuple(paths)


def save_gif(frames: Sequence[np.ndarray], path: str, fps: float = 15.0) -> str:
    if not frames:
        raise ValueError("no frames to save")
    images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=False,
    )
    return path


def render_gif(
    actions: Sequence[int | str],
    gif_path: str | None,
    png_dir: str | None = None,
    *,
    env: QuadrupedDedsEnv | None = None,
    seed: int = 0,
    every: int = 4,
    width: int = 320,
    height: int = 240,
    fps: float = 15.0,
) -> RenderResult:
    """Reset, run the actions (indices or names) and write PNG frames and/or a GIF."""
    own = env is None
    if env is None:
        env = QuadrupedDedsEnv()
    env.reset(seed=seed)
    idx = [a if isinstance(a, int) else env.spec_.action_index(a) for a in actions]
    frames = record_frames(env, idx, every, width, height)
    pngs = save_frames(frames, png_dir) if png_dir else ()
    gif = save_gif(frames, gif_path, fps) if gif_path else None
    if own:
        env.close()
    return RenderResult(len(frames), pngs, gif)
