"""The control-basis TOML schema: ``resources``, ``controllers``, ``composition`` and the
predicates' bindings, read into a :class:`~supervisor.spec.controlbasis.basis.Basis`.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal

from supervisor.errors import ExprError, SpecSyntaxError, did_you_mean
from supervisor.ir import Predicate
from supervisor.spec.controlbasis.basis import (
    COMPOSITION_KEYS,
    CONTROLLER_KEYS,
    DEFAULT_MAX_SPLIT,
    EFFECT_MODES,
    INPUTS,
    OUTPUT_RULE_KEYS,
    OUTPUT_RULES,
    PRESERVE_MODES,
    SELECTOR_KEYS,
    TOP_LEVEL_KEYS,
    Basis,
    Controller,
    EffectMode,
    PreserveMode,
    Resources,
)
from supervisor.spec.source import SourceContext, check_keys, err, string, typename
from supervisor.spec.syntax import parse_expr


# -- parsing -------------------------------------------------------------------------------
def _table(ctx: SourceContext, key: str, value: object) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise err(ctx, key, f"{key} must be a table, got {typename(value)}")
    return value


def _str_list(ctx: SourceContext, key: str, value: object) -> list[str]:
    """A string, or an array of strings."""
    if isinstance(value, str):
        return [value]
    if not isinstance(value, list):
        raise err(ctx, key, f"{key} must be a string or an array of strings, "
                  f"got {typename(value)}")
    return [string(ctx, f"{key}[{i}]", v) for i, v in enumerate(value)]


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
            raise err(self.ctx, key, f"unknown resource {name!r}"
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
        raise err(self.ctx, key, f"unknown resource or group {name!r}"
                   + did_you_mean(name, choices) + f"; known: {', '.join(choices)}", name)

    def selector(self, key: str, item: object) -> list[Resources]:
        """Bindings named by one selector: a group, an explicit array, or a subsets table."""
        if isinstance(item, str):
            if item not in self.groups:
                raise err(self.ctx, key, f"{item!r} is not a resource group"
                           + did_you_mean(item, list(self.groups))
                           + "; write one binding as an array of resource names, e.g. "
                           f"[{item!r}]", item)
            return [self.groups[item]]
        if isinstance(item, list):
            names = [self.resource(f"{key}[{i}]", string(self.ctx, f"{key}[{i}]", v))
                     for i, v in enumerate(item)]
            if not names:
                raise err(self.ctx, key, f"{key}: a binding needs at least one resource")
            if len(set(names)) != len(names):
                raise err(self.ctx, key, f"{key}: a resource is listed twice in {names}")
            return [self.canonical(names)]
        if isinstance(item, dict):
            check_keys(self.ctx, key, item, SELECTOR_KEYS)
            if "subsets" not in item:
                raise err(self.ctx, key, f"{key} needs 'subsets' (a group name)")
            group_name = string(self.ctx, f"{key}.subsets", item["subsets"])
            if group_name not in self.groups:
                raise err(self.ctx, f"{key}.subsets", f"unknown group {group_name!r}"
                           + did_you_mean(group_name, list(self.groups)), group_name)
            group = self.groups[group_name]
            if ("size" in item) == ("sizes" in item):
                raise err(self.ctx, key, f"{key} needs exactly one of 'size' or 'sizes'")
            raw = [item["size"]] if "size" in item else item["sizes"]
            if not isinstance(raw, list) or not raw:
                raise err(self.ctx, f"{key}.sizes", f"{key}.sizes must be a non-empty array "
                           "of integers")
            out: list[Resources] = []
            for size in raw:
                if not isinstance(size, int) or isinstance(size, bool) or not (
                        1 <= size <= len(group)):
                    raise err(self.ctx, key, f"{key}: subset size {size!r} must be an "
                               f"integer between 1 and {len(group)} (the size of "
                               f"{group_name!r})")
                out.extend(tuple(c) for c in itertools.combinations(group, size))
            return out
        raise err(self.ctx, key, f"{key} must be a group name, an array of resources or a "
                   f"table {{subsets, size}}, got {typename(item)}")

    def selectors(self, key: str, value: object) -> list[Resources]:
        if not isinstance(value, list):
            raise err(self.ctx, key, f"{key} must be an array of selectors, "
                       f"got {typename(value)}")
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
            raise err(ctx, k, f"a control basis needs [{k}] (it declares one of "
                       f"{', '.join(k2 for k2 in TOP_LEVEL_KEYS if k2 in data)})")
    resources, groups = _parse_resources(ctx, data["resources"])
    res = _Resolver(ctx, resources, groups)
    display = _parse_symbols(ctx, res, data.get("resource_symbols", {}))
    names_pred = tuple(p.name for p in predicates)
    raw = _table(ctx, "controllers", data["controllers"])
    if not raw:
        raise err(ctx, "controllers", "[controllers] declares no controller")
    controllers = tuple(_parse_controller(ctx, res, name, raw[name], names_pred)
                        for name in raw)
    for attr, what in (("symbol", "symbol"), ("ascii", "ascii")):
        seen: dict[str, str] = {}
        for c in controllers:
            s = getattr(c, attr)
            if s in seen:
                raise err(ctx, f"controllers.{c.name}.{attr}", f"controllers {seen[s]!r} and "
                           f"{c.name!r} have the same {what} {s!r}", s)
            seen[s] = c.name
    for words, what in (([display.get(r, r) for r in resources], "symbols"),
                        (list(resources), "names")):
        clash = _prefix_free(words)
        if clash:
            raise err(ctx, "resources", f"resource {what} must be prefix-free so that action "
                       f"names read back unambiguously: {clash[0]!r} is a prefix of "
                       f"{clash[1]!r}")
    comp = _table(ctx, "composition", data.get("composition", {}))
    check_keys(ctx, "composition", comp, COMPOSITION_KEYS)
    max_c = comp.get("max_concurrent", 1)
    if not isinstance(max_c, int) or isinstance(max_c, bool) or max_c < 1:
        raise err(ctx, "composition.max_concurrent", "composition.max_concurrent must be a "
                   f"positive integer, got {max_c!r}")
    rule = string(ctx, "composition.outputs", comp.get("outputs", "disjoint"))
    if rule not in OUTPUT_RULES:
        raise err(ctx, "composition.outputs", f"composition.outputs must be one of "
                   f"{', '.join(OUTPUT_RULES)}, got {rule!r}" + did_you_mean(rule, OUTPUT_RULES),
                   rule)
    same = comp.get("same_controller", True)
    if not isinstance(same, bool):
        raise err(ctx, "composition.same_controller", "composition.same_controller must be "
                   f"a boolean, got {typename(same)}")
    max_split = comp.get("max_split", DEFAULT_MAX_SPLIT)
    if not isinstance(max_split, int) or isinstance(max_split, bool) or max_split < 0:
        raise err(ctx, "composition.max_split", "composition.max_split must be a "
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
        raise err(ctx, "resources", "[resources] declares no resource group")
    groups: dict[str, Resources] = {}
    owner: dict[str, str] = {}
    for g, members in table.items():
        key = f"resources.{g}"
        names = _str_list(ctx, key, members)
        if not names:
            raise err(ctx, key, f"resource group {g!r} is empty")
        for j, r in enumerate(names):
            if not r or any(c.isspace() for c in r) or any(c in "[]|<@◁" for c in r):
                raise err(ctx, f"{key}[{j}]", f"resource name {r!r} must be non-empty without "
                           "spaces or any of []|<@◁", r)
            if r == INPUTS:
                raise err(ctx, f"{key}[{j}]", f"{INPUTS!r} is a keyword, not a resource name", r)
            if r in owner:
                raise err(ctx, f"{key}[{j}]", f"resource {r!r} is in groups {owner[r]!r} and "
                           f"{g!r}; a resource belongs to one group", r)
            owner[r] = g
        if g in owner or g == INPUTS:
            raise err(ctx, key, f"group name {g!r} clashes with a resource name or keyword")
        groups[g] = tuple(names)
    for g in groups:
        if g in owner:
            raise err(ctx, f"resources.{g}", f"group name {g!r} is also a resource name")
    return tuple(owner), groups


def _parse_symbols(ctx: SourceContext, res: _Resolver, value: object) -> dict[str, str]:
    table = _table(ctx, "resource_symbols", value)
    out: dict[str, str] = {}
    for r, sym in table.items():
        key = f"resource_symbols.{r}"
        res.resource(key, r)
        text = string(ctx, key, sym)
        if not text or any(c.isspace() for c in text) or any(c in "[]|<@◁" for c in text):
            raise err(ctx, key, f"resource symbol {text!r} must be non-empty without spaces "
                       "or any of []|<@◁", text)
        out[r] = text
    return out


def _parse_controller(ctx: SourceContext, res: _Resolver, name: str, value: object,
                      pred_names: tuple[str, ...]) -> Controller:
    key = f"controllers.{name}"
    table = _table(ctx, key, value)
    check_keys(ctx, key, table, CONTROLLER_KEYS)
    for req in ("symbol", "inputs", "outputs"):
        if req not in table:
            raise err(ctx, key, f"controller {name!r} needs {req!r}")
    symbol = string(ctx, f"{key}.symbol", table["symbol"])
    ascii_default = symbol if symbol.isascii() else name
    ascii_sym = string(ctx, f"{key}.ascii", table.get("ascii", ascii_default))
    for k, s in ((f"{key}.symbol", symbol), (f"{key}.ascii", ascii_sym)):
        if not s or any(c.isspace() for c in s) or any(c in "[]|<@◁" for c in s):
            raise err(ctx, k, f"{k} {s!r} must be non-empty without spaces or any of []|<@◁", s)
    if not ascii_sym.isascii():
        raise err(ctx, f"{key}.ascii", f"{key}.ascii {ascii_sym!r} must be ASCII", ascii_sym)
    doc = string(ctx, f"{key}.doc", table.get("doc", ""))
    inputs = res.selectors(f"{key}.inputs", table["inputs"])
    if not inputs:
        raise err(ctx, f"{key}.inputs", f"controller {name!r} has no input binding")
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
    mode = string(ctx, f"{key}.preserves", table.get("preserves", "self"))
    if mode not in PRESERVE_MODES:
        raise err(ctx, f"{key}.preserves", f"{key}.preserves must be one of "
                   f"{', '.join(PRESERVE_MODES)}, got {mode!r}"
                   + did_you_mean(mode, PRESERVE_MODES), mode)
    pre_text = string(ctx, f"{key}.pre", table.get("pre", "true"))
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
                raise err(ctx, f"{key}.outputs", f"controller {name!r} on inputs "
                           f"{list(inp)} with outputs {list(out)}: the outputs do not "
                           f"affect its objective (depends on {sorted(c.depends(inp))}); "
                           "add them to 'depends' or drop the output rule")
    return c


def _effect_mode(ctx: SourceContext, key: str, value: object) -> EffectMode:
    mode = string(ctx, key, value)
    if mode not in EFFECT_MODES:
        raise err(ctx, key, f"{key} must be one of {', '.join(EFFECT_MODES)}, got {mode!r}"
                   + did_you_mean(mode, EFFECT_MODES), mode)
    return "guaranteed" if mode == "guaranteed" else "attempted"


def _parse_outputs(ctx: SourceContext, res: _Resolver, key: str, value: object,
                   inputs: list[Resources], default_effect: EffectMode,
                   ) -> tuple[dict[Resources, tuple[Resources, ...]],
                              set[tuple[Resources, Resources]]]:
    """Output bindings per input binding, and the (inputs, outputs) whose effect is attempted.

    An empty array declares a controller that generates no action: its predicates only say
    whether it would be converged, and change as the actions move what it depends on."""
    if not isinstance(value, list):
        raise err(ctx, key, f"{key} must be an array of output rules, got {typename(value)}")
    out: dict[Resources, list[Resources]] = {inp: [] for inp in inputs}
    mode: dict[tuple[Resources, Resources], tuple[EffectMode, str]] = {}

    def add(inp: Resources, o: Resources, effect: EffectMode, where: str) -> None:
        if o not in out[inp]:
            out[inp].append(o)
        prev = mode.get((inp, o))
        if prev is not None and prev[0] != effect:
            raise err(ctx, f"{where}.effect", f"{where} makes the effect of inputs {list(inp)} "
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
            raise err(ctx, k, f"{k} must be an array of resources or a table "
                       f"{{one_of | set, for_inputs, effect}}, got {typename(rule)}")
        check_keys(ctx, k, rule, OUTPUT_RULE_KEYS)
        effect = (_effect_mode(ctx, f"{k}.effect", rule["effect"]) if "effect" in rule
                  else default_effect)
        if ("one_of" in rule) == ("set" in rule):
            raise err(ctx, k, f"{k} needs exactly one of 'one_of' or 'set'")
        scope = inputs
        if "for_inputs" in rule:
            wanted = res.selectors(f"{k}.for_inputs", rule["for_inputs"])
            for w in wanted:
                if w not in inputs:
                    raise err(ctx, f"{k}.for_inputs", f"{k}.for_inputs names the binding "
                               f"{list(w)}, which is not one of the controller's inputs")
            scope = [inp for inp in inputs if inp in wanted]
        if "set" in rule:
            fixed = res.selector(f"{k}.set", _set_value(ctx, f"{k}.set", rule["set"]))[0]
            for inp in scope:
                add(inp, fixed, effect, k)
        else:
            pool_name = string(ctx, f"{k}.one_of", rule["one_of"])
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
        return [string(ctx, f"{key}[{i}]", v) for i, v in enumerate(value)]
    raise err(ctx, key, f"{key} must be an array of resource names, got {typename(value)}")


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
                raise err(ctx, key, f"predicate {p.name!r} has inputs but no controller")
            out.append(p)
            continue
        if p.controller not in by_name:
            raise err(ctx, f"{key}.controller", f"predicate {p.name!r} names unknown controller "
                       f"{p.controller!r}" + did_you_mean(p.controller, list(by_name)),
                       p.controller)
        c = by_name[p.controller]
        for j, r in enumerate(p.inputs):
            res.resource(f"{key}.inputs[{j}]", r)
        if len(set(p.inputs)) != len(p.inputs):
            raise err(ctx, f"{key}.inputs", f"predicate {p.name!r} lists an input twice")
        inputs = res.canonical(p.inputs)
        if inputs not in c.inputs:
            raise err(ctx, f"{key}.inputs", f"predicate {p.name!r}: {list(inputs)} is not an "
                       f"input binding of controller {c.name!r} (its bindings: "
                       + ", ".join("{" + ",".join(i) + "}" for i in c.inputs) + ")")
        if (c.name, inputs) in bound:
            raise err(ctx, key, f"predicates {bound[c.name, inputs]!r} and {p.name!r} both bind "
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
        raise err(ctx, "predicates", f"every input binding needs a named predicate; missing: "
                   f"{shown}{more}. Declare it in [predicates], e.g. {example}")
    return bound, out
