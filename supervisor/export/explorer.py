"""The supervisor explorer: one self-contained HTML page per supervisor or learning run.

:func:`explorer_data` gathers everything the page shows as plain JSON data (format
``deds-explorer``, documented in docs/explorer.md): the compiled supervisor exactly as
``deds compile -o`` writes it (docs/json-schema.md), the distinct successor sets S(s, a),
the reason every other action is not allowed (the clauses of ``deds explain``), CTL results
with their paths, and optionally a learning run's greedy policy, cycles, estimated outcome
probabilities and learning curve. :func:`explorer_html` inlines that data, the page's
script and its style sheet (package data in ``explorer_assets/``) into one HTML file that
needs no network and no JS library.

The reasons are computed with the bitset semantics of :mod:`supervisor.analysis.semantics`, one
clause at a time in the order of :func:`supervisor.analysis.explain.explain_action`, which gives the
same code, witness, constraint and round (the tests compare the two); the page turns them
into the same sentences.
"""

from __future__ import annotations

import html
import json
from collections import defaultdict
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from supervisor.analysis.ctl import ModelChecker
from supervisor.analysis.ctl_syntax import parse_ctl
from supervisor.analysis.semantics import Semantics, semantics_of
from supervisor.automaton import Supervisor
from supervisor.errors import CTLSyntaxError, ExplorerError
from supervisor.export.serialize import supervisor_to_dict

EXPLORER_FORMAT = "deds-explorer"
VERSION = 1
#: the page draws every state up to this many; past it, it opens on a projection
DRAW_LIMIT = 400
#: merged edges drawn at once; past it only the selected state's edges (and highlights)
EDGE_LIMIT = 1500
#: (state, action) pairs whose reasons are embedded; past it the page says to use deds explain
EXPLAIN_LIMIT = 1_000_000
#: allowed (state, action) pairs the page can hold at all (about 30 MB of page)
MAX_PAIRS = 500_000
#: projected classes the page opens on when the full graph is past DRAW_LIMIT
PROJECT_LIMIT = 64

REASON_CODES = ("allowed", "pre", "transient", "no_outcome", "leaves")



# -- reasons --------------------------------------------------------------------------------
class Reasons:
    """Why each action is (not) allowed at a state, as compact data for the page.

    One call per state returns ``{"allowed": [a, ...], "pre": [a, ...], "transient":
    [[a, witness, k], ...], "no_outcome": [a, ...], "leaves": [[a, witness, k, round], ...]}``
    with ``k`` the index of the violated safety constraint (−1: none) and ``round`` the
    fixpoint round that removed the witness (0: it is not legal at all). The clause order
    and the choice of witness are those of :func:`supervisor.analysis.explain.explain_action`.
    """

    def __init__(self, sup: Supervisor) -> None:
        self.sup = sup
        self.spec = sup.spec
        self.sem: Semantics = semantics_of(sup.spec)
        sem = self.sem
        removed = 0
        by_rank: dict[int, int] = defaultdict(int)
        for r in sup.removed:
            removed |= 1 << r.state
            by_rank[r.rank] |= 1 << r.state
        self.rank_bits = sorted(by_rank.items())
        self.safe_set = sem.legal_bits & ~removed
        self.unsafe = sem.full ^ sem.safe_bits
        self.pre = [sem.table(a.pre) for a in self.spec.actions]

    def safety_index(self, state: int) -> int:
        """The first safety constraint ``state`` violates (−1: none)."""
        for k, c in enumerate(self.spec.safety):
            if not self.sem.holds(c.expr, state):
                return k
        return -1

    def of_state(self, state: int, outcomes: bool = False) -> dict[str, list[Any]]:
        """The reasons at ``state``; with ``outcomes`` also ``"allowed_outcomes"``, the
        outcome list of each allowed action (for states outside the supervisor, whose
        successor sets the page does not otherwise hold)."""
        sem = self.sem
        out: dict[str, list[Any]] = {c: [] for c in REASON_CODES}
        for a in range(len(self.spec.actions)):
            if not self.pre[a] >> state & 1:
                out["pre"].append(a)
                continue
            bad = sem.transient_bits(state, a) & self.unsafe
            if bad:
                w = _lowest(bad)
                out["transient"].append([a, w, self.safety_index(w)])
                continue
            outs = sem.outcome_bits(state, a)
            if not outs:
                out["no_outcome"].append(a)
                continue
            leaving = outs & ~self.safe_set
            if not leaving:
                out["allowed"].append(a)
                if outcomes:
                    out.setdefault("allowed_outcomes", []).append(list(sem.outcomes(state, a)))
                continue
            illegal = leaving & ~sem.legal_bits
            if illegal:
                w = _lowest(illegal)
                out["leaves"].append([a, w, self.safety_index(w), 0])
                continue
            for rank, bits in self.rank_bits:
                hit = leaving & bits
                if hit:
                    out["leaves"].append([a, _lowest(hit), -1, rank])
                    break
        return out

    def status(self, state: int) -> dict[str, Any]:
        """The state's status as ``deds explain`` names it, with the violated constraints."""
        sem, spec = self.sem, self.spec
        removal = self.sup.removal(state)
        if not sem.in_domain(state):
            return {"status": "impossible",
                    "violated": [c.label for c in sem.violated(spec.domain, state)]}
        if not sem.is_safe(state):
            return {"status": "unsafe",
                    "violated": [c.label for c in sem.violated(spec.safety, state)]}
        if removal is not None:
            return {"status": "removed", "rank": removal.rank, "kind": removal.kind}
        if self.sup.is_supervised(state):
            return {"status": "supervised"}
        return {"status": "unreachable"}


def _lowest(bits: int) -> int:
    return (bits & -bits).bit_length() - 1


# -- successors -----------------------------------------------------------------------------
def successor_data(sup: Supervisor) -> tuple[list[list[int]], list[list[int]]]:
    """The distinct successor sets and, per state and allowed action, the index of its set.

    The quadruped's 27,744 allowed pairs have 3.7 million successors but only 71 distinct
    sets (S(s, a) depends on the frame class of s only), so the page stores each set once.
    """
    sets: dict[tuple[int, ...], int] = {}
    index: list[list[int]] = []
    for e in sup.edges:
        row = []
        for _, succ in e:
            k = sets.get(succ)
            if k is None:
                k = sets[succ] = len(sets)
            row.append(k)
        index.append(row)
    return [list(s) for s in sets], index


# -- CTL ------------------------------------------------------------------------------------
def ctl_data(sup: Supervisor, formulas: Sequence[str]) -> list[dict[str, Any]]:
    """Each formula's result with the satisfying states and the witness/counterexample path."""
    if not formulas:
        return []
    parsed = []
    for text in formulas:
        try:
            parsed.append((text, parse_ctl(text, sup.spec.predicate_names)))
        except CTLSyntaxError as exc:
            raise CTLSyntaxError(f"--ctl {text!r}: {exc.message}") from None
    mc = ModelChecker(sup)
    out = []
    for text, f in parsed:
        r = mc.check(f)
        out.append({
            "formula": text, "parsed": r.formula, "holds": r.holds,
            "satisfying": sorted(r.satisfying), "failing_initial": list(r.failing_initial),
            "path_kind": r.path_kind or None,
            "path": [[st.state, st.action] for st in r.path], "loop_start": r.loop_start,
            "text": r.text(sup),
        })
    return out


# -- learning run ---------------------------------------------------------------------------
#: the entry-point group of run readers: ``NAME = "module:function"``, where
#: ``function(sup, run_dir, *, min_prob, limit) -> dict`` reads a learning run as the page
#: shows it (the robot's: :func:`sim.explore_run.run_data`)
RUN_READERS = "deds.run_readers"


def read_run(sup: Supervisor, run: str | Path, *, min_prob: float = 0.05, limit: int = 10
             ) -> dict[str, Any]:
    """A learning run for the page, read by the installed run reader (see ``RUN_READERS``)."""
    from importlib.metadata import entry_points

    readers = sorted(entry_points(group=RUN_READERS), key=lambda e: e.name)
    if not readers:
        raise ExplorerError(f"--run {run}: no installed package reads learning runs (the "
                            "robot's does: pip install 'deds-supervisor[sim]')")
    reader = readers[0].load()
    data: dict[str, Any] = reader(sup, run, min_prob=min_prob, limit=limit)
    return data


# -- the whole document ---------------------------------------------------------------------
def explorer_data(sup: Supervisor, *, ctl: Sequence[str] = (), run: dict[str, Any] | None = None,
                  source: str = "") -> dict[str, Any]:
    """Everything the page shows, as plain JSON data (the ``deds-explorer`` format)."""
    if sup.n_allowed > MAX_PAIRS:
        raise ExplorerError(
            f"{source or sup.spec.name}: {sup.n_allowed:,} allowed pairs, more than the "
            f"explorer's limit of {MAX_PAIRS:,}; explore a smaller spec, or use deds dot "
            "--project and deds explain")
    spec = sup.spec
    n_actions = len(spec.actions)
    reasons = Reasons(sup)
    states_with_reasons: list[int] = list(sup.states)
    states_with_reasons += [r.state for r in sup.removed] + list(sup.unrealizable)
    explained = len(states_with_reasons) * n_actions <= EXPLAIN_LIMIT
    reason_map: dict[str, Any] = {}
    if explained:
        for s in dict.fromkeys(states_with_reasons):
            reason_map[str(s)] = reasons.of_state(s, outcomes=not sup.is_supervised(s))
    sets, index = successor_data(sup)
    return {
        "format": EXPLORER_FORMAT,
        "version": VERSION,
        "source": source,
        "supervisor": supervisor_to_dict(sup),
        "successor_sets": sets,
        "successor_index": index,
        "explained": explained,
        "reasons": reason_map,
        "unrealizable": [{"state": s, **reasons.status(s)} for s in sup.unrealizable],
        "ctl": ctl_data(sup, ctl),
        "run": run,
        "limits": {"draw": DRAW_LIMIT, "edges": EDGE_LIMIT, "explain": EXPLAIN_LIMIT,
                   "project": PROJECT_LIMIT},
    }


def _asset(name: str) -> str:
    return (resources.files("supervisor.export") / "explorer_assets" / name).read_text(
        encoding="utf-8")


def script_json(data: Any) -> str:
    """JSON text safe inside ``<script type="application/json">``: every ``<`` is escaped
    (it only occurs inside strings), so no ``</script>`` or ``<!--`` can end the element."""
    text = json.dumps(data, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029",
                                                                             "\\u2029")


def explorer_html(data: dict[str, Any]) -> str:
    """The self-contained page: template, style sheet, script and ``data`` inlined."""
    page = _asset("explorer.html")
    name = str(data.get("supervisor", {}).get("ir", {}).get("name", "supervisor"))
    head, sep, tail = page.partition("__DEDS_DATA__")
    if not sep:
        raise AssertionError("explorer.html has no __DEDS_DATA__ marker")
    head = (head.replace("__DEDS_TITLE__", html.escape(name))
            .replace("/*__DEDS_CSS__*/", _asset("explorer.css")))
    tail = tail.replace("/*__DEDS_JS__*/", _asset("explorer.js"))
    return head + script_json(data) + tail


def build_explorer(sup: Supervisor, *, ctl: Iterable[str] = (), run: str | Path | None = None,
                   source: str = "", min_prob: float = 0.05, cycle_limit: int = 10) -> str:
    """The explorer page for ``sup`` (and the learning run in directory ``run``)."""
    rd = None if run is None else read_run(sup, run, min_prob=min_prob, limit=cycle_limit)
    return explorer_html(explorer_data(sup, ctl=list(ctl), run=rd, source=source))
