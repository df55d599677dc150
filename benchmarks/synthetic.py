"""Deterministic generated specs for engine scaling (not physically meaningful).

Each spec has ``n`` predicates, a domain of implications, a safety constraint of a
few clauses, and ``actions`` actions that each modify 2-4 predicates, with a
literal-conjunction precondition, a during formula and a literal effect.
"""

from __future__ import annotations

import random

import sympy
from sympy.logic.boolalg import And, Implies, Not, Or

from supervisor.ir import Action, Constraint, Predicate, Spec


def synthetic_spec(n: int, actions: int, seed: int = 0) -> Spec:
    rng = random.Random(seed * 1_000_003 + n * 7919 + actions)
    syms = [sympy.Symbol(f"q{i}") for i in range(n)]
    preds = tuple(Predicate(f"q{i}", f"generated predicate {i}") for i in range(n))

    def lit(i: int) -> sympy.Basic:
        return syms[i] if rng.random() < 0.5 else Not(syms[i])

    domain = tuple(
        Constraint(Implies(syms[i], syms[(i + 1) % n]), f"d{i}")
        for i in rng.sample(range(n), max(1, n // 5)))
    clauses = [Or(*(lit(j) for j in rng.sample(range(n), 3))) for _ in range(max(1, n // 6))]
    safety = (Constraint(And(*clauses), "safe"),)
    acts = []
    for k in range(actions):
        mod = rng.sample(range(n), rng.randint(2, 4))
        pre_vars = rng.sample([i for i in range(n) if i not in mod], 2)
        acts.append(Action(
            name=f"a{k}",
            pre=And(*(lit(i) for i in pre_vars)),
            during=Or(*(lit(i) for i in mod[:2])),
            effect=lit(mod[0]),
            modifies=frozenset(f"q{i}" for i in mod),
        ))
    return Spec(name=f"synthetic-{n}x{actions}", predicates=preds, actions=tuple(acts),
                domain=domain, safety=safety,
                initial=And(*(Not(s) for s in syms[: n // 2])))
