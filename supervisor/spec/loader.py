"""Spec files: TOML text → :class:`~supervisor.ir.Spec`, and a Spec back to TOML text.

The file format (every key but ``predicates`` is optional; unknown keys are errors)::

    name = "example"                      # default: the file's stem
    doc = "what this spec is about"
    domain = ["(p1 | p2) -> p3"]          # strings, or tables {expr, name, doc}
    safety = ["p1 | p2 | p3"]
    initial = "p3"                        # default: every legal state
    marked = "p3"                         # optional nonblocking target

    [predicates]                          # ordered: bit i of a state = i-th predicate
    p1 = "doc of p1"                      # or a table {doc, controller, inputs}

    [[actions]]
    name = "lift0"
    alias = "lift-0"                      # optional second name (ASCII, for the CLI)
    doc = "..."
    pre = "p1"                            # default true
    during = "~p2"                        # default true
    effect = "p2"                         # default true
    modifies = ["p3"]                     # default []; during/effect names count too

A spec may instead (or also) declare a control basis; see :mod:`supervisor.spec.controlbasis`.
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

from supervisor.errors import (
    DedsError,
    Location,
    SpecError,
    SpecSyntaxError,
    did_you_mean,
)
from supervisor.ir import Action, Binding, Spec
from supervisor.spec.sections import read_constraints, read_predicates
from supervisor.spec.source import (
    SourceContext,
    check_keys,
    err,
    expr_at,
    read_spec_text,
    string,
    string_list,
    typename,
)
from supervisor.spec.syntax import named_predicates
from supervisor.spec.writer import dump_spec

CORE_KEYS = ("name", "doc", "domain", "safety", "initial", "marked", "predicates", "actions")


ACTION_KEYS = ("name", "alias", "doc", "pre", "during", "effect", "modifies", "bindings")


BINDING_KEYS = ("controller", "symbol", "inputs", "outputs")


def _control_basis_keys() -> tuple[str, ...]:
    try:
        from supervisor.spec import controlbasis
    except ImportError:  # pragma: no cover - layer not installed
        return ()
    return tuple(getattr(controlbasis, "TOP_LEVEL_KEYS", ()))


def load_spec(path: str | os.PathLike[str], *, validate: bool = True) -> Spec:
    """Read and validate a spec file."""
    p = Path(path)
    text = read_spec_text(p)
    return loads_spec(text, filename=str(p), default_name=p.stem, validate=validate)


def loads_spec(
    text: str,
    *,
    filename: str | None = None,
    default_name: str = "spec",
    validate: bool = True,
) -> Spec:
    """Parse spec TOML ``text``; ``filename`` is used in error messages only."""
    if not isinstance(text, str):
        raise SpecSyntaxError("spec text must be str")
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark some editors write
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _toml_error(exc, text, filename) from None
    except RecursionError:
        raise SpecSyntaxError(f"{filename or 'spec'}: TOML nested too deeply") from None
    ctx = SourceContext(text, filename)
    spec = _build(data, ctx, default_name)
    if validate:
        from supervisor.spec.validate import validate_spec

        validate_spec(spec)
    return spec


def _build(data: dict[str, Any], ctx: SourceContext, default_name: str) -> Spec:
    cb_keys = _control_basis_keys()
    check_keys(ctx, "", data, CORE_KEYS + cb_keys)

    name = string(ctx, "name", data.get("name", default_name))
    doc = string(ctx, "doc", data.get("doc", ""))

    predicates = list(read_predicates(ctx, data.get("predicates", {})))
    actions_extra: list[Action] = []
    if any(k in data for k in cb_keys):
        from supervisor.spec import controlbasis

        predicates, actions_extra = controlbasis.generate(data, predicates, ctx)
    names = tuple(p.name for p in predicates)
    if not names:
        raise err(ctx, "predicates", "a spec needs at least one predicate in [predicates]")

    domain = read_constraints(ctx, "domain", data.get("domain", []), names)
    safety = read_constraints(ctx, "safety", data.get("safety", []), names)
    initial = expr_at(ctx, "initial", data["initial"], names) if "initial" in data else None
    marked = expr_at(ctx, "marked", data["marked"], names) if "marked" in data else None

    raw_actions = data.get("actions", [])
    if not isinstance(raw_actions, list):
        raise err(ctx, "actions", f"actions must be an array of tables ([[actions]]), "
                   f"got {typename(raw_actions)}")
    actions = [_action(ctx, i, a, names) for i, a in enumerate(raw_actions)] + actions_extra
    seen: dict[str, str] = {}
    for a in actions:
        for n in a.names:
            if n in seen:
                raise SpecError(f"action name {n!r} is used twice", a.location)
            seen[n] = a.name
    if not actions:
        raise err(ctx, "actions", "a spec needs at least one action")
    try:
        return Spec(name=name, doc=doc, predicates=tuple(predicates), actions=tuple(actions),
                    domain=domain, safety=safety, initial=initial, marked=marked,
                    source=ctx.file)
    except DedsError as exc:
        if ctx.file and exc.location is None:
            raise SpecError(exc.message, Location(ctx.file)) from None
        raise


def _toml_error(exc: tomllib.TOMLDecodeError, text: str, filename: str | None
                ) -> SpecSyntaxError:
    """tomllib's message as ``file:line:col: invalid TOML: ...`` with the line and a caret."""
    msg = str(exc)
    m = re.search(r"\s*\(at line (\d+), column (\d+)\)$", msg) or re.search(
        r"\s*\(at end of document\)$", msg)
    if m is None or not m.groups():
        where = Location(filename, None, None, None) if filename else None
        return SpecSyntaxError(f"invalid TOML: {msg[: m.start()] if m else msg}", where)
    line, col = int(m.group(1)), int(m.group(2))
    lines = text.splitlines()
    src = lines[line - 1] if 0 < line <= len(lines) else None
    return SpecSyntaxError(f"invalid TOML: {msg[: m.start()]}",
                           Location(filename, None, line, col, src))


def _action(ctx: SourceContext, i: int, table: object, names: tuple[str, ...]) -> Action:
    key = f"actions[{i}]"
    if not isinstance(table, dict):
        raise err(ctx, key, f"{key} must be a table, got {typename(table)}")
    check_keys(ctx, key, table, ACTION_KEYS)
    if "name" not in table:
        raise err(ctx, key, f"{key} needs a 'name'")
    aname = string(ctx, f"{key}.name", table["name"])
    if not aname.strip():
        raise err(ctx, f"{key}.name", "an action name must not be empty", aname)
    alias = table.get("alias")
    if alias is not None:
        alias = string(ctx, f"{key}.alias", alias)
    modifies = string_list(ctx, f"{key}.modifies", table.get("modifies", []))
    for j, m in enumerate(modifies):
        if m not in names:
            raise err(ctx, f"{key}.modifies[{j}]",
                       f"unknown predicate {m!r} in modifies" + did_you_mean(m, names), m)
    exprs = {k: expr_at(ctx, f"{key}.{k}", table.get(k, "true"), names)
             for k in ("pre", "during", "effect")}
    # the frame: every predicate the text of during or effect names, even where sympy's
    # simplification drops it (x -> x is true, but the action still may change x)
    named = frozenset().union(*(named_predicates(table[k]) for k in ("during", "effect")
                                if isinstance(table.get(k), str)))
    raw_bindings = table.get("bindings", [])
    if not isinstance(raw_bindings, list):
        raise err(ctx, f"{key}.bindings", "bindings must be an array of tables, got "
                   f"{typename(raw_bindings)}")
    bindings = []
    for j, b in enumerate(raw_bindings):
        bk = f"{key}.bindings[{j}]"
        if not isinstance(b, dict):
            raise err(ctx, bk, f"{bk} must be a table, got {typename(b)}")
        check_keys(ctx, bk, b, BINDING_KEYS)
        try:
            bindings.append(Binding(
                controller=string(ctx, f"{bk}.controller", b.get("controller", "")),
                symbol=string(ctx, f"{bk}.symbol", b.get("symbol", "")),
                inputs=tuple(string_list(ctx, f"{bk}.inputs", b.get("inputs", []))),
                outputs=tuple(string_list(ctx, f"{bk}.outputs", b.get("outputs", [])))))
        except SpecError as exc:
            raise err(ctx, bk, exc.message) from None
    try:
        return Action(name=aname, alias=alias,
                      doc=string(ctx, f"{key}.doc", table.get("doc", "")),
                      modifies=frozenset(modifies) | named,
                      location=ctx.locate(f"{key}.name", aname),
                      bindings=tuple(bindings), **exprs)
    except SpecError as exc:
        raise err(ctx, f"{key}.name", exc.message) from None


__all__ = ["Binding", "dump_spec", "load_spec", "loads_spec"]
