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

import time
from collections.abc import Sequence
from typing import Any

from sympy.logic.boolalg import (
    Boolean,
)

from supervisor.engine import ENGINE_LIMITS
from supervisor.engine.bdd import (
    BACKENDS,
    ActionPart,
    Group,
    Manager,
    Node,
    ProgressFn,
    Round,
    backend,
    progress_steps,
    variable_order,
)
from supervisor.ir import TRUE, Spec


class SymbolicEngine:
    """Symbolic synthesis over BDDs (``dd``); no limit on predicates but the BDDs' size."""

    name = "symbolic"
    max_predicates = ENGINE_LIMITS["symbolic"]

    def __init__(self, *, prefer: str | None = None, reorder: bool = False,
                 max_memory: int | None = None, progress: ProgressFn | None = None) -> None:
        """``max_memory`` (bytes, CUDD only; ``None``: CUDD's own, no limit) bounds the BDD
        package's memory: past it synthesis stops with an
        :class:`~supervisor.errors.EngineLimitError` naming the stage it reached.
        ``progress`` is told each stage's progress (the command line draws it)."""
        if max_memory is not None and max_memory <= 0:
            raise ValueError(f"max_memory must be a number of bytes > 0, not {max_memory!r}")
        self.prefer = prefer
        self.reorder = reorder
        self.max_memory = max_memory
        self.progress = progress

    def synthesize(self, spec: Spec) -> Any:
        """The :class:`~supervisor.engine.symbolic_supervisor.SymbolicSupervisor` of ``spec``."""
        start = time.perf_counter()
        mgr = Manager(spec, prefer=self.prefer, reorder=self.reorder, max_memory=self.max_memory)
        sup = Synthesis(spec, mgr, self.progress).run()
        object.__setattr__(sup, "elapsed", time.perf_counter() - start)
        return sup


class Synthesis:
    """One run of the fixpoint over a manager (see the module docstring)."""

    def __init__(self, spec: Spec, mgr: Manager, progress: ProgressFn | None = None) -> None:
        self.spec = spec
        self.m = mgr
        self.progress = progress
        with mgr.budget(f"building the domain from its {len(spec.domain)} constraints"):
            self.domain = mgr.all_of((c.expr for c in spec.domain), None if progress is None
                                     else lambda k, n: progress("domain", k, n))
        with mgr.budget("building the safety constraints"):
            self.safe = mgr.all_of(c.expr for c in spec.safety)
            self.legal = self.domain & self.safe
            self.unsafe_domain = self.domain & ~self.safe
        self._ts: dict[tuple[int, Boolean], Node] = {}
        self._allowed_at: tuple[Node, list[tuple[Group, Node]]] | None = None
        with mgr.budget(f"grouping the {len(spec.actions):,} actions by frame and outcome"):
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
        for (mask, effect), members in progress_steps(self.progress, "action groups",
                                                      list(by_key.items())):
            frame = tuple(n for n in m.order if spec.bit(n) & mask)
            outcome = self.domain & m.expr(effect)
            # ∃F. outcome and the transient verdicts are functions of the predicates
            # outside the frame, and pre of a few predicates: small BDDs. The candidate is
            # built from them alone and meets Legal (a large BDD) only in the emptiness
            # tests, never in a conjunction per action (radial7: 14 s -> 2.7 s).
            some = m.exist(frame, outcome)
            if not m.meets(self.legal, some):
                continue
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
                any_pre = m.false
                for pre in pre_set:
                    any_pre |= m.expr(pre)
                cand |= base & any_pre
            if m.meets(self.legal, cand):
                groups.append(Group(frame, mask, outcome, cand, tuple(parts)))
        return tuple(groups)

    def leaves(self, g: Group, x: Node) -> Node:
        """Where some outcome of the group's actions lies outside ``x``."""
        return self.m.and_exist(g.frame, g.outcome, ~x)

    def allowed_in(self, g: Group, x: Node) -> Node:
        """Where some action of the group is allowed with respect to ``x``, correct on
        ``x`` (outside ``Legal`` the group's candidate BDD may say anything)."""
        return g.candidate & ~self.leaves(g, x)

    # -- fixpoints -------------------------------------------------------------------------
    def safe_set(self, x: Node, rounds: list[Round]) -> Node:
        """Greatest subset of ``x`` in which every state has an allowed action."""
        m = self.m
        while True:
            oks = [(g, self.allowed_in(g, x)) for g in progress_steps(
                self.progress, f"fixpoint round {len(rounds) + 1}", self.groups)]
            # the states of x without an allowed action: x with each group's allowed set
            # taken away until nothing is left (usually after a few groups), never the
            # union of the allowed sets, a BDD far larger than x where x is small
            gone = x
            for _, ok in oks:
                gone &= ~ok
                if gone == m.false:
                    break
            if gone == m.false:
                self._allowed_at = (x, [(g, ok) for g, ok in oks if ok != m.false])
                return x
            rounds.append(Round(len(rounds) + 1, "deadlock", gone))
            x = x & ~gone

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
                new |= x & ok & m.and_exist(g.frame, g.outcome, new)
            if new == reach:
                return reach
            reach = new

    def reachable(self, start: Node, allowed: Sequence[tuple[Group, Node]],
                  bound: Node | None = None) -> Node:
        """Forward closure of ``start`` under the allowed actions (chaotic iteration),
        stopping as soon as it fills ``bound``, a set known to contain the closure (the
        safe set: an allowed action's outcomes lie in it)."""
        m = self.m
        reach = start
        step = 0
        while True:
            step += 1
            if self.progress is not None:
                self.progress("reachable states", step, 0)
            new = reach
            for g, ok in allowed:
                src = m.and_exist(g.frame, new, ok)
                if src != m.false:
                    new |= g.outcome & src
                    if new == bound:
                        return new
            if new == reach:
                return reach
            reach = new

    def _restricted(self, allowed: Sequence[tuple[Group, Node]],
                    reach: Node) -> tuple[tuple[Group, Node], ...]:
        """Each group's allowed set within the reachable states."""
        return tuple((g, ok & reach) for g, ok in progress_steps(
            self.progress, "allowed sets within the reachable states", allowed))

    def run(self) -> Any:
        from supervisor.engine.symbolic_supervisor import SymbolicSupervisor

        spec, m = self.spec, self.m
        rounds: list[Round] = []
        with m.budget(f"computing the greatest fixpoint over {len(self.groups):,} action "
                      "groups"):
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
        with m.budget("computing the reachable states"):
            init = self.domain & m.expr(spec.initial if spec.initial is not None else TRUE)
            if spec.initial is None:
                init &= self.safe
            start = init & x
            allowed = self.allowed_groups(x)
            reach = self.reachable(start, allowed, bound=x)
        with m.budget("restricting the allowed sets to the reachable states"):
            groups = self._restricted(allowed, reach)
        return SymbolicSupervisor(
            spec=spec, manager=m, states_bdd=reach, initial_bdd=start, safe_bdd=x,
            legal_bdd=self.legal, domain_bdd=self.domain, safety_bdd=self.safe,
            unrealizable_bdd=init & ~x,
            groups=groups,
            rounds=tuple(rounds), transients=dict(self._ts))


__all__ = ["BACKENDS", "Group", "Manager", "Round", "SymbolicEngine", "backend",
           "variable_order"]
