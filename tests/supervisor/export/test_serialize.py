"""JSON of the IR and of supervisors: round trips, determinism, malformed documents."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from supervisor import compile_spec, load_spec
from supervisor.analysis.verify import verify
from supervisor.errors import DedsError
from supervisor.export.serialize import (
    dumps,
    load_supervisor,
    spec_from_dict,
    spec_to_dict,
    supervisor_from_dict,
    supervisor_json,
    supervisor_to_dict,
)
from supervisor.ir import Spec
from supervisor.testing.strategies import specs
from tests.paths import SPECS

SPEC = SPECS / "quadruped_small.toml"


def test_ir_round_trip() -> None:
    spec = load_spec(SPEC)
    assert spec_from_dict(json.loads(dumps(spec_to_dict(spec)))) == spec


def test_supervisor_round_trip_and_verify_from_file(tmp_path: Path) -> None:
    sup = compile_spec(load_spec(SPEC))
    path = tmp_path / "sup.json"
    path.write_text(dumps(supervisor_to_dict(sup)), encoding="utf-8")
    back = load_supervisor(path)
    assert back == sup
    assert verify(back).ok


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.text() | st.integers() | st.booleans(), inner, max_size=4),
    max_leaves=30,
)


@given(st.dictionaries(st.text(), _JSON, max_size=5))
def test_the_readable_layout_is_the_same_json_as_the_json_module_writes(
        data: dict[str, Any]) -> None:
    assert json.loads(dumps(data)) == json.loads(json.dumps(data))
    assert json.loads(dumps(data, compact=True)) == json.loads(json.dumps(data))


def test_a_state_is_one_line_and_a_scalar_list_stays_on_its_line() -> None:
    sup = compile_spec(load_spec(SPEC))
    lines = dumps(supervisor_to_dict(sup)).splitlines()
    states = lines[lines.index(' "states": [') + 1:]
    states = states[:states.index(" ],")]
    assert len(states) == len(sup.states)
    assert [json.loads(x.rstrip(","))["state"] for x in states] == list(sup.states)
    assert '  "modifies": [' not in "\n".join(lines)  # lists of names are not spread out


@given(specs())
def test_the_fast_writer_writes_the_same_text_as_the_generic_one(spec: Spec) -> None:
    """``deds compile -o``'s writer against the dictionary and the readable layout (and
    the compact one with the successor sets), character for character."""
    sup = compile_spec(spec, validate=False)
    assert supervisor_json(sup) == dumps(supervisor_to_dict(sup))
    assert supervisor_json(sup, True) == dumps(supervisor_to_dict(sup, True), compact=True)


def test_the_fast_writer_on_the_paper_spec() -> None:
    sup = compile_spec(load_spec(SPECS / "quadruped.toml"))
    assert supervisor_json(sup) == dumps(supervisor_to_dict(sup))


def test_json_is_deterministic() -> None:
    a = dumps(supervisor_to_dict(compile_spec(load_spec(SPEC))))
    b = dumps(supervisor_to_dict(compile_spec(load_spec(SPEC))))
    assert a == b


@pytest.mark.parametrize("mutate", [
    lambda d: d.pop("ir"),
    lambda d: d.__setitem__("format", "other"),
    lambda d: d.__setitem__("version", 99),
    lambda d: d["states"][0].pop("allowed"),
    lambda d: d["states"][0]["allowed"][0].__setitem__("index", 999),
    lambda d: d["ir"]["actions"][0].__setitem__("pre", "p1 &"),
])
def test_malformed_documents_raise_deds_errors(mutate: object) -> None:
    data = supervisor_to_dict(compile_spec(load_spec(SPEC)))
    mutate(data)  # type: ignore[operator]
    with pytest.raises(DedsError):
        supervisor_from_dict(data)
