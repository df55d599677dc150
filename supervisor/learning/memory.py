"""A one-step memory for the learner: its state is (DEDS state, previous action).

The paper's learner acts on the DEDS state alone. A gait may need to pass the same
predicate state twice per cycle with different actions - the hand-written creep gait passes
``{p3, p4, p5}`` once before swinging leg 3 and once before swinging leg 2 - and no
memoryless policy can follow it. With ``memory=1`` the learner's state is the pair
*(DEDS state, the action that led there)*, packed into one integer *key* so that the
Q-table, the transition model, the learning-speed evaluation and the gait FSM work on keys
unchanged. The supervisor still gates by the DEDS state: :class:`MemoryGate` answers for a
key with the underlying :class:`~supervisor.gate.Gate`'s answer for its DEDS state, and
predicts the keys of the predicted DEDS successors.

Keys: ``state | (previous + 1) << KEY_SHIFT``; ``previous = -1`` after a reset, so with no
memory (or right after a reset) the key *is* the DEDS state.
"""

from __future__ import annotations

import numpy as np

from ..gate import Gate
from .model import FALL

KEY_SHIFT = 32
_STATE_MASK = (1 << KEY_SHIFT) - 1
MEMORIES = (0, 1)


def learner_key(state: int, previous: int, memory: int) -> int:
    """The learner's state for DEDS ``state`` reached by action ``previous`` (−1: none)."""
    if memory == 0 or previous < 0:
        return state
    if not 0 <= state <= _STATE_MASK:
        raise ValueError(f"DEDS state {state} does not fit in {KEY_SHIFT} bits")
    return state | ((previous + 1) << KEY_SHIFT)


def deds_state(key: int) -> int:
    """The DEDS state of a learner key (``FALL`` stays ``FALL``)."""
    return FALL if key == FALL else key & _STATE_MASK


def previous_action(key: int) -> int:
    """The remembered action of a key (−1: none)."""
    return -1 if key == FALL else (key >> KEY_SHIFT) - 1


class MemoryGate:
    """The :class:`~supervisor.gate.Gate` interface over learner keys."""

    def __init__(self, gate: Gate) -> None:
        self.base = gate
        self.n_actions = gate.n_actions
        self.gated = gate.gated
        self.states = gate.states  # the memory-free keys (start states after a reset)

    def allowed(self, key: int) -> tuple[int, ...]:
        return self.base.allowed(deds_state(key))

    def allowed_array(self, key: int) -> np.ndarray:
        return self.base.allowed_array(deds_state(key))

    def is_allowed(self, key: int, action: int) -> bool:
        return self.base.is_allowed(deds_state(key), action)

    def is_supervised(self, key: int) -> bool:
        return self.base.is_supervised(deds_state(key))

    def mask_of(self, key: int) -> np.ndarray:
        return self.base.mask_of(deds_state(key))

    def predicted(self, key: int, action: int) -> frozenset[int] | None:
        """Keys of the predicted DEDS successors, each remembering ``action``."""
        pred = self.base.predicted(deds_state(key), action)
        if pred is None:
            return None
        return frozenset(learner_key(s, action, 1) for s in pred)


def learner_gate(gate: Gate, memory: int) -> Gate | MemoryGate:
    """The gate the learner consults: ``gate`` itself without memory."""
    if memory not in MEMORIES:
        raise ValueError(f"memory must be one of {MEMORIES}, not {memory!r}")
    return gate if memory == 0 else MemoryGate(gate)
