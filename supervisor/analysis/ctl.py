"""CTL model checking over the supervised (closed-loop) automaton.

The Kripke structure has the supervisor's states; ``s → t`` when some allowed
action at ``s`` can end in ``t``. Path quantifiers range over every path the
supervised system can take (any allowed action, any outcome). The supervisor is
deadlock-free, so every path is infinite; a (tampered) file that is not, or that lets an
action end outside its states, is refused with :class:`~supervisor.errors.SpecError`.

Syntax (loosest first)::

    f := f <-> f | f -> f | f | f | f ^ f | f & f | ~f
       | EX f | AX f | EF f | AF f | EG f | AG f
       | E [ f U f ] | A [ f U f ] | ( f ) | PRED | true | false

Temporal operators bind like ``~``. A formula *holds* when it is true at every
initial state. ``check`` returns a witness path for a satisfied existential
formula and a counterexample path for a violated universal one.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import networkx as nx

from supervisor.analysis.ctl_syntax import KEYWORDS, Formula, parse_ctl
from supervisor.automaton import Supervisor
from supervisor.errors import SpecError
from supervisor.ir import RESERVED

if set(KEYWORDS) != RESERVED:  # predicate names are checked against ir.RESERVED
    raise AssertionError("supervisor.ir.RESERVED must be the CTL keywords")


# -- checking -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Step:
    state: int
    action: str | None  # the action taken from this state to the next one


@dataclass(frozen=True)
class CTLResult:
    """Outcome of :func:`check`. ``path`` is a witness (holds) or counterexample (fails).

    ``loop_start`` is the index in ``path`` where an infinite witness (EG/AF) cycles back.
    """

    formula: str
    holds: bool
    satisfying: frozenset[int]
    failing_initial: tuple[int, ...]
    path: tuple[Step, ...] = ()
    loop_start: int | None = None
    path_kind: str = ""

    def text(self, sup: Supervisor) -> str:
        fmt = sup.spec.format_state
        head = f"{self.formula}: {'holds' if self.holds else 'does NOT hold'}"
        head += f" ({len(self.satisfying)} of {sup.n_states} states satisfy it)"
        if self.failing_initial:
            head += "\n  fails at initial state(s): " + ", ".join(
                fmt(s) for s in self.failing_initial[:5])
        if self.path:
            head += f"\n  {self.path_kind}:"
            for i, st in enumerate(self.path):
                mark = "  ↺ loop starts here" if i == self.loop_start else ""
                head += f"\n    {i:>3}. {fmt(st.state)}{mark}"
                if st.action is not None:
                    head += f"\n         --{st.action}-->"
        return head

    def to_dict(self, sup: Supervisor) -> dict[str, object]:
        return {"formula": self.formula, "holds": self.holds,
                "satisfying_states": len(self.satisfying),
                "failing_initial": [sup.spec.true_in(s) for s in self.failing_initial],
                "path_kind": self.path_kind or None,
                "path": [{"state": list(sup.spec.true_in(st.state)), "action": st.action}
                         for st in self.path],
                "loop_start": self.loop_start}


class ModelChecker:
    """Labelling-algorithm CTL checker over one supervisor's closed loop."""

    def __init__(self, sup: Supervisor) -> None:
        self.sup = sup
        self.states = frozenset(sup.states)
        self.succ: dict[int, list[tuple[int, int]]] = {s: [] for s in sup.states}
        self.pred: dict[int, set[int]] = {s: set() for s in sup.states}
        fmt = sup.spec.format_state
        for s, a, t in sup.transitions():
            if t not in self.pred:  # only a tampered file: the semantics needs closure
                raise SpecError(f"not a closed supervisor: {sup.spec.actions[a].name} at "
                                f"{fmt(s)} can end in {fmt(t)}, which it does not list "
                                "(run deds verify)")
            self.succ[s].append((a, t))
            self.pred[t].add(s)
        dead = next((s for s in sup.states if not self.succ[s]), None)
        if dead is not None:
            raise SpecError(f"not a deadlock-free supervisor: no action is allowed at "
                            f"{fmt(dead)} (run deds verify)")
        self._memo: dict[Formula, frozenset[int]] = {}

    def sat(self, f: Formula) -> frozenset[int]:
        """The set of states satisfying ``f``."""
        hit = self._memo.get(f)
        if hit is None:
            hit = frozenset(self._sat(f))
            self._memo[f] = hit
        return hit

    def _sat(self, f: Formula) -> set[int]:
        op, a = f.op, f.args
        spec = self.sup.spec
        if not a:
            if op == "true":
                return set(self.states)
            if op == "false":
                return set()
            bit = spec.bit(op)
            return {s for s in self.states if s & bit}
        if op == "~":
            return set(self.states - self.sat(a[0]))
        if op in ("&", "|", "^", "->", "<->"):
            x, y = self.sat(a[0]), self.sat(a[1])
            if op == "&":
                return set(x & y)
            if op == "|":
                return set(x | y)
            if op == "^":
                return set(x ^ y)
            if op == "->":
                return set((self.states - x) | y)
            return set(self.states - (x ^ y))
        if op == "EX":
            return self._ex(self.sat(a[0]))
        if op == "AX":
            x = self.sat(a[0])
            return {s for s in self.states if all(t in x for _, t in self.succ[s])}
        if op == "EF":
            return self._eu(self.states, self.sat(a[0]))
        if op == "EU":
            return self._eu(self.sat(a[0]), self.sat(a[1]))
        if op == "EG":
            return self._eg(self.sat(a[0]))
        if op == "AF":  # AF f = ~EG ~f
            return set(self.states - self._eg(self.states - self.sat(a[0])))
        if op == "AG":  # AG f = ~EF ~f
            return set(self.states - self._eu(self.states, self.states - self.sat(a[0])))
        if op == "AU":  # A[f U g] = ~(E[~g U (~f & ~g)] | EG ~g)
            x, y = self.sat(a[0]), self.sat(a[1])
            ng = self.states - y
            bad = self._eu(ng, ng - x) | self._eg(ng)
            return set(self.states - bad)
        raise AssertionError(f"unknown CTL operator {op}")

    def _ex(self, x: frozenset[int] | set[int]) -> set[int]:
        return {s for t in x for s in self.pred.get(t, ())}

    def _eu(self, x: frozenset[int] | set[int], y: frozenset[int] | set[int]) -> set[int]:
        out = set(y)
        queue = deque(y)
        while queue:
            t = queue.popleft()
            for s in self.pred[t]:
                if s not in out and s in x:
                    out.add(s)
                    queue.append(s)
        return out

    def _eg(self, x: frozenset[int] | set[int]) -> set[int]:
        """States with an infinite path inside ``x``: backward reach within x of its
        nontrivial SCCs (networkx)."""
        g = nx.DiGraph()
        g.add_nodes_from(x)
        g.add_edges_from((s, t) for s in x for _, t in self.succ[s] if t in x)
        core: set[int] = set()
        for comp in nx.strongly_connected_components(g):
            if len(comp) > 1 or any(g.has_edge(v, v) for v in comp):
                core |= comp
        return self._eu(x, core)

    # -- paths ------------------------------------------------------------------------------
    def path_to(self, start: int, within: frozenset[int] | set[int],
                target: frozenset[int] | set[int]) -> tuple[Step, ...]:
        """Shortest path from ``start`` through ``within`` to ``target`` (BFS)."""
        parent: dict[int, tuple[int, int] | None] = {start: None}
        queue = deque([start])
        while queue:
            s = queue.popleft()
            if s in target:
                return self._unwind(parent, s)
            if s not in within:
                continue
            for a, t in self.succ[s]:
                if t not in parent:
                    parent[t] = (s, a)
                    queue.append(t)
        return ()

    def _unwind(self, parent: dict[int, tuple[int, int] | None], end: int) -> tuple[Step, ...]:
        chain: list[Step] = [Step(end, None)]
        cur = end
        while parent[cur] is not None:
            prev, a = parent[cur]  # type: ignore[misc]
            chain.append(Step(prev, self.sup.spec.actions[a].name))
            cur = prev
        return tuple(reversed(chain))

    def lasso(self, start: int, x: frozenset[int] | set[int]) -> tuple[tuple[Step, ...], int]:
        """An infinite path inside ``x`` from ``start`` as a prefix plus a loop."""
        eg = self._eg(x)
        path: list[Step] = []
        seen: dict[int, int] = {}
        s = start
        while s not in seen:
            seen[s] = len(path)
            nxt = next((a, t) for a, t in self.succ[s] if t in eg)
            path.append(Step(s, self.sup.spec.actions[nxt[0]].name))
            s = nxt[1]
        path.append(Step(s, None))
        return tuple(path), seen[s]

    def check(self, f: Formula) -> CTLResult:
        sat = self.sat(f)
        failing = tuple(s for s in self.sup.initial if s not in sat)
        holds = not failing and bool(self.sup.initial)
        res = CTLResult(str(f), holds, sat, failing)
        inits = self.sup.initial
        if not inits:
            return res
        if holds and f.op in ("EF", "EU", "EX", "EG"):
            s0 = inits[0]
            if f.op == "EF":
                return _with(res, self.path_to(s0, self.states, self.sat(f.args[0])), "witness")
            if f.op == "EU":
                return _with(res, self.path_to(s0, self.sat(f.args[0]), self.sat(f.args[1])),
                             "witness")
            if f.op == "EX":
                target = self.sat(f.args[0])
                a, t = next((a, t) for a, t in self.succ[s0] if t in target)
                return _with(res, (Step(s0, self.sup.spec.actions[a].name), Step(t, None)),
                             "witness")
            path, loop = self.lasso(s0, self.sat(f.args[0]))
            return _with(res, path, "witness", loop)
        if not holds and f.op in ("AG", "AF", "AX", "AU"):
            s0 = failing[0]
            inner = self.sat(f.args[0])
            if f.op == "AG":
                return _with(res, self.path_to(s0, self.states, self.states - inner),
                             "counterexample")
            if f.op == "AX":
                a, t = next((a, t) for a, t in self.succ[s0] if t not in inner)
                return _with(res, (Step(s0, self.sup.spec.actions[a].name), Step(t, None)),
                             "counterexample")
            if f.op == "AF":
                path, loop = self.lasso(s0, self.states - inner)
                return _with(res, path, "counterexample", loop)
            ng = self.states - self.sat(f.args[1])
            bad_end = ng - inner
            p = self.path_to(s0, ng, bad_end) if s0 in self._eu(ng, bad_end) else ()
            if p:
                return _with(res, p, "counterexample")
            path, loop = self.lasso(s0, ng)
            return _with(res, path, "counterexample", loop)
        return res


def _with(res: CTLResult, path: tuple[Step, ...], kind: str,
          loop: int | None = None) -> CTLResult:
    return CTLResult(res.formula, res.holds, res.satisfying, res.failing_initial, path, loop,
                     kind)


def check(sup: Supervisor, formula: str | Formula) -> CTLResult:
    """Model-check ``formula`` on ``sup``: holds at every initial state? With a path."""
    f = parse_ctl(formula, sup.spec.predicate_names) if isinstance(formula, str) else formula
    return ModelChecker(sup).check(f)
