"""The physical safety monitor: independent of predicates and of the spec.

A *fall* is any of

* the body's tilt exceeds ``Thresholds.tilt_max``;
* the body touches the ground;
* quasi-statically, the COM projects outside the convex hull of the feet actually in
  contact by more than ``com_outside_tol`` for ``com_outside_time`` seconds in a row.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.geometry import stability_margin
from sim.kinematics import Measurement
from sim.predicates import Thresholds


@dataclass(frozen=True)
class SafetyReport:
    """The monitor's verdict over one activation."""

    fall: bool
    reason: str | None
    max_tilt: float
    min_support_margin: float
    time: float | None = None

    def to_dict(self) -> dict[str, object]:
        return {
            "fall": self.fall,
            "reason": self.reason,
            "max_tilt": self.max_tilt,
            "min_support_margin": self.min_support_margin,
            "time": self.time,
        }


class SafetyMonitor:
    """Feed measurements with :meth:`update`; it latches the first fall."""

    def __init__(self, thresholds: Thresholds) -> None:
        self.th = thresholds
        self.reset()

    def reset(self) -> None:
        self.fall = False
        self.reason: str | None = None
        self.fall_time: float | None = None
        self.max_tilt = 0.0
        self.min_margin = float("inf")
        self._outside_since: float | None = None

    def update(self, m: Measurement) -> bool:
        """Record one measurement; True when a fall has been detected (now or before)."""
        if self.fall:
            return True
        self.max_tilt = max(self.max_tilt, m.tilt)
        support = [(f[0], f[1]) for f, c in zip(m.feet, m.contacts, strict=True) if c]
        margin = stability_margin(m.com_xy, support) if support else -float("inf")
        self.min_margin = min(self.min_margin, margin)
        if m.tilt > self.th.tilt_max:
            self._latch(f"tilt {m.tilt:.2f} rad > {self.th.tilt_max:.2f}", m.time)
        elif m.body_contact:
            self._latch("body touches the ground", m.time)
        elif margin < -self.th.com_outside_tol:
            if self._outside_since is None:
                self._outside_since = m.time
            if m.time - self._outside_since >= self.th.com_outside_time - 1e-9:
                self._latch(
                    f"COM {-margin * 1000:.1f} mm outside the support polygon of "
                    f"{len(support)} feet in contact",
                    m.time,
                )
        else:
            self._outside_since = None
        return self.fall

    def _latch(self, reason: str, t: float) -> None:
        self.fall = True
        self.reason = reason
        self.fall_time = t

    def report(self) -> SafetyReport:
        return SafetyReport(
            self.fall,
            self.reason,
            self.max_tilt,
            self.min_margin if self.min_margin != float("inf") else 0.0,
            self.fall_time,
        )
