"""Grammar-aware mutations of spec TOML text, seeded and deterministic.

Used by the fuzz command (``python -m tests.fuzz``) and by the property tests. Every
mutation keeps the text a ``str``; many keep it valid TOML so that the input reaches
the spec builder, the expression parser and the semantic validation.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable

KEYS = ("name", "doc", "domain", "safety", "initial", "marked", "predicates", "actions",
        "alias", "pre", "during", "effect", "modifies", "bindings", "expr", "controller",
        "inputs", "outputs", "symbol", "prre", "Name", "p1", "p99", "true", "")
TOKENS = ("[predicates]\n", "[[actions]]\n", "[[predicates]]\n", "[actions]\n",
          "[predicates.p1]\n", "[actions.x]\n", "\n", "=", '"', "'", '"""', "'''", "[", "]",
          "{", "}", ",", "#", ".", "\\", "\\u0000", "\\uD800", "\\U0010FFFF", "\x00", "\x7f",
          "\ufeff", "Φ", "\u2028", "\r\n", "\t", " = ", 'name = "a"\n', "modifies = []\n",
          'pre = "p1"\n', "p1 = \"\"\n", "->", "<->", "~", "&", "|", "^", "(", ")", "true",
          "false", "1979-05-27", "inf", "nan", "0x1F", "1e400")
CHARS = "()~&|^-<>=[]{}\"',.#\\ \n\t_0123456789aAzZpΦ\x00\x1f\x7f\u00e9\u200b"
VALUES = ('1', '-0', '1.5', 'true', '[]', '{}', '[1, "a"]', '"x"', "'''multi\nline'''",
          '""', '"p1 -> "', '"~~~~"', '[["a"]]', '{ expr = 1 }', '{ expr = "p1", name = 2 }',
          '1979-05-27T07:32:00Z', '"p1 p2"', '["p1", "p1"]', '"true"', '[""]', "inf")
NAMES = ("p1", "p2", "p3", "p5", "p10", "x", "q", "true", "false", "E", "AG", "_", "p_1")
_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')


def expression(rng: random.Random) -> str:
    """A random expression text: well-formed, malformed, huge or deeply nested."""
    kind = rng.randrange(8)
    name = rng.choice(NAMES)
    if kind == 0:  # deep parentheses
        d = rng.choice((1, 5, 50, 140, 300, 1000))
        return "(" * d + name + ")" * d
    if kind == 1:  # deep negation
        return "~" * rng.choice((2, 50, 500, 3000)) + name
    if kind == 2:  # long chains
        op = rng.choice((" & ", " | ", " ^ ", " -> ", " <-> "))
        return op.join(rng.choice(NAMES) for _ in range(rng.choice((2, 10, 200, 2000))))
    if kind == 3:  # random token soup
        return "".join(rng.choice(("p1", "p2", "~", "&", "|", "^", "->", "<->", "(", ")",
                                   " ", "true", "false", "!", "=>", "-", "<"))
                       for _ in range(rng.randrange(1, 20)))
    if kind == 4:
        return "".join(rng.choice(CHARS) for _ in range(rng.randrange(0, 12)))
    if kind == 5:
        return rng.choice(("", " ", "p1 <-> p2 <-> p3", "p1 p2", "(p1", "p1)", "p1 &",
                           "-> p1", "p1 - > p2", "p1 = p2", "ʃ", "p1\\n", "P1", "p11",
                           "p1 => p2", "!p1", "p1 && p2", "p1 || p2", "p1 == p2"))
    a, b = rng.choice(NAMES), rng.choice(NAMES)
    return rng.choice((f"{a} -> {b}", f"~({a} & {b})", f"{a} | ~{a}", f"{a} & ~{a}",
                       f"({a} <-> {b}) ^ {a}"))


def _pos(rng: random.Random, text: str) -> int:
    return rng.randrange(len(text) + 1)


def flip_char(rng: random.Random, text: str) -> str:
    if not text:
        return rng.choice(CHARS)
    i = rng.randrange(len(text))
    return text[:i] + rng.choice(CHARS) + text[i + 1:]


def insert_token(rng: random.Random, text: str) -> str:
    i = _pos(rng, text)
    return text[:i] + rng.choice(TOKENS) + text[i:]


def delete_span(rng: random.Random, text: str) -> str:
    i = _pos(rng, text)
    return text[:i] + text[i + rng.randrange(1, 20):]


def line_edit(rng: random.Random, text: str) -> str:
    lines = text.split("\n")
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    op = rng.randrange(3)
    if op == 0:
        lines.insert(j, lines[i])
    elif op == 1:
        del lines[i]
    else:
        lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines)


def replace_string(rng: random.Random, text: str) -> str:
    """Replace one string literal's content, mostly by an expression text."""
    spans = [m.span() for m in _STRING.finditer(text)]
    if not spans:
        return insert_token(rng, text)
    a, b = rng.choice(spans)
    content = expression(rng) if rng.random() < 0.8 else rng.choice(NAMES)
    content = content.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return text[:a] + '"' + content + '"' + text[b:]


def replace_value(rng: random.Random, text: str) -> str:
    """Replace the value of one ``key = value`` line by a value of another type."""
    lines = text.split("\n")
    idx = [i for i, line in enumerate(lines) if " = " in line]
    if not idx:
        return insert_token(rng, text)
    i = rng.choice(idx)
    key = lines[i].split(" = ", 1)[0]
    lines[i] = f"{key} = {rng.choice(VALUES)}"
    return "\n".join(lines)


def rename_key(rng: random.Random, text: str) -> str:
    lines = text.split("\n")
    idx = [i for i, line in enumerate(lines) if " = " in line]
    if not idx:
        return insert_token(rng, text)
    i = rng.choice(idx)
    value = lines[i].split(" = ", 1)[1]
    lines[i] = f"{rng.choice(KEYS)} = {value}"
    return "\n".join(lines)


def add_line(rng: random.Random, text: str) -> str:
    """Add a ``key = value`` line somewhere (often a duplicate or unknown key)."""
    lines = text.split("\n")
    value = (f'"{expression(rng)}"'.replace("\\", "\\\\") if rng.random() < 0.5
             else rng.choice(VALUES))
    lines.insert(rng.randrange(len(lines) + 1), f"{rng.choice(KEYS)} = {value}")
    return "\n".join(lines)


def splice(rng: random.Random, text: str) -> str:
    if not text:
        return text
    a = rng.randrange(len(text))
    b = min(len(text), a + rng.randrange(1, 200))
    i = _pos(rng, text)
    return text[:i] + text[a:b] + text[i:]


def truncate(rng: random.Random, text: str) -> str:
    return text[:_pos(rng, text)]


MUTATIONS: tuple[Callable[[random.Random, str], str], ...] = (
    flip_char, insert_token, delete_span, line_edit, replace_string, replace_string,
    replace_string, replace_value, replace_value, rename_key, add_line, add_line, splice,
    truncate)


#: Mutations that mostly keep the text valid TOML, so the input reaches the spec builder.
STRUCTURED: tuple[Callable[[random.Random, str], str], ...] = (
    replace_string, replace_string, replace_value, rename_key, add_line, line_edit)


def mutate(text: str, seed: int, rounds: int = 3) -> str:
    """``rounds`` random mutations of ``text``, reproducible from ``seed``.

    Two inputs in three use only :data:`STRUCTURED` mutations (valid TOML, invalid
    spec); the rest mix in character-level damage.
    """
    rng = random.Random(seed)
    ops = STRUCTURED if rng.random() < 2 / 3 else MUTATIONS
    for _ in range(rounds):
        text = rng.choice(ops)(rng, text)
    return text
