"""The derivation rules: primitives and composites of a basis, and each one's core
:class:`~supervisor.ir.Action` (pre, during, effect, modifies; variants by cases).

The rules and the argument why each encoding is exact are in docs/control-basis.md and the
package docstring (:mod:`supervisor.spec.controlbasis`).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import sympy
from sympy.core.operations import AssocOp
from sympy.core.sorting import _nodes, default_sort_key
from sympy.logic.boolalg import And, Boolean, Not

from supervisor.ir import TRUE, Action, Predicate, symbols_of
from supervisor.logic.sat import Satisfiability
from supervisor.spec.controlbasis.basis import (
    VARIANT_ASCII,
    VARIANT_SYMBOL,
    Basis,
    Primitive,
    Resources,
)
from supervisor.spec.controlbasis.schema import parse_basis
from supervisor.spec.sections import read_constraints
from supervisor.spec.source import SourceContext
from supervisor.spec.syntax import to_text


@dataclass(frozen=True)
class Derivation:
    """How the actions of one composite were derived (for ``deds expand`` and tests).

    ``reaches`` says whether the dominant's predicate is guaranteed on completion (its
    output rule's ``effect``); ``kept`` are the preserved predicates the keep rule applies
    to (modified, not falsified); ``forced`` those true in every legal start; ``automatic``
    those every successor satisfies anyway (``domain ∧ d ⊨ k``); ``dropped`` maps the kept
    predicates that need no encoding to why (``independent``: no constraint mentions them;
    ``safe``: the transients are safe whatever they are; ``approximated``: beyond
    ``max_split``, not encoded); ``split`` lists the predicates the action is split on;
    ``framed`` those left out of ``modifies`` in some variant because a ``during`` conjunct
    would contradict the domain.
    """

    combo: tuple[Primitive, ...]
    name: str
    alias: str
    reaches: bool
    moved: Resources
    modified: tuple[str, ...]
    falsified: tuple[str, ...]
    kept: tuple[str, ...]
    forced: tuple[str, ...]
    automatic: tuple[str, ...]
    dropped: tuple[tuple[str, str], ...]
    split: tuple[str, ...]
    framed: tuple[str, ...]
    actions: tuple[Action, ...]


@dataclass(frozen=True, eq=False)
class Expansion:
    """Everything the layer generated from one spec."""

    basis: Basis
    primitives: tuple[Primitive, ...]
    derivations: tuple[Derivation, ...]

    @property
    def actions(self) -> tuple[Action, ...]:
        return tuple(a for d in self.derivations for a in d.actions)

    def derivation_of(self, action_name: str) -> Derivation | None:
        for d in self.derivations:
            if any(action_name in a.names for a in d.actions):
                return d
        return None


# -- the loader hook -----------------------------------------------------------------------
def generate(data: Mapping[str, Any], predicates: list[Predicate],
             ctx: SourceContext) -> tuple[list[Predicate], list[Action]]:
    """The loader's hook: the full predicate list and the generated actions."""
    exp = expand(data, predicates, ctx)
    return list(exp.basis.predicates), list(exp.actions)


def expand(data: Mapping[str, Any], predicates: Sequence[Predicate],
           ctx: SourceContext) -> Expansion:
    """Parse the control basis of ``data`` and derive every primitive and composite."""
    basis = parse_basis(data, predicates, ctx)
    logic = _logic_of(data, basis, ctx)
    prims = tuple(primitives(basis))
    derivations = tuple(derive(basis, combo, logic) for combo in composites(basis, prims))
    return Expansion(basis, prims, derivations)


# -- primitives and composites ----------------------------------------------------------------
def primitives(basis: Basis) -> list[Primitive]:
    """Every admissible (controller, inputs, outputs), in the order of the bound predicates."""
    out: list[Primitive] = []
    for p, c in basis.bound_predicates():
        for o in c.outputs[p.inputs]:
            out.append(Primitive(c.name, p.inputs, o, p.name))
    return out


def compatible(basis: Basis, combo: Sequence[Primitive]) -> bool:
    """Whether ``combo`` obeys the composition rule (size, outputs, controllers)."""
    if not 1 <= len(combo) <= basis.max_concurrent or len(set(combo)) != len(combo):
        return False
    for a, b in itertools.combinations(combo, 2):
        if not basis.same_controller and a.controller == b.controller:
            return False
        if basis.output_rule == "disjoint" and set(a.outputs) & set(b.outputs):
            return False
    return True


def composites(basis: Basis, prims: Sequence[Primitive]) -> list[tuple[Primitive, ...]]:
    """Every action's bindings, dominant first: lone primitives, then pairs, triples…"""
    if basis.max_concurrent < 1:
        return []
    out: list[tuple[Primitive, ...]] = [(p,) for p in prims]
    # the rule is pairwise: a combo extended by p is compatible iff p is compatible with
    # each member (bit j of with_[i]: prims i and j may run together)
    n = len(prims)
    with_ = _pairwise(basis, prims)
    layer: list[tuple[tuple[int, ...], int]] = [((i,), with_[i]) for i in range(n)]
    for _ in range(2, basis.max_concurrent + 1):
        nxt: list[tuple[tuple[int, ...], int]] = []
        for combo, mask in layer:
            m = mask
            while m:
                low = m & -m
                j = low.bit_length() - 1
                m ^= low
                nxt.append(((*combo, j), mask & with_[j]))
        out.extend(tuple(prims[i] for i in combo) for combo, _ in nxt)
        layer = nxt
    return out


def _pairwise(basis: Basis, prims: Sequence[Primitive]) -> list[int]:
    """Bit j of entry i: ``compatible(basis, (prims[i], prims[j]))`` for i ≠ j, from one
    bitmask per controller and per output resource (linear in the primitives, where asking
    :func:`compatible` for every pair is quadratic: radial8 has about 1,000 primitives)."""
    n = len(prims)
    if basis.max_concurrent < 2:
        return [0] * n
    every = (1 << n) - 1
    by_controller: dict[str, int] = {}
    by_output: dict[str, int] = {}
    by_value: dict[Primitive, int] = {}  # equal primitives never run together
    for j, p in enumerate(prims):
        by_controller[p.controller] = by_controller.get(p.controller, 0) | 1 << j
        by_value[p] = by_value.get(p, 0) | 1 << j
        for r in p.outputs:
            by_output[r] = by_output.get(r, 0) | 1 << j
    out: list[int] = []
    for p in prims:
        mask = every & ~by_value[p]
        if not basis.same_controller:
            mask &= ~by_controller[p.controller]
        if basis.output_rule == "disjoint":
            for r in p.outputs:
                mask &= ~by_output[r]
        out.append(mask)
    return out


# -- satisfiability over the spec's predicates ------------------------------------------------
class Logic:
    """Satisfiability of conjunctions over the spec's predicates, with the constraints
    (exact: :class:`supervisor.logic.sat.Satisfiability`)."""

    def __init__(self, names: tuple[str, ...], domain: Sequence[Boolean],
                 safety: Sequence[Boolean]) -> None:
        self.names = names
        self.domain: Boolean = And(*domain)
        self.safety: Boolean = And(*safety)
        self.mentioned = frozenset().union(*(symbols_of(e) for e in (*domain, *safety)))
        self._sat = Satisfiability(names)
        self._memo: dict[tuple[object, ...], bool] = {}

    def sat(self, *exprs: Boolean) -> bool:
        return self._sat.sat(exprs)

    def consistent(self, true: tuple[str, ...] = (), false: tuple[str, ...] = (), *,
                   pre: Boolean = TRUE, safety: bool | None = None) -> bool:
        """Whether ``domain ∧ pre ∧ ⋀true ∧ ⋀¬false`` (∧ safety, or ∧ ¬safety when
        ``safety`` is False) has a model, memoised on the names: the composites ask the
        same few questions thousands of times, and building and hashing the formulas for
        each was most of the derivation's time."""
        key = (true, false, pre, safety)  # names in the callers' (fixed) orders
        hit = self._memo.get(key)
        if hit is None:
            parts = [self.domain, pre, *(_sym(k) for k in true), *(_not(k) for k in false)]
            if safety is not None:
                parts.append(self.safety if safety else Not(self.safety))
            hit = self._memo[key] = self.sat(*parts)
        return hit


def _logic_of(data: Mapping[str, Any], basis: Basis, ctx: SourceContext) -> Logic:
    names = tuple(p.name for p in basis.predicates)
    domain = read_constraints(ctx, "domain", data.get("domain", []), names)
    safety = read_constraints(ctx, "safety", data.get("safety", []), names)
    return Logic(names, [c.expr for c in domain], [c.expr for c in safety])


# -- the derivation rules -------------------------------------------------------------------
@functools.lru_cache(maxsize=4096)
def _and(*parts: Boolean) -> Boolean:
    """``And(*parts)``, memoised: the composites share most of their conjunctions, and
    sympy's canonical argument ordering is the expensive part of building them."""
    return And(*parts)


@functools.lru_cache(maxsize=1 << 16)
def _conj(true: tuple[str, ...], false: tuple[str, ...]) -> Boolean:
    """``And(*true, *(Not(f) for f in false))`` for distinct names, built without sympy's
    argument filter: that sorts the arguments twice with computed keys, which was a third
    of radial8's derivation. The result is sympy's own (its arguments in sympy's canonical
    order, from keys computed once per literal); a test compares it with ``And``."""
    if set(true) & set(false):
        return _and(*(_sym(k) for k in true), *(_not(k) for k in false))
    lits = sorted({*((k, False) for k in true), *((k, True) for k in false)},
                  key=_literal_key)
    if not lits:
        return TRUE
    if len(lits) == 1:
        k, neg = lits[0]
        return _not(k) if neg else _sym(k)
    args = [_not(k) if neg else _sym(k) for k, neg in lits]
    obj = super(AssocOp, And).__new__(And, *args)
    obj._argset = frozenset(args)
    return obj


@functools.lru_cache(maxsize=1 << 16)
def _literal_key(lit: tuple[str, bool]) -> tuple[Any, ...]:
    """The keys ``sympy.ordered`` sorts a literal by (node count, ``default_sort_key``)."""
    e = _not(lit[0]) if lit[1] else _sym(lit[0])
    return (_nodes(e), default_sort_key(e))


@functools.lru_cache(maxsize=1 << 16)
def _frozen(names: tuple[str, ...]) -> frozenset[str]:
    return frozenset(names)


@functools.cache
def _sym(name: str) -> sympy.Symbol:
    return sympy.Symbol(name)


@functools.cache
def _not(name: str) -> Boolean:
    return Not(sympy.Symbol(name))


def moved_by(basis: Basis, combo: Sequence[Primitive]) -> Resources:
    """Rule *moves*: the union of the bindings' outputs."""
    return basis.canonical(r for p in combo for r in p.outputs)


@functools.lru_cache(maxsize=1 << 16)
def modified_by(basis: Basis, moved: Resources) -> tuple[str, ...]:
    """Rule *modifies*: every bound predicate whose objective depends on a moved resource."""
    m = set(moved)
    return tuple(p.name for p, c in basis.bound_predicates() if c.depends(p.inputs) & m)


@functools.lru_cache(maxsize=1 << 16)
def falsified_by(basis: Basis, moved: Resources) -> tuple[str, ...]:
    """Rule *lift*: predicates that need a moved, lifted resource are false during."""
    m = set(moved)
    return tuple(p.name for p, c in basis.bound_predicates()
                 if set(p.inputs) & m & c.falsified_by_moving)


@functools.lru_cache(maxsize=1 << 16)
def preserved_by(basis: Basis, dominant: Primitive) -> tuple[str, ...]:
    """Rule *keep*: what the dominant keeps true if true at the start."""
    c = basis.controller(dominant.controller)
    if c.preserves == "none":
        return ()
    if c.preserves == "self":
        return (dominant.predicate,)
    want = set(dominant.inputs)
    return tuple(p.name for p, pc in basis.bound_predicates()
                 if pc.name == c.name and want <= set(p.inputs))


def derive(basis: Basis, combo: Sequence[Primitive], logic: Logic) -> Derivation:
    """The core actions of one composite (one action, or variants split on start values).

    The keep rule says: each kept predicate ``k`` (preserved by the dominant, modified,
    not falsified) that is true at the start stays true during the action *and* at its
    completion. With ``B`` the lift negations, ``d`` the dominant's predicate:

    1. *forced*: ``k`` true in every legal start satisfying ``pre``: unconditional.
    2. The completion half is *automatic* when ``domain ∧ d ⊨ k`` (e.g. ``k = d``):
       every successor satisfies ``k`` anyway.
    3. The transient half needs no encoding when ``k`` is *independent* (mentioned by
       neither domain, safety nor ``B``: fixing it cannot decide whether an unsafe
       transient exists) or the action is *safe* anyway (``domain ∧ B ∧ forced ⊨
       safety``): transients are only ever checked against safety.
    4. A ``k`` that is neither forced nor both automatic and transient-free is *split*
       on: one variant per assignment of the split predicates at the start (``pre ∧
       ±k…``); variants that no legal start satisfies are dropped. At most
       ``composition.max_split`` predicates are split on (in declaration order, so the
       dominant's own first); the keep rule of the others is left unencoded
       (*approximated*): more transients and successors than the rule allows, which is
       sound but no longer exact.

    In each action the predicates kept true (forced, or true by the variant's ``pre``)
    are conjuncts of ``during`` and, unless automatic, of ``effect`` (encoding E1).
    When that ``during`` would contradict the domain (the core validator rejects it)
    they are instead left out of ``modifies`` (*framed*, encoding E2): the frame keeps
    them at their start value, true, in every transient and successor, which is the
    same transient and successor sets. A variant whose ``effect`` contradicts the
    domain has no successor from any start and is dropped.
    """
    combo = tuple(combo)
    dom = combo[0]
    d = dom.predicate
    name, alias = basis.action_name(combo), basis.action_name(combo, ascii=True)
    moved = moved_by(basis, combo)
    modified = modified_by(basis, moved)
    falsified = falsified_by(basis, moved)
    fset = set(falsified)
    mset = _frozen(modified)
    kept = tuple(k for k in preserved_by(basis, dom) if k in mset and k not in fset)
    pre = _and(*(basis.controller(p.controller).pre for p in combo))
    forced = tuple(k for k in kept
                   if not logic.consistent(false=(k,), pre=pre, safety=True))
    reaches = basis.controller(dom.controller).reaches(dom.inputs, dom.outputs)
    automatic = tuple(k for k in kept if reaches and (
        k == d or not logic.consistent((d,), (k,))))
    base_names = fset | set(forced)
    forced_set, automatic_set = set(forced), set(automatic)
    safe_anyway = not logic.consistent(forced, falsified, safety=False)
    dropped: list[tuple[str, str]] = []
    cond: list[str] = []
    for k in kept:
        if k in forced_set:
            continue
        independent = k not in logic.mentioned and k not in base_names
        if k in automatic_set and (independent or safe_anyway):
            dropped.append((k, "independent" if independent else "safe"))
        else:
            cond.append(k)
    if len(cond) > basis.max_split:  # sound approximation: leave the rest unencoded
        dropped.extend((k, "approximated") for k in cond[basis.max_split:])
        cond = cond[:basis.max_split]
    bindings = tuple(basis.binding(p) for p in combo)
    doc = _doc(basis, combo)
    actions: list[Action] = []
    framed: set[str] = set()
    for values in itertools.product((True, False), repeat=len(cond)):
        on = tuple(k for k, v in zip(cond, values, strict=True) if v)
        off = tuple(k for k, v in zip(cond, values, strict=True) if not v)
        if cond and not logic.consistent(on, off, pre=pre, safety=True):
            continue
        true_kept = (*forced, *on)
        during_true: tuple[str, ...] = true_kept
        effect_true = (*((d,) if reaches else ()),
                       *(k for k in true_kept if k not in automatic_set))
        mods: Sequence[str] = modified
        if true_kept and not logic.consistent(true_kept, falsified):
            during_true = ()
            tk = set(true_kept)
            mods = [m for m in modified if m not in tk]
            effect_true = tuple(e for e in effect_true if e not in tk)
            framed.update(true_kept)
        if not logic.consistent(effect_true):
            continue
        guard = _conj(on, off) if cond else TRUE
        suffix_text = to_text(guard) if cond else ""
        a_name = name + (VARIANT_SYMBOL + suffix_text if cond else "")
        a_alias = alias + (VARIANT_ASCII + suffix_text.replace(" ", "") if cond else "")
        a_doc = doc + (f" [variant for starts with {suffix_text}]" if cond else "")
        actions.append(Action(name=a_name, alias=None if a_alias == a_name else a_alias,
                              doc=a_doc, pre=(guard if pre is TRUE else _and(pre, guard))
                              if cond else pre,
                              during=_conj(during_true, falsified),
                              effect=_conj(effect_true, ()),
                              modifies=mset if mods is modified else frozenset(mods),
                              bindings=bindings))
    return Derivation(combo=combo, name=name, alias=alias, reaches=reaches,
                      moved=moved, modified=modified,
                      falsified=falsified, kept=kept, forced=forced, automatic=automatic,
                      dropped=tuple(dropped), split=tuple(cond),
                      framed=tuple(m for m in modified if m in framed) if framed else (),
                      actions=tuple(actions))


def _doc(basis: Basis, combo: Sequence[Primitive]) -> str:
    return "; ".join(_doc_part(basis, p, i == 0) for i, p in enumerate(combo))


@functools.lru_cache(maxsize=1 << 16)
def _doc_part(basis: Basis, p: Primitive, dominant: bool) -> str:
    role = "dominant" if dominant else "subject to the above"
    return (f"{p.controller} on {{{','.join(p.inputs)}}} ({p.predicate}) moving "
            f"{basis.show(p.outputs)} [{role}]")
