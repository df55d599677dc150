"""The control-basis layer: resources, controllers and bindings generate the core IR.

A spec declares a *control basis* (Huber & Grupen 1998) instead of writing composite
actions by hand: named resource groups, controllers with their input bindings,
admissible output bindings and objective dependencies, predicates bound to
(controller, input binding), and a composition rule. This module turns that into
core :class:`~supervisor.ir.Predicate` and :class:`~supervisor.ir.Action` values;
the loader calls :func:`generate` whenever one of :data:`TOP_LEVEL_KEYS` is present.

The TOML keys and every derivation rule are documented, with a worked example and
the argument why each encoding is exact under the core semantics, in
``docs/control-basis.md``. In short, for an action ``b_k ◁ … ◁ b_1`` (``b_1`` the
dominant, bindings in priority order) that moves the resources ``R`` (the union of
the bindings' outputs):

* **pre**: the conjunction of the controllers' ``pre`` guards.
* **effect**: the dominant's predicate holds on completion - unless the binding is
  declared ``effect = "attempted"`` (the controller may stop short, e.g. at a reach
  limit): then the predicate is only modified, and whether it holds is the outcome's.
* **modifies**: every bound predicate whose objective depends on a resource in ``R``.
* **lift**: a predicate of a controller that declares ``falsified_by_moving = G`` is
  false during the action when one of its inputs is in ``R ∩ G``.
* **keep**: the predicates the dominant ``preserves`` (``self``: its own predicate;
  ``supersets``: every predicate of its controller on a superset of its inputs) stay
  true throughout *if they are true at the start* - unless the lift rule falsifies
  them (a lifted leg supports nothing, whatever the controllers do).
* **free**: every other modified predicate may take any value during the action.

``during`` is one formula over the transient valuation and cannot mention the start
state, so the conditional keep rule is compiled by cases (see :func:`derive`):
a kept predicate true in every legal start is an unconditional conjunct; one that
cannot influence transient safety, or an action whose transients are safe anyway,
needs no conjunct; otherwise the action is split into variants whose ``pre`` fixes
the start value of the kept predicates, named ``NAME @ p4`` / ``NAME @ ~p4``.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import sympy
from sympy.logic.boolalg import And, Boolean, Not

from supervisor.errors import SpecError, SpecSyntaxError, did_you_mean
from supervisor.ir import Action, Binding, Predicate, symbols_of
from supervisor.logic.sat import Clauses
from supervisor.spec.syntax import ExprError, parse_expr, to_text

if TYPE_CHECKING:
    from supervisor.spec.loader import SourceContext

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
BRUTE_FORCE_MAX = 14  # up to this many predicates, satisfiability is decided by enumeration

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

    def controller(self, name: str) -> Controller:
        for c in self.controllers:
            if c.name == name:
                return c
        raise SpecError(f"unknown controller {name!r}"
                        + did_you_mean(name, [c.name for c in self.controllers]))

    def canonical(self, names: Iterable[str]) -> Resources:
        """Resources in declaration order, without repetitions."""
        wanted = set(names)
        return tuple(r for r in self.resources if r in wanted)

    def bound_predicates(self) -> Iterable[tuple[Predicate, Controller]]:
        for p in self.predicates:
            if p.controller is not None:
                yield p, self.controller(p.controller)

    def binding(self, prim: Primitive) -> Binding:
        c = self.controller(prim.controller)
        return Binding(controller=c.name, symbol=c.symbol, inputs=prim.inputs,
                       outputs=prim.outputs)

    def show(self, resources: Resources, ascii: bool = False) -> str:
        return "".join(r if ascii else self.display.get(r, r) for r in resources)

    def binding_name(self, prim: Primitive, ascii: bool = False) -> str:
        c = self.controller(prim.controller)
        sym = c.ascii if ascii else c.symbol
        return f"{sym}[{self.show(prim.outputs, ascii)}|{self.show(prim.inputs, ascii)}]"

    def action_name(self, combo: Sequence[Primitive], ascii: bool = False) -> str:
        """``Φ2[φ|0123] ◁ Φ1[0|012]`` (subordinate ◁ dominant) for ``combo`` dominant first."""
        sep = SUB_ASCII if ascii else SUB_SYMBOL
        return sep.join(self.binding_name(p, ascii) for p in reversed(combo))


@dataclass(frozen=True)
class Derivation:
    """How the actions of one composite were derived (for ``deds expand`` and tests).

    ``reaches`` says whether the dominant's predicate is guaranteed on completion (its
    output rule's ``effect``); ``kept`` are the preserved predicates the keep rule applies
    to (modified, not falsified); ``forced`` those true in every legal start; ``automatic``
    those every successor satisfies anyway (``domain ∧ d ⊨ k``); ``dropped`` maps the kept
    predicates that need no encoding to why (``independent``: no constraint mentions them;
    ``safe``: the transients are safe whatever they are; ``approximated``: beyond
    ``max_split``, not encoded); ``split`` lists the predicates the action is split on;
    ``framed`` those left out of ``modifies`` in some variant because a ``during`` conjunct
    would contradict the domain.
    """

    combo: tuple[Primitive, ...]
    name: str
    alias: str
    reaches: bool
    moved: Resources
    modified: tuple[str, ...]
    falsified: tuple[str, ...]
    kept: tuple[str, ...]
    forced: tuple[str, ...]
    automatic: tuple[str, ...]
    dropped: tuple[tuple[str, str], ...]
    split: tuple[str, ...]
    framed: tuple[str, ...]
    actions: tuple[Action, ...]


@dataclass(frozen=True, eq=False)
class Expansion:
    """Everything the layer generated from one spec."""

    basis: Basis
    primitives: tuple[Primitive, ...]
    derivations: tuple[Derivation, ...]

    @property
    def actions(self) -> tuple[Action, ...]:
        return tuple(a for d in self.derivations for a in d.actions)

    def derivation_of(self, action_name: str) -> Derivation | None:
        for d in self.derivations:
            if any(action_name in a.names for a in d.actions):
                return d
        return None


# -- the loader hook -----------------------------------------------------------------------
def generate(data: Mapping[str, Any], predicates: list[Predicate],
             ctx: SourceContext) -> tuple[list[Predicate], list[Action]]:
    """The loader's hook: the full predicate list and the generated actions."""
    exp = expand(data, predicates, ctx)
    return list(exp.basis.predicates), list(exp.actions)


def expand(data: Mapping[str, Any], predicates: Sequence[Predicate],
           ctx: SourceContext) -> Expansion:
    """Parse the control basis of ``data`` and derive every primitive and composite."""
    basis = parse_basis(data, predicates, ctx)
    logic = _logic_of(data, basis, ctx)
    prims = tuple(primitives(basis))
    derivations = tuple(derive(basis, combo, logic) for combo in composites(basis, prims))
    return Expansion(basis, prims, derivations)


# -- parsing -------------------------------------------------------------------------------
def _typename(value: object) -> str:
    return {str: "string", int: "integer", float: "float", bool: "boolean", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def _err(ctx: SourceContext, key: str, message: str, value: str | None = None) -> SpecError:
    return SpecError(message, ctx.locate(key, value))


def _check_keys(ctx: SourceContext, where: str, table: Mapping[str, Any],
                allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            raise _err(ctx, f"{where}.{k}", f"unknown key {k!r}" + did_you_mean(k, allowed)
                       + f"; allowed: {', '.join(allowed)}")


def _table(ctx: SourceContext, key: str, value: object) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise _err(ctx, key, f"{key} must be a table, got {_typename(value)}")
    return value


def _str(ctx: SourceContext, key: str, value: object) -> str:
    if not isinstance(value, str):
        raise _err(ctx, key, f"{key} must be a string, got {_typename(value)} {value!r}")
    return value


def _str_list(ctx: SourceContext, key: str, value: object) -> list[str]:
    if isinstance(value, str):
        return [value]
    if not isinstance(value, list):
        raise _err(ctx, key, f"{key} must be a string or an array of strings, "
                   f"got {_typename(value)}")
    return [_str(ctx, f"{key}[{i}]", v) for i, v in enumerate(value)]


def _prefix_free(words: Sequence[str]) -> tuple[str, str] | None:
    for a in words:
        for b in words:
            if a != b and b.startswith(a):
                return a, b
    return None


class _Resolver:
    """Resource and group names of a basis, for parsing selectors."""

    def __init__(self, ctx: SourceContext, resources: Resources,
                 groups: Mapping[str, Resources]) -> None:
        self.ctx = ctx
        self.resources = resources
        self.groups = groups
        self.index = {r: i for i, r in enumerate(resources)}

    def canonical(self, names: Iterable[str]) -> Resources:
        wanted = set(names)
        return tuple(r for r in self.resources if r in wanted)

    def resource(self, key: str, name: str) -> str:
        if name not in self.index:
            raise _err(self.ctx, key, f"unknown resource {name!r}"
                       + did_you_mean(name, list(self.resources))
                       + f"; declared: {', '.join(self.resources)}", name)
        return name

    def names(self, key: str, name: str, allow_inputs: bool = False) -> Resources:
        """A group name (its members) or a resource name (itself)."""
        if allow_inputs and name == INPUTS:
            return ()
        if name in self.groups:
            return self.groups[name]
        if name in self.index:
            return (name,)
        choices = [*self.groups, *self.resources] + ([INPUTS] if allow_inputs else [])
        raise _err(self.ctx, key, f"unknown resource or group {name!r}"
                   + did_you_mean(name, choices) + f"; known: {', '.join(choices)}", name)

    def selector(self, key: str, item: object) -> list[Resources]:
        """Bindings named by one selector: a group, an explicit array, or a subsets table."""
        if isinstance(item, str):
            if item not in self.groups:
                raise _err(self.ctx, key, f"{item!r} is not a resource group"
                           + did_you_mean(item, list(self.groups))
                           + "; write one binding as an array of resource names, e.g. "
                           f"[{item!r}]", item)
            return [self.groups[item]]
        if isinstance(item, list):
            names = [self.resource(f"{key}[{i}]", _str(self.ctx, f"{key}[{i}]", v))
                     for i, v in enumerate(item)]
            if not names:
                raise _err(self.ctx, key, f"{key}: a binding needs at least one resource")
            if len(set(names)) != len(names):
                raise _err(self.ctx, key, f"{key}: a resource is listed twice in {names}")
            return [self.canonical(names)]
        if isinstance(item, dict):
            _check_keys(self.ctx, key, item, SELECTOR_KEYS)
            if "subsets" not in item:
                raise _err(self.ctx, key, f"{key} needs 'subsets' (a group name)")
            group_name = _str(self.ctx, f"{key}.subsets", item["subsets"])
            if group_name not in self.groups:
                raise _err(self.ctx, f"{key}.subsets", f"unknown group {group_name!r}"
                           + did_you_mean(group_name, list(self.groups)), group_name)
            group = self.groups[group_name]
            if ("size" in item) == ("sizes" in item):
                raise _err(self.ctx, key, f"{key} needs exactly one of 'size' or 'sizes'")
            raw = [item["size"]] if "size" in item else item["sizes"]
            if not isinstance(raw, list) or not raw:
                raise _err(self.ctx, f"{key}.sizes", f"{key}.sizes must be a non-empty array "
                           "of integers")
            out: list[Resources] = []
            for size in raw:
                if not isinstance(size, int) or isinstance(size, bool) or not (
                        1 <= size <= len(group)):
                    raise _err(self.ctx, key, f"{key}: subset size {size!r} must be an "
                               f"integer between 1 and {len(group)} (the size of "
                               f"{group_name!r})")
                out.extend(tuple(c) for c in itertools.combinations(group, size))
            return out
        raise _err(self.ctx, key, f"{key} must be a group name, an array of resources or a "
                   f"table {{subsets, size}}, got {_typename(item)}")

    def selectors(self, key: str, value: object) -> list[Resources]:
        if not isinstance(value, list):
            raise _err(self.ctx, key, f"{key} must be an array of selectors, "
                       f"got {_typename(value)}")
        out: list[Resources] = []
        for i, item in enumerate(value):
            for b in self.selector(f"{key}[{i}]", item):
                if b not in out:
                    out.append(b)
        return out


def parse_basis(data: Mapping[str, Any], predicates: Sequence[Predicate],
                ctx: SourceContext) -> Basis:
    """Check and parse the control-basis keys of a spec."""
    for k in TOP_LEVEL_KEYS:
        if k not in {"resource_symbols", "composition"} and k not in data:
            raise _err(ctx, k, f"a control basis needs [{k}] (it declares one of "
                       f"{', '.join(k2 for k2 in TOP_LEVEL_KEYS if k2 in data)})")
    resources, groups = _parse_resources(ctx, data["resources"])
    res = _Resolver(ctx, resources, groups)
    display = _parse_symbols(ctx, res, data.get("resource_symbols", {}))
    names_pred = tuple(p.name for p in predicates)
    raw = _table(ctx, "controllers", data["controllers"])
    if not raw:
        raise _err(ctx, "controllers", "[controllers] declares no controller")
    controllers = tuple(_parse_controller(ctx, res, name, raw[name], names_pred)
                        for name in raw)
    for attr, what in (("symbol", "symbol"), ("ascii", "ascii")):
        seen: dict[str, str] = {}
        for c in controllers:
            s = getattr(c, attr)
            if s in seen:
                raise _err(ctx, f"controllers.{c.name}.{attr}", f"controllers {seen[s]!r} and "
                           f"{c.name!r} have the same {what} {s!r}", s)
            seen[s] = c.name
    for words, what in (([display.get(r, r) for r in resources], "symbols"),
                        (list(resources), "names")):
        clash = _prefix_free(words)
        if clash:
            raise _err(ctx, "resources", f"resource {what} must be prefix-free so that action "
                       f"names read back unambiguously: {clash[0]!r} is a prefix of "
                       f"{clash[1]!r}")
    comp = _table(ctx, "composition", data.get("composition", {}))
    _check_keys(ctx, "composition", comp, COMPOSITION_KEYS)
    max_c = comp.get("max_concurrent", 1)
    if not isinstance(max_c, int) or isinstance(max_c, bool) or max_c < 1:
        raise _err(ctx, "composition.max_concurrent", "composition.max_concurrent must be a "
                   f"positive integer, got {max_c!r}")
    rule = _str(ctx, "composition.outputs", comp.get("outputs", "disjoint"))
    if rule not in OUTPUT_RULES:
        raise _err(ctx, "composition.outputs", f"composition.outputs must be one of "
                   f"{', '.join(OUTPUT_RULES)}, got {rule!r}" + did_you_mean(rule, OUTPUT_RULES),
                   rule)
    same = comp.get("same_controller", True)
    if not isinstance(same, bool):
        raise _err(ctx, "composition.same_controller", "composition.same_controller must be "
                   f"a boolean, got {_typename(same)}")
    max_split = comp.get("max_split", DEFAULT_MAX_SPLIT)
    if not isinstance(max_split, int) or isinstance(max_split, bool) or max_split < 0:
        raise _err(ctx, "composition.max_split", "composition.max_split must be a "
                   f"non-negative integer, got {max_split!r}")
    bound, preds = _bind_predicates(ctx, res, controllers, predicates)
    output_rule: Literal["disjoint", "shared"] = "disjoint" if rule == "disjoint" else "shared"
    return Basis(resources=resources, groups=groups, display=display, controllers=controllers,
                 max_concurrent=max_c, output_rule=output_rule, same_controller=same,
                 max_split=max_split,
                 predicates=tuple(preds), bound=bound)


def _parse_resources(ctx: SourceContext, value: object) -> tuple[Resources, dict[str, Resources]]:
    table = _table(ctx, "resources", value)
    if not table:
        raise _err(ctx, "resources", "[resources] declares no resource group")
    groups: dict[str, Resources] = {}
    owner: dict[str, str] = {}
    for g, members in table.items():
        key = f"resources.{g}"
        names = _str_list(ctx, key, members)
        if not names:
            raise _err(ctx, key, f"resource group {g!r} is empty")
        for j, r in enumerate(names):
            if not r or any(c.isspace() for c in r) or any(c in "[]|<@◁" for c in r):
                raise _err(ctx, f"{key}[{j}]", f"resource name {r!r} must be non-empty without "
                           "spaces or any of []|<@◁", r)
            if r == INPUTS:
                raise _err(ctx, f"{key}[{j}]", f"{INPUTS!r} is a keyword, not a resource name", r)
            if r in owner:
                raise _err(ctx, f"{key}[{j}]", f"resource {r!r} is in groups {owner[r]!r} and "
                           f"{g!r}; a resource belongs to one group", r)
            owner[r] = g
        if g in owner or g == INPUTS:
            raise _err(ctx, key, f"group name {g!r} clashes with a resource name or keyword")
        groups[g] = tuple(names)
    for g in groups:
        if g in owner:
            raise _err(ctx, f"resources.{g}", f"group name {g!r} is also a resource name")
    return tuple(owner), groups


def _parse_symbols(ctx: SourceContext, res: _Resolver, value: object) -> dict[str, str]:
    table = _table(ctx, "resource_symbols", value)
    out: dict[str, str] = {}
    for r, sym in table.items():
        key = f"resource_symbols.{r}"
        res.resource(key, r)
        text = _str(ctx, key, sym)
        if not text or any(c.isspace() for c in text) or any(c in "[]|<@◁" for c in text):
            raise _err(ctx, key, f"resource symbol {text!r} must be non-empty without spaces "
                       "or any of []|<@◁", text)
        out[r] = text
    return out


def _parse_controller(ctx: SourceContext, res: _Resolver, name: str, value: object,
                      pred_names: tuple[str, ...]) -> Controller:
    key = f"controllers.{name}"
    table = _table(ctx, key, value)
    _check_keys(ctx, key, table, CONTROLLER_KEYS)
    for req in ("symbol", "inputs", "outputs"):
        if req not in table:
            raise _err(ctx, key, f"controller {name!r} needs {req!r}")
    symbol = _str(ctx, f"{key}.symbol", table["symbol"])
    ascii_default = symbol if symbol.isascii() else name
    ascii_sym = _str(ctx, f"{key}.ascii", table.get("ascii", ascii_default))
    for k, s in ((f"{key}.symbol", symbol), (f"{key}.ascii", ascii_sym)):
        if not s or any(c.isspace() for c in s) or any(c in "[]|<@◁" for c in s):
            raise _err(ctx, k, f"{k} {s!r} must be non-empty without spaces or any of []|<@◁", s)
    if not ascii_sym.isascii():
        raise _err(ctx, f"{key}.ascii", f"{key}.ascii {ascii_sym!r} must be ASCII", ascii_sym)
    doc = _str(ctx, f"{key}.doc", table.get("doc", ""))
    inputs = res.selectors(f"{key}.inputs", table["inputs"])
    if not inputs:
        raise _err(ctx, f"{key}.inputs", f"controller {name!r} has no input binding")
    default_effect = _effect_mode(ctx, f"{key}.effect", table.get("effect", "guaranteed"))
    outputs, attempted = _parse_outputs(ctx, res, f"{key}.outputs", table["outputs"], inputs,
                                        default_effect)
    deps_raw = _str_list(ctx, f"{key}.depends", table.get("depends", [INPUTS]))
    dep_inputs = INPUTS in deps_raw
    dep_fixed: set[str] = set()
    for j, d in enumerate(deps_raw):
        dep_fixed.update(res.names(f"{key}.depends[{j}]", d, allow_inputs=True))
    fals: set[str] = set()
    for j, d in enumerate(_str_list(ctx, f"{key}.falsified_by_moving",
                                    table.get("falsified_by_moving", []))):
        fals.update(res.names(f"{key}.falsified_by_moving[{j}]", d))
    mode = _str(ctx, f"{key}.preserves", table.get("preserves", "self"))
    if mode not in PRESERVE_MODES:
        raise _err(ctx, f"{key}.preserves", f"{key}.preserves must be one of "
                   f"{', '.join(PRESERVE_MODES)}, got {mode!r}"
                   + did_you_mean(mode, PRESERVE_MODES), mode)
    pre_text = _str(ctx, f"{key}.pre", table.get("pre", "true"))
    try:
        pre = parse_expr(pre_text, pred_names)
    except ExprError as exc:
        raise SpecSyntaxError(f"in {key}.pre: {exc.message}",
                              ctx.locate(f"{key}.pre", pre_text, exc.offset)) from None
    preserves: PreserveMode = "self" if mode == "self" else (
        "supersets" if mode == "supersets" else "none")
    c = Controller(name=name, symbol=symbol, ascii=ascii_sym, doc=doc, inputs=tuple(inputs),
                   outputs=outputs, depends_on_inputs=dep_inputs,
                   depends_fixed=frozenset(dep_fixed), falsified_by_moving=frozenset(fals),
                   preserves=preserves, pre=pre, attempted=frozenset(attempted))
    for inp in c.inputs:
        for out in c.outputs[inp]:
            if not set(out) & c.depends(inp):
                raise _err(ctx, f"{key}.outputs", f"controller {name!r} on inputs "
                           f"{list(inp)} with outputs {list(out)}: the outputs do not "
                           f"affect its objective (depends on {sorted(c.depends(inp))}); "
                           "add them to 'depends' or drop the output rule")
    return c


def _effect_mode(ctx: SourceContext, key: str, value: object) -> EffectMode:
    mode = _str(ctx, key, value)
    if mode not in EFFECT_MODES:
        raise _err(ctx, key, f"{key} must be one of {', '.join(EFFECT_MODES)}, got {mode!r}"
                   + did_you_mean(mode, EFFECT_MODES), mode)
    return "guaranteed" if mode == "guaranteed" else "attempted"


def _parse_outputs(ctx: SourceContext, res: _Resolver, key: str, value: object,
                   inputs: list[Resources], default_effect: EffectMode,
                   ) -> tuple[dict[Resources, tuple[Resources, ...]],
                              set[tuple[Resources, Resources]]]:
    """Output bindings per input binding, and the (inputs, outputs) whose effect is attempted."""
    if not isinstance(value, list) or not value:
        raise _err(ctx, key, f"{key} must be a non-empty array of output rules, "
                   f"got {_typename(value)}")
    out: dict[Resources, list[Resources]] = {inp: [] for inp in inputs}
    mode: dict[tuple[Resources, Resources], tuple[EffectMode, str]] = {}

    def add(inp: Resources, o: Resources, effect: EffectMode, where: str) -> None:
        if o not in out[inp]:
            out[inp].append(o)
        prev = mode.get((inp, o))
        if prev is not None and prev[0] != effect:
            raise _err(ctx, f"{where}.effect", f"{where} makes the effect of inputs {list(inp)} "
                       f"with outputs {list(o)} {effect!r}, but {prev[1]} made it "
                       f"{prev[0]!r}", effect)
        mode[inp, o] = (effect, where)

    for i, rule in enumerate(value):
        k = f"{key}[{i}]"
        if isinstance(rule, list):
            fixed = res.selector(k, rule)[0]
            for inp in inputs:
                add(inp, fixed, default_effect, k)
            continue
        if not isinstance(rule, dict):
            raise _err(ctx, k, f"{k} must be an array of resources or a table "
                       f"{{one_of | set, for_inputs, effect}}, got {_typename(rule)}")
        _check_keys(ctx, k, rule, OUTPUT_RULE_KEYS)
        effect = (_effect_mode(ctx, f"{k}.effect", rule["effect"]) if "effect" in rule
                  else default_effect)
        if ("one_of" in rule) == ("set" in rule):
            raise _err(ctx, k, f"{k} needs exactly one of 'one_of' or 'set'")
        scope = inputs
        if "for_inputs" in rule:
            wanted = res.selectors(f"{k}.for_inputs", rule["for_inputs"])
            for w in wanted:
                if w not in inputs:
                    raise _err(ctx, f"{k}.for_inputs", f"{k}.for_inputs names the binding "
                               f"{list(w)}, which is not one of the controller's inputs")
            scope = [inp for inp in inputs if inp in wanted]
        if "set" in rule:
            fixed = res.selector(f"{k}.set", _set_value(ctx, f"{k}.set", rule["set"]))[0]
            for inp in scope:
                add(inp, fixed, effect, k)
        else:
            pool_name = _str(ctx, f"{k}.one_of", rule["one_of"])
            pool = res.names(f"{k}.one_of", pool_name, allow_inputs=True)
            for inp in scope:
                for r in (inp if pool_name == INPUTS else pool):
                    add(inp, (r,), effect, k)
    attempted = {io for io, (m, _) in mode.items() if m == "attempted"}
    return {inp: tuple(o) for inp, o in out.items()}, attempted


def _set_value(ctx: SourceContext, key: str, value: object) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, list):
        return [_str(ctx, f"{key}[{i}]", v) for i, v in enumerate(value)]
    raise _err(ctx, key, f"{key} must be an array of resource names, got {_typename(value)}")


def _bind_predicates(ctx: SourceContext, res: _Resolver, controllers: tuple[Controller, ...],
                     predicates: Sequence[Predicate],
                     ) -> tuple[dict[tuple[str, Resources], str], list[Predicate]]:
    by_name = {c.name: c for c in controllers}
    bound: dict[tuple[str, Resources], str] = {}
    out: list[Predicate] = []
    for p in predicates:
        key = f"predicates.{p.name}"
        if p.controller is None:
            if p.inputs:
                raise _err(ctx, key, f"predicate {p.name!r} has inputs but no controller")
            out.append(p)
            continue
        if p.controller not in by_name:
            raise _err(ctx, f"{key}.controller", f"predicate {p.name!r} names unknown controller "
                       f"{p.controller!r}" + did_you_mean(p.controller, list(by_name)),
                       p.controller)
        c = by_name[p.controller]
        for j, r in enumerate(p.inputs):
            res.resource(f"{key}.inputs[{j}]", r)
        if len(set(p.inputs)) != len(p.inputs):
            raise _err(ctx, f"{key}.inputs", f"predicate {p.name!r} lists an input twice")
        inputs = res.canonical(p.inputs)
        if inputs not in c.inputs:
            raise _err(ctx, f"{key}.inputs", f"predicate {p.name!r}: {list(inputs)} is not an "
                       f"input binding of controller {c.name!r} (its bindings: "
                       + ", ".join("{" + ",".join(i) + "}" for i in c.inputs) + ")")
        if (c.name, inputs) in bound:
            raise _err(ctx, key, f"predicates {bound[c.name, inputs]!r} and {p.name!r} both bind "
                       f"controller {c.name!r} on {list(inputs)}")
        bound[c.name, inputs] = p.name
        out.append(Predicate(p.name, p.doc, c.name, inputs))
    missing = [(c, inp) for c in controllers for inp in c.inputs if (c.name, inp) not in bound]
    if missing:
        shown = "; ".join(f"{c.name} on {list(inp)}" for c, inp in missing[:6])
        more = f" and {len(missing) - 6} more" if len(missing) > 6 else ""
        c0, i0 = missing[0]
        example = ("NAME = { doc = \"...\", controller = " + f'"{c0.name}", inputs = ['
                   + ", ".join(f'"{r}"' for r in i0) + "] }")
        raise _err(ctx, "predicates", f"every input binding needs a named predicate; missing: "
                   f"{shown}{more}. Declare it in [predicates], e.g. {example}")
    return bound, out


# -- primitives and composites ----------------------------------------------------------------
def primitives(basis: Basis) -> list[Primitive]:
    """Every admissible (controller, inputs, outputs), in the order of the bound predicates."""
    out: list[Primitive] = []
    for p, c in basis.bound_predicates():
        for o in c.outputs[p.inputs]:
            out.append(Primitive(c.name, p.inputs, o, p.name))
    return out


def compatible(basis: Basis, combo: Sequence[Primitive]) -> bool:
    """Whether ``combo`` obeys the composition rule (size, outputs, controllers)."""
    if not 1 <= len(combo) <= basis.max_concurrent or len(set(combo)) != len(combo):
        return False
    for a, b in itertools.combinations(combo, 2):
        if not basis.same_controller and a.controller == b.controller:
            return False
        if basis.output_rule == "disjoint" and set(a.outputs) & set(b.outputs):
            return False
    return True


def composites(basis: Basis, prims: Sequence[Primitive]) -> list[tuple[Primitive, ...]]:
    """Every action's bindings, dominant first: lone primitives, then pairs, triples…"""
    out: list[tuple[Primitive, ...]] = [(p,) for p in prims]
    layer: list[tuple[Primitive, ...]] = list(out)
    for _ in range(2, basis.max_concurrent + 1):
        nxt: list[tuple[Primitive, ...]] = []
        for combo in layer:
            for p in prims:
                cand = (*combo, p)
                if compatible(basis, cand):
                    nxt.append(cand)
        out.extend(nxt)
        layer = nxt
    return out


# -- satisfiability over the spec's predicates ------------------------------------------------
class Logic:
    """Satisfiability of conjunctions over the spec's predicates, with the constraints.

    Exact in both regimes: enumeration of every valuation (numpy) up to
    :data:`BRUTE_FORCE_MAX` predicates; beyond, a small DPLL solver on the clauses of
    each conjunct (converted once with sympy's ``to_cnf`` and cached).
    """

    def __init__(self, names: tuple[str, ...], domain: Sequence[Boolean],
                 safety: Sequence[Boolean]) -> None:
        self.names = names
        self.domain: Boolean = And(*domain)
        self.safety: Boolean = And(*safety)
        self.mentioned = frozenset().union(*(symbols_of(e) for e in (*domain, *safety)))
        self._cache: dict[frozenset[Boolean], bool] = {}
        self._clauses = Clauses(names)
        self._vals = None
        if len(names) <= BRUTE_FORCE_MAX:
            from supervisor.logic.valuations import Valuations

            self._vals = Valuations(names)

    def sat(self, *exprs: Boolean) -> bool:
        key = frozenset(exprs)
        hit = self._cache.get(key)
        if hit is None:
            if self._vals is not None:
                acc = np.ones(1 << len(self.names), dtype=np.bool_)
                for e in exprs:
                    acc = acc & self._vals(e)
                hit = bool(acc.any())
            else:
                hit = self._clauses.sat(exprs)
            self._cache[key] = hit
        return hit

    def clauses(self, expr: Boolean) -> list[frozenset[int]]:
        """CNF clauses of ``expr`` as sets of signed variable numbers (cached)."""
        return self._clauses.of(expr)


def _logic_of(data: Mapping[str, Any], basis: Basis, ctx: SourceContext) -> Logic:
    from supervisor.spec.loader import _constraints

    names = tuple(p.name for p in basis.predicates)
    domain = _constraints(ctx, "domain", data.get("domain", []), names)
    safety = _constraints(ctx, "safety", data.get("safety", []), names)
    return Logic(names, [c.expr for c in domain], [c.expr for c in safety])


# -- the derivation rules -------------------------------------------------------------------
@functools.lru_cache(maxsize=4096)
def _and(*parts: Boolean) -> Boolean:
    """``And(*parts)``, memoised: the composites share most of their conjunctions, and
    sympy's canonical argument ordering is the expensive part of building them."""
    return And(*parts)


def _sym(name: str) -> sympy.Symbol:
    return sympy.Symbol(name)


def moved_by(basis: Basis, combo: Sequence[Primitive]) -> Resources:
    """Rule *moves*: the union of the bindings' outputs."""
    return basis.canonical(r for p in combo for r in p.outputs)


def modified_by(basis: Basis, moved: Resources) -> tuple[str, ...]:
    """Rule *modifies*: every bound predicate whose objective depends on a moved resource."""
    m = set(moved)
    return tuple(p.name for p, c in basis.bound_predicates() if c.depends(p.inputs) & m)


def falsified_by(basis: Basis, moved: Resources) -> tuple[str, ...]:
    """Rule *lift*: predicates that need a moved, lifted resource are false during."""
    m = set(moved)
    return tuple(p.name for p, c in basis.bound_predicates()
                 if set(p.inputs) & m & c.falsified_by_moving)


def preserved_by(basis: Basis, dominant: Primitive) -> tuple[str, ...]:
    """Rule *keep*: what the dominant keeps true if true at the start."""
    c = basis.controller(dominant.controller)
    if c.preserves == "none":
        return ()
    if c.preserves == "self":
        return (dominant.predicate,)
    want = set(dominant.inputs)
    return tuple(p.name for p, pc in basis.bound_predicates()
                 if pc.name == c.name and want <= set(p.inputs))


def derive(basis: Basis, combo: Sequence[Primitive], logic: Logic) -> Derivation:
    """The core actions of one composite (one action, or variants split on start values).

    The keep rule says: each kept predicate ``k`` (preserved by the dominant, modified,
    not falsified) that is true at the start stays true during the action *and* at its
    completion. With ``B`` the lift negations, ``d`` the dominant's predicate:

    1. *forced*: ``k`` true in every legal start satisfying ``pre``: unconditional.
    2. The completion half is *automatic* when ``domain ∧ d ⊨ k`` (e.g. ``k = d``):
       every successor satisfies ``k`` anyway.
    3. The transient half needs no encoding when ``k`` is *independent* (mentioned by
       neither domain, safety nor ``B``: fixing it cannot decide whether an unsafe
       transient exists) or the action is *safe* anyway (``domain ∧ B ∧ forced ⊨
       safety``): transients are only ever checked against safety.
    4. A ``k`` that is neither forced nor both automatic and transient-free is *split*
       on: one variant per assignment of the split predicates at the start (``pre ∧
       ±k…``); variants that no legal start satisfies are dropped. At most
       ``composition.max_split`` predicates are split on (in declaration order, so the
       dominant's own first); the keep rule of the others is left unencoded
       (*approximated*): more transients and successors than the rule allows, which is
       sound but no longer exact.

    In each action the predicates kept true (forced, or true by the variant's ``pre``)
    are conjuncts of ``during`` and, unless automatic, of ``effect`` (encoding E1).
    When that ``during`` would contradict the domain (the core validator rejects it)
    they are instead left out of ``modifies`` (*framed*, encoding E2): the frame keeps
    them at their start value, true, in every transient and successor, which is the
    same transient and successor sets. A variant whose ``effect`` contradicts the
    domain has no successor from any start and is dropped.
    """
    combo = tuple(combo)
    dom = combo[0]
    d = dom.predicate
    name, alias = basis.action_name(combo), basis.action_name(combo, ascii=True)
    moved = moved_by(basis, combo)
    modified = modified_by(basis, moved)
    falsified = falsified_by(basis, moved)
    fset = set(falsified)
    kept = tuple(k for k in preserved_by(basis, dom) if k in modified and k not in fset)
    pre = _and(*(basis.controller(p.controller).pre for p in combo))
    base = [Not(_sym(f)) for f in falsified]
    forced = tuple(k for k in kept if not logic.sat(logic.domain, logic.safety, pre,
                                                   Not(_sym(k))))
    reaches = basis.controller(dom.controller).reaches(dom.inputs, dom.outputs)
    automatic = tuple(k for k in kept if reaches and (
        k == d or not logic.sat(logic.domain, _sym(d), Not(_sym(k)))))
    base_names = set(falsified) | set(forced)
    safe_anyway = not logic.sat(logic.domain, *base, *(_sym(k) for k in forced),
                                Not(logic.safety))
    dropped: list[tuple[str, str]] = []
    cond: list[str] = []
    for k in kept:
        if k in forced:
            continue
        independent = k not in logic.mentioned and k not in base_names
        if k in automatic and (independent or safe_anyway):
            dropped.append((k, "independent" if independent else "safe"))
        else:
            cond.append(k)
    if len(cond) > basis.max_split:  # sound approximation: leave the rest unencoded
        dropped.extend((k, "approximated") for k in cond[basis.max_split:])
        cond = cond[:basis.max_split]
    bindings = tuple(basis.binding(p) for p in combo)
    doc = _doc(basis, combo)
    actions: list[Action] = []
    framed: set[str] = set()
    for values in itertools.product((True, False), repeat=len(cond)):
        guard = [_sym(k) if v else Not(_sym(k)) for k, v in zip(cond, values, strict=True)]
        if cond and not logic.sat(logic.domain, logic.safety, pre, *guard):
            continue
        true_kept = [*forced, *(k for k, v in zip(cond, values, strict=True) if v)]
        during_parts = [*base, *(_sym(k) for k in true_kept)]
        effect_parts = [*([_sym(d)] if reaches else []),
                        *(_sym(k) for k in true_kept if k not in automatic)]
        mods = list(modified)
        if true_kept and not logic.sat(logic.domain, *during_parts):
            during_parts = list(base)
            mods = [m for m in modified if m not in true_kept]
            effect_parts = [e for e in effect_parts if str(e) not in true_kept]
            framed.update(true_kept)
        if not logic.sat(logic.domain, *effect_parts):
            continue
        suffix_text = to_text(_and(*guard)) if guard else ""
        a_name = name + (VARIANT_SYMBOL + suffix_text if guard else "")
        a_alias = alias + (VARIANT_ASCII + suffix_text.replace(" ", "") if guard else "")
        a_doc = doc + (f" [variant for starts with {suffix_text}]" if guard else "")
        actions.append(Action(name=a_name, alias=None if a_alias == a_name else a_alias,
                              doc=a_doc,
                              pre=_and(pre, *guard), during=_and(*during_parts),
                              effect=_and(*effect_parts), modifies=frozenset(mods),
                              bindings=bindings))
    return Derivation(combo=combo, name=name, alias=alias, reaches=reaches,
                      moved=moved, modified=modified,
                      falsified=falsified, kept=kept, forced=forced, automatic=automatic,
                      dropped=tuple(dropped), split=tuple(cond),
                      framed=tuple(m for m in modified if m in framed),
                      actions=tuple(actions))


def _doc(basis: Basis, combo: Sequence[Primitive]) -> str:
    parts = []
    for i, p in enumerate(combo):
        role = "dominant" if i == 0 else "subject to the above"
        parts.append(f"{p.controller} on {{{','.join(p.inputs)}}} ({p.predicate}) moving "
                     f"{basis.show(p.outputs)} [{role}]")
    return "; ".join(parts)


# -- reading names back ---------------------------------------------------------------------
def parse_action_name(basis: Basis, text: str) -> tuple[Binding, ...]:
    """The bindings (dominant first) named by ``text``, in the Unicode or the ASCII form.

    A variant suffix (``@ p4``) is ignored: every variant has the same bindings.
    """
    body = text.split(VARIANT_ASCII, 1)[0].strip()
    sep = SUB_SYMBOL.strip() if SUB_SYMBOL.strip() in body else SUB_ASCII
    parts = [s.strip() for s in body.split(sep)]
    out: list[Binding] = []
    for part in reversed(parts):
        if not part.endswith("]") or "[" not in part or "|" not in part:
            raise SpecError(f"cannot read binding {part!r}: expected SYMBOL[OUTPUTS|INPUTS]")
        sym, rest = part[:-1].split("[", 1)
        outs, ins = rest.split("|", 1)
        ctrl = next((c for c in basis.controllers if sym in (c.symbol, c.ascii)), None)
        if ctrl is None:
            raise SpecError(f"unknown controller symbol {sym!r}" + did_you_mean(
                sym, [s for c in basis.controllers for s in (c.symbol, c.ascii)]))
        ascii = sym == ctrl.ascii and sym != ctrl.symbol
        out.append(Binding(ctrl.name, ctrl.symbol, _decode(basis, ins, ascii),
                           _decode(basis, outs, ascii)))
    return tuple(out)


def _decode(basis: Basis, text: str, ascii: bool) -> Resources:
    words = {(r if ascii else basis.display.get(r, r)): r for r in basis.resources}
    if not ascii:
        words.update({r: r for r in basis.resources if r not in words})
    out: list[str] = []
    i = 0
    while i < len(text):
        hit = next((w for w in sorted(words, key=len, reverse=True) if text.startswith(w, i)),
                   None)
        if hit is None:
            raise SpecError(f"cannot read resources {text!r} at {text[i:]!r}")
        out.append(words[hit])
        i += len(hit)
    return basis.canonical(out)


__all__ = [
    "TOP_LEVEL_KEYS",
    "Basis",
    "Controller",
    "Derivation",
    "Expansion",
    "Logic",
    "Primitive",
    "compatible",
    "composites",
    "derive",
    "expand",
    "falsified_by",
    "generate",
    "modified_by",
    "moved_by",
    "parse_action_name",
    "parse_basis",
    "preserved_by",
    "primitives",
]
