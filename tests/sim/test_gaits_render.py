"""Gaits exist, and activation sequences render to PNG/GIF."""

from __future__ import annotations

import math
from pathlib import Path

from PIL import Image

from sim.gaits import TURN_GAIT, WALK_GAIT, run_gait
from sim.render import render_gif


def test_turning_gait() -> None:
    rep = run_gait(TURN_GAIT, cycles=3)
    assert rep.falls == 0 and rep.timeouts == 0
    assert rep.unsafe_ticks == 0 and rep.disallowed == 0
    assert len(rep.cycles) == 3
    for c in rep.cycles:
        assert math.degrees(c.rotation) > 60.0
        assert math.hypot(*c.translation) < 0.02


def test_walking_gait() -> None:
    rep = run_gait(WALK_GAIT, cycles=3)
    assert rep.falls == 0 and rep.timeouts == 0
    assert rep.unsafe_ticks == 0 and rep.disallowed == 0
    for c in rep.cycles[1:]:  # the first cycle includes the start transient
        assert c.forward > 0.05
        assert abs(c.lateral) < 0.01
        assert abs(math.degrees(c.rotation)) < 2.0


def test_render_png_and_gif(tmp_path: Path) -> None:
    res = render_gif(
        ["phi1[xy|123]"],
        str(tmp_path / "a.gif"),
        str(tmp_path / "png"),
        every=8,
        width=96,
        height=72,
    )
    assert res.frames >= 3 and len(res.png_paths) == res.frames
    with Image.open(tmp_path / "a.gif") as im:
        assert getattr(im, "n_frames", 1) == res.frames
    with Image.open(res.png_paths[0]) as im:
        assert im.size == (96, 72)
