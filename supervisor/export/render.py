"""Rendering DOT text to SVG/PNG with the ``graphviz`` package and the ``dot`` binary."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from supervisor.errors import RenderError, require
from supervisor.fileio import atomic_write_bytes

FORMATS = ("svg", "png", "pdf")


def dot_available() -> bool:
    """Whether the Graphviz ``dot`` executable is on PATH."""
    return shutil.which("dot") is not None


def render_bytes(dot_text: str, fmt: str = "svg", engine: str = "dot") -> bytes:
    """Render DOT text to image bytes."""
    if fmt not in FORMATS:
        raise RenderError(f"unknown render format {fmt!r}; allowed: {', '.join(FORMATS)}")
    graphviz = require("graphviz", "render")
    if not dot_available():
        raise RenderError("the Graphviz 'dot' program is not installed; install it with "
                          "'apt-get install graphviz' (Debian/Ubuntu) or 'brew install graphviz'")
    try:
        data: bytes = graphviz.Source(dot_text, engine=engine).pipe(format=fmt)  # type: ignore[attr-defined]
    except Exception as exc:  # graphviz raises CalledProcessError / ExecutableNotFound
        raise RenderError(f"graphviz failed to render: {exc}") from None
    return data


def render_file(dot_text: str, out: str | os.PathLike[str], fmt: str | None = None) -> Path:
    """Render DOT text to ``out`` (format from the suffix unless given), atomically."""
    path = Path(out)
    kind = fmt or path.suffix.lstrip(".").lower()
    return atomic_write_bytes(path, render_bytes(dot_text, kind))
