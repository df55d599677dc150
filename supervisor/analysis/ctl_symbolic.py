"""CTL over a symbolic supervisor: the fixpoint characterisations, computed on BDDs.

Same language and closed loop as :mod:`supervisor.analysis.ctl` (states of the supervisor,
s → t when some allowed action at s can end in t), but sets of states are BDDs:

* ``EX y`` = pre-image of y; ``AX y`` = ¬EX ¬y (the loop is deadlock-free)
* ``E[x U y]`` = μZ. y ∨ (x ∧ EX Z);  ``EG x`` = νZ. x ∧ EX Z
* ``AF``, ``AG``, ``A[x U y]`` by their duals, as in :mod:`supervisor.analysis.ctl`.

Witnesses and counterexamples for ``EF``/``E[U]``/``AG`` are shortest paths built from
the backward layers of the fixpoint: one concrete state is picked per layer.
"""

from __future__ import annotations

from dataclasses import dataclass

from supervisor.analysis.ctl import Step
from supervisor.analysis.ctl_syntax import Formula, parse_ctl
from supervisor.engine.bdd import Node, ProgressFn
from supervisor.engine.symbolic_supervisor import SymbolicSupervisor


@dataclass(frozen=True)
class SymbolicCTLResult:
    """Outcome of :func:`check_symbolic`: counts instead of state sets, and a path."""

    formula: str
    holds: bool
    satisfying_count: int
    failing_initial: tuple[int, ...]
    path: tuple[Step, ...] = ()
    loop_start: int | None = None
    path_kind: str = ""

    def text(self, sup: SymbolicSupervisor) -> str:
        fmt = sup.spec.format_state
        head = f"{self.formula}: {'holds' if self.holds else 'does NOT hold'}"
        head += f" ({self.satisfying_count:,} of {sup.n_states:,} states satisfy it)"
        if self.failing_initial:
            head += "\n  fails at initial state(s): " + ", ".join(
                fmt(s) for s in self.failing_initial[:5])
        if self.path:
            head += f"\n  {self.path_kind}:"
            for i, st in enumerate(self.path):
                head += f"\n    {i:>3}. {fmt(st.state)}"
                if st.action is not None:
                    head += f"\n         --{st.action}-->"
        return head

    def to_dict(self, sup: SymbolicSupervisor) -> dict[str, object]:
        return {"formula": self.formula, "holds": self.holds,
                "satisfying_states": self.satisfying_count,
                "failing_initial": [sup.spec.true_in(s) for s in self.failing_initial],
                "path_kind": self.path_kind or None,
                "path": [{"state": list(sup.spec.true_in(st.state)), "action": st.action}
                         for st in self.path],
                "loop_start": self.loop_start}


class SymbolicModelChecker:
    """Fixpoint CTL checker over one symbolic supervisor's closed loop."""

    def __init__(self, sup: SymbolicSupervisor,
                 progress: ProgressFn | None = None) -> None:
        """``progress(stage, done, 0)`` hears each pre-image computed (the fixpoints' steps)."""
        self.sup = sup
        self.m = sup.manager
        self.states = sup.states_bdd
        self._memo: dict[Formula, Node] = {}
        self.progress = progress
        self._stage = ""
        self._images = 0

    def sat(self, f: Formula) -> Node:
        """The supervised states satisfying ``f`` (a BDD)."""
        hit = self._memo.get(f)
        if hit is None:
            hit = self._memo[f] = self._sat(f) & self.states
        return hit

    def _sat(self, f: Formula) -> Node:
        op, a = f.op, f.args
        m, top = self.m, self.states
        if not a:
            if op == "true":
                return top
            if op == "false":
                return m.false
            return m.bdd.var(op)
        if op == "~":
            return top & ~self.sat(a[0])
        if op in ("&", "|", "^", "->", "<->"):
            x, y = self.sat(a[0]), self.sat(a[1])
            if op == "&":
                return x & y
            if op == "|":
                return x | y
            if op == "^":
                return m.bdd.apply("xor", x, y)
            if op == "->":
                return (top & ~x) | y
            return top & ~m.bdd.apply("xor", x, y)
        if op == "EX":
            return self.ex(self.sat(a[0]))
        if op == "AX":
            return top & ~self.ex(top & ~self.sat(a[0]))
        if op == "EF":
            return self.eu(top, self.sat(a[0]))
        if op == "EU":
            return self.eu(self.sat(a[0]), self.sat(a[1]))
        if op == "EG":
            return self.eg(self.sat(a[0]))
        if op == "AF":
            return top & ~self.eg(top & ~self.sat(a[0]))
        if op == "AG":
            return top & ~self.eu(top, top & ~self.sat(a[0]))
        if op == "AU":
            x, y = self.sat(a[0]), self.sat(a[1])
            ng = top & ~y
            return top & ~(self.eu(ng, ng & ~x) | self.eg(ng))
        raise AssertionError(f"unknown CTL operator {op}")

    def ex(self, y: Node) -> Node:
        if self.progress is not None:
            self._images += 1
            self.progress(self._stage, self._images, 0)
        return self.sup.pre_image(y) & self.states

    def eu_layers(self, x: Node, y: Node) -> list[Node]:
        """Backward layers of μZ. y ∨ (x ∧ EX Z): layer k = states k steps from y."""
        layers = [y]
        reach = y
        while True:
            new = x & self.ex(reach) & ~reach
            if new == self.m.false:
                return layers
            layers.append(new)
            reach |= new

    def eu(self, x: Node, y: Node) -> Node:
        out = self.m.false
        for layer in self.eu_layers(x, y):
            out |= layer
        return out

    def eg(self, x: Node) -> Node:
        z = x
        while True:
            new = x & self.ex(z)
            if new == z:
                return z
            z = new

    # -- paths ------------------------------------------------------------------------------
    def path_to(self, start: int, within: Node, target: Node) -> tuple[Step, ...]:
        """A shortest path from ``start`` through ``within`` to ``target``."""
        m, sup = self.m, self.sup
        layers = self.eu_layers(within, target)
        k = next((i for i, layer in enumerate(layers) if m.holds(layer, start)), None)
        if k is None:
            return ()
        path: list[Step] = []
        s = start
        for i in range(k, 0, -1):
            step = self._step(s, layers[i - 1])
            if step is None:  # pragma: no cover - the layers guarantee a successor
                break
            path.append(Step(s, sup.spec.actions[step[0]].name))
            s = step[1]
        path.append(Step(s, None))
        return tuple(path)

    def _step(self, s: int, target: Node) -> tuple[int, int] | None:
        """An allowed action at ``s`` and one of its outcomes in ``target``: group first
        (one BDD test per group), then the group's actions."""
        m, sup, spec = self.m, self.sup, self.sup.spec
        for g, ok in sup.groups:
            if not m.holds(ok, s):
                continue
            keep = [n for n in m.order if not spec.bit(n) & g.mask]
            hits = g.outcome & target & m.cube(s, keep)
            if hits == m.false:
                continue
            for part in g.actions:
                if m.holds(sup.allowed_bdd(part.index), s):
                    return part.index, m.first_states(hits, 1)[0]
        return None

    def check(self, f: Formula) -> SymbolicCTLResult:
        self._stage, self._images = f"checking {f} (pre-images)", 0
        with self.m.budget(f"model-checking {f}"):
            return self._check(f)

    def _check(self, f: Formula) -> SymbolicCTLResult:
        m, sup = self.m, self.sup
        sat = self.sat(f)
        failing_bdd = sup.initial_bdd & ~sat
        failing = tuple(m.first_states(failing_bdd, 5))
        holds = failing_bdd == m.false and sup.initial_bdd != m.false
        res = SymbolicCTLResult(str(f), holds, m.count(sat), failing)
        if sup.initial_bdd == m.false:
            return res
        path: tuple[Step, ...] = ()
        kind = ""
        if holds and f.op in ("EF", "EU"):
            s0 = m.first_states(sup.initial_bdd & sat, 1)[0]
            within = self.states if f.op == "EF" else self.sat(f.args[0])
            path, kind = self.path_to(s0, within, self.sat(f.args[-1])), "witness"
        elif not holds and f.op == "AG":
            s0 = failing[0]
            path = self.path_to(s0, self.states, self.states & ~self.sat(f.args[0]))
            kind = "counterexample"
        if path:
            return SymbolicCTLResult(res.formula, holds, res.satisfying_count, failing, path,
                                     None, kind)
        return res


def check_symbolic(sup: SymbolicSupervisor, formula: str | Formula) -> SymbolicCTLResult:
    """Model-check ``formula`` on a symbolic supervisor: holds at every initial state?"""
    f = parse_ctl(formula, sup.spec.predicate_names) if isinstance(formula, str) else formula
    return SymbolicModelChecker(sup).check(f)


__all__ = ["SymbolicCTLResult", "SymbolicModelChecker", "check_symbolic"]
