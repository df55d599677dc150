"""Semantic checks of a spec before synthesis: contradictions are bad input, not empty results.

Satisfiability is decided by truth tables up to ``TRUTH_TABLE_LIMIT`` predicates and by
DPLL on cached CNF clauses beyond (:mod:`supervisor.logic.sat`), so these checks do not depend on
the number of predicates.
"""

from __future__ import annotations

from collections.abc import Sequence

from sympy.logic.boolalg import Boolean

from supervisor.errors import SpecError
from supervisor.ir import Constraint, Spec
from supervisor.logic.sat import Satisfiability
from supervisor.spec.syntax import to_text


def _sat(exprs: Sequence[Boolean]) -> bool:
    return Satisfiability(sorted({str(s) for e in exprs for s in e.free_symbols})).sat(exprs)


def minimal_conflict(constraints: Sequence[Constraint]) -> tuple[Constraint, ...]:
    """A minimal unsatisfiable subset of ``constraints`` (deletion-based; they must conflict)."""
    core = list(constraints)
    i = 0
    while i < len(core):
        trial = core[:i] + core[i + 1:]
        if not _sat([c.expr for c in trial]):
            core = trial
        else:
            i += 1
    return tuple(core)


def _describe(cons: Sequence[Constraint]) -> str:
    return "; ".join(f"{c.label!r}" + (f" ({c.location.prefix()})" if c.location and
                                        c.location.line else "") for c in cons)


def validate_spec(spec: Spec) -> None:
    """Raise :class:`SpecError` when the spec has no legal state or an impossible action."""
    check = Satisfiability(spec.predicate_names)
    legal = (*spec.domain, *spec.safety)
    if not check.sat([c.expr for c in legal]):
        core = minimal_conflict(legal)
        raise SpecError(
            "the constraints admit no legal state; a minimal conflicting set is: "
            + _describe(core), core[0].location if core else None)
    domain = [c.expr for c in spec.domain]
    if spec.initial is not None and not check.sat([*domain, spec.initial]):
        raise SpecError(f"initial {to_text(spec.initial)!r} selects no state the domain allows")
    # actions share their formulas (a control basis derives thousands of actions from a few
    # hundred distinct ones): one satisfiability question per distinct formula
    verdict: dict[Boolean, bool] = {}
    for a in spec.actions:
        for what, expr in (("during", a.during), ("effect", a.effect)):
            ok = verdict.get(expr)
            if ok is None:
                ok = verdict[expr] = check.sat([*domain, expr])
            if not ok:
                core = minimal_conflict(
                    (*spec.domain, Constraint(expr, f"{a.name}.{what}: {to_text(expr)}")))
                raise SpecError(
                    f"action {a.name!r}: {what} {to_text(expr)!r} contradicts the domain; "
                    "a minimal conflicting set is: " + _describe(core), a.location)
