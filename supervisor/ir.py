"""Core intermediate representation: immutable predicates, constraints, actions and specs.

A *state* is a valuation of the spec's predicates, encoded as an ``int`` bitmask:
bit ``i`` is the value of ``spec.predicates[i]``. The order of predicates is the
order of declaration and never changes, so encodings are stable across runs.
"""

from __future__ import annotations

import functools
import unicodedata
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import sympy
from sympy.logic.boolalg import Boolean

from supervisor.errors import SpecError, UnknownStateError, did_you_mean

if TYPE_CHECKING:
    from supervisor.errors import Location

#: the operators of the CTL language (``deds check``): a predicate named so could not be
#: named in a formula
CTL_OPERATORS = ("EX", "AX", "EF", "AF", "EG", "AG", "E", "A", "U")
#: names no predicate may have: the constants of the expression language and the CTL operators
RESERVED = frozenset({"true", "false", *CTL_OPERATORS})
TRUE: Boolean = sympy.true
FALSE: Boolean = sympy.false


@functools.lru_cache(maxsize=1 << 16)
def symbols_of(expr: Boolean) -> frozenset[str]:
    """Names of the predicates an expression mentions (memoised: sympy recomputes
    ``free_symbols`` on every call, and a control basis derives thousands of actions from
    a few hundred distinct formulas)."""
    return frozenset(s.name for s in expr.free_symbols)


@dataclass(frozen=True)
class Binding:
    """One controller bound to input and output resources, e.g. ``Φ1[0|012]``.

    Produced by the control-basis layer; explicit actions have none.
    """

    controller: str
    symbol: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.controller or not self.inputs or not self.outputs:
            raise SpecError(f"binding {self!r} needs a controller, inputs and outputs")


@dataclass(frozen=True)
class Predicate:
    """A boolean atom of the DEDS state.

    ``controller``/``inputs`` record, for predicates generated from a control basis,
    which controller's convergence on which input binding the predicate stands for.
    """

    name: str
    doc: str = ""
    controller: str | None = None
    inputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not is_identifier(self.name):
            raise SpecError(
                f"predicate name {self.name!r} is not an identifier "
                "(ASCII letters, digits and '_', starting with a letter or '_')"
            )
        if self.name in ("true", "false"):
            raise SpecError(f"predicate name {self.name!r} is reserved: 'true' and 'false' "
                            "are the boolean constants of the expression language")
        if self.name in RESERVED:
            raise SpecError(f"predicate name {self.name!r} is reserved: it is a CTL operator "
                            f"({' '.join(CTL_OPERATORS)}), so no CTL formula could name it")


@dataclass(frozen=True)
class Constraint:
    """A named boolean formula of the domain or the safety specification."""

    expr: Boolean
    label: str
    doc: str = ""
    location: Location | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Action:
    """A (composite) controller activation as the DEDS sees it.

    ``modifies`` is the full frame: the explicitly declared predicates plus every
    predicate named in ``during`` or ``effect``. Everything else keeps its value.
    """

    name: str
    doc: str = ""
    pre: Boolean = TRUE
    during: Boolean = TRUE
    effect: Boolean = TRUE
    modifies: frozenset[str] = frozenset()
    alias: str | None = None
    bindings: tuple[Binding, ...] = ()
    location: Location | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not self.name:
            raise SpecError("an action needs a non-empty name")
        for what, text in (("name", self.name), ("alias", self.alias or "")):
            if text.isprintable():  # no character of category C (nor a line break)
                continue
            for k, c in enumerate(text):
                if unicodedata.category(c) in ("Cc", "Cf"):
                    raise SpecError(
                        f"action {what} {text!r} contains the control character "
                        f"U+{ord(c):04X} at position {k} (names are printed in DOT, JSON and "
                        "logs; use visible characters)"
                    )
        full = frozenset(self.modifies) | symbols_of(self.during) | symbols_of(self.effect)
        object.__setattr__(self, "modifies", full)

    @property
    def names(self) -> tuple[str, ...]:
        """Every name this action answers to."""
        return (self.name,) if self.alias is None else (self.name, self.alias)


@dataclass(frozen=True)
class Spec:
    """A complete DEDS specification: the input of every synthesis engine."""

    name: str
    predicates: tuple[Predicate, ...]
    actions: tuple[Action, ...]
    domain: tuple[Constraint, ...] = ()
    safety: tuple[Constraint, ...] = ()
    initial: Boolean | None = None
    marked: Boolean | None = None
    doc: str = ""
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        names = [p.name for p in self.predicates]
        seen: set[str] = set()
        for n in names:
            if n in seen:
                raise SpecError(f"predicate {n!r} is declared twice")
            seen.add(n)
        if not names:
            raise SpecError("a spec needs at least one predicate")
        known = frozenset(names)
        action_names: set[str] = set()
        for a in self.actions:
            for n in a.names:
                if n in action_names:
                    raise SpecError(f"action name {n!r} is used twice")
                action_names.add(n)
            for what, expr in (("pre", a.pre), ("during", a.during), ("effect", a.effect)):
                _check_names(expr, known, f"action {a.name!r} {what}")
            if not a.modifies <= known:
                for m in sorted(a.modifies - known):
                    raise SpecError(
                        f"action {a.name!r} modifies unknown predicate {m!r}"
                        + did_you_mean(m, names)
                    )
        for c in (*self.domain, *self.safety):
            _check_names(c.expr, known, f"constraint {c.label!r}")
        if self.initial is not None:
            _check_names(self.initial, known, "initial")
        if self.marked is not None:
            _check_names(self.marked, known, "marked")

    # -- predicates and the state encoding -------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.predicates)

    @cached_property
    def predicate_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.predicates)

    @cached_property
    def _bit_of(self) -> dict[str, int]:
        return {p.name: 1 << i for i, p in enumerate(self.predicates)}

    def bit(self, name: str) -> int:
        """The bitmask of one predicate."""
        try:
            return self._bit_of[name]
        except KeyError:
            raise UnknownStateError(
                f"unknown predicate {name!r}" + did_you_mean(name, self.predicate_names)
            ) from None

    def mask(self, names: Iterable[str]) -> int:
        out = 0
        for n in names:
            out |= self.bit(n)
        return out

    def true_in(self, state: int) -> tuple[str, ...]:
        """Names of the predicates true in ``state``, in declaration order."""
        return tuple(p.name for i, p in enumerate(self.predicates) if state >> i & 1)

    def format_state(self, state: int) -> str:
        """A state printed as the set of its true predicates, e.g. ``{p1, p5}``."""
        return "{" + ", ".join(self.true_in(state)) + "}"

    def parse_state(self, text: str) -> int:
        """Parse ``"p1 p5"``, ``"p1,p5"``, ``"{p1, p5}"`` or ``"{}"`` into a state."""
        cleaned = text.strip()
        if cleaned.startswith("{") and cleaned.endswith("}"):
            cleaned = cleaned[1:-1]
        tokens = [t for t in cleaned.replace(",", " ").split() if t]
        return self.mask(tokens)

    def valuation(self, state: int) -> dict[str, bool]:
        return {p.name: bool(state >> i & 1) for i, p in enumerate(self.predicates)}

    # -- actions ---------------------------------------------------------------------------
    @cached_property
    def _squeezed_names(self) -> tuple[tuple[str, ...], ...]:
        """Every action's names and aliases without whitespace (the lookups' keys)."""
        return tuple(tuple("".join(n.split()) for n in a.names) for a in self.actions)

    @cached_property
    def _variants_of(self) -> dict[str, tuple[int, ...]]:
        """Squeezed name -> indices of the actions called that or ``that@…``, in order."""
        table: dict[str, list[int]] = {}
        for i, names in enumerate(self._squeezed_names):
            keys = set()
            for m in names:
                keys.add(m)
                keys.update(m[:k] for k, ch in enumerate(m) if ch == "@")
            for key in keys:
                table.setdefault(key, []).append(i)
        return {k: tuple(v) for k, v in table.items()}

    def action_index(self, name: str) -> int:
        """Index of an action by its name or alias (whitespace-insensitive)."""
        wanted = "".join(name.split())
        for i, names in enumerate(self._squeezed_names):
            if wanted in names:
                return i
        every = [n for a in self.actions for n in a.names]
        raise UnknownStateError(f"unknown action {name!r}" + did_you_mean(name, every))

    def action_variants(self, name: str) -> tuple[int, ...]:
        """Indices of the action called ``name`` and of its start-condition variants
        (``NAME @ p4``, ``NAME @ ~p4`` from the control-basis layer), whitespace-insensitive."""
        out = self._variants_of.get("".join(name.split()), ())
        if not out:
            every = [n for a in self.actions for n in a.names]
            raise UnknownStateError(f"unknown action {name!r}" + did_you_mean(name, every))
        return out

    def modifies_mask(self, action: Action) -> int:
        return self.mask(sorted(action.modifies))

    def iter_states(self) -> Iterator[int]:
        return iter(range(1 << self.n))


def _check_names(expr: Boolean, known: frozenset[str], where: str) -> None:
    names = symbols_of(expr)
    if names <= known:
        return
    for s in sorted(names):
        if s not in known:
            raise SpecError(
                f"{where} names unknown predicate {s!r}" + did_you_mean(s, sorted(known))
            )


def is_identifier(name: str) -> bool:
    return bool(name) and (name[0].isalpha() or name[0] == "_") and all(
        c.isalnum() or c == "_" for c in name
    ) and name.isascii()
