"""The compiled supervisor: a nondeterministic automaton over DEDS states.

``state → allowed actions → possible successors``. The value is immutable and
engine-independent: the explicit engine builds it today, a symbolic engine can
build the same value (or implement the same query methods) later.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING, Literal

from supervisor.errors import UnknownStateError
from supervisor.ir import Spec
from supervisor.logic.bits import members as _bits

if TYPE_CHECKING:
    import networkx as nx
    import numpy as np
    import numpy.typing as npt

RemovalKind = Literal["deadlock", "blocking"]


@dataclass(frozen=True)
class Removal:
    """A legal state the synthesis removed, with the fixpoint round (1-based) that removed it.

    ``deadlock``: no action was allowed any more; ``blocking``: no marked state stayed
    reachable through allowed actions.
    """

    state: int
    rank: int
    kind: RemovalKind


@dataclass(frozen=True)
class Supervisor:
    """Maximally permissive safe (and, with ``marked``, nonblocking) supervisor of a spec.

    ``states`` are the supervised states reachable from the initial ones, sorted.
    ``allowed_masks[i]`` has bit ``a`` set when action ``a`` is allowed at
    ``states[i]`` (the control pattern). Successors are not stored: S(s, a) is fixed
    by the spec's definitions and computed on demand (:meth:`successors`, :attr:`edges`).
    ``removed`` are the legal states outside the greatest safe set; ``unrealizable``
    are initial states (allowed by the domain) from which no supervisor exists.
    """

    spec: Spec
    states: tuple[int, ...]
    initial: tuple[int, ...]
    allowed_masks: tuple[int, ...]
    removed: tuple[Removal, ...]
    unrealizable: tuple[int, ...]
    legal_count: int
    safe_count: int
    engine: str = "explicit"

    def __post_init__(self) -> None:
        if len(self.states) != len(self.allowed_masks):
            raise AssertionError("states and allowed_masks must align")

    # -- queries ---------------------------------------------------------------------------
    @cached_property
    def _index(self) -> dict[int, int]:
        return {s: i for i, s in enumerate(self.states)}

    @cached_property
    def _allowed(self) -> dict[int, tuple[int, ...]]:
        return {s: _bits(m) for s, m in zip(self.states, self.allowed_masks, strict=True)}

    @cached_property
    def _outcomes(self) -> Outcomes:
        return Outcomes(self.spec)

    @cached_property
    def edges(self) -> tuple[tuple[tuple[int, tuple[int, ...]], ...], ...]:
        """For each of :attr:`states`: its allowed actions with their possible successors."""
        out = self._outcomes
        return tuple(tuple((a, out(s, a)) for a in self._allowed[s]) for s in self.states)

    @cached_property
    def _removed(self) -> dict[int, Removal]:
        return {r.state: r for r in self.removed}

    @property
    def realizable(self) -> bool:
        """True when every initial state the domain allows is supervised."""
        return not self.unrealizable and bool(self.initial)

    def is_supervised(self, state: int) -> bool:
        return state in self._index

    def allowed(self, state: int) -> tuple[int, ...]:
        """Indices of the actions allowed at ``state`` (empty outside the supervisor)."""
        return self._allowed.get(state, ())

    def allowed_names(self, state: int) -> tuple[str, ...]:
        return tuple(self.spec.actions[a].name for a in self.allowed(state))

    def successors(self, state: int, action: int) -> tuple[int, ...]:
        """Possible outcomes S(s, a) of an allowed action; raises for a disallowed one."""
        if action not in self._allowed.get(state, ()):
            raise UnknownStateError(
                f"action {action} is not allowed at state {self.spec.format_state(state)}")
        return self._outcomes(state, action)

    def removal(self, state: int) -> Removal | None:
        return self._removed.get(state)

    def transitions(self) -> Iterator[tuple[int, int, int]]:
        """Every (state, action, successor) triple, in a stable order."""
        for s, e in zip(self.states, self.edges, strict=True):
            for a, succ in e:
                for t in succ:
                    yield s, a, t

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_allowed(self) -> int:
        """Number of allowed (state, action) pairs."""
        return sum(m.bit_count() for m in self.allowed_masks)

    @property
    def n_transitions(self) -> int:
        return sum(len(succ) for e in self.edges for _, succ in e)

    def to_networkx(self) -> nx.MultiDiGraph:
        """A fresh networkx MultiDiGraph: one edge per (action, successor), keyed by action name."""
        import networkx as nx

        g = nx.MultiDiGraph(spec=self.spec.name)
        init = set(self.initial)
        for s in self.states:
            g.add_node(s, label=self.spec.format_state(s), true=self.spec.true_in(s),
                       initial=s in init)
        for s, a, t in self.transitions():
            name = self.spec.actions[a].name
            g.add_edge(s, t, key=name, action=a, name=name)
        return g

    def summary(self) -> dict[str, object]:
        """The numbers the CLI prints after compiling."""
        return {
            "spec": self.spec.name,
            "predicates": self.spec.n,
            "valuations": 1 << self.spec.n,
            "legal_states": self.legal_count,
            "safe_states": self.safe_count,
            "supervisor_states": self.n_states,
            "initial_states": len(self.initial),
            "actions": len(self.spec.actions),
            "allowed_pairs": self.n_allowed,
            "removed_states": len(self.removed),
            "unrealizable_initial": len(self.unrealizable),
            "realizable": self.realizable,
            "engine": self.engine,
        }


class Outcomes:
    """S(s, a) for a spec: valuations satisfying domain ∧ effect in the frame of ``s``.

    Vectorised per action with numpy truth tables for up to 20 predicates (built on
    first use), memoised per frame class, since every state of a class has the same
    outcomes.
    """

    TABLE_LIMIT = 20

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.masks = [spec.modifies_mask(a) for a in spec.actions]
        self._tables: dict[int, object] = {}
        self._memo: dict[tuple[int, int], tuple[int, ...]] = {}
        self._valuations: object = None

    def __call__(self, state: int, action: int) -> tuple[int, ...]:
        mask = self.masks[action]
        key = (state & ~mask, action)
        hit = self._memo.get(key)
        if hit is None:
            hit = self._compute(state & ~mask, action, mask)
            self._memo[key] = hit
        return hit

    def _compute(self, base: int, action: int, mask: int) -> tuple[int, ...]:

        from supervisor.logic.valuations import evaluate

        if self.spec.n > self.TABLE_LIMIT:
            a = self.spec.actions[action]

            def ok(t: int) -> bool:
                val = self.spec.valuation(t)
                return all(evaluate(c.expr, val) for c in self.spec.domain) and evaluate(
                    a.effect, val)
            return tuple(t for t in sorted(base | x for x in _subsets(mask)) if ok(t))
        table = self._table(action)
        idx = base + _subset_array(mask)  # the frame: base has none of mask's bits
        return tuple(idx[table[idx]].tolist())  # type: ignore[index]

    def _table(self, action: int) -> object:
        """domain ∧ effect of ``action`` as a boolean truth table over all valuations."""
        from supervisor.logic.valuations import Valuations

        table = self._tables.get(action)
        if table is None:
            if self._valuations is None:
                self._valuations = Valuations(self.spec.predicate_names)
            v: Valuations = self._valuations  # type: ignore[assignment]
            arr = v(self.spec.actions[action].effect).copy()
            for c in self.spec.domain:
                arr &= v(c.expr)
            table = arr
            self._tables[action] = table
        return table


@lru_cache(maxsize=4096)
def _subset_array(mask: int) -> npt.NDArray[np.int64]:
    """:func:`_subsets` as a read-only ``int64`` array (shared by every automaton)."""
    import numpy as np

    out = np.asarray(_subsets(mask), dtype=np.int64)
    out.setflags(write=False)
    return out


def _subsets(mask: int) -> list[int]:
    """Every subset of the bits of ``mask``, ascending."""
    subs = [0]
    for b in range(mask.bit_length()):
        if mask >> b & 1:
            subs += [x | 1 << b for x in subs]
    return sorted(subs)
