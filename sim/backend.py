"""What executes a control tick: the :class:`Backend` interface (PyBullet in :mod:`sim.physics`)
and the ideal robot, :class:`KinematicBackend`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from sim.kinematics import Measurement, Reference


class Backend(Protocol):
    """Executes a reference for one control tick and reports a measurement."""

    @property
    def control_dt(self) -> float: ...

    @property
    def physics_steps(self) -> int: ...

    @property
    def time(self) -> float: ...

    def command(self, ref: Reference) -> Measurement: ...

    def measure(self) -> Measurement: ...


class KinematicBackend:
    """The ideal robot: the measurement is the reference itself (for planning and tests)."""

    def __init__(self, ref: Reference, control_dt: float = 1.0 / 60.0) -> None:
        self._dt = control_dt
        self._ticks = 0
        self._last = ref.measurement(0.0)

    @property
    def control_dt(self) -> float:
        return self._dt

    @property
    def physics_steps(self) -> int:
        return self._ticks

    @property
    def time(self) -> float:
        return self._ticks * self._dt

    def command(self, ref: Reference) -> Measurement:
        self._ticks += 1
        self._last = ref.measurement(self.time)
        return self._last

    def measure(self) -> Measurement:
        return self._last

    def save(self) -> tuple[int, Measurement]:
        """All the state this backend has (the measurement is immutable)."""
        return (self._ticks, self._last)

    def restore(self, saved: tuple[int, Measurement]) -> None:
        self._ticks, self._last = saved


TickCallback = Callable[[Measurement], bool]
