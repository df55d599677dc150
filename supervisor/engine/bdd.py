"""Predicate valuations as BDDs over ``dd`` (CUDD through ``dd.cudd`` where the wheel has it,
the pure-Python ``dd.autoref`` otherwise): the :class:`Manager`, the variable order derived
from the control basis, and the values the symbolic engine and its supervisor share
(action groups, fixpoint rounds).
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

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
from supervisor.engine import format_bytes, is_out_of_memory
from supervisor.errors import EngineLimitError, MissingDependencyError
from supervisor.ir import Spec, symbols_of

#: a BDD node of the chosen ``dd`` backend (``dd`` ships no type information)
Node = Any

#: ``progress(stage, done, total)``: where a long symbolic computation is (``total`` 0: not
#: known ahead); the command line draws it (supervisor.cli.progress)
ProgressFn = Callable[[str, int, int], None]

_T = TypeVar("_T")


def progress_steps(progress: ProgressFn | None, stage: str,
                   items: Sequence[_T]) -> Iterator[_T]:
    """``items`` one by one, telling ``progress`` how many are done before each and when
    all are."""
    n = len(items)
    for k, item in enumerate(items):
        if progress is not None:
            progress(stage, k, n)
        yield item
    if progress is not None:
        progress(stage, n, n)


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
    """The BDD variable order derived from the spec's domain constraints.

    For control-basis specs: the predicates no domain constraint relates to another (each
    leg's posture) at the top, then each connected part of the constraint graph (two
    predicates are adjacent when one conjunct of a domain constraint names both) in
    spectral order: sorted by the graph's Fiedler vector, which puts related predicates
    close together, so a stance sits among its one-foot-more and one-foot-less stances
    (see :func:`spectral_order`). Specs without control-basis predicates keep the
    declaration order. The state encoding (bit i = predicate i) does not depend on this.
    On the radial robots this order keeps the domain BDD far smaller than ordering by
    stance size (radial7: tens of thousands of nodes instead of 2.2 million;
    docs/engines.md).
    """
    if not any(p.inputs for p in spec.predicates):
        return spec.predicate_names
    return spectral_order(spec.predicate_names,
                          [sorted(symbols_of(part)) for c in spec.domain
                           for part in conjuncts(c.expr)])


def spectral_order(names: Sequence[str], cliques: Iterable[Sequence[str]]) -> tuple[str, ...]:
    """``names`` ordered for a BDD by the spectral method: each clique's names pairwise
    adjacent; isolated names first (declaration order), then each connected component
    (largest first) by its Fiedler vector (the Laplacian's eigenvector of the second
    smallest eigenvalue, chosen canonically: :func:`_fiedler`), ties by declaration
    order."""
    import networkx as nx
    import numpy as np

    index = {n: i for i, n in enumerate(names)}
    g: nx.Graph = nx.Graph()
    g.add_nodes_from(names)
    for clique in cliques:
        for a, b in itertools.combinations(clique, 2):
            g.add_edge(a, b)
    isolated = [n for n in names if g.degree(n) == 0]
    comps = sorted((sorted(c, key=index.__getitem__) for c in nx.connected_components(g)
                    if len(c) > 1), key=lambda c: (-len(c), index[c[0]]))
    out = list(isolated)
    for comp in comps:
        if len(comp) <= 2:
            out.extend(comp)
            continue
        pos = {n: i for i, n in enumerate(comp)}
        lap = np.zeros((len(comp), len(comp)))
        for a, b in g.subgraph(comp).edges:
            i, j = pos[a], pos[b]
            lap[i, j] = lap[j, i] = -1.0
        lap[np.diag_indices_from(lap)] = -lap.sum(axis=1)
        fiedler = _fiedler(lap)
        rank = sorted(range(len(comp)), key=lambda i: (round(float(fiedler[i]), 9), i))
        out.extend(comp[i] for i in rank)
    return tuple(out)


def _fiedler(lap: Any) -> Any:
    """A Fiedler vector of a connected graph's Laplacian that does not depend on how the
    eigen-solver picks a basis: symmetric graphs (every radial robot, by its rotations)
    have a second eigenvalue of multiplicity two or more, so the solver's own vector is an
    arbitrary member of that eigenspace. This takes the eigenspace's projection of the
    first declared predicate's unit vector (of the next one where that is zero), which is
    a property of the graph and the declaration order alone."""
    import numpy as np

    vals, vecs = np.linalg.eigh(lap)
    tol = 1e-8 * max(1.0, float(vals[-1]))
    basis = vecs[:, np.abs(vals - vals[1]) <= tol]
    for k in range(basis.shape[0]):
        v = basis @ basis[k]  # the projection of e_k; v[k] = |basis[k]|² > 0
        if float(v[k]) > 1e-9:
            return v
    raise AssertionError("a connected graph's Fiedler eigenspace is not zero")


def conjuncts(e: Boolean) -> Iterable[Boolean]:
    """The conjuncts of ``e`` as small formulas whose conjunction is ``e``: ``And``
    flattened, ``(a | b) -> (c & d)`` split into ``a -> c``, ``a -> d``, ``b -> c``,
    ``b -> d``, ``~(a | b)`` into ``~a``, ``~b``. A domain written as a few long
    constraints becomes many two-predicate clauses, which are what the variable order and
    the conjunction schedule of :meth:`Manager.all_of` work on."""
    if isinstance(e, And):
        for a in e.args:
            yield from conjuncts(a)
    elif isinstance(e, Implies):
        a, b = e.args
        lhs = a.args if isinstance(a, Or) else (a,)
        rhs = b.args if isinstance(b, And) else (b,)
        if len(lhs) == 1 and len(rhs) == 1:
            yield e
        else:
            for x in lhs:
                for y in rhs:
                    yield Implies(x, y, evaluate=False)
    elif isinstance(e, Not) and isinstance(e.args[0], Or):
        for a in e.args[0].args:
            yield from conjuncts(Not(a))
    else:
        yield e


class Manager:
    """A BDD manager over a spec's predicates and the translation of formulas into it."""

    def __init__(self, spec: Spec, *, prefer: str | None = None, reorder: bool = False,
                 order: Sequence[str] | None = None, max_memory: int | None = None) -> None:
        if max_memory is not None and max_memory <= 0:
            raise ValueError(f"max_memory must be a number of bytes > 0, not {max_memory!r}")
        self.spec = spec
        self.max_memory = max_memory
        self.backend, mod = backend(prefer)
        if self.backend == "dd.cudd":
            # CUDD sizes its tables from this estimate: the default (1 GiB) costs ~10 ms
            # per manager, which dominates small specs, and a budget below it would be
            # spent on the empty tables
            estimate = (1 << 26) if spec.n <= 30 else (1 << 30)
            if max_memory is not None:
                estimate = min(estimate, max_memory)
            self.bdd: Any = mod.BDD(memory_estimate=estimate)
        else:
            self.bdd = mod.BDD()
        self.order = tuple(order) if order is not None else variable_order(spec)
        if sorted(self.order) != sorted(spec.predicate_names):
            raise ValueError("a variable order must list every predicate once")
        self.bdd.declare(*self.order)
        if self.backend == "dd.cudd":
            self.bdd.configure(reordering=reorder)
            if max_memory is not None:  # CUDD returns no node past it: see budget()
                self.bdd.configure(max_memory=max_memory)
        elif reorder:
            self.bdd.configure(reordering=True)
        self.true: Node = self.bdd.true
        self.false: Node = self.bdd.false
        self._and_exists = getattr(mod, "and_exists", None) if self.backend == "dd.cudd" else None
        self._all_vars = set(self.order)
        self._expr: dict[Boolean, Node] = {}

    @contextmanager
    def budget(self, stage: str) -> Iterator[None]:
        """Report CUDD running out of the manager's memory budget while ``stage`` runs (say,
        "building the domain") as an :class:`~supervisor.errors.EngineLimitError` that names
        the spec, the budget and the stage. (The pure-Python backend has no budget.)"""
        try:
            yield
        except EngineLimitError:
            raise
        except ValueError as exc:
            if not is_out_of_memory(exc):
                raise
            spec = self.spec
            limit = ("its memory budget of " + format_bytes(self.max_memory)
                     if self.max_memory is not None else "the machine's memory")
            try:
                with warnings.catch_warnings():  # dd notes that "mem" is in bytes now
                    warnings.simplefilter("ignore")
                    mem = self.bdd.statistics(exact_node_count=False).get("mem", 0)
                live = (f" ({len(self.bdd):,} BDD nodes and {format_bytes(int(mem))} in "
                        "CUDD's tables when it stopped)")
            except Exception:  # the manager may be past answering
                live = ""
            raise EngineLimitError(
                f"spec {spec.name!r} ({spec.n} predicates, {len(spec.actions):,} actions): the "
                f"symbolic engine's BDDs outgrew {limit} while {stage}{live}. A larger "
                "budget (max_memory; deds --max-memory) may get further; docs/engines.md "
                "says which specs this engine compiles and how their BDDs grow") from None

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

    def all_of(self, exprs: Iterable[Boolean],
               on_step: Callable[[int, int], None] | None = None) -> Node:
        """The conjunction of ``exprs``, built bottom-up: the formulas are split into
        :func:`conjuncts` and conjoined in order of their top variable, lowest first, so
        each partial conjunction constrains a bottom part of the order (radial7's domain:
        0.1 s instead of 47 s)."""
        bdd, true, false = self.bdd, self.true, self.false
        parts: list[tuple[int, int, Node]] = []
        for e in exprs:
            for c in conjuncts(e):
                u = self.expr(c)
                if u == false:
                    return false
                if u != true:
                    parts.append((-bdd.level_of_var(u.var), len(parts), u))
        parts.sort(key=lambda t: (t[0], t[1]))
        out = true
        for k, (_, _, u) in enumerate(parts, start=1):
            out &= u
            if on_step is not None:
                on_step(k, len(parts))
        return out

    def meets(self, u: Node, v: Node) -> bool:
        """Whether ``u`` and ``v`` share a valuation, without building ``u & v`` where the
        backend can help (CUDD's and-abstract over every variable stops at the first
        common path)."""
        if self._and_exists is not None:
            return bool(self._and_exists(u, v, self._all_vars) == self.true)
        return bool((u & v) != self.false)

    # -- states ----------------------------------------------------------------------------
    def exist(self, names: Sequence[str], u: Node) -> Node:
        return self.bdd.exist(names, u) if names else u

    def and_exist(self, names: Sequence[str], u: Node, v: Node) -> Node:
        """``∃names. (u ∧ v)`` without building ``u ∧ v`` where the backend can (CUDD's
        and-abstract, the relational product)."""
        if not names:
            return u & v
        if self._and_exists is not None:
            return self._and_exists(u, v, set(names))
        return self.bdd.exist(names, u & v)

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
        """Model count with Python integers (CUDD's count is a double).

        Iterative (no recursive closure: one would tie the manager and its nodes into a
        reference cycle, which the garbage collector may free in an order dd rejects).
        dd hands out the children of the *regular* node, so a complemented edge flips both.
        """
        bdd = self.bdd
        true, false = self.true, self.false

        def level(x: Node) -> int:
            return n if x in (true, false) else int(bdd.level_of_var(x.var))

        def children(x: Node) -> tuple[Node, Node]:
            lo, hi = x.low, x.high
            return (~lo, ~hi) if x.negated else (lo, hi)

        memo: dict[int, int] = {int(true): 1, int(false): 0}
        stack = [u]
        while stack:
            x = stack[-1]
            if int(x) in memo:
                stack.pop()
                continue
            lo, hi = children(x)
            todo = [c for c in (lo, hi) if int(c) not in memo]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            lv = level(x)
            memo[int(x)] = ((memo[int(lo)] << (level(lo) - lv - 1))
                            + (memo[int(hi)] << (level(hi) - lv - 1)))
        return memo[int(u)] << level(u)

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
