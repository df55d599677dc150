"""The control-basis layer: every derivation rule on minimal examples, against hand-written IR.

The expected IR of each test is derived by hand from the rules in docs/control-basis.md,
never copied from the generator's output. ``test_encoding_is_exact_*`` compares the
generated IR, state by state, with a brute-force implementation of the rules'
intended meaning (the conditional keep rule applied literally to start and end states),
written here independently of the generator.
"""

from __future__ import annotations

import functools
import itertools
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

from supervisor import load_spec, loads_spec
from supervisor.errors import SpecError, SpecSyntaxError
from supervisor.ir import Action, Binding, Spec
from supervisor.logic.valuations import Valuations
from supervisor.spec.controlbasis import TOP_LEVEL_KEYS, parse_action_name
from supervisor.spec.controlbasis.derive import _conj
from supervisor.spec.syntax import parse_expr
from tests.paths import SPECS

# -- minimal examples --------------------------------------------------------------------------
# Three legs, body x. Contact on pairs and on all legs; posture per leg. Safety: some stance.
TRI = """
name = "tri"
safety = ["s01 | s02 | s12 | s012"]
domain = ["(s01 | s02 | s12) -> s012"]

[resources]
legs = ["0", "1", "2"]
body = ["x"]

[controllers.contact]
symbol = "C"
inputs = [{ subsets = "legs", size = 2 }, "legs"]
outputs = [{ one_of = "inputs" }, ["x"]]
depends = ["inputs", "x"]
falsified_by_moving = "legs"
preserves = "supersets"
%(contact_extra)s

[controllers.posture]
symbol = "P"
inputs = [{ subsets = "legs", size = 1 }]
outputs = [{ one_of = "inputs" }]
depends = ["inputs"]
preserves = "self"
%(posture_extra)s

[composition]
max_concurrent = %(max_concurrent)s
outputs = "%(outputs)s"
same_controller = %(same)s

[predicates]
s01 = { controller = "contact", inputs = ["0", "1"] }
s02 = { controller = "contact", inputs = ["0", "2"] }
s12 = { controller = "contact", inputs = ["1", "2"] }
s012 = { controller = "contact", inputs = ["0", "1", "2"] }
q0 = { controller = "posture", inputs = ["0"] }
q1 = { controller = "posture", inputs = ["1"] }
q2 = { controller = "posture", inputs = ["2"] }
"""

# Two legs, body x; contact on each leg and on both, moved by the body only; no domain.
TWO = """
name = "two"
safety = ["c0 | c1"]
[resources]
legs = ["0", "1"]
body = ["x"]
[controllers.contact]
symbol = "C"
inputs = [{ subsets = "legs", size = 1 }, "legs"]
outputs = [["x"]]
depends = ["inputs", "x"]
preserves = "%(preserves)s"
%(extra)s
[predicates]
c0 = { controller = "contact", inputs = ["0"] }
c1 = { controller = "contact", inputs = ["1"] }
c01 = { controller = "contact", inputs = ["0", "1"] }
"""


def tri(contact_extra: str = "", posture_extra: str = "", max_concurrent: int = 2,
        outputs: str = "disjoint", same: str = "false", validate: bool = True) -> Spec:
    return loads_spec(TRI % {"contact_extra": contact_extra, "posture_extra": posture_extra,
                             "max_concurrent": max_concurrent, "outputs": outputs,
                             "same": same}, validate=validate)


def two(preserves: str = "self", extra: str = "") -> Spec:
    return loads_spec(TWO % {"preserves": preserves, "extra": extra})


@functools.lru_cache(maxsize=1)
def quadruped() -> Spec:
    return load_spec(SPECS / "quadruped.toml")


def act(spec: Spec, name: str) -> Action:
    return spec.actions[spec.action_index(name)]


def expr(text: str) -> sympy.Basic:
    return parse_expr(text)


def assert_ir(a: Action, pre: str, during: str, effect: str, modifies: str) -> None:
    assert a.pre == expr(pre), (a.name, "pre")
    assert a.during == expr(during), (a.name, "during")
    assert a.effect == expr(effect), (a.name, "effect")
    assert a.modifies == frozenset(modifies.split()), (a.name, "modifies")


# -- rule by rule ----------------------------------------------------------------------------------
def test_rule_modifies_body_move_touches_every_objective_on_the_body() -> None:
    # C[x|01] moves x; every contact objective depends on x, no posture objective does.
    a = act(tri(), "C[x|01]")
    assert a.modifies == frozenset({"s01", "s02", "s12", "s012"})


def test_rule_modifies_leg_move_touches_objectives_on_that_leg() -> None:
    # P[0|0] moves leg 0: contact on {0,1}, {0,2}, {0,1,2} and posture of leg 0.
    a = act(tri(), "P[0|0]")
    assert a.modifies == frozenset({"s01", "s02", "s012", "q0"})


def test_rule_effect_is_the_dominant_predicate() -> None:
    spec = tri()
    assert act(spec, "C[0|01]").effect == expr("s01")
    assert act(spec, "P[2|2]").effect == expr("q2")
    # composite: dominant C[0|02] (right of ◁), subordinate P[1|1]
    assert act(spec, "P[1|1] ◁ C[0|02]").effect == expr("s02")
    assert act(spec, "C[0|02] ◁ P[1|1]").effect == expr("q1")


def test_rule_lift_moved_leg_falsifies_contacts_that_need_it() -> None:
    # C[0|01]: leg 0 is lifted, so s01, s02, s012 are false during; the keep rule does
    # not apply (its kept predicates s01, s012 are all falsified: a lifted leg supports
    # nothing). Hand-written IR:
    assert_ir(act(tri(), "C[0|01]"), pre="true", during="~s01 & ~s02 & ~s012",
              effect="s01", modifies="s01 s02 s012 q0")


def test_rule_lift_is_declared_per_controller_not_per_resource_kind() -> None:
    # Without falsified_by_moving on contact, a moved leg falsifies nothing.
    spec = loads_spec(TRI.replace('falsified_by_moving = "legs"\n', "") % {
        "contact_extra": "", "posture_extra": "", "max_concurrent": 1,
        "outputs": "disjoint", "same": "false"})
    a = act(spec, "P[0|0]")
    assert a.during == sympy.true and a.modifies == frozenset({"s01", "s02", "s012", "q0"})


def test_rule_keep_forced_is_an_unconditional_during_conjunct() -> None:
    # C[x|01]: supersets of {0,1} are s01 and s012. s012 holds in every legal state
    # (safety + domain), so it is kept unconditionally. s01 is the dominant predicate:
    # its completion half is the effect, its transient half is irrelevant because
    # s012 during already implies safety.
    assert_ir(act(tri(), "C[x|01]"), pre="true", during="s012", effect="s01",
              modifies="s01 s02 s12 s012")


def test_rule_keep_independent_predicate_needs_no_encoding() -> None:
    # P[0|0] keeps q0 if true; no constraint mentions q0 and the effect is q0 anyway.
    assert_ir(act(tri(), "P[0|0]"), pre="true", during="~s01 & ~s02 & ~s012",
              effect="q0", modifies="s01 s02 s012 q0")


def test_rule_keep_split_with_frame_when_during_would_contradict_domain() -> None:
    # P[2|2] ◁ C[x|01]: moves 2 and x. Lift: s02, s12, s012 false. Keep: s01 (s012 is
    # falsified). s01 is in the safety and the lifted transient may be unsafe, so the
    # action splits on s01 at the start. With s01 true, "during s01" contradicts the
    # domain (s01 -> s012, s012 false), so s01 is framed instead: left out of modifies.
    spec = tri()
    names = {a.name for a in spec.actions if a.name.startswith("P[2|2] ◁ C[x|01]")}
    assert names == {"P[2|2] ◁ C[x|01] @ s01", "P[2|2] ◁ C[x|01] @ ~s01"}
    assert_ir(act(spec, "P[2|2] ◁ C[x|01] @ s01"), pre="s01", during="~s02 & ~s12 & ~s012",
              effect="true", modifies="s02 s12 s012 q2")
    assert_ir(act(spec, "P[2|2] ◁ C[x|01] @ ~s01"), pre="~s01",
              during="~s02 & ~s12 & ~s012", effect="s01", modifies="s01 s02 s12 s012 q2")
    assert act(spec, "P[2|2]<C[x|01]@s01").name == "P[2|2] ◁ C[x|01] @ s01"


def test_rule_keep_split_with_during_conjunct() -> None:
    # TWO, preserves self: C[x|0] keeps c0 if true. c0 is in the safety, nothing else
    # makes the transients safe: split. With c0 true, "during c0" is consistent.
    spec = two()
    assert_ir(act(spec, "C[x|0] @ c0"), pre="c0", during="c0", effect="c0",
              modifies="c0 c1 c01")
    assert_ir(act(spec, "C[x|0] @ ~c0"), pre="~c0", during="true", effect="c0",
              modifies="c0 c1 c01")
    # c01 is kept (self) but mentioned by no constraint: one action.
    assert_ir(act(spec, "C[x|01]"), pre="true", during="true", effect="c01",
              modifies="c0 c1 c01")


def test_rule_keep_supersets_hold_at_completion_too() -> None:
    # TWO, preserves supersets: C[x|0] keeps c0 and c01. Nothing implies c01 at the end
    # (no domain), so a true c01 must also be an effect conjunct: four variants.
    spec = two("supersets")
    got = {a.name for a in spec.actions if a.name.startswith("C[x|0] @")}
    assert len(got) == 4
    cases = {  # start values of (c0, c01) -> (during, effect)
        (True, True): ("c0 & c01", "c0 & c01"),
        (True, False): ("c0", "c0"),
        (False, True): ("c01", "c0 & c01"),
        (False, False): ("true", "c0"),
    }
    for (v0, v01), (during, effect) in cases.items():
        guard = expr(f"{'' if v0 else '~'}c0 & {'' if v01 else '~'}c01")
        (a,) = [a for a in spec.actions if a.name.startswith("C[x|0] @") and a.pre == guard]
        assert_ir(a, pre=f"{'' if v0 else '~'}c0 & {'' if v01 else '~'}c01", during=during,
                  effect=effect, modifies="c0 c1 c01")


def test_rule_keep_none() -> None:
    spec = two("none")
    assert_ir(act(spec, "C[x|0]"), pre="true", during="true", effect="c0",
              modifies="c0 c1 c01")


def test_rule_pre_guards_conjoin_over_the_bindings() -> None:
    spec = tri(contact_extra='pre = "s012"', posture_extra='pre = "q1"')
    assert act(spec, "C[0|01]").pre == expr("s012")
    assert act(spec, "P[0|0]").pre == expr("q1")
    assert act(spec, "P[0|0] ◁ C[1|01]").pre == expr("s012 & q1")


def test_rule_pre_guard_enters_the_forced_check() -> None:
    # TWO with pre c0 on the controller: at every legal start where C[x|0] may run, c0
    # holds, so the keep of c0 is forced: no split, an unconditional conjunct.
    spec = two(extra='pre = "c0"')
    assert_ir(act(spec, "C[x|0]"), pre="c0", during="c0", effect="c0", modifies="c0 c1 c01")


def test_rule_effect_attempted_drops_the_promise_not_the_frame() -> None:
    # effect = "attempted": the dominant's predicate is modified but not promised, and a
    # kept predicate (here s01 itself, true at the start) is split on instead of automatic.
    sure, maybe = tri(), tri(contact_extra='effect = "attempted"')
    assert_ir(act(sure, "C[0|01]"), pre="true", during="~s01 & ~s02 & ~s012", effect="s01",
              modifies="s01 s02 s012 q0")
    assert_ir(act(maybe, "C[0|01]"), pre="true", during="~s01 & ~s02 & ~s012", effect="true",
              modifies="s01 s02 s012 q0")
    assert_ir(act(maybe, "C[x|01] @ s01"), pre="s01", during="s01 & s012",
              effect="s01 & s012", modifies="s01 s02 s12 s012")
    # s012 holds in every legal start (forced): kept unconditionally, promised at the end
    assert_ir(act(maybe, "C[x|01] @ ~s01"), pre="~s01", during="s012", effect="s012",
              modifies="s01 s02 s12 s012")
    # the posture controller keeps its guarantee
    assert act(maybe, "P[0|0]").effect == expr("q0")


def test_rule_effect_per_output_rule() -> None:
    text = TRI.replace('outputs = [{ one_of = "inputs" }, ["x"]]',
                       'outputs = [{ one_of = "inputs", effect = "attempted" }, ["x"]]')
    spec = loads_spec(text % {"contact_extra": "", "posture_extra": "", "max_concurrent": 2,
                              "outputs": "disjoint", "same": "false"})
    assert act(spec, "C[0|01]").effect == expr("true")  # a leg placement: attempted
    assert act(spec, "C[x|01]").effect == expr("s01")  # the body shift: guaranteed


@pytest.mark.parametrize(("extra", "outputs", "message"), [
    ('effect = "maybe"', None, "effect must be one of guaranteed, attempted, got 'maybe'"),
    ('effect = "atempted"', None, "did you mean 'attempted'"),
    ("", '[{ one_of = "inputs" }, { one_of = "inputs", effect = "attempted" }]',
     "makes the effect of inputs ['0', '1'] with outputs ['0'] 'attempted', but "
     "controllers.contact.outputs[0] made it 'guaranteed'"),
])
def test_effect_errors(extra: str, outputs: str | None, message: str) -> None:
    text = TRI
    if outputs is not None:
        text = text.replace('outputs = [{ one_of = "inputs" }, ["x"]]', f"outputs = {outputs}")
    with pytest.raises(SpecError) as err:
        loads_spec(text % {"contact_extra": extra, "posture_extra": "", "max_concurrent": 2,
                           "outputs": "disjoint", "same": "false"})
    assert message in str(err.value)
    assert err.value.location is not None and err.value.location.line is not None


def test_composition_priority_order_and_names() -> None:
    spec = quadruped()
    a = act(spec, "Φ2[φ|0123] ◁ Φ1[0|012]")
    assert a.alias == "phi2[phi|0123]<phi1[0|012]"
    assert a.bindings == (Binding("contact", "Φ1", ("0", "1", "2"), ("0",)),
                          Binding("posture", "Φ2", ("0", "1", "2", "3"), ("phi",)))
    # moves leg 0 and φ: contact with leg 0 (p2..p5) and every posture objective change;
    # leg 0 is lifted (no stance with it, no posture of it); p1 (legs 1 2 3) is untouched;
    # Φ1's effect p4 is only attempted.
    assert_ir(a, pre="true", during="~p2 & ~p3 & ~p4 & ~p5 & ~p6 & ~p10", effect="true",
              modifies="p2 p3 p4 p5 p6 p7 p8 p9 p10")


def _hand_primitives() -> list[tuple[str, frozenset[str], frozenset[str]]]:
    """TRI's primitives written out by hand: (controller, inputs, outputs)."""
    out = []
    for inputs in ("01", "02", "12", "012"):
        for o in [*inputs, "x"]:
            out.append(("contact", frozenset(inputs), frozenset(o)))
    for leg in "012":
        out.append(("posture", frozenset(leg), frozenset(leg)))
    return out


@pytest.mark.parametrize(("max_c", "rule", "same"), [
    (1, "disjoint", "false"), (2, "disjoint", "false"), (2, "disjoint", "true"),
    (2, "shared", "true"), (3, "disjoint", "true")])
def test_composition_rule_counts_against_brute_force(max_c: int, rule: str, same: str) -> None:
    spec = tri(max_concurrent=max_c, outputs=rule, same=same, validate=False)
    prims = _hand_primitives()
    expected = set()
    for k in range(1, max_c + 1):
        for combo in itertools.permutations(prims, k):
            if same == "false" and len({c for c, _, _ in combo}) < k:
                continue
            if rule == "disjoint" and any(a[2] & b[2] for a, b in
                                          itertools.combinations(combo, 2)):
                continue
            expected.add(tuple((c, i, o) for c, i, o in combo))
    got = {tuple((b.controller, frozenset(b.inputs), frozenset(b.outputs)) for b in a.bindings)
           for a in spec.actions}
    assert got == expected


@pytest.mark.parametrize("path", ["quadruped.toml", "radial/radial5.toml"])
def test_generated_actions_never_move_a_resource_twice(path: str) -> None:
    spec = load_spec(SPECS / path, validate=False)
    for a in spec.actions:
        assert 1 <= len(a.bindings) <= 2
        outs = [r for b in a.bindings for r in b.outputs]
        assert len(outs) == len(set(outs)), a.name
        assert len({b.controller for b in a.bindings}) == len(a.bindings), a.name


def test_shared_rule_does_allow_overlapping_outputs() -> None:
    spec = tri(outputs="shared", same="true", validate=False)
    assert any(set(a.bindings[0].outputs) & set(a.bindings[1].outputs)
               for a in spec.actions if len(a.bindings) == 2)


# -- the encoding is exact -------------------------------------------------------------------------
class Oracle:
    """The rules' meaning, literally: per start state, the transients and successors.

    Tables are written by hand per example; nothing is taken from the generator.
    """

    def __init__(self, spec: Spec, contact: dict[str, set[str]], posture: dict[str, set[str]],
                 contact_deps: set[str], posture_deps: set[str], lifted: set[str],
                 contact_keeps: str,
                 attempted: Callable[[Binding], bool] = lambda b: False,
                 posture_lifted: frozenset[str] = frozenset()) -> None:
        self.spec = spec
        self.attempted = attempted
        self.posture_lifted = posture_lifted
        self.contact, self.posture = contact, posture
        self.deps = {**{p: set(s) | contact_deps for p, s in contact.items()},
                     **{p: set(s) | posture_deps for p, s in posture.items()}}
        self.lifted = lifted
        self.contact_keeps = contact_keeps
        names = spec.predicate_names
        self.bit = {n: 1 << i for i, n in enumerate(names)}
        v = Valuations(names)
        every = np.arange(1 << spec.n)
        self.domain = np.ones(1 << spec.n, dtype=bool)
        for c in spec.domain:
            self.domain &= v(c.expr)
        self.safe = np.ones(1 << spec.n, dtype=bool)
        for c in spec.safety:
            self.safe &= v(c.expr)
        self.legal = every[self.domain & self.safe].astype(np.int64)
        self.v = v

    def predicate_of(self, b: Binding) -> str:
        table = self.contact if b.controller == "contact" else self.posture
        (name,) = [p for p, s in table.items() if s == set(b.inputs)]
        return name

    def mask(self, names: set[str]) -> int:
        return sum(self.bit[n] for n in names)

    def rules(self, bindings: tuple[Binding, ...]) -> tuple[int, int, int, int]:
        moved = {r for b in bindings for r in b.outputs}
        mod = {p for p, d in self.deps.items() if d & moved}
        fals = {p for p, s in self.contact.items() if s & moved & self.lifted}
        fals |= {p for p, s in self.posture.items() if s & moved & self.posture_lifted}
        dom = bindings[0]
        d = self.predicate_of(dom)
        if dom.controller == "contact" and self.contact_keeps == "supersets":
            keep = {p for p, s in self.contact.items() if s >= set(dom.inputs)}
        else:
            keep = {d}
        keep = (keep & mod) - fals
        reached = 0 if self.attempted(dom) else self.bit[d]  # 0: the effect is not promised
        return self.mask(mod), self.mask(fals), self.mask(keep), reached

    @staticmethod
    def subs(mod: int) -> np.ndarray:
        out = [0]
        for b in range(mod.bit_length()):
            if mod >> b & 1:
                out += [x | 1 << b for x in out]
        return np.array(out, dtype=np.int64)

    def _bitmap(self, tmat: np.ndarray, sel: np.ndarray) -> np.ndarray:
        rows = np.broadcast_to(np.arange(tmat.shape[0])[:, None], tmat.shape)
        out = np.zeros((tmat.shape[0], 1 << self.spec.n), dtype=bool)
        out[rows[sel], tmat[sel]] = True
        return out

    def intended(self, starts: np.ndarray, bindings: tuple[Binding, ...],
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Per start: are all transients safe; the successors as a bitmap."""
        mod, fals, keep, d = self.rules(bindings)
        tmat = (starts[:, None] & ~mod) | self.subs(mod)[None, :]
        sk = (starts & keep)[:, None]
        ok = self.domain[tmat] & ((tmat & sk) == sk)
        trans = ok & ((tmat & fals) == 0)
        safe = ~(trans & ~self.safe[tmat]).any(axis=1)
        return safe, self._bitmap(tmat, ok & ((tmat & d) == d))

    def generated(self, starts: np.ndarray, a: Action) -> tuple[np.ndarray, np.ndarray]:
        mod = self.spec.modifies_mask(a)
        tmat = (starts[:, None] & ~mod) | self.subs(mod)[None, :]
        ok = self.domain[tmat]
        trans = ok & self.v(a.during)[tmat]
        safe = ~(trans & ~self.safe[tmat]).any(axis=1)
        return safe, self._bitmap(tmat, ok & self.v(a.effect)[tmat])

    def check(self) -> int:
        groups: dict[tuple[Binding, ...], list[Action]] = {}
        for a in self.spec.actions:
            groups.setdefault(a.bindings, []).append(a)
        checked = 0
        for bindings, actions in groups.items():
            starts = self.legal
            want_safe, want_succ = self.intended(starts, bindings)
            applies = np.array([self.v(a.pre)[starts] for a in actions])
            assert (applies.sum(axis=0) <= 1).all(), [a.name for a in actions]
            for a, rows in zip(actions, applies, strict=True):
                got_safe, got_succ = self.generated(starts[rows], a)
                assert (got_safe == want_safe[rows]).all(), a.name
                assert (got_succ == want_succ[rows]).all(), a.name
            # a start no variant applies to: only where nothing can follow
            none = ~applies.any(axis=0)
            assert not want_succ[none].any(), [a.name for a in actions]
            checked += len(starts)
        return checked


def test_encoding_is_exact_on_the_three_leg_example() -> None:
    spec = tri()
    o = Oracle(spec, {"s01": {"0", "1"}, "s02": {"0", "2"}, "s12": {"1", "2"},
                      "s012": {"0", "1", "2"}},
               {"q0": {"0"}, "q1": {"1"}, "q2": {"2"}}, {"x"}, set(), {"0", "1", "2"},
               "supersets")
    assert o.check() > 0


def test_encoding_is_exact_with_attempted_effects() -> None:
    spec = tri(contact_extra='effect = "attempted"')
    o = Oracle(spec, {"s01": {"0", "1"}, "s02": {"0", "2"}, "s12": {"1", "2"},
                      "s012": {"0", "1", "2"}},
               {"q0": {"0"}, "q1": {"1"}, "q2": {"2"}}, {"x"}, set(), {"0", "1", "2"},
               "supersets", attempted=lambda b: b.controller == "contact")
    assert o.check() > 0


def test_encoding_is_exact_on_the_quadruped() -> None:
    spec = quadruped()
    legs = {"0", "1", "2", "3"}
    o = Oracle(spec,
               {"p1": {"1", "2", "3"}, "p2": {"0", "2", "3"}, "p3": {"0", "1", "3"},
                "p4": {"0", "1", "2"}, "p5": set(legs)},
               {"p6": {"0"}, "p7": {"1"}, "p8": {"2"}, "p9": {"3"}, "p10": set(legs)},
               # posture reads joint angles, which every leg's motion disturbs
               {"x", "y"}, {"x", "y", "phi"} | legs, legs, "supersets",
               # the spec declares every effect attempted, and a lifted leg's posture false
               attempted=lambda b: True, posture_lifted=frozenset(legs))
    assert o.check() == 288 * 376  # legal states x composites (30 primitives + 346 pairs)


# -- names -----------------------------------------------------------------------------------------
def test_names_and_aliases_round_trip() -> None:
    from supervisor.cli.controlbasis import expansion_of

    spec, exp = expansion_of(str(SPECS / "quadruped.toml"))
    assert exp is not None
    for a in spec.actions:
        assert a.alias is not None and a.alias.isascii()
        assert parse_action_name(exp.basis, a.name) == a.bindings
        assert parse_action_name(exp.basis, a.alias) == a.bindings
        assert spec.actions[spec.action_index(a.alias)] is a
        assert spec.actions[spec.action_index(a.name.replace(" ", ""))] is a


def test_top_level_keys() -> None:
    assert set(TOP_LEVEL_KEYS) == {"resources", "resource_symbols", "controllers",
                                   "composition"}


# -- bad input -------------------------------------------------------------------------------------
@pytest.mark.parametrize(("edit", "message"), [
    (lambda t: t.replace('q2 = { controller = "posture", inputs = ["2"] }\n', ""),
     "every input binding needs a named predicate; missing: posture on ['2']"),
    (lambda t: t.replace('controller = "posture", inputs = ["2"]',
                         'controller = "postur", inputs = ["2"]'),
     "unknown controller 'postur' (did you mean 'posture'?)"),
    (lambda t: t.replace('inputs = ["0", "1"] }', 'inputs = ["0", "3"] }'),
     "unknown resource '3'"),
    (lambda t: t.replace('s02 = { controller = "contact", inputs = ["0", "2"] }',
                         's02 = { controller = "contact", inputs = ["0"] }'),
     "['0'] is not an input binding of controller 'contact'"),
    (lambda t: t.replace('preserves = "supersets"', 'preserves = "superset"'),
     "did you mean 'supersets'?"),
    (lambda t: t.replace('depends = ["inputs", "x"]', 'depends = ["inputs"]'),
     "the outputs do not affect its objective"),
    (lambda t: t.replace('falsified_by_moving = "legs"', 'falsified_by_movng = "legs"'),
     "unknown key 'falsified_by_movng' (did you mean 'falsified_by_moving'?)"),
    (lambda t: t.replace('one_of = "inputs"', 'one_of = "input"'),
     "unknown resource or group 'input'"),
    (lambda t: t.replace('outputs = "disjoint"', 'outputs = "disjunct"'),
     "composition.outputs must be one of disjoint, shared"),
    (lambda t: t.replace('{ subsets = "legs", size = 2 }', '{ subsets = "legs", size = 5 }'),
     "subset size 5 must be an integer between 1 and 3"),
    (lambda t: t.replace('body = ["x"]', 'body = ["x", "0"]'),
     "resource '0' is in groups 'legs' and 'body'"),
])
def test_bad_input_is_a_located_spec_error(edit: object, message: str) -> None:
    text = TRI % {"contact_extra": "", "posture_extra": "", "max_concurrent": 2,
                  "outputs": "disjoint", "same": "false"}
    with pytest.raises(SpecError) as info:
        loads_spec(edit(text), filename="tri.toml")  # type: ignore[operator]
    assert message in str(info.value)
    assert str(info.value).startswith("tri.toml")


def test_bad_pre_guard_is_a_syntax_error_with_a_caret() -> None:
    with pytest.raises(SpecSyntaxError) as info:
        tri(contact_extra='pre = "s012 & & q0"')
    assert "controllers.contact.pre" in str(info.value) and "^" in str(info.value)


def test_prefix_free_resource_names_are_required() -> None:
    text = TWO.replace('legs = ["0", "1"]', 'legs = ["0", "1", "10"]') % {
        "preserves": "self", "extra": ""}
    with pytest.raises(SpecError, match="prefix-free"):
        loads_spec(text)


# -- deds expand -----------------------------------------------------------------------------------
def test_expand_json_and_text(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from supervisor.cli.controlbasis import main

    out = tmp_path / "q.json"
    assert main(["expand", str(SPECS / "quadruped.toml"), "--json", "-o", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["format"] == "deds-expand/1"
    assert [p["name"] for p in data["predicates"]] == [f"p{i}" for i in range(1, 11)]
    by_name = {a["name"]: a for a in data["actions"]}
    a = by_name["Φ2[φ|0123] ◁ Φ1[0|012]"]
    assert a["moves"] == ["0", "phi"] and a["during"] == "~p10 & ~p2 & ~p3 & ~p4 & ~p5 & ~p6"
    assert a["modifies"] == ["p2", "p3", "p4", "p5", "p6", "p7", "p8", "p9", "p10"]
    assert a["bindings"][0]["controller"] == "contact"
    assert data["counts"]["actions"] == len(data["actions"])
    small = tmp_path / "tri.toml"
    small.write_text(TRI % {"contact_extra": "", "posture_extra": "", "max_concurrent": 2,
                            "outputs": "disjoint", "same": "false"}, encoding="utf-8")
    assert main(["expand", str(small)]) == 0
    text = capsys.readouterr().out
    assert "P[2|2] ◁ C[x|01] @ s01" in text and "P[2|2]<C[x|01]@s01" in text
    assert "~s012 & ~s02 & ~s12" in text


def test_expand_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from supervisor.cli.controlbasis import main

    assert main(["expand", str(tmp_path / "missing.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_sat_by_dpll_gives_the_same_ir(monkeypatch: pytest.MonkeyPatch) -> None:
    from supervisor.logic import sat

    want = [quadruped().actions, tri().actions, two("supersets").actions]
    monkeypatch.setattr(sat, "TRUTH_TABLE_LIMIT", 0)
    got = [load_spec(SPECS / "quadruped.toml", validate=False).actions,
           tri(validate=False).actions, two("supersets").actions]
    assert got == want


def test_sat_solver_against_enumeration() -> None:
    from supervisor.logic.sat import Satisfiability

    names = tuple(f"v{i}" for i in range(6))
    syms = [sympy.Symbol(n) for n in names]
    rng = np.random.default_rng(7)

    def rnd(depth: int) -> sympy.Basic:
        if depth == 0 or rng.random() < 0.3:
            s = syms[int(rng.integers(len(syms)))]
            return s if rng.random() < 0.5 else sympy.Not(s)
        ops = (sympy.And, sympy.Or, sympy.Implies, sympy.Xor, sympy.Equivalent)
        op = ops[int(rng.integers(len(ops)))]
        return op(rnd(depth - 1), rnd(depth - 1))

    for _ in range(200):
        exprs = [rnd(3) for _ in range(int(rng.integers(1, 4)))]
        enum, solver = Satisfiability(names), Satisfiability(names, truth_table_limit=0)
        assert enum._vals is not None and solver._vals is None
        assert enum.sat(exprs) == solver.sat(exprs), exprs


def test_max_split_approximates_soundly() -> None:
    # TWO with supersets and max_split = 1: C[x|0] splits on c0 only; the keep of c01
    # is left out, so a true c01 may become false (more transients and successors).
    text = (TWO % {"preserves": "supersets", "extra": ""}) + "[composition]\nmax_split = 1\n"
    spec = loads_spec(text)
    assert_ir(act(spec, "C[x|0] @ c0"), pre="c0", during="c0", effect="c0",
              modifies="c0 c1 c01")
    assert_ir(act(spec, "C[x|0] @ ~c0"), pre="~c0", during="true", effect="c0",
              modifies="c0 c1 c01")
    with pytest.raises(SpecError, match="max_split"):
        loads_spec(text.replace("max_split = 1", "max_split = -1"))


_NAMES = st.sampled_from(["p1", "p2", "p9", "p10", "p11", "p100", "a", "B", "x_2", "z10", "z9"])


@given(st.lists(_NAMES, unique=True, max_size=11), st.data())
def test_literal_conjunction_is_sympys_and(names: list[str], data: st.DataObject) -> None:
    # the derivation builds its conjunctions of literals without sympy's constructor;
    # the oracle is the constructor: equal, same argument order, hash and printed form
    cut = data.draw(st.integers(0, len(names)))
    true, false = tuple(names[:cut]), tuple(names[cut:])
    if data.draw(st.booleans()) and true:  # a complementary pair takes sympy's path
        false = (*false, true[0])
    got = _conj(true, false)
    want = sympy.And(*map(sympy.Symbol, true), *(sympy.Not(sympy.Symbol(f)) for f in false))
    assert got == want
    assert type(got) is type(want)
    assert got.args == want.args
    assert hash(got) == hash(want)
    assert str(got) == str(want)


# -- a controller without output bindings: predicates only --------------------------------------
REACH = """
[controllers.reach]
symbol = "R"
inputs = [{ subsets = "legs", size = 1 }]
outputs = []
depends = ["inputs", "x"]
falsified_by_moving = "legs"

[composition]"""
REACH_PREDICATES = "".join(f'r{i} = {{ controller = "reach", inputs = ["{i}"] }}\n'
                           for i in range(3))


def test_a_controller_without_outputs_adds_predicates_and_no_action() -> None:
    """Oracle: the same spec without the controller, and the modifies and lift rules of
    docs/control-basis.md applied by hand: an action modifies r_l when it moves leg l or
    the body x (the objective's resources), and holds r_l false while it moves leg l."""
    base = tri()
    text = TRI % {"contact_extra": "", "posture_extra": "", "max_concurrent": 2,
                  "outputs": "disjoint", "same": "false"}
    text = text.replace("[composition]", REACH) + REACH_PREDICATES
    spec = loads_spec(text)
    assert [p.name for p in spec.predicates][-3:] == ["r0", "r1", "r2"]
    assert [a.name for a in spec.actions] == [a.name for a in base.actions]
    for a, b in zip(spec.actions, base.actions, strict=True):
        moved = {r for bnd in a.bindings for r in bnd.outputs}
        want = set(b.modifies) | ({"r0", "r1", "r2"} if "x" in moved else set()) | {
            f"r{leg}" for leg in "012" if leg in moved}
        assert a.modifies == frozenset(want), a.name
        for leg in "012":
            if leg in moved:  # false throughout the move of its leg
                assert sympy.satisfiable(a.during & sympy.Symbol(f"r{leg}")) is False, a.name
    with pytest.raises(SpecError, match="must be an array of output rules"):
        loads_spec(text.replace("outputs = []", 'outputs = "x"'))
