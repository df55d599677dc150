"""What a run's ``summary.json`` says: counters, per-phase means, the body's path, stalls.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from supervisor.learning.agent import QLearner
from supervisor.learning.config import LearnConfig
from supervisor.learning.memory import (
    deds_state,
)
from supervisor.learning.rundir import read_log
from supervisor.learning.tasks import Task, logged_measures
from supervisor.learning.transitions import Violation


@dataclass
class Counters:
    falls: int = 0
    resets: int = 0
    dead_ends: int = 0
    unpredicted: int = 0
    sim_errors: int = 0
    reward_sum: float = 0.0


def phase_means(task: Task, rows: list[dict[str, Any]], lo: int, hi: int) -> dict[str, float]:
    """Mean progress / error / reward per step over log rows with lo <= t < hi, and the
    body's path over them (``net_rotation``, ``net_displacement``: see :func:`body_path`)."""
    sel = [r for r in rows if lo <= r["t"] < hi]
    if not sel:
        return {"steps": 0}
    pe = [task.progress_and_error(logged_measures(r)) for r in sel]
    yaw, dist = body_path(sel)
    return {
        "steps": len(sel),
        "progress": float(np.mean([p for p, _ in pe])),
        "error": float(np.mean([e for _, e in pe])),
        "reward": float(np.mean([r["r"] for r in sel])),
        "falls": int(sum(bool(r["fall"]) for r in sel)),
        "net_rotation": yaw,
        "net_displacement": dist,
    }


def body_path(rows: list[dict[str, Any]]) -> tuple[float, float]:
    """The body's net yaw change (rad) and straight-line displacement (m) over consecutive
    log rows, chaining each activation's displacement in the body frame at its start
    (``fwd``, ``lat``) and its yaw change (``rot``).

    Per-activation means say how much each step moves and turns; the path says where the
    robot got: a gait whose steps turn left and right in turn walks a straight line."""
    x = y = yaw = 0.0
    for r in rows:
        c, s = math.cos(yaw), math.sin(yaw)
        x += c * r["fwd"] - s * r["lat"]
        y += s * r["fwd"] + c * r["lat"]
        yaw += r["rot"]
    return yaw, math.hypot(x, y)


#: an activation that left the DEDS state as it was and moved the body less than this
#: (m forward and sideways; rad) changed nothing: a no-op (its controllers stopped at a
#: limit)
STILL_TRANSLATION = 5e-4


STILL_ROTATION = 5e-3


def is_still(row: dict[str, Any], translation: float = STILL_TRANSLATION,
             rotation: float = STILL_ROTATION) -> bool:
    """Whether the activation of a log row changed nothing (see ``STILL_TRANSLATION``)."""
    return bool(row["s"] == row["s2"] and abs(row["fwd"]) < translation
                and abs(row["lat"]) < translation and abs(row["rot"]) < rotation)


def still_tail(rows: list[dict[str, Any]], translation: float = STILL_TRANSLATION,
               rotation: float = STILL_ROTATION) -> int:
    """How many activations at the end of the log changed nothing (a stalled robot)."""
    n = 0
    for row in reversed(rows):
        if not is_still(row, translation, rotation):
            break
        n += 1
    return n


def _deds_violations(viol: list[Violation]) -> list[dict[str, int]]:
    """Violations over DEDS states (a memory's keys of one DEDS state pooled)."""
    pooled: Counter[tuple[int, int, int]] = Counter()
    for v in viol:
        pooled[(deds_state(v.state), v.action, deds_state(v.outcome))] += v.count
    return [Violation(s, a, s2, c).to_dict() for (s, a, s2), c in sorted(pooled.items())]


def summarize(out: Path, cfg: LearnConfig, task: Task, t: int, c: Counters, learner: QLearner,
              wall: float, new_steps: int) -> dict[str, Any]:
    """The run's summary after ``t`` activations (``new_steps`` of them in ``wall`` s)."""
    rows = read_log(out)
    viol = learner.model.violation_list()
    return {
        "task": cfg.task,
        "method": cfg.method,
        "supervised": cfg.supervised,
        "seed": cfg.seed,
        "steps": t,
        "explore_until": cfg.explore_until,
        "falls": c.falls,
        "falls_per_1000": 1000.0 * c.falls / max(t, 1),
        "resets": c.resets,
        "dead_ends": c.dead_ends,
        "sim_errors": c.sim_errors,
        "sim_error_examples": [r["error"] for r in rows if "error" in r][:5],
        "unpredicted_transitions": c.unpredicted,
        "violations": _deds_violations(viol)[:50],
        "memory": cfg.memory,
        "feature": cfg.feature,
        "learner_states": learner.n_rows,
        "distinct_pairs_tried": learner.model.n_pairs,
        "exploring": phase_means(task, rows, 0, cfg.explore_until),
        "greedy": phase_means(task, rows, cfg.explore_until, cfg.steps),
        "last_1000": phase_means(task, rows, max(0, t - 1000), t),
        "still_at_end": still_tail(rows),
        "wall_seconds": round(wall, 2),  # of this invocation (a resumed run: since resuming)
        "activations_per_second": round(new_steps / wall, 2) if wall > 0 else None,
    }
