"""The compiled supervisor: a nondeterministic automaton over DEDS states.

``state → allowed actions → possible successors``. The value is immutable and
engine-independent: the explicit engine builds it today, a symbolic engine can
build the same value (or implement the same query methods) later.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Literal

from .errors import UnknownStateError
from .ir import Spec

if TYPE_CHECKING:
    import networkx as nx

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
    ``edges[i]`` lists, for ``states[i]``, each allowed action index with its
    possible successors. ``removed`` are the legal states outside the greatest
    safe set; ``unrealizable`` are initial states (allowed by the domain) from
    which no supervisor exists.
    """

    spec: Spec
    states: tuple[int, ...]
    initial: tuple[int, ...]
    edges: tuple[tuple[tuple[int, tuple[int, ...]], ...], ...]
    removed: tuple[Removal, ...]
    unrealizable: tuple[int, ...]
    legal_count: int
    safe_count: int
    engine: str = "explicit"
    elapsed: float = field(default=0.0, compare=False)

    def __post_init__(self) -> None:
        if len(self.states) != len(self.edges):
            raise AssertionError("states and edges must align")

    # -- queries ---------------------------------------------------------------------------
    @cached_property
    def _index(self) -> dict[int, int]:
        return {s: i for i, s in enumerate(self.states)}

    @cached_property
    def _table(self) -> dict[int, dict[int, tuple[int, ...]]]:
        return {s: dict(e) for s, e in zip(self.states, self.edges, strict=True)}

    @cached_property
    def _allowed(self) -> dict[int, tuple[int, ...]]:
        return {s: tuple(a for a, _ in e) for s, e in zip(self.states, self.edges, strict=True)}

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
        """Possible outcomes of an allowed action; raises for a disallowed one."""
        try:
            return self._table[state][action]
        except KeyError:
            raise UnknownStateError(
                f"action {action} is not allowed at state {self.spec.format_state(state)}"
            ) from None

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
        return sum(len(e) for e in self.edges)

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
            "transitions": self.n_transitions,
            "removed_states": len(self.removed),
            "unrealizable_initial": len(self.unrealizable),
            "realizable": self.realizable,
            "engine": self.engine,
        }
