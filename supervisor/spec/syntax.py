"""The boolean expression language: a hand-written parser to sympy and a printer back.

Grammar, loosest binding first (all binary operators but ``->`` are left-associative)::

    expr    := iff
    iff     := implies [ "<->" implies ]        (non-associative: a <-> b <-> c needs parentheses)
    implies := or [ "->" implies ]              (right-associative: a -> b -> c = a -> (b -> c))
    or      := xor { "|" xor }
    xor     := and { "^" and }
    and     := unary { "&" unary }
    unary   := "~" unary | atom
    atom    := IDENT | "true" | "false" | "(" expr ")"

Identifiers are ASCII letters, digits and ``_`` starting with a letter or ``_``.
Text is never handed to ``eval`` or ``sympify``: tokens are built into sympy
objects directly.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import sympy
from sympy.logic.boolalg import (
    And,
    Boolean,
    BooleanFalse,
    BooleanTrue,
    Equivalent,
    Implies,
    Not,
    Or,
    Xor,
)

from supervisor.errors import ExprError, SpecError, did_you_mean

KEYWORDS = ("true", "false")
OPERATORS = ("<->", "->", "~", "&", "|", "^", "(", ")")


@dataclass(frozen=True)
class Token:
    kind: str  # "ident", "op", "end"
    text: str
    offset: int



def named_predicates(text: str) -> frozenset[str]:
    """The predicates an expression's text names, whether or not its value depends on them
    (``x -> x`` names ``x``): an action's frame is taken from what the spec says, not from
    the simplified formula (docs/semantics.md)."""
    return frozenset(t.text for t in tokenize(text) if t.kind == "ident" and t.text not in KEYWORDS)


def tokenize(text: str) -> list[Token]:
    tokens: list[Token] = []
    i = 0
    while i < len(text):
        c = text[i]
        if c in " \t\r\n":
            i += 1
            continue
        if c.isascii() and (c.isalpha() or c == "_"):
            j = i + 1
            while j < len(text) and text[j].isascii() and (text[j].isalnum() or text[j] == "_"):
                j += 1
            tokens.append(Token("ident", text[i:j], i))
            i = j
            continue
        for op in OPERATORS:
            if text.startswith(op, i):
                tokens.append(Token("op", op, i))
                i += len(op)
                break
        else:
            hint = ""
            if c == "!":
                hint = " (negation is '~')"
            elif c == "=" or text.startswith("=>", i):
                hint = " (implication is '->', equivalence is '<->')"
            elif c in {"-", "<"}:
                hint = " (did you mean '->' or '<->'?)"
            raise ExprError(
                f"unexpected character {c!r}{hint}; allowed: identifiers, true, false, "
                "~ & ^ | -> <-> and parentheses",
                text,
                i,
            )
    tokens.append(Token("end", "", len(text)))
    return tokens


class _Parser:
    def __init__(self, text: str, names: tuple[str, ...] | None) -> None:
        self.text = text
        self.tokens = tokenize(text)
        self.pos = 0
        self.names = names
        self.symbols: dict[str, sympy.Symbol] = {}

    def peek(self) -> Token:
        return self.tokens[self.pos]

    def take(self) -> Token:
        tok = self.tokens[self.pos]
        self.pos += 1
        return tok

    def fail(self, message: str, tok: Token) -> ExprError:
        return ExprError(message, self.text, tok.offset)

    def at(self, op: str) -> bool:
        tok = self.peek()
        return tok.kind == "op" and tok.text == op

    def parse(self) -> Boolean:
        if self.peek().kind == "end":
            raise self.fail("empty expression", self.peek())
        expr = self.iff()
        tok = self.peek()
        if tok.kind != "end":
            raise self.fail(f"unexpected {tok.text!r} after a complete expression", tok)
        return expr

    def iff(self) -> Boolean:
        left = self.implies()
        if self.at("<->"):
            self.take()
            right = self.implies()
            if self.at("<->"):
                raise self.fail("'<->' is non-associative: add parentheses", self.peek())
            return Equivalent(left, right)
        return left

    def implies(self) -> Boolean:
        left = self.or_()
        if self.at("->"):
            self.take()
            return Implies(left, self.implies())
        return left

    def _chain(self, op: str, sub: Callable[[], Boolean], build: Callable[..., Boolean]) -> Boolean:
        parts = [sub()]
        while self.at(op):
            self.take()
            parts.append(sub())
        return parts[0] if len(parts) == 1 else build(*parts)

    def or_(self) -> Boolean:
        return self._chain("|", self.xor, Or)

    def xor(self) -> Boolean:
        return self._chain("^", self.and_, Xor)

    def and_(self) -> Boolean:
        return self._chain("&", self.unary, And)

    def unary(self) -> Boolean:
        if self.at("~"):
            self.take()
            return Not(self.unary())
        return self.atom()

    def atom(self) -> Boolean:
        tok = self.take()
        if tok.kind == "op" and tok.text == "(":
            inner = self.iff()
            if not self.at(")"):
                raise self.fail(f"expected ')' to close the '(' at column {tok.offset + 1}",
                                self.peek())
            self.take()
            return inner
        if tok.kind == "ident":
            if tok.text == "true":
                return sympy.true
            if tok.text == "false":
                return sympy.false
            if self.names is not None and tok.text not in self.names:
                raise self.fail(
                    f"unknown predicate {tok.text!r}" + did_you_mean(tok.text, self.names)
                    + f"; declared: {', '.join(self.names)}",
                    tok,
                )
            if tok.text not in self.symbols:
                self.symbols[tok.text] = sympy.Symbol(tok.text)
            return self.symbols[tok.text]
        if tok.kind == "end":
            raise self.fail("unexpected end of expression", tok)
        raise self.fail(f"unexpected {tok.text!r}; expected a predicate, true, false, '~' "
                        "or '('", tok)


def parse_expr(text: str, names: Iterable[str] | None = None) -> Boolean:
    """Parse ``text`` into a sympy Boolean; with ``names``, reject any other identifier."""
    if not isinstance(text, str):
        raise SpecError(f"an expression must be a string, got {type(text).__name__}")
    try:
        return _Parser(text, None if names is None else tuple(names)).parse()
    except RecursionError:
        raise ExprError("expression nested too deeply", text, 0) from None


# -- printing -------------------------------------------------------------------------------
_PREC = {"iff": 1, "implies": 2, "or": 3, "xor": 4, "and": 5, "not": 6, "atom": 7}


def to_text(expr: Boolean) -> str:
    """Print an expression in the spec language; ``parse_expr(to_text(e)) == e``."""
    return _print(expr)[0]


def _wrap(part: tuple[str, int], minimum: int) -> str:
    text, prec = part
    return text if prec >= minimum else f"({text})"


def _print(expr: Boolean) -> tuple[str, int]:
    if isinstance(expr, BooleanTrue):
        return "true", _PREC["atom"]
    if isinstance(expr, BooleanFalse):
        return "false", _PREC["atom"]
    if isinstance(expr, sympy.Symbol):
        return expr.name, _PREC["atom"]
    if isinstance(expr, Not):
        return "~" + _wrap(_print(expr.args[0]), _PREC["not"]), _PREC["not"]
    for cls, op, key in ((And, " & ", "and"), (Xor, " ^ ", "xor"), (Or, " | ", "or")):
        if isinstance(expr, cls):
            prec = _PREC[key]
            return op.join(_wrap(_print(a), prec + 1) for a in expr.args), prec
    if isinstance(expr, Implies):
        a, b = expr.args
        prec = _PREC["implies"]
        return f"{_wrap(_print(a), prec + 1)} -> {_wrap(_print(b), prec)}", prec
    if isinstance(expr, Equivalent):
        args = list(expr.args)
        prec = _PREC["iff"]
        if len(args) == 2:
            left, right = _wrap(_print(args[0]), prec + 1), _wrap(_print(args[1]), prec + 1)
            return f"{left} <-> {right}", prec
        pairs = [Equivalent(x, y) for x, y in itertools.pairwise(args)]
        return _print(And(*pairs))
    raise SpecError(f"cannot print {type(expr).__name__} in the spec language: {expr}")
