"""The supervisor value the symbolic engine builds: sets of states as BDDs.

It answers the same queries as :class:`~supervisor.automaton.Supervisor` (gate lookup,
successors, removals, counts) without enumerating states, so a supervisor with millions
of states stays a few thousand BDD nodes. Whatever enumerates (the explicit value, a
networkx graph, JSON of every pair) goes through :meth:`SymbolicSupervisor.to_explicit`,
which refuses past a size limit and says how big the result would be.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

from sympy.logic.boolalg import Boolean

from supervisor.automaton import Removal, Supervisor
from supervisor.engine.bdd import Group, Manager, Node, ProgressFn, Round, progress_steps
from supervisor.errors import EngineLimitError, UnknownStateError
from supervisor.ir import Spec

if TYPE_CHECKING:
    import networkx as nx

#: at most this many supervisor states (or removed states) are enumerated on request
ENUMERATION_LIMIT = 1 << 20
#: at most this many (state, action) pairs are enumerated on request
PAIR_LIMIT = 20_000_000


class SymbolicSizeError(EngineLimitError):
    """A request to enumerate a symbolic supervisor that is too large to list."""


@dataclass(frozen=True, eq=False)
class SymbolicSupervisor:
    """Maximally permissive supervisor as BDDs over the spec's predicates (one manager).

    ``states_bdd``: the supervised (reachable) states; ``safe_bdd``: X*; ``groups``: per
    group of actions with one frame and effect, the group and the supervised states where
    some of its actions is allowed; ``rounds``: the removed states of each fixpoint round.
    Equality is identity: two values are compared through :meth:`to_explicit`.
    """

    spec: Spec
    manager: Manager = field(repr=False)
    states_bdd: Node = field(repr=False)
    initial_bdd: Node = field(repr=False)
    safe_bdd: Node = field(repr=False)
    legal_bdd: Node = field(repr=False)
    domain_bdd: Node = field(repr=False)
    safety_bdd: Node = field(repr=False)
    unrealizable_bdd: Node = field(repr=False)
    groups: tuple[tuple[Group, Node], ...] = field(repr=False)
    rounds: tuple[Round, ...] = field(repr=False)
    transients: Mapping[tuple[int, Boolean], Node] = field(repr=False)
    engine: str = "symbolic"
    elapsed: float = 0.0

    # -- sizes -----------------------------------------------------------------------------
    @property
    def backend(self) -> str:
        """The ``dd`` module in use (``dd.cudd`` or ``dd.autoref``)."""
        return self.manager.backend

    @cached_property
    def n_states(self) -> int:
        return self.manager.count(self.states_bdd)

    @cached_property
    def legal_count(self) -> int:
        return self.manager.count(self.legal_bdd)

    @cached_property
    def safe_count(self) -> int:
        return self.manager.count(self.safe_bdd)

    @cached_property
    def n_initial(self) -> int:
        return self.manager.count(self.initial_bdd)

    @cached_property
    def n_removed(self) -> int:
        return sum(self.manager.count(r.states) for r in self.rounds)

    @cached_property
    def n_unrealizable(self) -> int:
        return self.manager.count(self.unrealizable_bdd)

    @cached_property
    def n_allowed(self) -> int:
        """Number of allowed (state, action) pairs, counted per distinct (pre, during)."""
        return self.count_allowed()

    def count_allowed(self, progress: ProgressFn | None = None) -> int:
        """:attr:`n_allowed`, telling ``progress("allowed pairs", done, total)`` per action
        group on the way (and keeping the count for :attr:`n_allowed`)."""
        if "n_allowed" in self.__dict__:
            return int(self.__dict__["n_allowed"])
        with self.manager.budget("counting the allowed (state, action) pairs"):
            total = self._count_allowed(progress)
        self.__dict__["n_allowed"] = total
        return total

    def _count_allowed(self, progress: ProgressFn | None) -> int:
        total = 0
        counted: dict[Node, int] = {}  # many actions' allowed sets are the same BDD
        for gi, (g, _) in progress_steps(progress, "allowed pairs",
                                         list(enumerate(self.groups))):
            mult: dict[tuple[Boolean, Boolean], int] = {}
            for part in g.actions:
                key = (part.pre, part.during)
                mult[key] = mult.get(key, 0) + 1
            for (pre, during), k in mult.items():
                u = self._allowed_of(gi, pre, during)
                c = counted.get(u)
                if c is None:
                    c = counted[u] = self.manager.count(u)
                total += k * c
        return total

    @property
    def bdd_nodes(self) -> int:
        """Live nodes in the BDD manager (every set of this supervisor shares them)."""
        return self.manager.node_count()

    @property
    def realizable(self) -> bool:
        """True when every initial state the domain allows is supervised."""
        m = self.manager
        return bool(self.unrealizable_bdd == m.false and self.initial_bdd != m.false)

    # -- per-state queries -----------------------------------------------------------------
    def _own(self, g: Group, pre: Boolean, during: Boolean) -> Node:
        """pre ∧ transients safe of one action of ``g`` (shared BDDs)."""
        m = self.manager
        ts = self.transients.get((g.mask, during), m.true)
        return m.expr(pre) & ts

    def is_supervised(self, state: int) -> bool:
        return self.manager.holds(self.states_bdd, state)

    def allowed(self, state: int) -> tuple[int, ...]:
        """Indices of the actions allowed at ``state`` (empty outside the supervisor)."""
        m = self.manager
        if not (0 <= state < 1 << self.spec.n) or not m.holds(self.states_bdd, state):
            return ()
        out: list[int] = []
        for g, ok in self.groups:
            if not m.holds(ok, state):
                continue
            for part in g.actions:
                if m.holds(self._own(g, part.pre, part.during), state):
                    out.append(part.index)
        return tuple(sorted(out))

    def allowed_names(self, state: int) -> tuple[str, ...]:
        return tuple(self.spec.actions[a].name for a in self.allowed(state))

    @cached_property
    def _by_action(self) -> dict[int, tuple[int, Boolean, Boolean]]:
        return {part.index: (gi, part.pre, part.during)
                for gi, (g, _) in enumerate(self.groups) for part in g.actions}

    @cached_property
    def _allowed_sets(self) -> dict[tuple[int, Boolean, Boolean], Node]:
        return {}

    def _allowed_of(self, gi: int, pre: Boolean, during: Boolean) -> Node:
        """Where the actions of group ``gi`` with this pre and during are allowed; kept, since
        counting the pairs and the verifier ask for the same sets."""
        key = (gi, pre, during)
        hit = self._allowed_sets.get(key)
        if hit is None:
            g, ok = self.groups[gi]
            hit = self._allowed_sets[key] = ok & self._own(g, pre, during)
        return hit

    def allowed_bdd(self, action: int) -> Node:
        """The supervised states at which ``action`` is allowed."""
        hit = self._by_action.get(action)
        if hit is None:
            return self.manager.false
        return self._allowed_of(*hit)

    def successors(self, state: int, action: int) -> tuple[int, ...]:
        """Possible outcomes S(s, a) of an allowed action; raises for a disallowed one."""
        m = self.manager
        hit = self._by_action.get(action)
        if hit is None or not m.holds(self._allowed_of(*hit), state):
            raise UnknownStateError(
                f"action {action} is not allowed at state {self.spec.format_state(state)}")
        g = self.groups[hit[0]][0]
        keep = [n for n in m.order if not self.spec.bit(n) & g.mask]
        return tuple(m.states(g.outcome & m.cube(state, keep)))

    def removal(self, state: int) -> Removal | None:
        for r in self.rounds:
            if self.manager.holds(r.states, state):
                return Removal(state, r.rank, r.kind)
        return None

    # -- set operations for CTL and the checker --------------------------------------------
    def pre_image(self, y: Node) -> Node:
        """Supervised states with some allowed action that can end in ``y``."""
        m = self.manager
        out = m.false
        for g, ok in self.groups:
            out |= ok & m.and_exist(g.frame, g.outcome, y)
        return out

    def post_image(self, x: Node) -> Node:
        """States some allowed action can lead to from ``x``."""
        m = self.manager
        out = m.false
        for g, ok in self.groups:
            src = m.and_exist(g.frame, x, ok)
            if src != m.false:
                out |= g.outcome & src
        return out

    # -- enumeration (bounded) -------------------------------------------------------------
    def _enumerate(self, u: Node, what: str, limit: int) -> list[int]:
        n = self.manager.count(u)
        if n > limit:
            raise SymbolicSizeError(
                f"{self.spec.name}: listing the {what} would enumerate {n:,} states "
                f"(limit {limit:,}); query states one at a time, use a projection "
                "(deds dot --project) or compile with --engine explicit for small specs")
        return self.manager.states(u)

    @property
    def states(self) -> tuple[int, ...]:
        """The supervised states, sorted (refuses past :data:`ENUMERATION_LIMIT`)."""
        return tuple(self._enumerate(self.states_bdd, "supervisor states", ENUMERATION_LIMIT))

    @property
    def initial(self) -> tuple[int, ...]:
        return tuple(self._enumerate(self.initial_bdd, "initial states", ENUMERATION_LIMIT))

    @property
    def unrealizable(self) -> tuple[int, ...]:
        return tuple(self._enumerate(self.unrealizable_bdd, "unrealizable initial states",
                                     ENUMERATION_LIMIT))

    @property
    def removed(self) -> tuple[Removal, ...]:
        out: list[Removal] = []
        for r in self.rounds:
            out.extend(Removal(s, r.rank, r.kind)
                       for s in self._enumerate(r.states, "removed states", ENUMERATION_LIMIT))
        return tuple(sorted(out, key=lambda r: r.state))

    def to_explicit(self, limit: int = ENUMERATION_LIMIT,
                    pair_limit: int = PAIR_LIMIT) -> Supervisor:
        """The same supervisor as an explicit :class:`Supervisor` (for exports and tests)."""
        if self.n_allowed > pair_limit:
            raise SymbolicSizeError(
                f"{self.spec.name}: the explicit supervisor would list {self.n_allowed:,} "
                f"allowed pairs over {self.n_states:,} states (limit {pair_limit:,} pairs); "
                "draw a projection (deds dot --project p1,p2,...) or query the symbolic "
                "supervisor (compile_spec(spec, 'symbolic')) instead")
        states = self._enumerate(self.states_bdd, "supervisor states", limit)
        masks = dict.fromkeys(states, 0)
        m = self.manager
        for g, ok in self.groups:
            for part in g.actions:
                bit = 1 << part.index
                for s in m.states(ok & self._own(g, part.pre, part.during)):
                    masks[s] |= bit
        sup = Supervisor(
            spec=self.spec, states=tuple(states), initial=self.initial,
            allowed_masks=tuple(masks[s] for s in states), removed=self.removed,
            unrealizable=self.unrealizable, legal_count=self.legal_count,
            safe_count=self.safe_count, engine=self.engine)
        object.__setattr__(sup, "elapsed", self.elapsed)
        return sup

    def transitions(self) -> Iterator[tuple[int, int, int]]:
        """Every (state, action, successor) triple (through :meth:`to_explicit`)."""
        return self.to_explicit().transitions()

    def to_networkx(self, limit: int = 100_000) -> nx.MultiDiGraph:
        """A networkx MultiDiGraph of the closed loop; refuses past ``limit`` states."""
        if self.n_states > limit:
            raise SymbolicSizeError(
                f"{self.spec.name}: a networkx graph would have {self.n_states:,} nodes and "
                f"{self.n_allowed:,} allowed pairs (limit {limit:,} nodes); use the "
                "symbolic queries or a projection instead")
        return self.to_explicit().to_networkx()

    def summary(self) -> dict[str, object]:
        """The numbers the CLI prints after compiling (those of ``Supervisor.summary``)."""
        return {
            "spec": self.spec.name,
            "predicates": self.spec.n,
            "valuations": 1 << self.spec.n,
            "legal_states": self.legal_count,
            "safe_states": self.safe_count,
            "supervisor_states": self.n_states,
            "initial_states": self.n_initial,
            "actions": len(self.spec.actions),
            "allowed_pairs": self.n_allowed,
            "removed_states": self.n_removed,
            "unrealizable_initial": self.n_unrealizable,
            "realizable": self.realizable,
            "engine": self.engine,
            "bdd_backend": self.backend,
            "bdd_nodes": self.bdd_nodes,
            "action_groups": len(self.groups),
            "rounds": len(self.rounds),
        }


def as_explicit(sup: Supervisor | SymbolicSupervisor) -> Supervisor:
    """``sup`` itself, or the explicit form of a symbolic supervisor (bounded)."""
    return sup.to_explicit() if isinstance(sup, SymbolicSupervisor) else sup


def bdd_of_states(sup: SymbolicSupervisor, states: Any) -> Node:
    """The BDD of an iterable of states (for tests and small sets)."""
    m = sup.manager
    out = m.false
    for s in states:
        out |= m.cube(s)
    return out


__all__ = ["ENUMERATION_LIMIT", "PAIR_LIMIT", "SymbolicSizeError", "SymbolicSupervisor",
           "as_explicit", "bdd_of_states"]
