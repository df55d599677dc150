"""The expression parser and printer, against sympy's own constructors and evaluation."""

from __future__ import annotations

import itertools

import pytest
import sympy
from sympy.logic.boolalg import And, Equivalent, Implies, Not, Or, Xor

from supervisor.errors import ExprError, SpecSyntaxError
from supervisor.logic.valuations import evaluate
from supervisor.spec.syntax import parse_expr, to_text

a, b, c, d = sympy.symbols("a b c d")
NAMES = ("a", "b", "c", "d")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a", a),
        ("true", sympy.true),
        ("false", sympy.false),
        ("~a", Not(a)),
        ("~~a", a),
        ("a & b | c", Or(And(a, b), c)),
        ("a | b & c", Or(a, And(b, c))),
        ("a ^ b & c", Xor(a, And(b, c))),
        ("a | b ^ c", Or(a, Xor(b, c))),
        ("a -> b -> c", Implies(a, Implies(b, c))),
        ("a | b -> c", Implies(Or(a, b), c)),
        ("a -> b <-> c", Equivalent(Implies(a, b), c)),
        ("~a & b", And(Not(a), b)),
        ("~(a & b)", Not(And(a, b))),
        ("(a <-> b) <-> c", Equivalent(Equivalent(a, b), c)),
        ("  a\n&\tb ", And(a, b)),
    ],
)
def test_precedence_matches_documented_grammar(text: str, expected: sympy.Basic) -> None:
    assert parse_expr(text, NAMES) == expected


@pytest.mark.parametrize(
    ("text", "column", "fragment"),
    [
        ("a &", 4, "unexpected end"),
        ("a && b", 4, "unexpected '&'"),
        ("(a | b", 7, "expected ')'"),
        ("a | e", 5, "unknown predicate 'e'"),
        ("a ! b", 3, "negation is '~'"),
        ("a => b", 3, "'->'"),
        ("a <-> b <-> c", 9, "non-associative"),
        ("", 1, "empty expression"),
        ("a b", 3, "after a complete expression"),
        ("a $ b", 3, "unexpected character '$'"),
    ],
)
def test_syntax_errors_name_the_column(text: str, column: int, fragment: str) -> None:
    with pytest.raises(ExprError) as info:
        parse_expr(text, NAMES)
    assert info.value.offset + 1 == column
    assert fragment in info.value.message
    assert isinstance(info.value, SpecSyntaxError) and isinstance(info.value, ValueError)


def test_unknown_name_suggests_close_match() -> None:
    with pytest.raises(ExprError, match=r"did you mean 'p10'"):
        parse_expr("p1 | p100", ("p1", "p10"))


def test_parser_never_evaluates_python() -> None:
    with pytest.raises(SpecSyntaxError):
        parse_expr("__import__('os').system('true')", None)


EXPRS = ["a", "~a", "a & b & c", "a | ~b", "a ^ b ^ c", "a -> b -> c", "(a -> b) -> c",
         "(a <-> b) & (c | ~d)", "~(a | b) <-> (c ^ d)", "a & (b | c) & ~(d -> a)",
         "(a | b) ^ (c & d)", "~(a <-> b)", "true & a", "false | (a -> false)"]


@pytest.mark.parametrize("text", EXPRS)
def test_print_parse_round_trip(text: str) -> None:
    e = parse_expr(text, NAMES)
    assert parse_expr(to_text(e), NAMES) == e


@pytest.mark.parametrize("text", EXPRS)
def test_evaluation_agrees_with_sympy_substitution(text: str) -> None:
    e = parse_expr(text, NAMES)
    for bits in itertools.product((False, True), repeat=4):
        val = dict(zip(NAMES, bits, strict=True))
        oracle = e.subs({sympy.Symbol(k): v for k, v in val.items()})
        assert evaluate(e, val) == bool(oracle)
