"""CTL formulas over a spec's predicates: the syntax tree (:class:`Formula`) and the parser
(:func:`parse_ctl`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from supervisor.errors import CTLSyntaxError, did_you_mean

UNARY = ("EX", "AX", "EF", "AF", "EG", "AG")


KEYWORDS = (*UNARY, "E", "A", "U", "true", "false")


@dataclass(frozen=True)
class Formula:
    """A CTL formula tree: ``op`` is a predicate name for atoms."""

    op: str
    args: tuple[Formula, ...] = ()

    def __str__(self) -> str:
        o, a = self.op, self.args
        if not a:
            return o
        if o == "~":
            return f"~{_paren(a[0])}"
        if o in UNARY:
            return f"{o} {_paren(a[0])}"
        if o in ("EU", "AU"):
            return f"{o[0]} [{a[0]} U {a[1]}]"
        return f"{_paren(a[0], o)} {o} {_paren(a[1], o)}"


def _paren(f: Formula, parent: str = "") -> str:
    if not f.args or f.op in ("~", "EU", "AU") or (f.op == parent and parent in "&|^"):
        return str(f)
    return f"({f})"


# -- parsing --------------------------------------------------------------------------------
_OPS = ("<->", "->", "~", "&", "|", "^", "(", ")", "[", "]")


def scan(text: str, ops: tuple[str, ...],
         bad: Callable[[int, str], Exception]) -> list[tuple[str, int]]:
    """Tokens of a formula language: ASCII identifiers and the operators ``ops`` (longest
    first), each with its offset, then ``("", len(text))``; ``bad(offset, char)`` is raised
    at any other character. Shared by CTL and the LTL of the Promela export."""
    out: list[tuple[str, int]] = []
    i = 0
    while i < len(text):
        c = text[i]
        if c.isspace():
            i += 1
            continue
        if c.isascii() and (c.isalpha() or c == "_"):
            j = i
            while j < len(text) and text[j].isascii() and (text[j].isalnum() or text[j] == "_"):
                j += 1
            out.append((text[i:j], i))
            i = j
            continue
        for op in ops:
            if text.startswith(op, i):
                out.append((op, i))
                i += len(op)
                break
        else:
            raise bad(i, c)
    out.append(("", len(text)))
    return out


def _tokens(text: str) -> list[tuple[str, int]]:
    return scan(text, _OPS, lambda i, c: CTLSyntaxError(_at(text, i,
                                                            f"unexpected character {c!r}")))


def _at(text: str, offset: int, message: str, width: int = 72) -> str:
    """``message`` at column ``offset + 1``, with the text around it and a caret."""
    lo = max(0, min(offset - width // 2, len(text) - width))
    shown = text[lo:lo + width]
    pre = "…" if lo > 0 else ""
    post = "…" if lo + width < len(text) else ""
    return (f"CTL column {offset + 1}: {message}\n    {pre}{shown}{post}\n"
            f"    {' ' * (len(pre) + offset - lo)}^")


#: the deepest formula tree accepted (the checker and the printer recurse on the tree)
MAX_DEPTH = 100


def depth(f: Formula) -> int:
    """The height of the formula tree (an atom: 1), without recursion."""
    best, stack = 0, [(f, 1)]
    while stack:
        g, d = stack.pop()
        best = max(best, d)
        stack.extend((a, d + 1) for a in g.args)
    return best


class TokenCursor:
    """A position in the tokens of :func:`scan`, for the recursive-descent parsers of CTL and
    of the Promela export's LTL; ``error(offset, message)`` builds their syntax error."""

    def __init__(self, text: str, toks: list[tuple[str, int]],
                 error: Callable[[int, str], Exception]) -> None:
        self.text, self.toks, self.error = text, toks, error
        self.i = 0

    def peek(self) -> str:
        return self.toks[self.i][0]

    def take(self, expected: str | None = None) -> str:
        tok, off = self.toks[self.i]
        if expected is not None and tok != expected:
            raise self.error(off, f"expected {expected!r}, found {tok or 'end of formula'!r}")
        self.i += 1
        return tok


class _Parser(TokenCursor):
    def __init__(self, text: str, names: tuple[str, ...]) -> None:
        super().__init__(text, _tokens(text),
                         lambda off, msg: CTLSyntaxError(_at(text, off, msg)))
        self.names = names
        self.nesting = 0

    def too_deep(self) -> CTLSyntaxError:
        return CTLSyntaxError(_at(self.text, self.toks[self.i][1],
                                  f"formula nested too deeply (more than {MAX_DEPTH} levels)"))

    def parse(self) -> Formula:
        f = self.iff()
        tok, off = self.toks[self.i]
        if tok:
            raise CTLSyntaxError(_at(self.text, off, f"unexpected {tok!r}"))
        if depth(f) > MAX_DEPTH:  # a long flat chain of binary operators
            raise CTLSyntaxError(_at(self.text, 0, f"formula nested too deeply (its tree has "
                                                  f"more than {MAX_DEPTH} levels)"))
        return f

    def iff(self) -> Formula:
        left = self.implies()
        if self.peek() == "<->":
            self.take()
            return Formula("<->", (left, self.implies()))
        return left

    def implies(self) -> Formula:
        parts = [self.binary(0)]  # right-associative, folded without recursion
        while self.peek() == "->":
            self.take()
            parts.append(self.binary(0))
        f = parts[-1]
        for left in reversed(parts[:-1]):
            f = Formula("->", (left, f))
        return f

    def binary(self, level: int) -> Formula:
        ops = ("|", "^", "&")
        if level == len(ops):
            return self.unary()
        left = self.binary(level + 1)
        while self.peek() == ops[level]:
            self.take()
            left = Formula(ops[level], (left, self.binary(level + 1)))
        return left

    def unary(self) -> Formula:
        self.nesting += 1
        if self.nesting > MAX_DEPTH:
            raise self.too_deep()
        try:
            return self._unary()
        finally:
            self.nesting -= 1

    def _unary(self) -> Formula:
        tok, off = self.toks[self.i]
        if tok == "~":
            self.take()
            return Formula("~", (self.unary(),))
        if tok in UNARY:
            self.take()
            return Formula(tok, (self.unary(),))
        if tok in ("E", "A"):
            self.take()
            self.take("[")
            left = self.iff()
            self.take("U")
            right = self.iff()
            self.take("]")
            return Formula(tok + "U", (left, right))
        if tok == "(":
            self.take()
            inner = self.iff()
            self.take(")")
            return inner
        if tok in ("true", "false"):
            self.take()
            return Formula(tok)
        if tok and (tok[0].isalpha() or tok[0] == "_") and tok not in KEYWORDS:
            if tok not in self.names:
                raise CTLSyntaxError(_at(self.text, off, f"unknown predicate {tok!r}"
                                         + did_you_mean(tok, self.names)))
            self.take()
            return Formula(tok)
        raise CTLSyntaxError(_at(self.text, off, f"expected a formula, found "
                                                 f"{tok or 'end of formula'!r}"))


def parse_ctl(text: str, predicates: tuple[str, ...]) -> Formula:
    """Parse a CTL formula over ``predicates``."""
    try:
        return _Parser(text, predicates).parse()
    except RecursionError:  # pragma: no cover - MAX_DEPTH keeps the parser below the limit
        raise CTLSyntaxError(f"CTL: formula nested too deeply (more than {MAX_DEPTH} levels)"
                             ) from None
