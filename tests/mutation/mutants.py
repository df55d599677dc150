"""Deliberately broken variants of the core, applied by monkeypatching (no file is edited).

Each mutant is a function that patches the imported modules in place; the pytest
plugin (:mod:`tests.mutation.plugin`) applies the one named by ``DEDS_MUTANT`` before
the test modules are imported. The patches target the current explicit engine's
internals; if the engine is refactored, a mutant whose target vanished raises
``AttributeError`` at configure time instead of silently testing nothing.
"""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Callable
from typing import Any

import numpy as np

MUTANTS: dict[str, tuple[str, Callable[[], None]]] = {}


def mutant(name: str, what: str) -> Callable[[Callable[[], None]], Callable[[], None]]:
    def register(fn: Callable[[], None]) -> Callable[[], None]:
        MUTANTS[name] = (what, fn)
        return fn
    return register


def _wrap(owner: Any, attr: str, make: Callable[[Any], Any]) -> None:
    original = getattr(owner, attr)  # AttributeError when the target is gone
    setattr(owner, attr, make(original))


# -- engine ---------------------------------------------------------------------------------
@mutant("no-transient-check", "engine ignores unsafe transients (during)")
def _no_transient() -> None:
    from supervisor.engine.explicit import _Run

    def make(orig: Any) -> Any:
        def _action(self: Any, i: int) -> Any:
            self.unsafe_domain = np.zeros_like(self.unsafe_domain)
            return orig(self, i)
        return _action
    _wrap(_Run, "_action", make)


@mutant("symbolic-no-transient-check",
        "symbolic engine ignores unsafe transients (during): every transient is safe")
def _symbolic_no_transient() -> None:
    from supervisor.engine.symbolic import Synthesis

    _wrap(Synthesis, "transients_ok",
          lambda orig: lambda self, frame, mask, during: self.m.true)


@mutant("symbolic-no-deadlock-removal", "the symbolic fixpoint never removes deadlocked states")
def _symbolic_no_deadlock() -> None:
    from supervisor.engine.symbolic import Synthesis

    _wrap(Synthesis, "safe_set", lambda orig: lambda self, x, rounds: x)


@mutant("no-frame-rule", "every predicate may change (modifies = all), engine and outcomes")
def _no_frame() -> None:
    from supervisor.ir import Spec

    Spec.modifies_mask = lambda self, action: (1 << self.n) - 1  # type: ignore[method-assign]


@mutant("frame-in-engine-only-empty", "engine treats every frame as empty (nothing changes)")
def _empty_frame() -> None:
    from supervisor.engine.explicit import _Run

    def make(orig: Any) -> Any:
        def _action(self: Any, i: int) -> Any:
            object.__setattr__(self.spec, "modifies_mask", lambda a: 0)  # shadow the method
            try:
                return orig(self, i)
            finally:
                object.__delattr__(self.spec, "modifies_mask")
        return _action
    _wrap(_Run, "_action", make)


@mutant("no-deadlock-removal", "the fixpoint never removes deadlocked states")
def _no_deadlock() -> None:
    from supervisor.engine.explicit import _Run

    _wrap(_Run, "safe_set", lambda orig: lambda self, x, rank, kind, round_: (x, round_))


@mutant("all-instead-of-any", "a state survives only if *every* candidate action is allowed")
def _all_any() -> None:
    from supervisor.engine.explicit import _Run

    def safe_set(self: Any, x: Any, rank: Any, kind: Any, round_: int) -> Any:
        while True:
            has = np.ones(self.size, dtype=np.bool_)
            for act in self.actions:
                has &= self.allowed_in(act, x) | ~act.candidate
            keep = x & has
            gone = x & ~keep
            if not gone.any():
                return x, round_
            round_ += 1
            rank[gone] = round_
            kind[gone] = 0
            x = keep
    _wrap(_Run, "safe_set", lambda orig: safe_set)


@mutant("no-reachability", "supervisor states = the whole safe set, not the reachable part")
def _no_reach() -> None:
    from supervisor.engine.explicit import _Run

    _wrap(_Run, "_extract",
          lambda orig: lambda self, x, reach, *rest: orig(self, x, x.copy(), *rest))


@mutant("ignore-pre", "engine ignores action preconditions")
def _ignore_pre() -> None:
    from supervisor.engine.explicit import _Run
    from supervisor.ir import TRUE

    def make(orig: Any) -> Any:
        def _action(self: Any, i: int) -> Any:
            real = self.spec
            acts = tuple(dataclasses.replace(a, pre=TRUE) for a in real.actions)
            self.spec = dataclasses.replace(real, actions=acts)
            try:
                return orig(self, i)
            finally:
                self.spec = real
        return _action
    _wrap(_Run, "_action", make)


@mutant("ignore-marked", "engine ignores the marked (nonblocking) requirement")
def _ignore_marked() -> None:
    from supervisor.engine.explicit import _Run

    _wrap(_Run, "coreachable", lambda orig: lambda self, x, target: x)


@mutant("wrong-successors", "S(s, a) loses its largest outcome when there are several")
def _wrong_succ() -> None:
    from supervisor.automaton import Outcomes

    def make(orig: Any) -> Any:
        def _compute(self: Any, *args: Any) -> Any:
            out = orig(self, *args)
            return out[:-1] if len(out) > 1 else out
        return _compute
    _wrap(Outcomes, "_compute", make)


@mutant("xor-as-or", "the numpy evaluator computes xor as or")
def _xor_or() -> None:
    from sympy.logic.boolalg import Xor

    from supervisor.logic.valuations import Valuations

    def make(orig: Any) -> Any:
        def _eval(self: Any, expr: Any) -> Any:
            if isinstance(expr, Xor):
                return np.logical_or.reduce([self._eval(a) for a in expr.args])
            return orig(self, expr)
        return _eval
    _wrap(Valuations, "_eval", make)


# -- syntax ---------------------------------------------------------------------------------
@mutant("printer-drops-parens", "to_text never writes parentheses")
def _no_parens() -> None:
    from supervisor.spec import syntax

    _wrap(syntax, "_wrap", lambda orig: lambda part, minimum: part[0])


@mutant("implies-left-assoc", "the parser reads a -> b -> c as (a -> b) -> c")
def _implies_left() -> None:
    from sympy.logic.boolalg import Implies

    from supervisor.spec.syntax import _Parser

    def implies(self: Any) -> Any:
        left = self.or_()
        while self.at("->"):
            self.take()
            left = Implies(left, self.or_())
        return left
    _wrap(_Parser, "implies", lambda orig: implies)


# -- serialisation and drawing --------------------------------------------------------------
@mutant("dump-drops-modifies", "dump_spec forgets the modifies lists")
def _dump_modifies() -> None:
    import supervisor
    from supervisor.spec import loader

    def make(orig: Any) -> Any:
        def dump_spec(spec: Any) -> str:
            return "\n".join(line for line in orig(spec).split("\n")
                             if not line.startswith("modifies ="))
        return dump_spec
    _wrap(loader, "dump_spec", make)
    supervisor.dump_spec = loader.dump_spec


@mutant("json-drops-removed", "supervisor JSON omits the last removed state")
def _json_removed() -> None:
    from supervisor.export import serialize

    def make(orig: Any) -> Any:
        def to_dict(sup: Any) -> Any:
            data = orig(sup)
            data["removed"] = data["removed"][:-1]
            return data
        return to_dict
    _wrap(serialize, "supervisor_to_dict", make)


@mutant("dot-nondeterministic", "DOT edge lines come out in random order")
def _dot_shuffle() -> None:
    from supervisor.export import dot

    def make(orig: Any) -> Any:
        def supervisor_dot(sup: Any, **kw: Any) -> str:
            lines = orig(sup, **kw).split("\n")
            idx = [i for i, line in enumerate(lines)
                   if " -> " in line and not line.lstrip().startswith("init")]
            moved = [lines[i] for i in idx]
            random.shuffle(moved)
            for i, line in zip(idx, moved, strict=True):
                lines[i] = line
            return "\n".join(lines)
        return supervisor_dot
    _wrap(dot, "supervisor_dot", make)


@mutant("dot-drops-action", "a merged DOT edge label loses its last action")
def _dot_drop() -> None:
    from supervisor.export import dot

    _wrap(dot, "edge_label", lambda orig: lambda names, max_listed: orig(
        names[:-1] if len(names) > 1 else names, max_listed))


# -- CTL ------------------------------------------------------------------------------------
@mutant("ctl-au-no-eg", "A[f U g] forgets the paths on which g never holds")
def _ctl_au() -> None:
    from supervisor.analysis.ctl import ModelChecker

    def make(orig: Any) -> Any:
        def _sat(self: Any, f: Any) -> Any:
            if f.op == "AU":
                x, y = self.sat(f.args[0]), self.sat(f.args[1])
                ng = self.states - y
                return set(self.states - self._eu(ng, ng - x))
            return orig(self, f)
        return _sat
    _wrap(ModelChecker, "_sat", make)


@mutant("ctl-eg-no-self-loops", "EG ignores self-loops (only SCCs of size > 1 count)")
def _ctl_eg() -> None:
    import networkx as nx

    from supervisor.analysis.ctl import ModelChecker

    def _eg(self: Any, x: Any) -> set[int]:
        g = nx.DiGraph()
        g.add_nodes_from(x)
        g.add_edges_from((s, t) for s in x for _, t in self.succ[s] if t in x)
        core: set[int] = set()
        for comp in nx.strongly_connected_components(g):
            if len(comp) > 1:
                core |= comp
        out: set[int] = self._eu(x, core)
        return out
    _wrap(ModelChecker, "_eg", lambda orig: _eg)


# -- loader ---------------------------------------------------------------------------------
@mutant("loader-leaks-typeerror", "a wrong value type escapes as TypeError, not SpecError")
def _loader_type() -> None:
    from supervisor.spec import loader, sections, source
    from supervisor.spec.controlbasis import schema

    def make(orig: Any) -> Any:
        def string(ctx: Any, key: str, value: object) -> str:
            if not isinstance(value, str):
                raise TypeError(f"{key}: not a string")
            return str(orig(ctx, key, value))
        return string
    # the readers import ``string`` by name: each module's binding is replaced
    for module in (source, loader, sections, schema):
        _wrap(module, "string", make)


@mutant("parser-hangs", "the tokenizer loops forever on '=>' instead of rejecting it")
def _parser_hang() -> None:
    from supervisor.spec import syntax

    def make(orig: Any) -> Any:
        def tokenize(text: str) -> Any:
            while "=>" in text:
                pass
            return orig(text)
        return tokenize
    _wrap(syntax, "tokenize", make)


def apply(name: str) -> None:
    """Apply the mutant called ``name``."""
    MUTANTS[name][1]()
