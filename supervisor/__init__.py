"""deds-supervisor: boolean specs compiled into verified nondeterministic supervisors.

Three lines::

    from supervisor import load_spec, compile_spec, verify
    sup = compile_spec(load_spec("specs/quadruped_small.toml"))
    assert verify(sup).ok

The package is the pipeline: :mod:`supervisor.spec` (spec text → :mod:`supervisor.ir`),
:mod:`supervisor.logic` (valuations, satisfiability), :mod:`supervisor.engine` (synthesis →
:class:`~supervisor.automaton.Supervisor`), :mod:`supervisor.analysis` (verify, explain,
CTL), :mod:`supervisor.export` (JSON, DOT, rendering), :mod:`supervisor.learning` (the gate
and learners over any DEDS environment), :mod:`supervisor.testing` (hypothesis strategies)
and :mod:`supervisor.cli`. Nothing here imports the robot (:mod:`sim`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from supervisor._version import __version__
from supervisor.errors import (
    DedsError,
    EngineLimitError,
    OutputError,
    SpecError,
    SpecFileError,
    SpecSyntaxError,
)

if TYPE_CHECKING:  # imported on first use (below), so the CLI starts without sympy
    from supervisor.analysis.verify import VerifyReport
    from supervisor.automaton import Removal, Supervisor
    from supervisor.engine import Engine, get_engine
    from supervisor.ir import Action, Binding, Constraint, Predicate, Spec
    from supervisor.spec.loader import dump_spec, load_spec, loads_spec
    from supervisor.spec.syntax import parse_expr, to_text

_LAZY: dict[str, str] = {
    "Removal": "supervisor.automaton", "Supervisor": "supervisor.automaton",
    "Engine": "supervisor.engine", "get_engine": "supervisor.engine",
    "Action": "supervisor.ir", "Binding": "supervisor.ir", "Constraint": "supervisor.ir",
    "Predicate": "supervisor.ir", "Spec": "supervisor.ir",
    "dump_spec": "supervisor.spec.loader", "load_spec": "supervisor.spec.loader",
    "loads_spec": "supervisor.spec.loader",
    "parse_expr": "supervisor.spec.syntax", "to_text": "supervisor.spec.syntax",
}


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'supervisor' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def compile_spec(spec: Spec, engine: str | Engine = "explicit", *,
                 validate: bool = True) -> Supervisor:
    """Synthesise the maximally permissive supervisor of ``spec``.

    A spec built in Python is checked first as :func:`load_spec` checks a file (some legal
    state, no action whose ``during`` or ``effect`` contradicts the domain);
    ``validate=False`` skips that for a spec known to be valid."""
    from supervisor.engine import get_engine
    from supervisor.spec.validate import validate_spec

    if validate:
        validate_spec(spec)
    eng = get_engine(engine) if isinstance(engine, str) else engine
    return eng.synthesize(spec)


def verify(sup: Supervisor) -> VerifyReport:
    """Check ``sup`` against its spec's definitions, independently of the engine that built it
    (see :func:`supervisor.analysis.verify.verify`)."""
    from supervisor.analysis.verify import verify as _verify

    return _verify(sup)


__all__ = [
    "Action",
    "Binding",
    "Constraint",
    "DedsError",
    "Engine",
    "EngineLimitError",
    "OutputError",
    "Predicate",
    "Removal",
    "Spec",
    "SpecError",
    "SpecFileError",
    "SpecSyntaxError",
    "Supervisor",
    "__version__",
    "compile_spec",
    "dump_spec",
    "get_engine",
    "load_spec",
    "loads_spec",
    "parse_expr",
    "to_text",
    "verify",
]
