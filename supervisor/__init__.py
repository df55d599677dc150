"""deds-supervisor: boolean specs compiled into verified nondeterministic supervisors.

Three lines::

    from supervisor import load_spec, compile_spec, verify
    sup = compile_spec(load_spec("specs/quadruped_small.toml"))
    assert verify(sup).ok
"""

from __future__ import annotations

from supervisor.automaton import Removal, Supervisor
from supervisor.engine import Engine, get_engine
from supervisor.errors import (
    DedsError,
    EngineLimitError,
    OutputError,
    SpecError,
    SpecFileError,
    SpecSyntaxError,
)
from supervisor.ir import Action, Binding, Constraint, Predicate, Spec
from supervisor.spec.loader import dump_spec, load_spec, loads_spec
from supervisor.spec.syntax import parse_expr, to_text

__version__ = "0.1.0"


def compile_spec(spec: Spec, engine: str | Engine = "explicit") -> Supervisor:
    """Synthesise the maximally permissive supervisor of ``spec``."""
    eng = get_engine(engine) if isinstance(engine, str) else engine
    return eng.synthesize(spec)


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
]
