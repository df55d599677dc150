"""Verification of a symbolic supervisor, independent of the engine that built it.

Two methods, chosen by size:

* up to :data:`EXPLICIT_LIMIT` predicates and :data:`EXPLICIT_PAIRS` allowed pairs the
  supervisor is enumerated
  (:meth:`~supervisor.engine.symbolic_supervisor.SymbolicSupervisor.to_explicit`) and
  handed to the explicit checker :func:`supervisor.verify.verify`, which evaluates the
  definitions one valuation at a time and shares no code with any engine;
* past it, :func:`certificate_check` re-derives every condition of docs/semantics.md as
  BDD identities over the *claims* of the supervisor (its state set, its per-action
  allowed sets, its removal rounds): it translates the spec's formulas itself, works per
  action (not per action group), and checks one step of each fixpoint — that the claimed
  sets satisfy the conditions — instead of iterating the engine's fixpoints. Only the
  forward (reachability) and backward (nonblocking) closures are recomputed, by plain
  image iteration from the definitions.
"""

from __future__ import annotations

from collections import defaultdict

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

from supervisor.analysis.verify import Finding, VerifyReport, verify
from supervisor.engine.bdd import Node, ProgressFn
from supervisor.engine.symbolic_supervisor import SymbolicSupervisor
from supervisor.ir import TRUE

#: up to this many predicates (and :data:`EXPLICIT_PAIRS` pairs), verify explicitly
EXPLICIT_LIMIT = 20
#: up to this many allowed pairs (the explicit checker walks every pair one at a time)
EXPLICIT_PAIRS = 200_000


class _Formulas:
    """The checker's own translation of sympy formulas into the supervisor's manager."""

    def __init__(self, sup: SymbolicSupervisor) -> None:
        self.bdd = sup.manager.bdd
        self.memo: dict[Boolean, Node] = {}

    def __call__(self, e: Boolean) -> Node:
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        b = self.bdd
        if isinstance(e, BooleanTrue):
            out = b.true
        elif isinstance(e, BooleanFalse):
            out = b.false
        elif isinstance(e, sympy.Symbol):
            out = b.var(e.name)
        else:
            xs = [self(a) for a in e.args]
            if isinstance(e, Not):
                out = ~xs[0]
            elif isinstance(e, And):
                out = b.true
                for x in xs:
                    out = b.apply("and", out, x)
            elif isinstance(e, Or):
                out = b.false
                for x in xs:
                    out = b.apply("or", out, x)
            elif isinstance(e, Xor):
                out = b.false
                for x in xs:
                    out = b.apply("xor", out, x)
            elif isinstance(e, Implies):
                out = b.apply("->", xs[0], xs[1])
            elif isinstance(e, Equivalent):
                every, none = b.true, b.true
                for x in xs:
                    every, none = every & x, none & ~x
                out = every | none
            elif isinstance(e, ITE):
                out = (xs[0] & xs[1]) | (~xs[0] & xs[2])
            else:
                raise TypeError(f"not a boolean expression: {e!r}")
        self.memo[e] = out
        return out


def verify_symbolic(sup: SymbolicSupervisor, *, max_findings: int = 1000,
                    method: str | None = None,
                    progress: ProgressFn | None = None) -> VerifyReport:
    """Verify ``sup``: explicitly for small specs, by :func:`certificate_check` otherwise.

    ``method`` forces ``"explicit"`` or ``"certificate"``; ``progress(stage, done, total)``
    hears how far the certificate check is.
    """
    if method not in (None, "explicit", "certificate"):
        raise ValueError(f"unknown verification method {method!r}: explicit or certificate")
    small = sup.spec.n <= EXPLICIT_LIMIT and sup.n_allowed <= EXPLICIT_PAIRS
    chosen = method or ("explicit" if small else "certificate")
    if chosen == "explicit":
        return verify(sup.to_explicit(), max_findings=max_findings)
    with sup.manager.budget("checking the supervisor's certificate"):
        return certificate_check(sup, max_findings=max_findings, progress=progress)


def certificate_check(sup: SymbolicSupervisor, *, max_findings: int = 1000,
                      progress: ProgressFn | None = None
                      ) -> VerifyReport:
    """Check the conditions of docs/semantics.md on the claimed sets, as BDD identities."""
    spec, m = sup.spec, sup.manager
    b = m.bdd
    f = _Formulas(sup)
    findings: list[Finding] = []
    counts: dict[str, int] = defaultdict(int)
    fmt = spec.format_state

    def fail(check: str, bad: Node, action: int | None, what: str) -> None:
        if len(findings) >= max_findings:
            return
        s = m.first_states(bad, 1)[0]
        name = None if action is None else spec.actions[action].name
        findings.append(Finding(check, s, name, f"{what} (e.g. at {fmt(s)}; "
                                                 f"{m.count(bad):,} states)"))

    def frame_of(a: int) -> list[str]:
        mask = spec.modifies_mask(spec.actions[a])
        return [n for n in spec.predicate_names if spec.bit(n) & mask]

    def ex(names: list[str], u: Node) -> Node:
        return b.exist(names, u) if names else u

    and_ex = m.and_exist  # ∃names. (u ∧ v): the BDD library's relational product

    domain = b.true
    for c in spec.domain:
        domain &= f(c.expr)
    safe = b.true
    for c in spec.safety:
        safe &= f(c.expr)
    legal = domain & safe
    r = sup.states_bdd
    removed_by_round = [(rd.rank, rd.kind, rd.states) for rd in sup.rounds]
    removed = b.false
    for _, _, u in removed_by_round:
        removed |= u
    x = legal & ~removed  # the claimed safe set X*

    counts["soundness"] = sup.n_states
    if (bad := r & ~legal) != b.false:
        fail("soundness", bad, None, "supervised states that are not legal")
    if (bad := r & removed) != b.false:
        fail("soundness", bad, None, "supervised states that are also listed as removed")
    if (bad := removed & ~legal) != b.false:
        fail("maximality", bad, None, "removed states that are not legal")

    # per action: the claimed allowed set against the definition of *allowed*. Actions with
    # the same definition (frame, pre, during, effect) have the same claim (a symbolic
    # supervisor's allowed set is a function of the definition), so each is checked once;
    # the quantified sets are memoised per (frame, effect) and (frame, during).
    idle = r  # supervised states no claim has covered yet (shrinks to nothing quickly)
    claims: list[tuple[int, list[str], Node, Node, Node]] = []
    seen: set[tuple[int, Boolean, Boolean, Boolean]] = set()
    per_effect: dict[tuple[int, Boolean], tuple[list[str], Node, Node, Node, Node]] = {}
    per_during: dict[tuple[int, Boolean], Node] = {}
    for a, action in enumerate(spec.actions):
        if progress is not None and a % 64 == 0:
            progress("certificate check", a, len(spec.actions))
        mask = spec.modifies_mask(action)
        key = (mask, action.pre, action.during, action.effect)
        if key in seen:
            continue
        seen.add(key)
        claim = sup.allowed_bdd(a)
        hit = per_effect.get((mask, action.effect))
        if hit is None:
            frame = frame_of(a)
            outcome = domain & f(action.effect)
            some = ex(frame, outcome)
            hit = per_effect[mask, action.effect] = (
                frame, outcome, some, and_ex(frame, outcome, ~r),
                # supervised, every outcome in X* (the small sets first, then r once)
                r & (some & ~and_ex(frame, outcome, ~x)))
        frame, outcome, some, leaves_r, fits_x = hit
        unsafe_t = per_during.get((mask, action.during))
        if unsafe_t is None:
            unsafe_t = per_during[mask, action.during] = ex(
                frame, domain & f(action.during) & ~safe)
        pre = f(action.pre)
        if idle != b.false:
            idle &= ~claim
        claims.append((a, frame, outcome, claim, pre & ~unsafe_t & some))
        # inclusions are tested with the BDD order (u <= v: u implies v), without building
        # the differences; the difference is built only to report a failure
        if claim != b.false:
            if not claim <= pre:
                fail("transients", claim & ~pre, a, "allowed although its pre is false")
            if not claim <= ~unsafe_t:
                fail("transients", claim & unsafe_t, a, "allowed although a transient is "
                                                        "unsafe")
            if not claim <= some:
                fail("closure", claim & ~some, a, "allowed with no possible outcome")
            if not claim <= ~leaves_r:
                fail("closure", claim & leaves_r, a, "an outcome of an allowed action is "
                                                     "not supervised")
            if not claim <= r:
                fail("closure", claim & ~r, a, "allowed at a state outside the supervisor")
        wanted = fits_x & (pre & ~unsafe_t)  # r ⊆ legal is checked above
        if not wanted <= claim:
            fail("maximality", wanted & ~claim, a, "allowed with respect to the safe set but "
                                                   "not listed")
    counts["transients"] = counts["closure"] = sup.n_allowed
    counts["maximality"] = sup.n_states * len(spec.actions) + sup.n_removed
    counts["deadlock"] = sup.n_states
    if idle != b.false:
        fail("deadlock", idle, None, "supervised states with no allowed action")

    # removal rounds: each round's states had nothing allowed w.r.t. what was left before it
    before = legal
    for rank, kind, u in removed_by_round:
        if kind == "deadlock":
            has = b.false
            for _, frame, outcome, _, cand in claims:
                has |= cand & before & ~ex(frame, outcome & ~before)
            if (bad := u & has) != b.false:
                fail("maximality", bad, None,
                     f"removed in round {rank} although an action was still allowed")
        else:
            co = _coreach(claims, before, f(spec.marked) if spec.marked is not None else
                          b.false, b)
            if (bad := u & co) != b.false:
                fail("maximality", bad, None, f"removed as blocking in round {rank} although "
                                              "a marked state is reachable")
        before &= ~u

    # initial coverage and reachability
    init = domain & f(spec.initial if spec.initial is not None else TRUE)
    if spec.initial is None:
        init &= safe
    counts["initial"] = sup.n_initial + sup.n_unrealizable
    if (bad := b.apply("xor", sup.initial_bdd, init & r)) != b.false:
        fail("initial", bad, None, "the initial states differ from domain ∧ initial ∧ supervised")
    if (bad := init & ~r & ~sup.unrealizable_bdd) != b.false:
        fail("initial", bad, None, "initial states neither supervised nor reported unrealizable")
    if (bad := sup.unrealizable_bdd & x) != b.false:
        fail("initial", bad, None, "reported unrealizable but in the safe set")
    reach = sup.initial_bdd
    while reach != r:  # once the closure is the claimed set there is nothing left to show
        new = reach
        for _, frame, outcome, claim, _ in claims:
            src = and_ex(frame, new, claim)
            if src != b.false:
                new |= outcome & src
                if new == r:
                    break
        if new == reach:
            break
        reach = new
    counts["reachability"] = sup.n_states
    if (bad := r & ~reach) != b.false:
        fail("reachability", bad, None, "supervised states not reachable from an initial one")

    if spec.marked is not None:
        co = _coreach([(a, fr, o, c, c) for a, fr, o, c, _ in claims], r, f(spec.marked), b)
        counts["nonblocking"] = sup.n_states
        if (bad := r & ~co) != b.false:
            fail("nonblocking", bad, None, "no marked state is reachable")

    order = ("soundness", "transients", "closure", "deadlock", "maximality", "initial",
             "reachability", "nonblocking")
    checks = tuple((k, counts[k]) for k in order if k in counts)
    return VerifyReport(spec.name, checks, tuple(findings))


def _coreach(claims: list[tuple[int, list[str], Node, Node, Node]], alive: Node,
             marked: Node, b: object) -> Node:
    """States of ``alive`` that reach ``marked ∧ alive`` through actions allowed w.r.t.
    ``alive`` (the last element of each claim is the action's candidate set)."""
    bdd: object = b
    false = bdd.false  # type: ignore[attr-defined]

    def ex(names: list[str], u: Node) -> Node:
        return bdd.exist(names, u) if names else u  # type: ignore[attr-defined]

    ok = [(fr, o, c & alive & ~ex(fr, o & ~alive)) for _, fr, o, _, c in claims]
    co = alive & marked
    while True:
        new = co
        for fr, o, allowed in ok:
            if allowed != false:
                new |= allowed & ex(fr, o & new)
        if new == co:
            return co
        co = new


__all__ = ["EXPLICIT_LIMIT", "EXPLICIT_PAIRS", "certificate_check", "verify_symbolic"]
