"""An action's frame is what its spec names (docs/semantics.md): ``modifies`` plus every
predicate the text of ``during`` or ``effect`` names, also where the formula does not depend
on it. Oracle: the spec's own TOML read with tomllib and its identifiers found by a regular
expression - no parser, no simplifier."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from supervisor import compile_spec, loads_spec
from supervisor.testing.strategies import expression_texts, predicate_names, spec_texts
from tests.paths import ROOT

IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def text_frame(action: dict[str, object]) -> set[str]:
    modifies = action.get("modifies", [])
    assert isinstance(modifies, list)
    names: set[str] = {str(n) for n in modifies}
    for key in ("during", "effect"):
        text = action.get(key)
        if isinstance(text, str):
            names |= {t for t in IDENT.findall(text) if t not in ("true", "false")}
    return names


def ir_frame(spec_text: str) -> list[set[str]]:
    spec = loads_spec(spec_text, validate=False)
    return [{spec.predicate_names[i] for i in range(spec.n) if spec.modifies_mask(a) >> i & 1}
            for a in spec.actions]


ONE = '''
safety = ["x"]
[predicates]
x = "x"
y = "y"
[[actions]]
name = "a"
during = "{during}"
'''


@pytest.mark.parametrize("during", ["x -> x", "x <-> x", "x ^ x", "x | true", "x & false",
                                    "x -> true", "false -> x", "x | ~x", "y | (x & ~x)"])
def test_a_predicate_named_in_a_tautology_or_contradiction_is_in_the_frame(during: str) -> None:
    text = ONE.format(during=during)
    action = tomllib.loads(text)["actions"][0]
    assert ir_frame(text) == [text_frame(action)]
    assert "x" in ir_frame(text)[0]


@st.composite
def raw_spec_texts(draw: st.DrawFn) -> str:
    """Spec TOML whose during/effect are rendered formula trees, not simplified: tautologies
    and contradictions over named predicates included."""
    names = draw(predicate_names(1, 4))
    lines = ["[predicates]", *(f'{n} = "{n}"' for n in names)]
    for k in range(draw(st.integers(1, 3))):
        mods = draw(st.lists(st.sampled_from(names), unique=True, max_size=2))
        lines += ["[[actions]]", f'name = "a{k}"',
                  f"during = {json.dumps(draw(expression_texts(names, max_leaves=5)))}",
                  f"effect = {json.dumps(draw(expression_texts(names, max_leaves=5)))}",
                  "modifies = [" + ", ".join(f'"{m}"' for m in mods) + "]"]
    return "\n".join(lines) + "\n"


@settings(deadline=None)
@given(st.one_of(raw_spec_texts(), spec_texts(max_predicates=4, max_actions=4)))
@example(ONE.format(during="x -> x"))
@example(ONE.format(during="(x ^ x) | y"))
def test_the_frame_computed_from_the_text_is_the_irs(text: str) -> None:
    actions = tomllib.loads(text).get("actions", [])
    assert ir_frame(text)[: len(actions)] == [text_frame(a) for a in actions]


def test_x_implies_x_during_a_safety_x_spec_is_unrealizable(tmp_path: Path) -> None:
    """The run passes through {} (x is in the frame), which violates safety: no supervisor."""
    spec = tmp_path / "frame.toml"
    spec.write_text('safety = ["x"]\n[predicates]\nx = "x"\n[[actions]]\nname = "a"\n'
                    'during = "x -> x"\n')
    out = subprocess.run([sys.executable, "-m", "supervisor", "compile", str(spec)],
                         capture_output=True, text=True, cwd=ROOT, check=False)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "unrealizable" in out.stdout + out.stderr
    assert not compile_spec(loads_spec(spec.read_text(), validate=False)).realizable
