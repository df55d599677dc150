"""The parsed control basis: resources, controllers with their bindings, primitives, and the
TOML keys of the layer (documented in docs/control-basis.md).
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from sympy.logic.boolalg import Boolean

from supervisor.errors import SpecError, did_you_mean
from supervisor.ir import Binding, Predicate

TOP_LEVEL_KEYS = ("resources", "resource_symbols", "controllers", "composition")


CONTROLLER_KEYS = ("symbol", "ascii", "doc", "inputs", "outputs", "depends",
                   "falsified_by_moving", "preserves", "pre", "effect")


COMPOSITION_KEYS = ("max_concurrent", "outputs", "same_controller", "max_split")


DEFAULT_MAX_SPLIT = 4  # at most 2**4 variants per composite; beyond, a sound approximation


OUTPUT_RULE_KEYS = ("one_of", "set", "for_inputs", "effect")


EFFECT_MODES = ("guaranteed", "attempted")


SELECTOR_KEYS = ("subsets", "size", "sizes")


PRESERVE_MODES = ("self", "supersets", "none")


OUTPUT_RULES = ("disjoint", "shared")


INPUTS = "inputs"  # the keyword for "the binding's own input resources"


SUB_SYMBOL = " ◁ "  # "subject to": the left binding acts in the nullspace of the right one


SUB_ASCII = "<"


VARIANT_SYMBOL = " @ "


VARIANT_ASCII = "@"


Resources = tuple[str, ...]


PreserveMode = Literal["self", "supersets", "none"]


EffectMode = Literal["guaranteed", "attempted"]


# -- the parsed basis ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Controller:
    """One control law of the basis with every binding it admits."""

    name: str
    symbol: str
    ascii: str
    doc: str
    inputs: tuple[Resources, ...]
    outputs: Mapping[Resources, tuple[Resources, ...]]
    depends_on_inputs: bool
    depends_fixed: frozenset[str]
    falsified_by_moving: frozenset[str]
    preserves: PreserveMode
    pre: Boolean
    attempted: frozenset[tuple[Resources, Resources]] = frozenset()

    def reaches(self, inputs: Resources, outputs: Resources) -> bool:
        """Whether this binding's predicate is guaranteed on completion (rule *effect*)."""
        return (inputs, outputs) not in self.attempted

    def depends(self, inputs: Resources) -> frozenset[str]:
        """The resources the objective of this controller on ``inputs`` depends on."""
        return self.depends_fixed | (frozenset(inputs) if self.depends_on_inputs else frozenset())


@dataclass(frozen=True)
class Primitive:
    """One controller bound to inputs and outputs; ``predicate`` names its objective."""

    controller: str
    inputs: Resources
    outputs: Resources
    predicate: str


@dataclass(frozen=True, eq=False)
class Basis:
    """A parsed control basis: resources, controllers, bound predicates, composition."""

    resources: Resources
    groups: Mapping[str, Resources]
    display: Mapping[str, str]
    controllers: tuple[Controller, ...]
    max_concurrent: int
    output_rule: Literal["disjoint", "shared"]
    same_controller: bool
    max_split: int
    predicates: tuple[Predicate, ...]
    bound: Mapping[tuple[str, Resources], str]

    @functools.cached_property
    def _by_name(self) -> dict[str, Controller]:
        return {c.name: c for c in self.controllers}

    @functools.cached_property
    def _bound(self) -> tuple[tuple[Predicate, Controller], ...]:
        return tuple((p, self.controller(p.controller)) for p in self.predicates
                     if p.controller is not None)

    def controller(self, name: str) -> Controller:
        c = self._by_name.get(name)
        if c is not None:
            return c
        raise SpecError(f"unknown controller {name!r}"
                        + did_you_mean(name, [c.name for c in self.controllers]))

    def canonical(self, names: Iterable[str]) -> Resources:
        """Resources in declaration order, without repetitions."""
        wanted = set(names)
        return tuple(r for r in self.resources if r in wanted)

    def bound_predicates(self) -> tuple[tuple[Predicate, Controller], ...]:
        """The predicates bound to a controller, with it (in declaration order)."""
        return self._bound

    def binding(self, prim: Primitive) -> Binding:
        c = self.controller(prim.controller)
        return Binding(controller=c.name, symbol=c.symbol, inputs=prim.inputs,
                       outputs=prim.outputs)

    def show(self, resources: Resources, ascii: bool = False) -> str:
        return "".join(r if ascii else self.display.get(r, r) for r in resources)

    @functools.cached_property
    def _names(self) -> dict[tuple[Primitive, bool], str]:
        return {}

    def binding_name(self, prim: Primitive, ascii: bool = False) -> str:
        """``Φ1[0|012]`` (memoised: a primitive is a part of hundreds of composites)."""
        key = (prim, ascii)
        hit = self._names.get(key)
        if hit is None:
            c = self.controller(prim.controller)
            sym = c.ascii if ascii else c.symbol
            hit = self._names[key] = (
                f"{sym}[{self.show(prim.outputs, ascii)}|{self.show(prim.inputs, ascii)}]")
        return hit

    def action_name(self, combo: Sequence[Primitive], ascii: bool = False) -> str:
        """``Φ2[φ|0123] ◁ Φ1[0|012]`` (subordinate ◁ dominant) for ``combo`` dominant first."""
        sep = SUB_ASCII if ascii else SUB_SYMBOL
        return sep.join(self.binding_name(p, ascii) for p in reversed(combo))
