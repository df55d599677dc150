"""A tiny literal reference implementation of the synthesis, for tests only.

It shares no code with the engine or with :mod:`supervisor.analysis.semantics`: formulas are
evaluated by sympy substitution, sets are Python sets, and every definition of the
model is applied exactly as written (no frame tricks, no vectorisation).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import sympy

from supervisor.ir import Spec

_TRUTH: dict[tuple[sympy.Basic, tuple[str, ...], int], bool] = {}


def truth(expr: sympy.Basic, spec: Spec, state: int) -> bool:
    key = (expr, spec.predicate_names, state)
    hit = _TRUTH.get(key)
    if hit is None:
        hit = _truth(expr, spec, state)
        _TRUTH[key] = hit
    return hit


def _truth(expr: sympy.Basic, spec: Spec, state: int) -> bool:
    subs = {sympy.Symbol(p.name): bool(state >> i & 1) for i, p in enumerate(spec.predicates)}
    value = expr.subs(subs)
    if value not in (sympy.true, sympy.false):
        raise AssertionError(f"{expr} did not evaluate under {subs}: {value}")
    return value is sympy.true


@dataclass(frozen=True)
class RefResult:
    safe: frozenset[int]
    states: frozenset[int]
    initial: frozenset[int]
    allowed: dict[int, frozenset[int]]
    successors: dict[tuple[int, int], frozenset[int]]
    unrealizable: frozenset[int]
    legal: frozenset[int]


def reference(spec: Spec) -> RefResult:
    n = spec.n
    every = [sum(b << i for i, b in enumerate(bits)) for bits in product((0, 1), repeat=n)]
    domain = {s for s in every if all(truth(c.expr, spec, s) for c in spec.domain)}
    safe_v = {s for s in every if all(truth(c.expr, spec, s) for c in spec.safety)}
    legal = domain & safe_v
    names = spec.predicate_names

    def agrees(s: int, t: int, mod: set[str]) -> bool:
        return all((s >> i & 1) == (t >> i & 1) for i, nm in enumerate(names) if nm not in mod)

    trans: dict[tuple[int, int], set[int]] = {}
    succ: dict[tuple[int, int], set[int]] = {}
    for s in every:
        for ai, a in enumerate(spec.actions):
            mod = set(a.modifies)
            trans[s, ai] = {t for t in domain if agrees(s, t, mod) and truth(a.during, spec, t)}
            succ[s, ai] = {t for t in domain if agrees(s, t, mod) and truth(a.effect, spec, t)}

    def allowed(s: int, ai: int, x: set[int]) -> bool:
        a = spec.actions[ai]
        return (truth(a.pre, spec, s) and all(t in safe_v for t in trans[s, ai])
                and bool(succ[s, ai]) and succ[s, ai] <= x)

    x = set(legal)
    while True:
        while True:
            keep = {s for s in x if any(allowed(s, ai, x) for ai in range(len(spec.actions)))}
            if keep == x:
                break
            x = keep
        if spec.marked is None:
            break
        co = {s for s in x if truth(spec.marked, spec, s)}
        while True:
            more = {s for s in x if s not in co and any(
                allowed(s, ai, x) and succ[s, ai] & co for ai in range(len(spec.actions)))}
            if not more:
                break
            co |= more
        if co == x:
            break
        x = co
    if spec.initial is None:
        init = set(legal)
    else:
        init = {s for s in domain if truth(spec.initial, spec, s)}
    start = init & x
    reach = set(start)
    frontier = set(start)
    while frontier:
        nxt = set()
        for s in frontier:
            for ai in range(len(spec.actions)):
                if allowed(s, ai, x):
                    nxt |= succ[s, ai]
        frontier = nxt - reach
        reach |= frontier
    allowed_map = {s: frozenset(ai for ai in range(len(spec.actions)) if allowed(s, ai, x))
                   for s in reach}
    successors = {(s, ai): frozenset(succ[s, ai]) for s in reach for ai in allowed_map[s]}
    return RefResult(frozenset(x), frozenset(reach), frozenset(start), allowed_map, successors,
                     frozenset(init - x), frozenset(legal))
