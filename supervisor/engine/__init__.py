"""Synthesis engines: a spec in, a :class:`~supervisor.automaton.Supervisor` out.

Every engine implements the same fixpoint semantics (see docs/semantics.md): the
explicit engine enumerates valuations with numpy, the symbolic engine works on BDDs
(docs/engines.md). Importing this package loads neither.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from supervisor.errors import SpecError, did_you_mean

if TYPE_CHECKING:
    from supervisor.automaton import Supervisor
    from supervisor.ir import Spec


@runtime_checkable
class Engine(Protocol):
    """What a synthesis engine provides."""

    name: str
    max_predicates: int

    def synthesize(self, spec: Spec) -> Supervisor:
        """The maximally permissive safe (nonblocking when marked) supervisor of ``spec``."""
        ...


#: the registered engines, in the order ``deds check`` lists them
ENGINE_NAMES = ("explicit", "symbolic")

#: each engine's predicate limit (its class's ``max_predicates``), here so that ``deds
#: check`` can report them without importing the engines (and numpy with them)
ENGINE_LIMITS: dict[str, int] = {"explicit": 24, "symbolic": 100_000}


def _engines() -> dict[str, type[Engine]]:
    from supervisor.engine.explicit import ExplicitEngine
    from supervisor.engine.symbolic import SymbolicEngine  # imports dd only when it synthesises

    return {"explicit": ExplicitEngine, "symbolic": SymbolicEngine}


def engines_for(spec: Spec) -> list[tuple[str, bool, str]]:
    """For each engine: whether it can compile ``spec``, and why not (its predicate limit,
    or a missing extra)."""
    import importlib.util

    out = []
    for name in ENGINE_NAMES:
        limit = ENGINE_LIMITS[name]
        if name == "symbolic" and importlib.util.find_spec("dd") is None:
            out.append((name, False, "needs the 'symbolic' extra: pip install "
                                     "'deds-supervisor[symbolic]'"))
        elif spec.n > limit:
            out.append((name, False, f"{spec.n} predicates, past its limit of {limit}"))
        else:
            out.append((name, True, f"up to {limit:,} predicates"))
    return out


def default_memory_budget() -> int | None:
    """Half of this machine's physical memory in bytes (``None`` where it cannot be read):
    the budget ``deds`` gives the symbolic engine's BDDs unless told otherwise."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None
    return pages * size // 2 if pages > 0 and size > 0 else None


def format_bytes(n: int) -> str:
    """``n`` bytes for a message: ``1.5 GiB``, ``500.0 MiB``, ``900 bytes``."""
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} bytes"


def is_out_of_memory(exc: BaseException) -> bool:
    """Whether ``exc`` is ``dd.cudd`` reporting that CUDD returned no node: an allocation
    past the manager's memory budget (or the machine's memory)."""
    return isinstance(exc, ValueError) and "NULL" in str(exc) and "DdNode" in str(exc)


def get_engine(name: str = "explicit") -> Engine:
    """The engine registered under ``name``."""
    engines = _engines()
    if name not in engines:
        raise SpecError(f"unknown engine {name!r}" + did_you_mean(name, list(engines))
                        + f"; available: {', '.join(engines)}")
    return engines[name]()


__all__ = ["ENGINE_LIMITS", "ENGINE_NAMES", "Engine", "default_memory_budget", "engines_for",
           "format_bytes", "get_engine", "is_out_of_memory"]
