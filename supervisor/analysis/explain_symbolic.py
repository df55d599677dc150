"""Explanations on a symbolic supervisor: the same answers as :mod:`supervisor.explain`.

:mod:`supervisor.explain` builds truth tables over all 2ⁿ valuations; here the frame
class of one state is a BDD (a cube on the predicates outside the frame), so T(s, a) and
S(s, a) are found without enumerating valuations, and ``pre`` and the constraints are
evaluated at single states. The clause order and texts are those of ``explain_action``.
"""

from __future__ import annotations

from supervisor.analysis.explain import ActionReason, StateExplanation, StateStatus, _kind_text
from supervisor.engine.bdd import Node
from supervisor.engine.symbolic_supervisor import SymbolicSupervisor
from supervisor.ir import Constraint
from supervisor.logic.valuations import evaluate
from supervisor.spec.syntax import to_text


def _violated(sup: SymbolicSupervisor, constraints: tuple[Constraint, ...],
              state: int) -> tuple[Constraint, ...]:
    val = sup.spec.valuation(state)
    return tuple(c for c in constraints if not evaluate(c.expr, val))


def _frame_class(sup: SymbolicSupervisor, state: int, action: int) -> Node:
    spec, m = sup.spec, sup.manager
    mask = spec.modifies_mask(spec.actions[action])
    return m.cube(state, [n for n in spec.predicate_names if not spec.bit(n) & mask])


def explain_action_symbolic(sup: SymbolicSupervisor, state: int, action: int) -> ActionReason:
    """Check the definition of *allowed* (w.r.t. X*) clause by clause; the first failure."""
    spec, m = sup.spec, sup.manager
    a = spec.actions[action]
    fmt = spec.format_state
    if not evaluate(a.pre, spec.valuation(state)):
        return ActionReason(state, action, a.name, "pre",
                            text=f"{a.name}: its precondition {to_text(a.pre)} is false at "
                                 f"{fmt(state)}")
    cls = _frame_class(sup, state, action)
    bad_t = cls & sup.domain_bdd & m.expr(a.during) & ~sup.safety_bdd
    if bad_t != m.false:
        t = m.min_state(bad_t)
        label = _violated(sup, spec.safety, t)[0].label
        return ActionReason(state, action, a.name, "transient", witness=t, constraint=label,
                            text=f"{a.name}: while it runs the system can pass through "
                                 f"{fmt(t)}, which violates safety {label!r}")
    outs = cls & sup.domain_bdd & m.expr(a.effect)
    if outs == m.false:
        return ActionReason(state, action, a.name, "no_outcome",
                            text=f"{a.name}: no valuation allowed by the domain satisfies its "
                                 f"effect {to_text(a.effect)} within its frame at {fmt(state)}")
    illegal = outs & ~sup.legal_bdd
    if illegal != m.false:  # round 0: not legal at all
        t = m.min_state(illegal)
        bad = _violated(sup, spec.safety, t)
        why: str | None = bad[0].label if bad else None
        return ActionReason(state, action, a.name, "leaves", witness=t, constraint=why,
                            witness_rank=0,
                            text=f"{a.name}: it can end in {fmt(t)}, which violates safety "
                                 f"{why!r}")
    for r in sup.rounds:  # the earliest round that removed an outcome
        hit = outs & r.states
        if hit != m.false:
            t = m.min_state(hit)
            return ActionReason(
                state, action, a.name, "leaves", witness=t, witness_rank=r.rank,
                text=f"{a.name}: it can end in {fmt(t)}, which was removed in fixpoint round "
                     f"{r.rank} ({_kind_text(r.kind)})")
    shown = m.first_states(outs, 20)
    more = m.count(outs) - len(shown)
    return ActionReason(state, action, a.name, "allowed",
                        text=f"{a.name}: allowed; possible outcomes "
                             + ", ".join(fmt(t) for t in shown)
                             + (f" and {more:,} more" if more > 0 else ""))


def explain_state_symbolic(sup: SymbolicSupervisor, state: int) -> StateExplanation:
    """Status of ``state`` and the reason for every action there."""
    spec, m = sup.spec, sup.manager
    label = spec.format_state(state)
    reasons = tuple(explain_action_symbolic(sup, state, i) for i in range(len(spec.actions)))
    removal = sup.removal(state)
    violated: tuple[str, ...] = ()
    rank = kind = None
    if not m.holds(sup.domain_bdd, state):
        status: StateStatus = "impossible"
        violated = tuple(c.label for c in _violated(sup, spec.domain, state))
        text = (f"{label} never occurs: it violates the domain constraint(s) "
                + ", ".join(repr(v) for v in violated))
    elif not m.holds(sup.safety_bdd, state):
        status = "unsafe"
        violated = tuple(c.label for c in _violated(sup, spec.safety, state))
        text = f"{label} is unsafe: it violates " + ", ".join(repr(v) for v in violated)
    elif removal is not None:
        status = "removed"
        rank, kind = removal.rank, removal.kind
        text = (f"{label} is legal but was removed in fixpoint round {removal.rank}: "
                f"{_kind_text(removal.kind)}.")
        text += "\n" + "\n".join(f"  - {r.text}" for r in reasons)
    elif sup.is_supervised(state):
        status = "supervised"
        text = f"{label} is supervised; allowed: " + ", ".join(
            r.name for r in reasons if r.allowed)
    else:
        status = "unreachable"
        text = (f"{label} is safe, but not reachable from the initial states under the "
                "allowed actions")
    return StateExplanation(state, label, status, rank, kind, violated, reasons, text)


__all__ = ["explain_action_symbolic", "explain_state_symbolic"]
