"""Hypothesis strategies for predicate names and boolean expressions over them (as trees, sympy
values and spec text in every style the parser accepts); re-exported by
:mod:`supervisor.testing.strategies`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import Any, TypeAlias

from supervisor.errors import require

require("hypothesis", "test")  # raises MissingDependencyError with the install hint

import sympy  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from sympy.logic.boolalg import (  # noqa: E402
    And,
    Boolean,
    Equivalent,
    Implies,
    Not,
    Or,
    Xor,
)

from supervisor.ir import RESERVED, is_identifier  # noqa: E402

#: A formula as a plain tree: ``("var", name)``, ``("const", bool)``, ``("not", t)``, or
#: ``(op, t1, t2, ...)`` with ``op`` in ``and or xor`` (two or more children) and
#: ``implies iff`` (exactly two).
ExprTree: TypeAlias = tuple[Any, ...]


_PREC = {"iff": 1, "implies": 2, "or": 3, "xor": 4, "and": 5, "not": 6, "var": 7, "const": 7}


_SYMBOL = {"and": "&", "or": "|", "xor": "^", "implies": "->", "iff": "<->"}


STYLES = ("minimal", "full", "spaced", "tight")


# -- names ----------------------------------------------------------------------------------
@lru_cache(maxsize=64)
def identifiers(max_size: int = 8) -> st.SearchStrategy[str]:
    """Identifiers of the spec language (never a keyword of the expression or CTL language)."""
    first = st.sampled_from("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_")
    rest = st.text("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_",
                   max_size=max(0, max_size - 1))
    return st.builds(lambda a, b: a + b, first, rest).filter(
        lambda s: s not in RESERVED and is_identifier(s))


def predicate_names(min_size: int = 1, max_size: int = 4, *,
                    style: str | None = None) -> st.SearchStrategy[tuple[str, ...]]:
    """Distinct predicate names; ``style="p"`` gives ``p1 … pn`` (the paper's), default mixes."""
    numbered = st.integers(min_size, max_size).map(
        lambda n: tuple(f"p{i + 1}" for i in range(n)))
    free = st.lists(identifiers(), min_size=min_size, max_size=max_size,
                    unique=True).map(tuple)
    if style == "p":
        return numbered
    if style == "free":
        return free
    return st.one_of(numbered, free)


# -- expressions ----------------------------------------------------------------------------
def expression_trees(names: Sequence[str], *, max_leaves: int = 8,
                     constants: bool = True) -> st.SearchStrategy[ExprTree]:
    """Formula trees over ``names`` (see :data:`ExprTree`)."""
    return _expression_trees(tuple(names), max_leaves, constants)


@lru_cache(maxsize=256)
def _expression_trees(names: tuple[str, ...], max_leaves: int,
                      constants: bool) -> st.SearchStrategy[ExprTree]:
    leaf_options: list[st.SearchStrategy[ExprTree]] = []
    if names:
        leaf_options.append(st.sampled_from(names).map(lambda n: ("var", n)))
    if constants or not names:
        leaf_options.append(st.booleans().map(lambda b: ("const", b)))
    leaves = st.one_of(*leaf_options)

    def extend(sub: st.SearchStrategy[ExprTree]) -> st.SearchStrategy[ExprTree]:
        nary = st.tuples(st.sampled_from(("and", "or", "xor")),
                         st.lists(sub, min_size=2, max_size=3)).map(
            lambda p: (p[0], *p[1]))
        binary = st.tuples(st.sampled_from(("implies", "iff")), sub, sub)
        return st.one_of(sub.map(lambda t: ("not", t)), nary, binary)

    return st.recursive(leaves, extend, max_leaves=max_leaves)


def tree_to_sympy(tree: ExprTree) -> Boolean:
    """The sympy Boolean of a formula tree (built with sympy's usual auto-simplification)."""
    op = tree[0]
    if op == "var":
        return sympy.Symbol(tree[1])
    if op == "const":
        return sympy.true if tree[1] else sympy.false
    args = [tree_to_sympy(t) for t in tree[1:]]
    builders: dict[str, Callable[..., Boolean]] = {
        "not": Not, "and": And, "or": Or, "xor": Xor, "implies": Implies, "iff": Equivalent}
    return builders[op](*args)


def render(tree: ExprTree, style: str = "minimal") -> str:
    """Spec-language text of a tree.

    ``minimal`` uses only the parentheses the precedence needs, ``full`` wraps every
    compound subformula, ``spaced`` adds redundant spaces/newlines and parentheses,
    ``tight`` has no spaces at all.
    """
    if style not in STYLES:
        raise ValueError(f"unknown style {style!r}; one of {', '.join(STYLES)}")
    text, _ = _render(tree, style)
    return f"  {text}\n" if style == "spaced" else text


def _render(tree: ExprTree, style: str) -> tuple[str, int]:
    op = tree[0]
    if op == "var":
        return tree[1], _PREC["var"]
    if op == "const":
        return ("true" if tree[1] else "false"), _PREC["const"]
    prec = _PREC[op]
    full = style in ("full", "spaced")

    def child(t: ExprTree, minimum: int) -> str:
        text, p = _render(t, style)
        if p < 7 and (full or p < minimum):
            return f"( {text} )" if style == "spaced" else f"({text})"
        return text

    if op == "not":
        return "~" + child(tree[1], prec), prec
    sep = {"tight": "{}", "spaced": "  {}\t"}.get(style, " {} ").format(_SYMBOL[op])
    if op == "implies":  # right-associative
        return sep.join((child(tree[1], prec + 1), child(tree[2], prec))), prec
    return sep.join(child(t, prec + 1) for t in tree[1:]), prec


def expressions(names: Sequence[str], *, max_leaves: int = 8,
                constants: bool = True) -> st.SearchStrategy[Boolean]:
    """sympy Boolean formulas over ``names`` (what the parser produces)."""
    return _expressions(tuple(names), max_leaves, constants)


@lru_cache(maxsize=256)
def _expressions(names: tuple[str, ...], max_leaves: int,
                 constants: bool) -> st.SearchStrategy[Boolean]:
    return _expression_trees(names, max_leaves, constants).map(tree_to_sympy)


def expression_texts(names: Sequence[str], *, max_leaves: int = 8,
                     constants: bool = True) -> st.SearchStrategy[str]:
    """Spec-language text of formulas over ``names``, in every :func:`render` style."""
    return st.builds(render, expression_trees(names, max_leaves=max_leaves,
                                              constants=constants), st.sampled_from(STYLES))
