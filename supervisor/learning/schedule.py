"""Boltzmann (softmax) exploration over the allowed actions, with its temperature schedule.

Schedule (documented in docs/learning.md): exponential decay from ``tau0`` at step 0 to
``tau_min`` at step ``explore_until``,

    τ(t) = tau0 · (tau_min / tau0) ** (t / explore_until)      for t < explore_until,

and from ``explore_until`` on exploration is switched off: τ = 0 means greedy (argmax of Q
over the allowed actions, ties to the lowest action index).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TemperatureSchedule:
    tau0: float = 1.0
    tau_min: float = 0.05
    explore_until: int = 20_000

    def __post_init__(self) -> None:
        if not (self.tau0 > 0 and 0 < self.tau_min <= self.tau0):
            raise ValueError("need tau0 >= tau_min > 0")
        if self.explore_until < 0:
            raise ValueError("explore_until must be >= 0")

    def __call__(self, t: int) -> float:
        if t >= self.explore_until:
            return 0.0
        frac = t / self.explore_until
        return float(self.tau0 * (self.tau_min / self.tau0) ** frac)


def boltzmann_choice(q: np.ndarray, tau: float, u: float) -> int:
    """Index into ``q`` drawn from softmax(q / tau) with the uniform number ``u`` ∈ [0, 1)
    (inverse CDF, so the draw is a pure function of ``u``); ``tau == 0`` is argmax."""
    if tau <= 0.0 or q.size == 1:
        return int(np.argmax(q))
    z = (q - q.max()) / tau
    p = np.exp(z)
    c = np.cumsum(p)
    return int(min(np.searchsorted(c, u * c[-1], side="right"), q.size - 1))
