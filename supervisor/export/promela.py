"""Promela text of a supervisor's closed loop, for an independent check by SPIN.

The model is built from the spec's *formulas* and the supervisor's *control pattern*
only; it never uses the successor sets this package computes. SPIN therefore derives the
transients and outcomes itself (by the frame rule, the domain and ``during``/``effect``)
and checks, by exhaustive search from every initial state of the spec:

* every supervised state and every transient satisfies the safety constraints,
* the ``pre`` of every action the supervisor allows holds where it allows it,
* every allowed action has an outcome, and
* no deadlock: every reachable state has an allowed action (an outcome outside the
  supervisor, or an initial state the supervisor lacks, has none, so SPIN reports an
  *invalid end state*; the model has no valid end state).

The translation and the commands to run SPIN are described in docs/model-checking.md.
:func:`promela_model` is a pure function: running SPIN is in :mod:`supervisor.export.spin`.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass

import sympy
from sympy.logic.boolalg import (
    ITE,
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

from supervisor.analysis.ctl_syntax import TokenCursor, scan
from supervisor.automaton import Supervisor
from supervisor.errors import DedsError, did_you_mean
from supervisor.ir import Spec

#: the widest spec the model handles: states are one C ``int`` (the explicit engine's
#: own limit is 24 predicates)
MAX_PREDICATES = 30


class LTLSyntaxError(DedsError, ValueError):
    """A malformed LTL formula given to ``deds export promela --ltl``."""


class PromelaExportError(DedsError, ValueError):
    """A supervisor the Promela translation cannot express."""


# -- boolean expressions --------------------------------------------------------------------
def promela_expr(expr: Boolean, var: str, spec: Spec) -> str:
    """``expr`` as a Promela (C-like) expression over the valuation held in ``var``.

    Predicate ``p`` becomes the macro ``P_p(var)``, bit ``spec.bit(p)`` of ``var``; the
    result is 0 or 1 and fully parenthesised.
    """
    if isinstance(expr, BooleanTrue):
        return "1"
    if isinstance(expr, BooleanFalse):
        return "0"
    if isinstance(expr, sympy.Symbol):
        spec.bit(expr.name)  # an unknown name is a bug in the IR, not in the export
        return f"P_{expr.name}({var})"
    args = [promela_expr(a, var, spec) for a in expr.args]
    if isinstance(expr, Not):  # parenthesised: `!!` is a Promela operator
        return f"(!{args[0]})"
    if isinstance(expr, And):
        return "(" + " && ".join(args) + ")"
    if isinstance(expr, Or):
        return "(" + " || ".join(args) + ")"
    if isinstance(expr, Xor):  # operands are 0/1, so bitwise xor is parity
        return "(" + " ^ ".join(args) + ")"
    if isinstance(expr, Implies):
        return f"((!{args[0]}) || {args[1]})"
    if isinstance(expr, Equivalent):
        return "(" + " && ".join(f"({a} == {b})" for a, b in itertools.pairwise(args)) + ")"
    if isinstance(expr, ITE):
        c, t, e = args
        return f"({c} -> {t} : {e})"
    raise PromelaExportError(f"cannot translate {type(expr).__name__} to Promela: {expr}")


def _conj(exprs: Iterable[Boolean]) -> Boolean:
    return And(*exprs)


# -- LTL ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LTL:
    """An LTL formula tree; ``op`` is a predicate name for atoms."""

    op: str
    args: tuple[LTL, ...] = ()


_LTL_OPS = ("<->", "->", "&&", "||", "[]", "<>", "!", "~", "&", "|", "(", ")")
_UNARY = {"!": "!", "~": "!", "[]": "[]", "G": "[]", "<>": "<>", "F": "<>"}
_UNTIL = {"U": "U", "W": "W", "R": "V", "V": "V"}
LTL_KEYWORDS = ("true", "false", "G", "F", "X", "U", "W", "R", "V")


def _ltl_tokens(text: str) -> list[tuple[str, int]]:
    return scan(text, _LTL_OPS, lambda i, c: LTLSyntaxError(_at(
        text, i, f"unexpected character {c!r} (operators: [] G <> F U W R V ! ~ && & || | "
                 "-> <->)")))


def _at(text: str, offset: int, message: str) -> str:
    return f"LTL column {offset + 1}: {message}\n    {text}\n    {' ' * offset}^"


class _LTLParser(TokenCursor):
    """Loosest first: ``<->``, ``->`` (right), ``||``, ``&&``, ``U W R V`` (right), unary."""

    def __init__(self, text: str, names: tuple[str, ...]) -> None:
        super().__init__(text, _ltl_tokens(text),
                         lambda off, msg: LTLSyntaxError(_at(text, off, msg)))
        self.names = names

    def is_pred(self, tok: str) -> bool:
        return tok in self.names

    def parse(self) -> LTL:
        f = self.iff()
        tok, off = self.toks[self.i]
        if tok:
            raise LTLSyntaxError(_at(self.text, off, f"unexpected {tok!r}"))
        return f

    def iff(self) -> LTL:
        left = self.implies()
        if self.peek() == "<->":
            self.take()
            return LTL("<->", (left, self.implies()))
        return left

    def implies(self) -> LTL:
        left = self.disj()
        if self.peek() == "->":
            self.take()
            return LTL("->", (left, self.implies()))
        return left

    def disj(self) -> LTL:
        left = self.conj()
        while self.peek() in ("||", "|"):
            self.take()
            left = LTL("||", (left, self.conj()))
        return left

    def conj(self) -> LTL:
        left = self.until()
        while self.peek() in ("&&", "&"):
            self.take()
            left = LTL("&&", (left, self.until()))
        return left

    def until(self) -> LTL:
        left = self.unary()
        tok = self.peek()
        if tok in _UNTIL and not self.is_pred(tok):
            self.take()
            return LTL(_UNTIL[tok], (left, self.until()))
        return left

    def unary(self) -> LTL:
        tok, off = self.toks[self.i]
        if tok in self.names:
            self.take()
            return LTL(tok)
        if tok in _UNARY:
            self.take()
            return LTL(_UNARY[tok], (self.unary(),))
        if tok == "X":
            raise LTLSyntaxError(_at(self.text, off, "X (next) is not supported: the model "
                                     "takes several steps per action, so only formulas "
                                     "without X keep their meaning"))
        if tok == "(":
            self.take()
            inner = self.iff()
            self.take(")")
            return inner
        if tok in ("true", "false"):
            self.take()
            return LTL(tok)
        if tok and (tok[0].isalpha() or tok[0] == "_") and tok not in LTL_KEYWORDS:
            raise LTLSyntaxError(_at(self.text, off, f"unknown predicate {tok!r}"
                                     + did_you_mean(tok, self.names)))
        raise LTLSyntaxError(_at(self.text, off, f"expected a formula, found "
                                                 f"{tok or 'end of formula'!r}"))


def parse_ltl(text: str, predicates: tuple[str, ...]) -> LTL:
    """Parse an LTL formula over ``predicates`` (SPIN's notation or ``G F ~ & |``).

    A predicate named like an operator (``G``, ``F``, ``W``, ``R``, ``V``, ``X``) is the predicate;
    write the operator as ``[]``, ``<>`` then.
    """
    try:
        return _LTLParser(text, predicates).parse()
    except RecursionError:
        raise LTLSyntaxError("LTL formula nested too deeply") from None


def spin_ltl(f: LTL, var: str = "cur") -> str:
    """SPIN's inline-``ltl`` text of a formula, atoms over the settled state ``var``."""
    if not f.args:
        if f.op in ("true", "false"):
            return f.op
        return f"P_{f.op}({var})"
    if len(f.args) == 1:
        return f"{f.op}({spin_ltl(f.args[0], var)})"
    return f"({spin_ltl(f.args[0], var)} {f.op} {spin_ltl(f.args[1], var)})"


# -- the model ------------------------------------------------------------------------------
@dataclass(frozen=True)
class PromelaModel:
    """The Promela text with what a trail reader needs to map SPIN's numbers back."""

    text: str
    spec: Spec
    ltl: str | None = None


def _comment(text: str) -> str:
    """``text`` safe inside a one-line C comment (of a ``#define`` too)."""
    flat = "".join(" " if not c.isprintable() else c for c in text)
    return flat.replace("*/", "* /").replace("/*", "/ *").replace("\\", "\\ ")


def _choose(target: str, base: str, mask: str, ok: str, indent: str,
            check: str) -> list[str]:
    """Promela that sets ``target`` to each valuation ``y`` agreeing with ``base`` outside
    ``mask`` with ``ok(y)``, one nondeterministic branch per such ``y``.

    A deterministic ``d_step`` first finds the largest such subset ``last`` of ``mask``
    (-1 when there is none: the ``assert`` named ``check`` fails); the choice then walks
    the subsets ``x`` of ``mask`` upwards, and at each candidate either takes it or moves
    on, so it never blocks and never visits a branch twice.
    """
    keep = f"({base} & ~{mask})"
    return [
        f"{indent}d_step {{ x = {mask}; last = -1;",
        f"{indent}  do",
        f"{indent}  :: y = {keep} | x;",
        f"{indent}     if",
        f"{indent}     :: {ok}(y) -> last = x; break",
        f"{indent}     :: else -> if :: x == 0 -> break :: else -> x = (x - 1) & {mask} fi",
        f"{indent}     fi",
        f"{indent}  od; x = 0; y = {keep} }};",
        f"{indent}assert(last >= 0);  /* {check} */",
        f"{indent}do",
        f"{indent}:: {ok}(y) -> {target} = y; x = 0; y = 0; last = 0; break",
        f"{indent}:: x < last -> x = (x - {mask}) & {mask}; y = {keep} | x",
        f"{indent}od;",
    ]


def promela_model(sup: Supervisor, ltl: str | None = None) -> PromelaModel:
    """The closed loop of ``sup`` as a Promela model (see the module docstring).

    ``ltl``: an LTL formula over the spec's predicates (:func:`parse_ltl`), added as the
    model's ``ltl`` claim ``user``; its atoms are read in the supervised (settled) states.
    """
    spec = sup.spec
    if spec.n > MAX_PREDICATES:
        raise PromelaExportError(f"the Promela export handles at most {MAX_PREDICATES} "
                                 f"predicates; {spec.name!r} has {spec.n}")
    claim = None if ltl is None else spin_ltl(parse_ltl(ltl, spec.predicate_names))

    def mac(expr: Boolean) -> str:
        return promela_expr(expr, "v", spec)

    by_action: dict[int, list[int]] = {a: [] for a in range(len(spec.actions))}
    for s in sup.states:
        for a in sup.allowed(s):
            by_action[a].append(s)
    used = [a for a in range(len(spec.actions)) if by_action[a]]
    # actions with the same frame, during and effect share the code that runs them
    kinds: dict[tuple[int, Boolean, Boolean], int] = {}
    kind_of: dict[int, int] = {}
    for a in used:
        act = spec.actions[a]
        key = (spec.modifies_mask(act), act.during, act.effect)
        kind_of[a] = kinds.setdefault(key, len(kinds))

    out: list[str] = [
        f"/* Closed loop of the supervisor of {_comment(spec.name)}, exported by",
        " * `deds export promela` (docs/model-checking.md explains the translation).",
        f" * {spec.n} predicates, {sup.n_states} supervised states, {len(sup.initial)} "
        f"initial, {len(spec.actions)} actions ({len(used)} ever allowed), "
        f"{sup.n_allowed} allowed (state, action) pairs.",
        " *",
        " * cur   the supervised state: bit i is predicate i (P_name(v) reads one);",
        " * unsafe -1, or a transient of action `act` that violates safety (then an assert fails);",
        " * act   the running action's index, -1 between actions; x, y, last: scratch.",
        " * No state is a valid end state: where no allowed action is enabled, SPIN",
        " * reports an invalid end state (a deadlock).",
        " */",
        "",
    ]
    for i, p in enumerate(spec.predicates):
        doc = f"  /* {_comment(p.doc)} */" if p.doc else ""
        out.append(f"#define P_{p.name}(v) (((v) >> {i}) & 1){doc}")
    out += [
        "",
        f"#define DOMAIN(v) {mac(_conj(c.expr for c in spec.domain))}",
        f"#define SAFE(v) {mac(_conj(c.expr for c in spec.safety))}",
    ]
    if spec.initial is None:
        out.append("#define INITIAL(v) SAFE(v)  /* no `initial`: every legal state */")
    else:
        out.append(f"#define INITIAL(v) {mac(spec.initial)}")
    out += ["#define START_OK(v) (DOMAIN(v) && INITIAL(v))",
            f"#define ALL {(1 << spec.n) - 1}", ""]
    for (mask, during, effect), k in kinds.items():
        names = ", ".join(str(a) for a in used if kind_of[a] == k)
        out += [
            f"/* run {k}: the frame, during and effect of actions {names} */",
            f"#define FRAME_{k} {mask}",
            f"#define RUN_OK_{k}(v) (DOMAIN(v) && {mac(during)})",
            f"#define END_OK_{k}(v) (DOMAIN(v) && {mac(effect)})",
        ]
    out.append("")
    for a in used:
        act = spec.actions[a]
        out += [
            f"/* action {a}: {_comment(act.name)} (run {kind_of[a]}) */",
            f"#define PRE_{a}(v) {mac(act.pre)}",
            f"#define ALLOWED_{a} (" + " || ".join(f"cur == {s}" for s in by_action[a]) + ")",
        ]
    out += [
        "",
        "int cur = -1;      /* -1 before the initial state is chosen */",
        "int unsafe = -1;",
        "short act = -1;",
        "int x, y, last;",
        "#define STARTED (cur >= 0)",
        "",
    ]
    if claim is not None:
        out += [f"/* --ltl {_comment(ltl or '')} */",
                f"ltl user {{ (!STARTED) U (STARTED && {claim}) }}", ""]
    out += [
        "active proctype closed_loop() {",
        "  atomic {  /* any initial state of the spec: domain and initial */",
        *_choose("cur", "0", "ALL", "START_OK", "    ", "an initial state exists"),
        "    assert(SAFE(cur))  /* safety in the initial state */",
        "  };",
        "loop:",
        "  do",
    ]
    for a in used:
        out.append(f"  :: ALLOWED_{a} -> atomic {{ act = {a}; assert(PRE_{a}(cur)); "
                   f"goto run_{kind_of[a]} }}  /* pre */  /* {_comment(spec.actions[a].name)} */")
    if not used:
        out.append("  :: false -> skip  /* no action is allowed anywhere: a deadlock */")
    out.append("  od;")
    for k in kinds.values():
        out += [
            f"run_{k}:",
            "  atomic {",
            "    d_step {  /* every transient: unsafe := one that violates safety, if any */",
            f"      x = FRAME_{k};",
            "      do",
            f"      :: y = (cur & ~FRAME_{k}) | x;",
            "         if",
            f"         :: RUN_OK_{k}(y) && !(SAFE(y)) -> unsafe = y; break",
            f"         :: else -> if :: x == 0 -> break :: else -> x = (x - 1) & FRAME_{k} fi",
            "         fi",
            "      od; x = 0; y = 0 };",
            "    assert(unsafe < 0);  /* safety while the action runs */",
            *_choose("cur", "cur", f"FRAME_{k}", f"END_OK_{k}", "    ", "an outcome exists"),
            "    assert(SAFE(cur));  /* safety in the outcome */",
            "    act = -1; goto loop",
            "  };",
        ]
    out += ["}", ""]
    return PromelaModel("\n".join(out), spec, ltl)
