"""A fast gate over a compiled supervisor: which actions may run in a state, in O(1).

:class:`Gate` precomputes, once, for every supervised state its allowed actions as a tuple,
as a ``numpy`` index array and as a boolean mask row, so a learner asking "what may I do
here?" pays one dictionary lookup (well under a microsecond) instead of decoding bitmasks.
Predicted successor sets (``S(s, a)``) are computed on first use and cached, for the model
checks of the learner (an observed outcome outside them is a *model violation*).

``Gate.ungated(n_actions)`` is the ablation: every action is allowed in every state and
nothing is predicted (``predicted`` returns ``None``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class SupervisorLike(Protocol):
    """What the gate needs from a supervisor (the compiled :class:`~supervisor.Supervisor`
    satisfies it)."""

    @property
    def states(self) -> tuple[int, ...]: ...

    def allowed(self, state: int) -> tuple[int, ...]: ...

    def successors(self, state: int, action: int) -> tuple[int, ...]: ...


class Gate:
    """Allowed actions per state as precomputed tuples / arrays / mask rows."""

    __slots__ = (
        "_all",
        "_all_arr",
        "_allowed",
        "_arrays",
        "_empty",
        "_empty_arr",
        "_pred",
        "_rows",
        "gated",
        "mask",
        "n_actions",
        "states",
        "supervisor",
    )

    def __init__(self, supervisor: SupervisorLike | None, n_actions: int) -> None:
        self.supervisor = supervisor
        self.n_actions = int(n_actions)
        self.gated = supervisor is not None
        self._empty: tuple[int, ...] = ()
        self._empty_arr = np.zeros(0, dtype=np.int64)
        self._pred: dict[tuple[int, int], frozenset[int]] = {}
        self._all: tuple[int, ...] = tuple(range(self.n_actions))
        self._all_arr = np.arange(self.n_actions, dtype=np.int64)
        if supervisor is None:
            self.states: tuple[int, ...] = ()
            self._rows: dict[int, int] = {}
            self._allowed: dict[int, tuple[int, ...]] = {}
            self._arrays: dict[int, np.ndarray] = {}
            self.mask = np.zeros((0, self.n_actions), dtype=bool)
            return
        self.states = tuple(int(s) for s in supervisor.states)
        self._rows = {s: i for i, s in enumerate(self.states)}
        self._allowed = {s: tuple(int(a) for a in supervisor.allowed(s)) for s in self.states}
        self._arrays = {s: np.asarray(t, dtype=np.int64) for s, t in self._allowed.items()}
        for arr in self._arrays.values():
            arr.setflags(write=False)
        self.mask = np.zeros((len(self.states), self.n_actions), dtype=bool)
        for s, t in self._allowed.items():
            self.mask[self._rows[s], list(t)] = True
        self.mask.setflags(write=False)

    @classmethod
    def ungated(cls, n_actions: int) -> Gate:
        """Every action everywhere (the ``--no-supervisor`` ablation)."""
        return cls(None, n_actions)

    def allowed(self, state: int) -> tuple[int, ...]:
        """Allowed action indices at ``state`` (empty outside the supervisor)."""
        if not self.gated:
            return self._all
        return self._allowed.get(state, self._empty)

    def allowed_array(self, state: int) -> np.ndarray:
        """The same as a read-only ``int64`` array."""
        if not self.gated:
            return self._all_arr
        return self._arrays.get(state, self._empty_arr)

    def is_allowed(self, state: int, action: int) -> bool:
        return action in self.allowed(state)

    def is_supervised(self, state: int) -> bool:
        return (not self.gated) or state in self._rows

    def row(self, state: int) -> int:
        """Row of ``state`` in :attr:`mask` (−1 outside the supervisor or when ungated)."""
        return self._rows.get(state, -1)

    def mask_of(self, state: int) -> np.ndarray:
        """Boolean mask over all actions."""
        if not self.gated:
            return np.ones(self.n_actions, dtype=bool)
        r = self._rows.get(state, -1)
        if r < 0:
            return np.zeros(self.n_actions, dtype=bool)
        row: np.ndarray = self.mask[r]
        return row

    def predicted(self, state: int, action: int) -> frozenset[int] | None:
        """The supervisor's predicted outcomes of an allowed action (cached); ``None`` when
        ungated or the action is not allowed (no prediction to check against)."""
        if self.supervisor is None:
            return None
        key = (state, action)
        got = self._pred.get(key)
        if got is None:
            if action not in self._allowed.get(state, self._empty):
                return None
            got = frozenset(int(x) for x in self.supervisor.successors(state, action))
            self._pred[key] = got
        return got

    def __len__(self) -> int:
        return len(self.states)

    def __repr__(self) -> str:
        if not self.gated:
            return f"Gate.ungated({self.n_actions})"
        return f"Gate({len(self.states)} states, {self.n_actions} actions)"
