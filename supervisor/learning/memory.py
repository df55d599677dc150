"""A one-step memory for the learner: its state is (DEDS state, what came just before).

The paper's learner acts on the DEDS state alone. A gait may need to pass the same
predicate state twice per cycle with different actions - the hand-written creep gait passes
``{p3, p4, p5}`` once before swinging leg 3 and once before swinging leg 2 - and no
memoryless policy can follow it. A memory makes the learner's state a pair:

* ``"state"``: (DEDS state, the DEDS state before it) - coarse, so exploration stays
  feasible (a gait's states have few predecessors);
* ``"action"``: (DEDS state, the action that led there) - finer, and many more pairs to
  explore (hundreds of actions);
* ``"none"``: the DEDS state (the paper).

The pair is packed into one integer *key* so that the Q-table, the transition model, the
learning-speed evaluation and the gait FSM work on keys unchanged. The supervisor still
gates by the DEDS state: :class:`MemoryGate` answers for a key with the underlying
:class:`~supervisor.gate.Gate`'s answer for its DEDS state, and predicts the keys of the
predicted DEDS successors.

Keys: ``state | (remembered + 1) << KEY_SHIFT``; ``remembered = -1`` after a reset, so right
after a reset (and without memory) the key *is* the DEDS state.
"""

from __future__ import annotations

import numpy as np

from ..gate import Gate
from .model import FALL

KEY_SHIFT = 32
_STATE_MASK = (1 << KEY_SHIFT) - 1
MEMORIES = ("none", "state", "action")


def check_memory(memory: str) -> str:
    if memory not in MEMORIES:
        raise ValueError(f"memory must be one of {', '.join(MEMORIES)}, not {memory!r}")
    return memory


def learner_key(state: int, remembered: int, memory: str) -> int:
    """The learner's state for DEDS ``state`` with ``remembered`` (the previous DEDS state
    or action, −1: none)."""
    if memory == "none" or remembered < 0:
        return state
    if not 0 <= state <= _STATE_MASK:
        raise ValueError(f"DEDS state {state} does not fit in {KEY_SHIFT} bits")
    return state | ((remembered + 1) << KEY_SHIFT)


def remembered_of(memory: str, state: int, action: int) -> int:
    """What a key reached from ``state`` by ``action`` remembers."""
    return action if memory == "action" else state if memory == "state" else -1


def step_key(memory: str, state: int, action: int, next_state: int) -> int:
    """The learner key of ``next_state``, reached from DEDS ``state`` by ``action``."""
    return learner_key(next_state, remembered_of(memory, state, action), memory)


def deds_state(key: int) -> int:
    """The DEDS state of a learner key (``FALL`` stays ``FALL``)."""
    return FALL if key == FALL else key & _STATE_MASK


def remembered(key: int) -> int:
    """The remembered previous state or action of a key (−1: none)."""
    return -1 if key == FALL else (key >> KEY_SHIFT) - 1


class MemoryGate:
    """The :class:`~supervisor.gate.Gate` interface over learner keys."""

    def __init__(self, gate: Gate, memory: str) -> None:
        self.base = gate
        self.memory = check_memory(memory)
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
        """Keys of the predicted DEDS successors, each with its memory of this step."""
        s = deds_state(key)
        pred = self.base.predicted(s, action)
        if pred is None:
            return None
        return frozenset(step_key(self.memory, s, action, t) for t in pred)


def learner_gate(gate: Gate, memory: str) -> Gate | MemoryGate:
    """The gate the learner consults: ``gate`` itself without memory."""
    return gate if check_memory(memory) == "none" else MemoryGate(gate, memory)
