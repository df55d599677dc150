from __future__ import annotations

from collections.abc import Iterator

import pytest

from sim.env import QuadrupedDedsEnv


class FakeSupervisor:
    """The duck-typed supervisor interface: ``allowed`` from a function of the state."""

    def __init__(
        self,
        allowed: dict[int, tuple[int, ...]] | None = None,
        default: tuple[int, ...] = (),
        successors: dict[tuple[int, int], tuple[int, ...]] | None = None,
        supervised: bool = True,
    ) -> None:
        self._allowed = allowed or {}
        self._default = default
        self._succ = successors
        self._supervised = supervised
        self.calls = 0

    def allowed(self, state: int) -> tuple[int, ...]:
        self.calls += 1
        return self._allowed.get(state, self._default)

    def successors(self, state: int, action: int) -> tuple[int, ...]:
        if self._succ is None:
            return tuple(range(1 << 10))
        return self._succ.get((state, action), ())

    def is_supervised(self, state: int) -> bool:
        return self._supervised


@pytest.fixture(scope="module")
def env() -> Iterator[QuadrupedDedsEnv]:
    e = QuadrupedDedsEnv()
    yield e
    e.close()
