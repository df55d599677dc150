"""The explorer page's data: reasons against ``supervisor.analysis.explain``, successor sets against
the brute-force oracle, the embedded supervisor against the JSON loader and verifier, CTL
paths against the semantics, a learning run against its own log and ``deds gait``; the
page's HTML (self-contained, safely escaped) and ``deds explore``'s CLI contract."""

from __future__ import annotations

import base64
import json
import random
from collections import Counter
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.analysis.explain import explain_action
from supervisor.analysis.semantics import semantics_of
from supervisor.analysis.verify import verify
from supervisor.automaton import Supervisor
from supervisor.cli import main
from supervisor.export.explorer import (
    REASON_CODES,
    Reasons,
    build_explorer,
    explorer_data,
    explorer_html,
)
from supervisor.export.serialize import dumps, supervisor_from_dict, supervisor_to_dict
from supervisor.ir import Spec
from supervisor.testing.strategies import specs
from tests.paths import ROOT
from tests.supervisor.prop_oracles import Brute

QUADRUPED = ROOT / "specs" / "quadruped.toml"
SMALL = ROOT / "specs" / "quadruped_small.toml"

#: a spec whose fixpoint removes {x} in round 1 and {y} in round 2
CHAIN = """
safety = ["~dead"]
initial = "~x & ~y & ~dead"
[predicates]
x = "x"
y = "y"
dead = "dead"
[[actions]]
name = "goy"
pre = "~x & ~y"
effect = "y"
[[actions]]
name = "gox"
pre = "y"
effect = "x & ~y"
[[actions]]
name = "stay"
pre = "~x & ~y"
effect = "~x & ~y"
[[actions]]
name = "die"
pre = "x"
during = "~dead"
effect = "dead"
"""


# -- helpers shared with test_explorer_browser.py -------------------------------------------
class _Page(HTMLParser):
    """The page's elements, as an HTML parser sees them."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.scripts: list[tuple[dict[str, str | None], str]] = []
        self._in: dict[str, str | None] | None = None
        self._buf: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        if tag == "script":
            self._in, self._buf = dict(attrs), []

    def handle_endtag(self, tag: str) -> None:
        if tag == "script" and self._in is not None:
            self.scripts.append((self._in, "".join(self._buf)))
            self._in = None

    def handle_data(self, data: str) -> None:
        if self._in is not None:
            self._buf.append(data)


def parse_page(text: str) -> _Page:
    p = _Page()
    p.feed(text)
    p.close()
    return p


def embedded_data(text: str) -> Any:
    """The JSON document in the page's ``deds-data`` script element."""
    (data,) = [body for attrs, body in parse_page(text).scripts if attrs.get("id") == "deds-data"]
    return json.loads(data)


def learn_abstract(out: Path, spec: Path = QUADRUPED, steps: int = 300,
                   memory: str = "none") -> Path:
    """A short real learning run on the abstract (physics-free) environment (Dyna: it finds a
    cycle in a few hundred activations, which the page then highlights)."""
    rc = main(["learn", "--task", "turn", "--steps", str(steps), "--explore-until",
               str(steps * 2 // 3), "--seed", "0", "--env", "abstract", "--spec", str(spec),
               "--method", "dyna",
               "--memory", memory, "--out", str(out), "--no-progress"])
    assert rc == 0
    return out


def decoded_reasons(sup: Supervisor, data: dict[str, list[Any]]) -> dict[int, tuple[Any, ...]]:
    """The page's reason entries as (code, witness, constraint label, witness round)."""
    label = [c.label for c in sup.spec.safety]
    out: dict[int, tuple[Any, ...]] = {}
    for a in data["allowed"]:
        out[a] = ("allowed", None, None, None)
    for a in data["pre"]:
        out[a] = ("pre", None, None, None)
    for a in data["no_outcome"]:
        out[a] = ("no_outcome", None, None, None)
    for a, w, k in data["transient"]:
        out[a] = ("transient", w, label[k] if k >= 0 else None, None)
    for a, w, k, r in data["leaves"]:
        out[a] = ("leaves", w, label[k] if k >= 0 else None, r)
    return out


def explained(sup: Supervisor, s: int, a: int) -> tuple[Any, ...]:
    r = explain_action(sup, s, a)
    return (r.code, r.witness, r.constraint, r.witness_rank)


@pytest.fixture(scope="module")
def quad() -> Supervisor:
    return compile_spec(load_spec(QUADRUPED))


@pytest.fixture(scope="module")
def small() -> Supervisor:
    return compile_spec(load_spec(SMALL))


@pytest.fixture(scope="module")
def abstract_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return learn_abstract(tmp_path_factory.mktemp("run") / "turn")


@pytest.fixture(scope="module")
def memory_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run whose learner state is (DEDS state, previous DEDS state)."""
    return learn_abstract(tmp_path_factory.mktemp("run") / "turn-memory", memory="state")


# -- reasons --------------------------------------------------------------------------------
def check_reasons(sup: Supervisor, states: list[int]) -> None:
    reasons = Reasons(sup)
    n = len(sup.spec.actions)
    for s in states:
        data = reasons.of_state(s)
        assert set(data) == set(REASON_CODES)
        got = decoded_reasons(sup, data)
        assert sorted(got) == list(range(n))  # every action exactly once
        for a in range(n):
            assert got[a] == explained(sup, s, a), (sup.spec.format_state(s), a)


@given(specs(max_predicates=4, max_actions=4, marked=None, docs=False))
def test_reasons_equal_explain_on_random_specs(spec: Spec) -> None:
    sup = compile_spec(spec)
    check_reasons(sup, [*sup.states, *(r.state for r in sup.removed), *sup.unrealizable,
                        *range(min(1 << spec.n, 16))])


@given(specs(max_predicates=4, max_actions=4, marked=True, docs=False))
def test_reasons_equal_explain_with_blocking_removals(spec: Spec) -> None:
    sup = compile_spec(spec)
    check_reasons(sup, [*sup.states, *(r.state for r in sup.removed)])


def test_reasons_equal_explain_on_a_removal_chain() -> None:
    """Rounds 1 and 2 of the fixpoint, a 'leaves' through an illegal and a removed state."""
    sup = compile_spec(loads_spec(CHAIN))
    assert {r.rank for r in sup.removed} == {1, 2}
    check_reasons(sup, list(range(8)))


def test_reasons_equal_explain_on_quadruped_small(small: Supervisor) -> None:
    check_reasons(small, list(small.states))


def test_reasons_equal_explain_on_quadruped_sample(quad: Supervisor) -> None:
    reasons = Reasons(quad)
    rng = random.Random(0)
    codes: Counter[str] = Counter()
    for s in rng.sample(quad.states, 12):
        got = decoded_reasons(quad, reasons.of_state(s))
        assert [a for a in sorted(got) if got[a][0] == "allowed"] == list(quad.allowed(s))
        for a in rng.sample(range(len(quad.spec.actions)), 12):
            assert got[a] == explained(quad, s, a)
            codes[got[a][0]] += 1
    assert {"allowed", "pre", "transient"} <= set(codes)


# -- successors, the embedded supervisor, CTL ----------------------------------------------
def check_successors(sup: Supervisor, sample: int | None = None) -> None:
    data = explorer_data(sup)
    brute = Brute(sup.spec)
    sets = data["successor_sets"]
    assert len(sets) == len({tuple(x) for x in sets})  # each set stored once
    pairs = []
    for s, row in zip(sup.states, data["successor_index"], strict=True):
        assert len(row) == len(sup.allowed(s))
        pairs += [(s, a, k) for a, k in zip(sup.allowed(s), row, strict=True)]
    if sample is not None:
        pairs = random.Random(0).sample(pairs, sample)
    for s, a, k in pairs:
        assert set(sets[k]) == brute.outcomes(s, a)


@given(specs(max_predicates=4, max_actions=4, marked=None, docs=False))
def test_successor_sets_are_the_brute_force_outcomes(spec: Spec) -> None:
    check_successors(compile_spec(spec))


def test_successor_sets_of_quadruped_small(small: Supervisor) -> None:
    check_successors(small, sample=200)


def test_embedded_supervisor_is_the_documented_format(small: Supervisor) -> None:
    page = build_explorer(small, source="quadruped_small.toml")
    data = embedded_data(page)
    assert data["format"] == "deds-explorer" and data["version"] == 1
    doc = data["supervisor"]
    assert doc["format"] == "deds-supervisor" and doc["version"] == 1
    assert json.loads(dumps(supervisor_to_dict(small))) == doc  # byte-for-byte the same data
    loaded = supervisor_from_dict(doc)
    assert loaded.states == small.states and loaded.allowed_masks == small.allowed_masks
    assert loaded.initial == small.initial
    assert verify(loaded).ok


def test_ctl_paths_follow_allowed_actions(quad: Supervisor) -> None:
    sem = semantics_of(quad.spec)
    p4 = quad.spec.bit("p4")
    data = explorer_data(quad, ctl=["EF p4", "AF p4", "AG (p1 | p5)"])
    ef, af, ag = data["ctl"]
    # oracle for EF p4: a state with p4 is reachable through allowed actions (BFS)
    seen, todo = set(quad.initial), list(quad.initial)
    while todo and not any(s & p4 for s in seen):
        s = todo.pop()
        for a in quad.allowed(s):
            for t in sem.outcomes(s, a):
                if t not in seen:
                    seen.add(t)
                    todo.append(t)
    assert ef["holds"] == any(s & p4 for s in seen)
    assert ef["path_kind"] == "witness" and ef["path"][-1][0] & p4
    assert ag["holds"] and not ag["path"]
    assert not af["holds"] and af["path_kind"] == "counterexample"
    assert af["path"][-1][0] == af["path"][af["loop_start"]][0]  # a lasso
    assert not any(s & p4 for s, _ in af["path"])
    for r in (ef, af):
        assert r["path"][0][0] in quad.initial
        for (s, act), (t, _) in zip(r["path"], r["path"][1:], strict=False):
            assert act in quad.allowed_names(s)
            assert t in sem.outcomes(s, quad.spec.action_index(act))
        assert set(r["satisfying"]) <= set(quad.states)


# -- the page -------------------------------------------------------------------------------
def test_page_is_self_contained(small: Supervisor) -> None:
    page = parse_page(build_explorer(small, ctl=["EF p5"]))
    for tag, attrs in page.tags:
        assert tag not in {"link", "iframe"}
        if tag in ("script", "img"):
            src = attrs.get("src")
            assert src is None or src.startswith("data:"), (tag, src)
    scripts = [body for attrs, body in page.scripts if attrs.get("id") != "deds-data"]
    assert len(scripts) == 1
    text = "".join(scripts)
    for needle in ("http://", "https://", "fetch(", "XMLHttpRequest", "import("):
        for line in text.splitlines():
            if needle in line:
                assert "www.w3.org/2000/svg" in line, line  # the SVG namespace only


def test_hostile_text_cannot_end_the_data_element() -> None:
    doc = "ends here: </script><script>alert(1)</script> <!-- and \u2028 too"
    spec = loads_spec(f'''
name = "hostile"
doc = {json.dumps(doc)}
[predicates]
p = {json.dumps(doc)}
[[actions]]
name = "flip"
effect = "~p"
''')
    sup = compile_spec(spec)
    page = build_explorer(sup)
    assert "</script><script>alert" not in page
    assert len(parse_page(page).scripts) == 2
    data = embedded_data(page)
    assert data["supervisor"]["ir"]["doc"] == doc
    assert data["supervisor"]["ir"]["predicates"][0]["doc"] == doc


def test_explorer_html_of_a_plain_supervisor_document(small: Supervisor) -> None:
    """The page takes any document the JS viewer accepts; the builder only inlines it."""
    doc = supervisor_to_dict(small)
    assert embedded_data(explorer_html(doc)) == doc


# -- the learning run -----------------------------------------------------------------------
@pytest.mark.parametrize("which", ["abstract_run", "memory_run"])
def test_run_data_matches_its_log_and_deds_gait(quad: Supervisor, which: str,
                                               request: pytest.FixtureRequest,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    from sim.explore_run import run_data

    abstract_run: Path = request.getfixturevalue(which)
    run = run_data(quad, abstract_run)
    # outcome counts per (DEDS state, action): counted again from the run's log
    counts: Counter[tuple[int, int, int]] = Counter()
    for line in (abstract_run / "log.jsonl").read_text().splitlines():
        row = json.loads(line)
        if "error" not in row:
            counts[row["s"], row["a"], -1 if row["fall"] else row["s2"]] += 1
    got = Counter({(s, a, t): c for s, a, _, outs in run["model"] for t, c in outs})
    assert got == counts
    assert all(n == sum(c for _, c in outs) for _, _, n, outs in run["model"])
    # cycles: those deds gait lists, in its order
    capsys.readouterr()
    assert main(["gait", str(abstract_run), "--json"]) == 0
    gait = json.loads(capsys.readouterr().out)
    assert [c["text"] for c in run["cycles"]] == [c["text"] for c in gait]
    assert [c["probability"] for c in run["cycles"]] == pytest.approx(
        [c["probability"] for c in gait])
    for c in run["cycles"]:
        for s, label in zip(c["states"], c["labels"], strict=True):
            assert label.startswith(quad.spec.format_state(s))  # with a memory: "... from {..}"
        for s, a in zip(c["states"], c["actions"], strict=True):
            assert a in quad.allowed(s)
    greedy = {tuple(x) for x in run["greedy"]}
    assert all(a in quad.allowed(s) for s, a in greedy)
    for e in run["policy_edges"]:
        assert (e["src"], e["action"]) in greedy
        if run["memory"] == "none":  # keys are DEDS states: the edge counts are the log's
            assert counts[e["src"], e["action"], e["dst"]] == e["count"]
    assert run["curve"].startswith("data:image/png;base64,")
    assert base64.b64decode(run["curve"].split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


# -- the CLI --------------------------------------------------------------------------------
def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_writes_the_page_from_a_spec_or_a_json(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    sup_json = tmp_path / "small.json"
    assert run_cli(capsys, "compile", str(SMALL), "-o", str(sup_json))[0] == 0
    for target in (str(SMALL), str(sup_json)):
        out = tmp_path / "page.html"
        rc, text, err = run_cli(capsys, "explore", target, "--ctl", "EF p5", "-o", str(out))
        assert rc == 0 and err == "" and "wrote" in text
        data = embedded_data(out.read_text(encoding="utf-8"))
        assert [r["formula"] for r in data["ctl"]] == ["EF p5"]
        assert data["source"] == target
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html", "small.json"]


@pytest.mark.parametrize(("argv", "message"), [
    (["missing.toml", "-o", "x.html"], "missing.toml: file not found"),
    ([str(SMALL), "-o", "x.svg"], "ending in .html"),
    ([str(SMALL), "--ctl", "EF p99", "-o", "x.html"], "unknown predicate 'p99'"),
    ([str(SMALL), "--ctl", "EF (p1", "-o", "x.html"], "--ctl 'EF (p1': CTL column"),
    ([str(SMALL), "--min-prob", "2", "-o", "x.html"], "--min-prob 2.0"),
    ([str(SMALL), "--run", "no-such-dir", "-o", "x.html"], "not a directory"),
])
def test_cli_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               monkeypatch: pytest.MonkeyPatch, argv: list[str],
                               message: str) -> None:
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli(capsys, "explore", *argv)
    assert rc == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "x.html").exists()


def test_cli_refuses_to_overwrite_an_input(tmp_path: Path, abstract_run: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "sup.html"
    page.write_text("{}")  # a file named .html given as the target: the page must not replace it
    rc, _, err = run_cli(capsys, "explore", str(page), "-o", str(page))
    assert rc == 2 and "refusing to overwrite the input file" in err
    assert page.read_text() == "{}"
    log = abstract_run / "log.jsonl"
    link = abstract_run.parent / "log.html"
    link.symlink_to(log)
    before = log.read_bytes()
    rc, _, err = run_cli(capsys, "explore", str(QUADRUPED), "--run", str(abstract_run),
                         "-o", str(link))
    assert rc == 2 and "refusing to overwrite the input file" in err
    assert log.read_bytes() == before


def test_cli_run_of_another_spec_exits_2(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    run = learn_abstract(tmp_path / "small-run", SMALL, steps=60)
    capsys.readouterr()
    rc, _, err = run_cli(capsys, "explore", str(QUADRUPED), "--run", str(run), "-o",
                         str(tmp_path / "x.html"))
    assert rc == 2 and "are not actions of the explored spec 'quadruped'" in err
    assert "quadruped_small.toml" in err
    assert not (tmp_path / "x.html").exists()


def test_cli_unrealizable_spec_still_gets_a_page(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "chain.toml"
    spec.write_text(CHAIN.replace('initial = "~x & ~y & ~dead"', 'initial = "y & ~x & ~dead"'))
    out = tmp_path / "chain.html"
    rc, _, err = run_cli(capsys, "explore", str(spec), "-o", str(out))
    assert rc == 0 and "unrealizable from 1 initial state(s)" in err
    data = embedded_data(out.read_text(encoding="utf-8"))
    assert data["supervisor"]["states"] == []
    assert [u["state"] for u in data["unrealizable"]] == [2]  # {y}: bit 1
    assert data["unrealizable"][0]["status"] == "removed"
    removed = {str(r["state"]) for r in data["supervisor"]["removed"]}
    assert {"1", "2"} <= removed  # {x} and {y}, removed in rounds 1 and 2
    assert set(data["reasons"]) == removed  # every removed state is explained


def test_past_the_size_limits(small: Supervisor, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    import supervisor.export.explorer as ex

    monkeypatch.setattr(ex, "EXPLAIN_LIMIT", small.n_states * len(small.spec.actions) - 1)
    data = explorer_data(small)
    assert not data["explained"] and data["reasons"] == {}
    assert data["limits"]["explain"] == ex.EXPLAIN_LIMIT  # the page states the limit it met
    monkeypatch.setattr(ex, "MAX_PAIRS", small.n_allowed - 1)
    rc, _, err = run_cli(capsys, "explore", str(SMALL), "-o", str(tmp_path / "x.html"))
    assert rc == 2 and "1,692 allowed pairs, more than the explorer's limit of 1,691" in err
    assert not (tmp_path / "x.html").exists()
