"""The symbolic engine: the semantics of docs/semantics.md over binary decision diagrams.

One BDD variable per predicate (no primed copies are needed): for an action with frame
F, "some valuation that agrees with ``s`` outside F and satisfies φ" is ``∃F. φ``, a
function of the predicates outside F, i.e. of the frame class of ``s``. So

* transients safe at s:  ¬∃F. (D ∧ during ∧ ¬Σ)
* some outcome at s:     ∃F. (D ∧ effect)
* leaves X at s:         ∃F. (D ∧ effect ∧ ¬X)
* image of a set R:      (D ∧ effect) ∧ ∃F. (R ∧ allowed)

Actions are grouped by (frame, effect), which fixes D ∧ effect and its quantifications:
the fixpoint needs one "candidate" BDD per group (the union of its actions' ``pre ∧
transients safe``), not one per action (radial6: 7,084 actions, 286 groups). The
per-action parts (``pre``, the transient verdict) are shared through caches keyed by
formula and (frame, during).

The BDD package is ``dd``: CUDD through ``dd.cudd`` when the wheel has it, the pure
Python ``dd.autoref`` otherwise (:func:`backend`). The variable order puts the
predicates of one control-basis resource binding next to each other
(:func:`variable_order`); dynamic reordering is off unless asked for.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import sympy
from sympy.logic.boolalg import (
    ITE,
    And,
    Boolean,
    BooleanFalse,
    BooleanTrue,
    Equivalent,
    Implies,
    Not,
    Or,
    Xor,
)

from supervisor.automaton import RemovalKind
from supervisor.errors import MissingDependencyError
from supervisor.ir import TRUE, Spec

#: a BDD node of the chosen ``dd`` backend (``dd`` ships no type information)
Node = Any

BACKENDS = ("dd.cudd", "dd.autoref")


def backend(prefer: str | None = None) -> tuple[str, Any]:
    """The ``dd`` module to use and its name: ``dd.cudd`` when importable, else ``dd.autoref``.

    ``prefer`` forces one of :data:`BACKENDS`.
    """
    import importlib

    names = BACKENDS if prefer is None else (prefer,)
    if prefer is not None and prefer not in BACKENDS:
        raise MissingDependencyError(f"unknown BDD backend {prefer!r}; "
                                     f"available: {', '.join(BACKENDS)}")
    for name in names:
        try:
            return name, importlib.import_module(name)
        except ImportError:
            continue
    raise MissingDependencyError(
        "the symbolic engine needs the optional package 'dd'; install it with: "
        "pip install 'deds-supervisor[symbolic]'")


def variable_order(spec: Spec) -> tuple[str, ...]:
    """The BDD variable order derived from the control basis.

    A predicate about more resources comes above the predicates about subsets of them
    (the full stance above its three-leg sub-stances, each leg's posture at the bottom),
    ties in reverse declaration order; specs without control-basis predicates keep the
    declaration order. The state encoding (bit i = predicate i) does not depend on this.
    Of the orders tried on radial6 (declaration, reverse declaration, this one) this one
    built the action groups fastest (see docs/engines.md).
    """
    if not any(p.inputs for p in spec.predicates):
        return spec.predicate_names
    ranked = sorted(enumerate(spec.predicates), key=lambda ip: (-len(ip[1].inputs), -ip[0]))
    return tuple(p.name for _, p in ranked)


class Manager:
    """A BDD manager over a spec's predicates and the translation of formulas into it."""

    def __init__(self, spec: Spec, *, prefer: str | None = None, reorder: bool = False,
                 order: Sequence[str] | None = None) -> None:
        self.spec = spec
        self.backend, mod = backend(prefer)
        if self.backend == "dd.cudd" and spec.n <= 30:
            # CUDD sizes its tables from this estimate; the default (1 GiB) costs ~10 ms
            # per manager, which dominates small specs
            self.bdd: Any = mod.BDD(memory_estimate=1 << 26)
        else:
            self.bdd = mod.BDD()
        self.order = tuple(order) if order is not None else variable_order(spec)
        if sorted(self.order) != sorted(spec.predicate_names):
            raise ValueError("a variable order must list every predicate once")
        self.bdd.declare(*self.order)
        if self.backend == "dd.cudd":
            self.bdd.configure(reordering=reorder)
        elif reorder:
            self.bdd.configure(reordering=True)
        self.true: Node = self.bdd.true
        self.false: Node = self.bdd.false
        self._expr: dict[Boolean, Node] = {}

    # -- formulas --------------------------------------------------------------------------
    def expr(self, e: Boolean) -> Node:
        """The BDD of a sympy boolean formula (memoised by formula)."""
        hit = self._expr.get(e)
        if hit is None:
            hit = self._expr[e] = self._build(e)
        return hit

    def _build(self, e: Boolean) -> Node:
        if isinstance(e, BooleanTrue):
            return self.true
        if isinstance(e, BooleanFalse):
            return self.false
        if isinstance(e, sympy.Symbol):
            return self.bdd.var(e.name)
        parts = [self.expr(a) for a in e.args]
        if isinstance(e, Not):
            return ~parts[0]
        if isinstance(e, And):
            out = self.true
            for x in parts:
                out &= x
            return out
        if isinstance(e, Or):
            out = self.false
            for x in parts:
                out |= x
            return out
        if isinstance(e, Xor):
            out = self.false
            for x in parts:
                out = self.bdd.apply("xor", out, x)
            return out
        if isinstance(e, Implies):
            return ~parts[0] | parts[1]
        if isinstance(e, Equivalent):
            every, none = self.true, self.true
            for x in parts:
                every &= x
                none &= ~x
            return every | none
        if isinstance(e, ITE):
            return self.bdd.ite(*parts)
        raise TypeError(f"not a boolean expression: {e!r}")

    def all_of(self, exprs: Iterable[Boolean]) -> Node:
        out = self.true
        for e in exprs:
            out &= self.expr(e)
        return out

    # -- states ----------------------------------------------------------------------------
    def exist(self, names: Sequence[str], u: Node) -> Node:
        return self.bdd.exist(names, u) if names else u

    def cube(self, state: int, names: Iterable[str] | None = None) -> Node:
        """The cube fixing ``names`` (default: every predicate) to their values in ``state``."""
        spec = self.spec
        chosen = spec.predicate_names if names is None else names
        return self.bdd.cube({n: bool(state & spec.bit(n)) for n in chosen})

    def assignment(self, state: int) -> dict[str, bool]:
        return {n: bool(state >> i & 1) for i, n in enumerate(self.spec.predicate_names)}

    def holds(self, u: Node, state: int) -> bool:
        """Whether ``state`` is in the set ``u``."""
        if u == self.true:
            return True
        if u == self.false:
            return False
        return bool(self.bdd.let(self.assignment(state), u) == self.true)

    def to_state(self, model: dict[str, bool]) -> int:
        spec = self.spec
        out = 0
        for name, value in model.items():
            if value:
                out |= spec.bit(name)
        return out

    def states(self, u: Node, care: Sequence[str] | None = None) -> list[int]:
        """The members of ``u`` (over ``care``, default every predicate), ascending."""
        names = list(self.spec.predicate_names if care is None else care)
        return sorted(self.to_state(m) for m in self.bdd.pick_iter(u, care_vars=names))

    def first_states(self, u: Node, k: int) -> list[int]:
        """Up to ``k`` members of ``u`` (not enumerating the rest)."""
        names = list(self.spec.predicate_names)
        return sorted(self.to_state(m) for m in
                      itertools.islice(self.bdd.pick_iter(u, care_vars=names), k))

    def min_state(self, u: Node) -> int:
        """The smallest member of a non-empty ``u`` (as an integer encoding): the highest
        predicate false whenever possible, then the next."""
        spec = self.spec
        for name in reversed(spec.predicate_names):
            v = self.bdd.var(name)
            low = u & ~v
            u = low if low != self.false else u & v
        return self.to_state(self.bdd.pick(u, care_vars=list(spec.predicate_names)))

    def count(self, u: Node, nvars: int | None = None) -> int:
        """Exact number of valuations (of all predicates) in ``u``."""
        n = self.spec.n if nvars is None else nvars
        if u == self.false:
            return 0
        approx = self.bdd.count(u, nvars=n)
        if approx < 2**50:
            return int(approx + 0.5)  # exact below 2**50 (a double)
        return self._exact_count(u, n)

    def _exact_count(self, u: Node, n: int) -> int:
        """Model count with Python integers (CUDD's count is a double)."""
        memo: dict[int, int] = {}
        bdd = self.bdd
        true, false = self.true, self.false

        def level(x: Node) -> int:
            return n if x in (true, false) else int(bdd.level_of_var(x.var))

        def rec(x: Node) -> int:
            if x == true:
                return 1
            if x == false:
                return 0
            key = int(x)
            hit = memo.get(key)
            if hit is None:
                lv = level(x)
                lo, hi = x.low, x.high
                hit = (rec(lo) << (level(lo) - lv - 1)) + (rec(hi) << (level(hi) - lv - 1))
                memo[key] = hit
            return hit

        return rec(u) << level(u)

    def node_count(self) -> int:
        """Live nodes in the manager."""
        return len(self.bdd)


@dataclass(frozen=True)
class ActionPart:
    """One action of a group: its index and the keys of its shared per-action BDDs."""

    index: int
    pre: Boolean
    during: Boolean


@dataclass(frozen=True)
class Group:
    """Actions with the same frame and effect: one outcome relation, one candidate set.

    ``outcome`` = D ∧ effect; ``candidate`` = Legal ∧ (∃F. outcome) ∧ ⋁ (pre ∧ transients
    safe) over the group's actions (only actions that are candidates somewhere are kept).
    """

    frame: tuple[str, ...]
    mask: int
    outcome: Node
    candidate: Node
    actions: tuple[ActionPart, ...]


@dataclass(frozen=True)
class Round:
    """The states one fixpoint round removed (a BDD) and why."""

    rank: int
    kind: RemovalKind
    states: Node


class SymbolicEngine:
    """Symbolic synthesis over BDDs (``dd``); no limit on predicates but the BDDs' size."""

    name = "symbolic"
    max_predicates = 100_000

    def __init__(self, *, prefer: str | None = None, reorder: bool = False) -> None:
        self.prefer = prefer
        self.reorder = reorder

    def synthesize(self, spec: Spec) -> Any:
        """The :class:`~supervisor.engine.symbolic_supervisor.SymbolicSupervisor` of ``spec``."""
        start = time.perf_counter()
        sup = Synthesis(spec, Manager(spec, prefer=self.prefer, reorder=self.reorder)).run()
        object.__setattr__(sup, "elapsed", time.perf_counter() - start)
        return sup


class Synthesis:
    """One run of the fixpoint over a manager (see the module docstring)."""

    def __init__(self, spec: Spec, mgr: Manager) -> None:
        self.spec = spec
        self.m = mgr
        self.domain = mgr.all_of(c.expr for c in spec.domain)
        self.safe = mgr.all_of(c.expr for c in spec.safety)
        self.legal = self.domain & self.safe
        self.unsafe_domain = self.domain & ~self.safe
        self._ts: dict[tuple[int, Boolean], Node] = {}
        self._allowed_at: tuple[Node, list[tuple[Group, Node]]] | None = None
        self.groups = self._groups()

    # -- the actions -----------------------------------------------------------------------
    def transients_ok(self, frame: tuple[str, ...], mask: int, during: Boolean) -> Node:
        """Where every transient of an action with this frame and ``during`` is safe."""
        key = (mask, during)
        hit = self._ts.get(key)
        if hit is None:
            bad = self.unsafe_domain if during is TRUE else (
                self.unsafe_domain & self.m.expr(during))
            hit = self._ts[key] = ~self.m.exist(frame, bad)
        return hit

    def _groups(self) -> tuple[Group, ...]:
        spec, m = self.spec, self.m
        by_key: dict[tuple[int, Boolean], list[int]] = {}
        for i, a in enumerate(spec.actions):
            by_key.setdefault((spec.modifies_mask(a), a.effect), []).append(i)
        groups: list[Group] = []
        for (mask, effect), members in by_key.items():
            frame = tuple(n for n in m.order if spec.bit(n) & mask)
            outcome = self.domain & m.expr(effect)
            some = self.legal & m.exist(frame, outcome)
            if some == m.false:
                continue
            # candidate = some ∧ ⋁ (pre ∧ transients safe), built per distinct (during, pre)
            # with the restriction to ``some`` first: the union of the bare ``pre``s (many
            # small cubes) is a far larger BDD than the union of the restricted terms
            pres: dict[Boolean, set[Boolean]] = {}
            parts: list[ActionPart] = []
            for i in members:
                a = spec.actions[i]
                pres.setdefault(a.during, set()).add(a.pre)
                parts.append(ActionPart(i, a.pre, a.during))
            cand = m.false
            for during, pre_set in pres.items():
                base = some & self.transients_ok(frame, mask, during)
                if base == m.false:
                    continue
                for pre in pre_set:
                    cand |= base & m.expr(pre)
            if cand != m.false:
                groups.append(Group(frame, mask, outcome, cand, tuple(parts)))
        return tuple(groups)

    def leaves(self, g: Group, x: Node) -> Node:
        """Where some outcome of the group's actions lies outside ``x``."""
        return self.m.exist(g.frame, g.outcome & ~x)

    def allowed_in(self, g: Group, x: Node) -> Node:
        """Where some action of the group is allowed with respect to ``x``."""
        return g.candidate & ~self.leaves(g, x)

    # -- fixpoints -------------------------------------------------------------------------
    def safe_set(self, x: Node, rounds: list[Round]) -> Node:
        """Greatest subset of ``x`` in which every state has an allowed action."""
        m = self.m
        while True:
            has = m.false
            oks = []
            for g in self.groups:
                ok = self.allowed_in(g, x)
                oks.append((g, ok))
                has |= ok
            gone = x & ~has
            if gone == m.false:
                self._allowed_at = (x, [(g, ok) for g, ok in oks if ok != m.false])
                return x
            rounds.append(Round(len(rounds) + 1, "deadlock", gone))
            x = x & has

    def allowed_groups(self, x: Node) -> list[tuple[Group, Node]]:
        """Each group with the states where it has an action allowed w.r.t. ``x`` (reusing
        the last round of :meth:`safe_set` when it was computed for the same set)."""
        m = self.m
        last = self._allowed_at
        if last is not None and last[0] == x:
            return last[1]
        return [(g, ok) for g in self.groups if (ok := self.allowed_in(g, x)) != m.false]

    def coreachable(self, x: Node, target: Node) -> Node:
        """States of ``x`` from which ``target`` can be reached through allowed actions."""
        m = self.m
        allowed = self.allowed_groups(x)
        reach = x & target
        while True:
            new = reach
            for g, ok in allowed:
                new |= ok & m.exist(g.frame, g.outcome & new)
            if new == reach:
                return reach
            reach = new

    def reachable(self, start: Node, allowed: Sequence[tuple[Group, Node]]) -> Node:
        """Forward closure of ``start`` under the allowed actions (chaotic iteration)."""
        m = self.m
        reach = start
        while True:
            new = reach
            for g, ok in allowed:
                src = m.exist(g.frame, new & ok)
                if src != m.false:
                    new |= g.outcome & src
            if new == reach:
                return reach
            reach = new

    def run(self) -> Any:
        from supervisor.engine.symbolic_supervisor import SymbolicSupervisor

        spec, m = self.spec, self.m
        rounds: list[Round] = []
        x = self.safe_set(self.legal, rounds)
        if spec.marked is not None:
            marked = m.expr(spec.marked)
            while True:
                co = self.coreachable(x, marked)
                blocked = x & ~co
                if blocked == m.false:
                    break
                rounds.append(Round(len(rounds) + 1, "blocking", blocked))
                x = self.safe_set(co, rounds)
        init = self.domain & m.expr(spec.initial if spec.initial is not None else TRUE)
        if spec.initial is None:
            init &= self.safe
        start = init & x
        allowed = self.allowed_groups(x)
        reach = self.reachable(start, allowed)
        return SymbolicSupervisor(
            spec=spec, manager=m, states_bdd=reach, initial_bdd=start, safe_bdd=x,
            legal_bdd=self.legal, domain_bdd=self.domain, safety_bdd=self.safe,
            unrealizable_bdd=init & ~x,
            groups=tuple((g, ok & reach) for g, ok in allowed),
            rounds=tuple(rounds), transients=dict(self._ts))


__all__ = ["BACKENDS", "Group", "Manager", "Round", "SymbolicEngine", "backend",
           "variable_order"]
