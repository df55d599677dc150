"""Synthesis engines: a spec in, a :class:`~supervisor.automaton.Supervisor` out.

Every engine implements the same fixpoint semantics (see docs/semantics.md); the
explicit engine enumerates valuations with numpy, a symbolic (BDD) engine can be
registered beside it without changing any caller.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from supervisor.automaton import Supervisor
from supervisor.errors import SpecError, did_you_mean
from supervisor.ir import Spec


@runtime_checkable
class Engine(Protocol):
    """What a synthesis engine provides."""

    name: str
    max_predicates: int

    def synthesize(self, spec: Spec) -> Supervisor:
        """The maximally permissive safe (nonblocking when marked) supervisor of ``spec``."""
        ...


def get_engine(name: str = "explicit") -> Engine:
    """The engine registered under ``name``."""
    from supervisor.engine.explicit import ExplicitEngine
    from supervisor.engine.symbolic import SymbolicEngine  # imports dd only when it synthesises

    engines: dict[str, type[Engine]] = {"explicit": ExplicitEngine, "symbolic": SymbolicEngine}
    if name not in engines:
        raise SpecError(f"unknown engine {name!r}" + did_you_mean(name, list(engines))
                        + f"; available: {', '.join(engines)}")
    return engines[name]()


__all__ = ["Engine", "get_engine"]
