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
:class:`~supervisor.learning.gate.Gate`'s answer for its DEDS state, and predicts the keys of the
predicted DEDS successors.

A *feature* refines the key further by what the environment reports about the robot's
configuration after each activation, which the DEDS state does not say. A feature is any
object with the :class:`Feature` interface; this module ships ``none`` and ``moved``
(whether the activation translated the body by at least ``MOVED_TRANSLATION``, from
``info["translation_body"]``, so any env that reports it); the robot package adds its own
(:mod:`sim.features`: each foot's fore-aft band relative to the body).

Keys: ``state | (remembered + 1) << KEY_SHIFT | feature << FEATURE_SHIFT``;
``remembered = -1`` after a reset, so right after a reset (and without memory or feature)
the key *is* the DEDS state. ``remembered + 1`` has 16 bits, the feature 15.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from supervisor.learning.gate import Gate
from supervisor.learning.transitions import FALL

KEY_SHIFT = 32
FEATURE_SHIFT = 48
_STATE_MASK = (1 << KEY_SHIFT) - 1
_REMEMBERED_MASK = (1 << (FEATURE_SHIFT - KEY_SHIFT)) - 1
_FEATURE_LIMIT = 1 << (63 - FEATURE_SHIFT)
MEMORIES = ("none", "state", "action")
#: m: an activation that translates the body less than this has not moved it (the
#: learner's ``"moved"`` feature; the same bound as a stall, ``runner.STILL_TRANSLATION``)
MOVED_TRANSLATION = 5e-4


def check_memory(memory: str) -> str:
    if memory not in MEMORIES:
        raise ValueError(f"memory must be one of {', '.join(MEMORIES)}, not {memory!r}")
    return memory


class Feature(Protocol):
    """What the learner's state holds besides the DEDS state, read from an activation's info."""

    @property
    def name(self) -> str: ...

    def value(self, info: Mapping[str, Any]) -> int:
        """The feature of the configuration an activation (or a reset) left (0 ≤ v < 2**15)."""
        ...

    def describe(self, value: int) -> str:
        """A feature value as text (for gait reports)."""
        ...


@dataclass(frozen=True)
class NoFeature:
    """The DEDS state alone (the paper)."""

    name: str = "none"

    def value(self, info: Mapping[str, Any]) -> int:
        return 0

    def describe(self, value: int) -> str:
        return ""


def moved(info: Mapping[str, Any]) -> int:
    """1 when the activation translated the body by at least ``MOVED_TRANSLATION``
    (a reset's info has no translation: it has not moved)."""
    return int(math.hypot(*info.get("translation_body", (0.0, 0.0))) >= MOVED_TRANSLATION)


@dataclass(frozen=True)
class MovedFeature:
    """Whether the last activation moved the body (1) or not (0)."""

    name: str = "moved"

    def value(self, info: Mapping[str, Any]) -> int:
        return moved(info)

    def describe(self, value: int) -> str:
        return "moved" if value & 1 else "still"


NO_FEATURE = NoFeature()


def learner_key(state: int, remembered: int, memory: str, feature: int = 0) -> int:
    """The learner's state for DEDS ``state`` with ``remembered`` (the previous DEDS state
    or action, −1: none) and ``feature`` (0: none)."""
    if (memory == "none" or remembered < 0) and feature == 0:
        return state
    if not 0 <= state <= _STATE_MASK:
        raise ValueError(f"DEDS state {state} does not fit in {KEY_SHIFT} bits")
    r = 0 if memory == "none" or remembered < 0 else remembered + 1
    if r > _REMEMBERED_MASK:
        raise ValueError(f"remembered value {remembered} does not fit in "
                         f"{FEATURE_SHIFT - KEY_SHIFT} bits")
    if not 0 <= feature < _FEATURE_LIMIT:
        raise ValueError(f"feature {feature} is outside 0..{_FEATURE_LIMIT - 1}")
    return state | r << KEY_SHIFT | feature << FEATURE_SHIFT


def remembered_of(memory: str, state: int, action: int) -> int:
    """What a key reached from ``state`` by ``action`` remembers."""
    return action if memory == "action" else state if memory == "state" else -1


def step_key(memory: str, state: int, action: int, next_state: int, feature: int = 0) -> int:
    """The learner key of ``next_state``, reached from DEDS ``state`` by ``action``."""
    return learner_key(next_state, remembered_of(memory, state, action), memory, feature)


def deds_state(key: int) -> int:
    """The DEDS state of a learner key (``FALL`` stays ``FALL``)."""
    return FALL if key == FALL else key & _STATE_MASK


def remembered(key: int) -> int:
    """The remembered previous state or action of a key (−1: none)."""
    return -1 if key == FALL else ((key >> KEY_SHIFT) & _REMEMBERED_MASK) - 1


def feature_of(key: int) -> int:
    """The feature of a key (0: none)."""
    return 0 if key == FALL else key >> FEATURE_SHIFT


class MemoryGate:
    """The :class:`~supervisor.learning.gate.Gate` interface over learner keys."""

    def __init__(self, gate: Gate, memory: str, feature: str = "none") -> None:
        self.base = gate
        self.memory = check_memory(memory)
        self.feature = feature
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

    def predicted(self, key: int, action: int, feature: int = 0) -> frozenset[int] | None:
        """Keys of the predicted DEDS successors, each with its memory of this step and
        ``feature``: the supervisor predicts DEDS states, not features, so an outcome is
        checked with the feature it was observed with."""
        s = deds_state(key)
        pred = self.base.predicted(s, action)
        if pred is None:
            return None
        return frozenset(step_key(self.memory, s, action, t, feature) for t in pred)


def learner_gate(gate: Gate, memory: str, feature: str = "none") -> Gate | MemoryGate:
    """The gate the learner consults: ``gate`` itself without memory and feature."""
    if check_memory(memory) == "none" and feature == "none":
        return gate
    return MemoryGate(gate, memory, feature)
