"""Spec source text: TOML parsing, the locations of keys and values, and typed readers.

Every reader of a spec's TOML (the core sections, the control basis) goes through these, so
an error names the file, line and column of the bad value and what is allowed.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sympy.logic.boolalg import Boolean

from supervisor.errors import (
    ExprError,
    Location,
    SpecError,
    SpecFileError,
    SpecSyntaxError,
    did_you_mean,
)
from supervisor.spec.syntax import parse_expr


@dataclass
class SourceContext:
    """The text being loaded, for turning key paths and offsets into line and column."""

    text: str
    file: str | None
    _strings: list[tuple[str, int, int, bool]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._strings = scan_strings(self.text)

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


def scan_strings(text: str) -> list[tuple[str, int, int, bool]]:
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


def read_spec_text(path: str | os.PathLike[str]) -> str:
    """The UTF-8 text of a spec file, or a :class:`DedsError` naming what is wrong."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise SpecFileError(f"spec file not found: {p}") from None
    except IsADirectoryError:
        raise SpecFileError(f"spec path is a directory, not a file: {p}") from None
    except UnicodeDecodeError as exc:
        raise SpecSyntaxError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise SpecFileError(f"cannot read spec file {p}: {exc.strerror}") from None


def err(ctx: SourceContext, key: str, message: str, value: str | None = None,
         offset: int = 0) -> SpecError:
    return SpecError(message, ctx.locate(key, value, offset))


def typename(value: object) -> str:
    return {str: "string", int: "integer", float: "float", bool: "boolean", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def check_keys(ctx: SourceContext, where: str, table: Mapping[str, Any],
                allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            raise err(ctx, f"{where}.{k}" if where else k,
                       f"unknown key {k!r}" + did_you_mean(k, allowed)
                       + f"; allowed: {', '.join(allowed)}")


def string(ctx: SourceContext, key: str, value: object) -> str:
    if not isinstance(value, str):
        raise err(ctx, key, f"{key} must be a string, got {typename(value)} {value!r}")
    return value


def expr_at(ctx: SourceContext, key: str, value: object, names: tuple[str, ...]) -> Boolean:
    text = string(ctx, key, value)
    try:
        return parse_expr(text, names)
    except ExprError as exc:
        raise SpecSyntaxError(exc.message,
                              ctx.locate(key, text, exc.offset)) from None


def string_list(ctx: SourceContext, key: str, value: object) -> list[str]:
    if not isinstance(value, list):
        raise err(ctx, key, f"{key} must be an array of strings, got {typename(value)}")
    return [string(ctx, f"{key}[{i}]", v) for i, v in enumerate(value)]
