"""`deds ctl`'s checker agrees with pyModelChecking, a CTL model checker written elsewhere.

Both get the same Kripke structure: the supervisor's states, ``s → t`` when some allowed
action at ``s`` can end in ``t``, each state labelled by its true predicates. A compiled
supervisor is deadlock-free, so the relation is total, which pyModelChecking requires
(it refuses other structures) and under which the two checkers' semantics coincide
exactly; the tests assert totality instead of assuming it. No fairness is passed to
pyModelChecking. ``^`` and ``<->``, which pyModelChecking lacks, are given to it by their
definitions in ``~ & | ->``, so those operators are checked against the definitions too.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from supervisor import compile_spec, load_spec
from supervisor.analysis.ctl import ModelChecker
from supervisor.analysis.ctl_syntax import Formula, parse_ctl
from supervisor.automaton import Supervisor
from supervisor.cli import main
from supervisor.errors import SpecError
from supervisor.export.serialize import dumps, supervisor_to_dict
from supervisor.testing.strategies import supervisors
from tests.paths import SPECS

pmc = pytest.importorskip("pyModelChecking", reason="pyModelChecking is not installed "
                          "(pip install 'deds-supervisor[dev]')")
CTL: Any = pytest.importorskip("pyModelChecking.CTL")


BINARY = ("&", "|", "^", "->", "<->", "EU", "AU")
UNARY = ("~", "EX", "AX", "EF", "AF", "EG", "AG")
#: every operator of `deds ctl` (docs/semantics.md, "CTL")
OPERATORS = frozenset({"true", "false", "atom", *BINARY, *UNARY})


def kripke(sup: Supervisor) -> Any:
    """pyModelChecking's Kripke structure of the closed loop of ``sup``."""
    edges = {(s, t) for s, _, t in sup.transitions()}
    sources = {s for s, _ in edges}
    assert sources == set(sup.states), "the closed loop must be total (deadlock-free)"
    labels = {s: set(sup.spec.true_in(s)) for s in sup.states}
    return pmc.Kripke(S=list(sup.states), S0=list(sup.initial), R=sorted(edges), L=labels)


def to_pmc(f: Formula) -> Any:
    """The same formula in pyModelChecking's CTL classes."""
    op, a = f.op, [to_pmc(x) for x in f.args]
    if not a:
        if op in ("true", "false"):
            return CTL.Bool(op == "true")
        return CTL.AtomicProposition(op)
    simple: dict[str, Any] = {
        "~": lambda: CTL.Not(a[0]), "&": lambda: CTL.And(a[0], a[1]),
        "|": lambda: CTL.Or(a[0], a[1]), "->": lambda: CTL.Imply(a[0], a[1]),
        "^": lambda: CTL.Or(CTL.And(a[0], CTL.Not(a[1])), CTL.And(CTL.Not(a[0]), a[1])),
        "<->": lambda: CTL.And(CTL.Imply(a[0], a[1]), CTL.Imply(a[1], a[0])),
        "EX": lambda: CTL.E(CTL.X(a[0])), "AX": lambda: CTL.A(CTL.X(a[0])),
        "EF": lambda: CTL.E(CTL.F(a[0])), "AF": lambda: CTL.A(CTL.F(a[0])),
        "EG": lambda: CTL.E(CTL.G(a[0])), "AG": lambda: CTL.A(CTL.G(a[0])),
        "EU": lambda: CTL.E(CTL.U(a[0], a[1])), "AU": lambda: CTL.A(CTL.U(a[0], a[1])),
    }
    return simple[op]()


def formulas(names: tuple[str, ...], max_leaves: int = 6) -> st.SearchStrategy[Formula]:
    """CTL formula trees over ``names`` with every operator `deds ctl` parses."""
    leaves = st.one_of(st.sampled_from(names).map(Formula),
                       st.sampled_from(("true", "false")).map(Formula))

    def extend(sub: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
        return st.one_of(
            st.tuples(st.sampled_from(UNARY), sub).map(lambda p: Formula(p[0], (p[1],))),
            st.tuples(st.sampled_from(BINARY), sub, sub).map(
                lambda p: Formula(p[0], (p[1], p[2]))))

    return st.recursive(leaves, extend, max_leaves=max_leaves)


def operators(f: Formula, names: tuple[str, ...]) -> set[str]:
    own = {"atom"} if f.op in names else {f.op}
    return own.union(*(operators(x, names) for x in f.args))


def agree(sup: Supervisor, f: Formula, mc: ModelChecker, k: Any) -> None:
    """Both checkers give the same satisfying set; ours read back from the text too."""
    ours = mc.sat(parse_ctl(str(f), sup.spec.predicate_names))
    theirs = set(CTL.modelcheck(k, to_pmc(f)))
    assert ours == theirs, (f"{f}: deds {sorted(ours)} vs pyModelChecking "
                            f"{sorted(theirs)} on {sup.n_states} states")


PER_SPEC = 10


def test_random_specs_and_formulas_agree_with_pymodelchecking() -> None:
    """≥ 500 (spec, formula) pairs (the example count is set here, whatever the profile)."""
    checked: list[Formula] = []
    seen: set[str] = set()

    @settings(max_examples=100)
    @given(data=st.data(), sup=supervisors(max_predicates=4, max_actions=4, docs=False))
    def run(data: st.DataObject, sup: Supervisor) -> None:
        if not sup.states:  # unrealizable from every initial state: nothing to compare
            return
        names = sup.spec.predicate_names
        fs = data.draw(st.lists(formulas(names), min_size=PER_SPEC, max_size=PER_SPEC))
        mc, k = ModelChecker(sup), kripke(sup)
        for f in fs:
            agree(sup, f, mc, k)
            checked.append(f)
            seen.update(operators(f, names))

    run()
    assert len(checked) >= 500, f"only {len(checked)} (spec, formula) pairs were compared"
    assert seen == OPERATORS, f"never drawn: {sorted(OPERATORS - seen)}"


@pytest.fixture(scope="module")
def quadruped() -> tuple[Supervisor, ModelChecker, Any]:
    sup = compile_spec(load_spec(SPECS / "quadruped.toml"))
    return sup, ModelChecker(sup), kripke(sup)


# the quadruped's documented properties (README, demo.sh) and a few that fail
@pytest.mark.parametrize("text", ["AG (p1 | p2 | p3 | p4 | p5)", "EF p4", "AG EF p5",
                                  "AF p4", "EG ~p5", "A [p5 U p1]", "AG (p1 -> EX p2)"])
def test_quadruped_properties_agree(quadruped: tuple[Supervisor, ModelChecker, Any],
                                    text: str) -> None:
    sup, mc, k = quadruped
    ours = mc.check(parse_ctl(text, sup.spec.predicate_names))
    theirs = set(CTL.modelcheck(k, to_pmc(parse_ctl(text, sup.spec.predicate_names))))
    assert ours.satisfying == theirs
    assert ours.holds == (set(sup.initial) <= theirs)


# -- structures that are not total ----------------------------------------------------------
def test_a_supervisor_file_that_is_not_closed_or_has_a_dead_end_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """pyModelChecking refuses a relation that is not total; `deds ctl` refuses a file
    whose closed loop would not be total (or would leave its states) instead of giving
    dead ends a meaning of its own."""
    sup = compile_spec(load_spec(SPECS / "quadruped_small.toml"))
    s0 = sup.initial[0]
    t = next(t for t in sup.successors(s0, sup.allowed(s0)[0]) if t != s0)
    i = sup.states.index(t)
    open_ = dataclasses.replace(sup, states=sup.states[:i] + sup.states[i + 1:],
                                allowed_masks=sup.allowed_masks[:i] + sup.allowed_masks[i + 1:])
    with pytest.raises(SpecError, match="not a closed supervisor"):
        ModelChecker(open_)
    dead = dataclasses.replace(sup, allowed_masks=(0, *sup.allowed_masks[1:]))
    with pytest.raises(SpecError, match="not a deadlock-free supervisor"):
        ModelChecker(dead)
    with pytest.raises(RuntimeError, match="supposed be total"):
        pmc.Kripke(S=[0, 1], S0=[0], R=[(0, 1)], L={})
    path = tmp_path / "open.json"
    path.write_text(dumps(supervisor_to_dict(open_)), encoding="utf-8")
    assert main(["ctl", str(path), "AG p5"]) == 2
    assert "not a closed supervisor" in capsys.readouterr().err
