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

import json
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sympy.logic.boolalg import Boolean

from supervisor.errors import (
    DedsError,
    Location,
    SpecError,
    SpecFileError,
    SpecSyntaxError,
    did_you_mean,
)
from supervisor.ir import Action, Binding, Constraint, Predicate, Spec
from supervisor.spec.syntax import ExprError, parse_expr, to_text

CORE_KEYS = ("name", "doc", "domain", "safety", "initial", "marked", "predicates", "actions")
ACTION_KEYS = ("name", "alias", "doc", "pre", "during", "effect", "modifies", "bindings")
BINDING_KEYS = ("controller", "symbol", "inputs", "outputs")
CONSTRAINT_KEYS = ("expr", "name", "doc")
PREDICATE_KEYS = ("doc", "controller", "inputs")


def _control_basis_keys() -> tuple[str, ...]:
    try:
        from supervisor.spec import controlbasis
    except ImportError:  # pragma: no cover - layer not installed
        return ()
    return tuple(getattr(controlbasis, "TOP_LEVEL_KEYS", ()))


@dataclass
class SourceContext:
    """The text being loaded, for turning key paths and offsets into line and column."""

    text: str
    file: str | None
    _strings: list[tuple[str, int, int, bool]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._strings = _scan_strings(self.text)

    def locate(self, key: str, value: str | None = None, offset: int = 0) -> Location:
        """Best location for ``value`` found at ``key`` (``offset`` characters into it)."""
        if value is None:
            return Location(self.file, key)
        hits = [s for s in self._strings if s[0] == value]
        if not hits:
            return Location(self.file, key)
        last = key.rsplit(".", 1)[-1].split("[", 1)[0]
        chosen = hits[0]
        if len(hits) > 1:
            for h in hits:
                line_start = self.text.rfind("\n", 0, h[1]) + 1
                if self.text[line_start:h[1]].lstrip().startswith(last):
                    chosen = h
                    break
        _, content_start, _, _ = chosen
        pos = content_start + min(offset, max(len(value), 0))
        line = self.text.count("\n", 0, pos) + 1
        line_start = self.text.rfind("\n", 0, pos) + 1
        line_end = self.text.find("\n", pos)
        src = self.text[line_start: line_end if line_end >= 0 else len(self.text)]
        return Location(self.file, key, line, pos - line_start + 1, src)


def _scan_strings(text: str) -> list[tuple[str, int, int, bool]]:
    """Every TOML string literal: (decoded value, content start, content end, is_literal)."""
    out: list[tuple[str, int, int, bool]] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "\"'":
            triple = text.startswith(c * 3, i)
            delim = c * 3 if triple else c
            start = i + len(delim)
            j = start
            while j < n:
                if c == '"' and text[j] == "\\":
                    j += 2
                    continue
                if text.startswith(delim, j):
                    break
                if not triple and text[j] == "\n":
                    break
                j += 1
            raw = text[start:j]
            value = raw
            if c == '"':
                try:
                    value = json.loads('"' + raw.replace("\n", "\\n").replace("\t", "\\t") + '"')
                except ValueError:
                    value = raw
            if triple and value.startswith("\n"):
                value = value[1:]
                start += 1
            out.append((value, start, j, c == "'"))
            i = j + len(delim)
            continue
        i += 1
    return out


def load_spec(path: str | os.PathLike[str], *, validate: bool = True) -> Spec:
    """Read and validate a spec file."""
    p = Path(path)
    text = read_spec_text(p)
    return loads_spec(text, filename=str(p), default_name=p.stem, validate=validate)


def read_spec_text(path: str | os.PathLike[str]) -> str:
    """The UTF-8 text of a spec file, or a :class:`DedsError` naming what is wrong."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecFileError(f"spec file not found: {p}") from None
    except IsADirectoryError:
        raise SpecFileError(f"spec path is a directory, not a file: {p}") from None
    except UnicodeDecodeError as exc:
        raise SpecSyntaxError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise SpecFileError(f"cannot read spec file {p}: {exc.strerror}") from None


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
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        where = f"{filename}: " if filename else ""
        raise SpecSyntaxError(f"{where}invalid TOML: {exc}") from None
    except RecursionError:
        raise SpecSyntaxError(f"{filename or 'spec'}: TOML nested too deeply") from None
    ctx = SourceContext(text, filename)
    spec = _build(data, ctx, default_name)
    if validate:
        from supervisor.spec.validate import validate_spec

        validate_spec(spec)
    return spec


def _err(ctx: SourceContext, key: str, message: str, value: str | None = None,
         offset: int = 0) -> SpecError:
    return SpecError(message, ctx.locate(key, value, offset))


def _typename(value: object) -> str:
    return {str: "string", int: "integer", float: "float", bool: "boolean", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def _check_keys(ctx: SourceContext, where: str, table: Mapping[str, Any],
                allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            raise _err(ctx, f"{where}.{k}" if where else k,
                       f"unknown key {k!r}" + did_you_mean(k, allowed)
                       + f"; allowed: {', '.join(allowed)}")


def _string(ctx: SourceContext, key: str, value: object) -> str:
    if not isinstance(value, str):
        raise _err(ctx, key, f"{key} must be a string, got {_typename(value)} {value!r}")
    return value


def _expr(ctx: SourceContext, key: str, value: object, names: tuple[str, ...]) -> Boolean:
    text = _string(ctx, key, value)
    try:
        return parse_expr(text, names)
    except ExprError as exc:
        raise SpecSyntaxError(exc.message,
                              ctx.locate(key, text, exc.offset)) from None


def _build(data: dict[str, Any], ctx: SourceContext, default_name: str) -> Spec:
    cb_keys = _control_basis_keys()
    _check_keys(ctx, "", data, CORE_KEYS + cb_keys)

    name = _string(ctx, "name", data.get("name", default_name))
    doc = _string(ctx, "doc", data.get("doc", ""))

    predicates = list(_predicates(ctx, data.get("predicates", {})))
    actions_extra: list[Action] = []
    if any(k in data for k in cb_keys):
        from supervisor.spec import controlbasis

        predicates, actions_extra = controlbasis.generate(data, predicates, ctx)
    names = tuple(p.name for p in predicates)
    if not names:
        raise _err(ctx, "predicates", "a spec needs at least one predicate in [predicates]")

    domain = _constraints(ctx, "domain", data.get("domain", []), names)
    safety = _constraints(ctx, "safety", data.get("safety", []), names)
    initial = _expr(ctx, "initial", data["initial"], names) if "initial" in data else None
    marked = _expr(ctx, "marked", data["marked"], names) if "marked" in data else None

    raw_actions = data.get("actions", [])
    if not isinstance(raw_actions, list):
        raise _err(ctx, "actions", f"actions must be an array of tables ([[actions]]), "
                   f"got {_typename(raw_actions)}")
    actions = [_action(ctx, i, a, names) for i, a in enumerate(raw_actions)] + actions_extra
    seen: dict[str, str] = {}
    for a in actions:
        for n in a.names:
            if n in seen:
                raise SpecError(f"action name {n!r} is used twice", a.location)
            seen[n] = a.name
    if not actions:
        raise _err(ctx, "actions", "a spec needs at least one action")
    try:
        return Spec(name=name, doc=doc, predicates=tuple(predicates), actions=tuple(actions),
                    domain=domain, safety=safety, initial=initial, marked=marked,
                    source=ctx.file)
    except DedsError as exc:
        if ctx.file and exc.location is None:
            raise SpecError(exc.message, Location(ctx.file)) from None
        raise


def _predicates(ctx: SourceContext, table: object) -> list[Predicate]:
    if not isinstance(table, dict):
        raise _err(ctx, "predicates", "predicates must be a table of name = \"doc\", got "
                   f"{_typename(table)}")
    out: list[Predicate] = []
    for pname, value in table.items():
        key = f"predicates.{pname}"
        inputs: tuple[str, ...] = ()
        if isinstance(value, str):
            pdoc, controller = value, None
        elif isinstance(value, dict):
            _check_keys(ctx, key, value, PREDICATE_KEYS)
            pdoc = _string(ctx, f"{key}.doc", value.get("doc", ""))
            controller = value.get("controller")
            if controller is not None:
                controller = _string(ctx, f"{key}.controller", controller)
            inputs = tuple(_string_list(ctx, f"{key}.inputs", value.get("inputs", [])))
        else:
            raise _err(ctx, key, f"{key} must be a doc string or a table, "
                       f"got {_typename(value)}")
        try:
            out.append(Predicate(pname, pdoc, controller, inputs))
        except SpecError as exc:
            raise _err(ctx, key, exc.message) from None
    return out


def _string_list(ctx: SourceContext, key: str, value: object) -> list[str]:
    if not isinstance(value, list):
        raise _err(ctx, key, f"{key} must be an array of strings, got {_typename(value)}")
    return [_string(ctx, f"{key}[{i}]", v) for i, v in enumerate(value)]


def _constraints(ctx: SourceContext, key: str, value: object,
                 names: tuple[str, ...]) -> tuple[Constraint, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list):
        raise _err(ctx, key, f"{key} must be an array of expressions, got {_typename(value)}")
    out: list[Constraint] = []
    for i, item in enumerate(value):
        k = f"{key}[{i}]"
        if isinstance(item, str):
            expr, label, cdoc, text = _expr(ctx, k, item, names), item, "", item
        elif isinstance(item, dict):
            _check_keys(ctx, k, item, CONSTRAINT_KEYS)
            if "expr" not in item:
                raise _err(ctx, k, f"{k} needs an 'expr'")
            text = _string(ctx, f"{k}.expr", item["expr"])
            expr = _expr(ctx, f"{k}.expr", text, names)
            label = _string(ctx, f"{k}.name", item.get("name", text))
            cdoc = _string(ctx, f"{k}.doc", item.get("doc", ""))
        else:
            raise _err(ctx, k, f"{k} must be an expression string or a table, "
                       f"got {_typename(item)}")
        out.append(Constraint(expr, label, cdoc, ctx.locate(k, text)))
    return tuple(out)


def _action(ctx: SourceContext, i: int, table: object, names: tuple[str, ...]) -> Action:
    key = f"actions[{i}]"
    if not isinstance(table, dict):
        raise _err(ctx, key, f"{key} must be a table, got {_typename(table)}")
    _check_keys(ctx, key, table, ACTION_KEYS)
    if "name" not in table:
        raise _err(ctx, key, f"{key} needs a 'name'")
    aname = _string(ctx, f"{key}.name", table["name"])
    if not aname.strip():
        raise _err(ctx, f"{key}.name", "an action name must not be empty", aname)
    alias = table.get("alias")
    if alias is not None:
        alias = _string(ctx, f"{key}.alias", alias)
    modifies = _string_list(ctx, f"{key}.modifies", table.get("modifies", []))
    for j, m in enumerate(modifies):
        if m not in names:
            raise _err(ctx, f"{key}.modifies[{j}]",
                       f"unknown predicate {m!r} in modifies" + did_you_mean(m, names), m)
    exprs = {k: _expr(ctx, f"{key}.{k}", table.get(k, "true"), names)
             for k in ("pre", "during", "effect")}
    raw_bindings = table.get("bindings", [])
    if not isinstance(raw_bindings, list):
        raise _err(ctx, f"{key}.bindings", "bindings must be an array of tables, got "
                   f"{_typename(raw_bindings)}")
    bindings = []
    for j, b in enumerate(raw_bindings):
        bk = f"{key}.bindings[{j}]"
        if not isinstance(b, dict):
            raise _err(ctx, bk, f"{bk} must be a table, got {_typename(b)}")
        _check_keys(ctx, bk, b, BINDING_KEYS)
        try:
            bindings.append(Binding(
                controller=_string(ctx, f"{bk}.controller", b.get("controller", "")),
                symbol=_string(ctx, f"{bk}.symbol", b.get("symbol", "")),
                inputs=tuple(_string_list(ctx, f"{bk}.inputs", b.get("inputs", []))),
                outputs=tuple(_string_list(ctx, f"{bk}.outputs", b.get("outputs", [])))))
        except SpecError as exc:
            raise _err(ctx, bk, exc.message) from None
    try:
        return Action(name=aname, alias=alias,
                      doc=_string(ctx, f"{key}.doc", table.get("doc", "")),
                      modifies=frozenset(modifies), location=ctx.locate(f"{key}.name", aname),
                      bindings=tuple(bindings), **exprs)
    except SpecError as exc:
        raise _err(ctx, f"{key}.name", exc.message) from None


# -- writing ------------------------------------------------------------------------------
def _q(text: str) -> str:
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _is_bare(key: str) -> bool:
    return bool(key) and all(c.isascii() and (c.isalnum() or c in "_-") for c in key)


def dump_spec(spec: Spec) -> str:
    """TOML text for ``spec`` in the core format (control-basis layers are written expanded).

    ``loads_spec(dump_spec(s)) == s`` for every valid spec.
    """
    lines = [f"name = {_q(spec.name)}"]
    if spec.doc:
        lines.append(f"doc = {_q(spec.doc)}")
    for key, cons in (("domain", spec.domain), ("safety", spec.safety)):
        items = []
        for c in cons:
            text = to_text(c.expr)
            if c.label == text and not c.doc:
                items.append(f"  {_q(text)},")
            else:
                extra = f", doc = {_q(c.doc)}" if c.doc else ""
                items.append(f"  {{ expr = {_q(text)}, name = {_q(c.label)}{extra} }},")
        lines.append(f"{key} = [" + ("\n" + "\n".join(items) + "\n" if items else "") + "]")
    if spec.initial is not None:
        lines.append(f"initial = {_q(to_text(spec.initial))}")
    if spec.marked is not None:
        lines.append(f"marked = {_q(to_text(spec.marked))}")
    lines += ["", "[predicates]"]
    for p in spec.predicates:
        if p.controller is None and not p.inputs:
            lines.append(f"{p.name} = {_q(p.doc)}")
        else:
            parts = [f"doc = {_q(p.doc)}"]
            if p.controller is not None:
                parts.append(f"controller = {_q(p.controller)}")
            parts.append("inputs = [" + ", ".join(_q(x) for x in p.inputs) + "]")
            lines.append(f"{p.name} = {{ {', '.join(parts)} }}")
    for a in spec.actions:
        lines += ["", "[[actions]]", f"name = {_q(a.name)}"]
        if a.alias is not None:
            lines.append(f"alias = {_q(a.alias)}")
        if a.doc:
            lines.append(f"doc = {_q(a.doc)}")
        lines.append(f"pre = {_q(to_text(a.pre))}")
        lines.append(f"during = {_q(to_text(a.during))}")
        lines.append(f"effect = {_q(to_text(a.effect))}")
        lines.append("modifies = [" + ", ".join(_q(m) for m in sorted(a.modifies)) + "]")
        if a.bindings:
            lines.append("bindings = [" + ", ".join(
                f"{{ controller = {_q(b.controller)}, symbol = {_q(b.symbol)}, inputs = ["
                + ", ".join(_q(x) for x in b.inputs) + "], outputs = ["
                + ", ".join(_q(x) for x in b.outputs) + "] }" for b in a.bindings) + "]")
    return "\n".join(lines) + "\n"


__all__ = ["Binding", "dump_spec", "load_spec", "loads_spec"]
