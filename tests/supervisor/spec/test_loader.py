"""Spec files: loading, every kind of bad input, and the TOML round trip."""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy

from supervisor import dump_spec, load_spec, loads_spec
from supervisor.errors import DedsError, SpecError, SpecFileError, SpecSyntaxError
from tests.paths import SPECS

GOOD = """
name = "tiny"
domain = ["a -> b"]
safety = ["b | c"]

[predicates]
a = "first"
b = "second"
c = "third"

[[actions]]
name = "go"
pre = "b"
during = "~a"
effect = "a"
modifies = ["c"]
"""


def test_loads_a_small_spec() -> None:
    spec = loads_spec(GOOD)
    assert spec.predicate_names == ("a", "b", "c")
    (act,) = spec.actions
    assert act.modifies == frozenset({"a", "c"})  # during/effect names count as modified
    assert act.pre == sympy.Symbol("b")
    assert spec.initial is None and spec.marked is None


def test_round_trip_through_toml() -> None:
    spec = loads_spec(GOOD)
    assert loads_spec(dump_spec(spec), default_name="x") == spec


# the large radial specs (hundreds to thousands of generated actions) are loaded by the
# control-basis tests; here the round trip runs on the hand-written ones and radial4
@pytest.mark.parametrize("path", [*sorted(SPECS.glob("*.toml")), SPECS / "radial" / "radial4.toml"],
                         ids=lambda p: p.name)
def test_shipped_specs_round_trip(path: Path) -> None:
    spec = load_spec(path)
    assert loads_spec(dump_spec(spec)) == spec


def _error(text: str) -> DedsError:
    with pytest.raises(DedsError) as info:
        loads_spec(text, filename="bad.toml")
    return info.value


def test_expression_error_points_at_line_and_column() -> None:
    err = _error(GOOD.replace('during = "~a"', 'during = "~a &"'))
    assert isinstance(err, SpecSyntaxError)
    assert err.location is not None
    assert (err.location.file, err.location.line) == ("bad.toml", 14)
    # the column points just after the '&' inside the string literal
    assert err.location.column == len('during = "~a &') + 1
    assert "actions[0].during" in str(err) and "^" in str(err)


def test_unknown_predicate_gets_did_you_mean() -> None:
    err = _error(GOOD.replace('effect = "a"', 'effect = "bb"'))
    assert "unknown predicate 'bb'" in str(err) and "did you mean 'b'" in str(err)
    assert err.location is not None and err.location.line == 15


def test_unknown_keys_are_errors_with_suggestion() -> None:
    err = _error(GOOD.replace("modifies =", "modifes ="))
    assert "unknown key 'modifes'" in str(err) and "did you mean 'modifies'" in str(err)
    err = _error("safty = []\n" + GOOD)
    assert "unknown key 'safty'" in str(err) and "'safety'" in str(err)


def test_wrong_types_name_the_value() -> None:
    err = _error(GOOD.replace('pre = "b"', "pre = 3"))
    assert "actions[0].pre must be a string, got integer 3" in str(err)
    err = _error(GOOD.replace('safety = ["b | c"]', "safety = 7"))
    assert "safety must be an array" in str(err)


def test_duplicate_names() -> None:
    dup_action = GOOD + '\n[[actions]]\nname = "go"\n'
    assert "action name 'go' is used twice" in str(_error(dup_action))


def test_malformed_toml_reports_position() -> None:
    err = _error("name = \n")
    assert isinstance(err, SpecSyntaxError) and "bad.toml:1:" in str(err)
    assert err.location is not None and err.location.line == 1


@pytest.fixture(params=["truth table", "clauses"])
def sat_regime(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Each semantic check in both regimes of supervisor.logic.sat (limit 0: DPLL)."""
    if request.param == "clauses":
        from supervisor.logic import sat

        monkeypatch.setattr(sat, "TRUTH_TABLE_LIMIT", 0)
    return str(request.param)


def test_contradictory_constraints_name_a_minimal_conflict(sat_regime: str) -> None:
    text = GOOD.replace('safety = ["b | c"]', 'safety = ["b | c", "~b", "~c", "a | ~a"]')
    err = _error(text)
    assert isinstance(err, SpecError)
    msg = str(err)
    assert "no legal state" in msg
    assert "'b | c'" in msg and "'~b'" in msg and "'~c'" in msg
    assert "'a | ~a'" not in msg  # not part of the minimal conflict


def test_effect_contradicting_domain_is_bad_input(sat_regime: str) -> None:
    err = _error(GOOD.replace('effect = "a"', 'effect = "a & ~b"'))
    assert "effect" in str(err) and "contradicts the domain" in str(err)


def test_no_actions_or_predicates() -> None:
    assert "at least one predicate" in str(_error('name = "x"\n'))
    only_preds = GOOD.split("[[actions]]", maxsplit=1)[0]
    assert "at least one action" in str(_error(only_preds))


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(SpecFileError, match="not found"):
        load_spec(tmp_path / "nope.toml")
    with pytest.raises(SpecFileError, match="directory"):
        load_spec(tmp_path)


def test_non_utf8_file(tmp_path: Path) -> None:
    p = tmp_path / "latin.toml"
    p.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(SpecSyntaxError, match="UTF-8"):
        load_spec(p)


@pytest.mark.parametrize("name", ["AG", "EF", "E", "A", "U", "EX"])
def test_a_predicate_named_like_a_ctl_operator_is_rejected_with_its_key(
    name: str, tmp_path: Path
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(f'[predicates]\np = ""\n{name} = ""\n[[actions]]\nname = "a"\n')
    with pytest.raises(SpecError, match=rf"predicates\.{name}.*CTL operator") as info:
        load_spec(path)
    assert str(path) in str(info.value)
    loads_spec(f'[predicates]\n{name}x = ""\n[[actions]]\nname = "a"\n')  # a longer name is fine


@pytest.mark.parametrize("bad", ["\\u0007", "\\n", "\\t", "\\u200b", "\\u0000"])
@pytest.mark.parametrize("field", ["name", "alias"])
def test_control_characters_in_action_names_are_rejected(bad: str, field: str) -> None:
    other = 'alias = "b"' if field == "name" else 'name = "b"'
    text = f'[predicates]\np = ""\n[[actions]]\n{field} = "go{bad}x"\n{other}\n'
    with pytest.raises(SpecError, match=r"actions\[0\]\.name.*control character U\+.*position 2"):
        loads_spec(text)
    loads_spec(f'[predicates]\np = ""\n[[actions]]\n{field} = "go Φ2 ◁ x"\n{other}\n')
