"""Reading a run directory: ``config.json``, ``log.jsonl`` and ``checkpoint.npz`` (layout in
:mod:`supervisor.learning.runner`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from supervisor.errors import RunError
from supervisor.learning.config import LearnConfig


def load_checkpoint_arrays(run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """All arrays of a run's checkpoint (plus ``meta`` decoded)."""
    path = Path(run_dir) / "checkpoint.npz"
    if not path.is_file():
        raise RunError(f"no checkpoint in {run_dir} (is it a run directory?)")
    with np.load(path, allow_pickle=False) as d:
        out: dict[str, Any] = {k: np.array(d[k]) for k in d.files if k != "meta"}
        out["meta"] = json.loads(str(d["meta"]))
    return out


def read_config(run_dir: str | os.PathLike[str]) -> LearnConfig:
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise RunError(f"{run_dir} is not a run directory (no config.json)")
    return LearnConfig.from_dict(json.loads(path.read_text()))


def read_log(run_dir: str | os.PathLike[str], limit: int | None = None) -> list[dict[str, Any]]:
    path = Path(run_dir) / "log.jsonl"
    rows: list[dict[str, Any]] = []
    if not path.is_file():
        return rows
    with path.open() as fh:
        for line in fh:
            if limit is not None and len(rows) >= limit:
                break
            if not line.endswith("\n"):
                break  # a partial last line of a killed run
            rows.append(json.loads(line))
    return rows
