"""The core sections of a spec file: ``[predicates]`` and the constraint lists.
"""

from __future__ import annotations

from supervisor.errors import (
    SpecError,
)
from supervisor.ir import Constraint, Predicate
from supervisor.spec.source import (
    SourceContext,
    check_keys,
    err,
    expr_at,
    string,
    string_list,
    typename,
)

CONSTRAINT_KEYS = ("expr", "name", "doc")


PREDICATE_KEYS = ("doc", "controller", "inputs")


def read_predicates(ctx: SourceContext, table: object) -> list[Predicate]:
    if not isinstance(table, dict):
        raise err(ctx, "predicates", "predicates must be a table of name = \"doc\", got "
                   f"{typename(table)}")
    out: list[Predicate] = []
    for pname, value in table.items():
        key = f"predicates.{pname}"
        inputs: tuple[str, ...] = ()
        if isinstance(value, str):
            pdoc, controller = value, None
        elif isinstance(value, dict):
            check_keys(ctx, key, value, PREDICATE_KEYS)
            pdoc = string(ctx, f"{key}.doc", value.get("doc", ""))
            controller = value.get("controller")
            if controller is not None:
                controller = string(ctx, f"{key}.controller", controller)
            inputs = tuple(string_list(ctx, f"{key}.inputs", value.get("inputs", [])))
        else:
            raise err(ctx, key, f"{key} must be a doc string or a table, "
                       f"got {typename(value)}")
        try:
            out.append(Predicate(pname, pdoc, controller, inputs))
        except SpecError as exc:
            raise err(ctx, key, exc.message) from None
    return out


def read_constraints(ctx: SourceContext, key: str, value: object,
                 names: tuple[str, ...]) -> tuple[Constraint, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list):
        raise err(ctx, key, f"{key} must be an array of expressions, got {typename(value)}")
    out: list[Constraint] = []
    for i, item in enumerate(value):
        k = f"{key}[{i}]"
        if isinstance(item, str):
            expr, label, cdoc, text = expr_at(ctx, k, item, names), item, "", item
        elif isinstance(item, dict):
            check_keys(ctx, k, item, CONSTRAINT_KEYS)
            if "expr" not in item:
                raise err(ctx, k, f"{k} needs an 'expr'")
            text = string(ctx, f"{k}.expr", item["expr"])
            expr = expr_at(ctx, f"{k}.expr", text, names)
            label = string(ctx, f"{k}.name", item.get("name", text))
            cdoc = string(ctx, f"{k}.doc", item.get("doc", ""))
        else:
            raise err(ctx, k, f"{k} must be an expression string or a table, "
                       f"got {typename(item)}")
        out.append(Constraint(expr, label, cdoc, ctx.locate(k, text)))
    return tuple(out)
