"""The learned gait: the greedy policy as a finite-state controller over DEDS states.

Nodes are the DEDS states reachable from the start state when every state takes its greedy
action and outcomes are those observed (counts in the estimated model); edges carry the
action and the observed outcome probability. The controller's cycles (networkx
``simple_cycles``) are the gait's repeating patterns, each listed as the sequence
``stance --action--> stance ...``. All functions are pure (data in, text out).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx

from supervisor.learning.transitions import FALL, TransitionModel


@dataclass(frozen=True)
class Edge:
    src: int
    action: int
    dst: int
    prob: float
    count: int


@dataclass(frozen=True)
class GaitFSM:
    start: int
    states: tuple[int, ...]
    edges: tuple[Edge, ...]
    policy: dict[int, int]

    def graph(self) -> nx.DiGraph:
        g = nx.DiGraph()
        g.add_nodes_from(self.states)
        for e in self.edges:
            if e.dst != FALL:
                g.add_edge(e.src, e.dst, action=e.action, prob=e.prob)
        return g


def build_fsm(policy: dict[int, int], model: TransitionModel, start: int,
              min_prob: float = 0.0) -> GaitFSM:
    seen = [start]
    todo = [start]
    edges: list[Edge] = []
    while todo:
        s = todo.pop()
        a = policy.get(s, -1)
        if a < 0:
            continue
        n = model.count(s, a)
        for s2, p in sorted(model.outcomes(s, a).items()):
            if p < min_prob:
                continue
            edges.append(Edge(s, a, s2, p, round(p * n)))
            if s2 != FALL and s2 not in seen:
                seen.append(s2)
                todo.append(s2)
    return GaitFSM(start, tuple(seen), tuple(edges), {s: policy[s] for s in seen
                                                       if policy.get(s, -1) >= 0})


def most_likely_cycle(fsm: GaitFSM) -> list[int]:
    """The cycle reached from the start by always following the most probable outcome."""
    best: dict[int, int] = {}
    for e in fsm.edges:
        if e.dst != FALL and (e.src not in best or e.prob > _prob(fsm, e.src, best[e.src])):
            best[e.src] = e.dst
    path = [fsm.start]
    while path[-1] in best:
        nxt = best[path[-1]]
        if nxt in path:
            cyc = path[path.index(nxt):]
            k = cyc.index(min(cyc))
            return cyc[k:] + cyc[:k]
        path.append(nxt)
    return []


def _prob(fsm: GaitFSM, s: int, d: int) -> float:
    return max((e.prob for e in fsm.edges if e.src == s and e.dst == d), default=0.0)


def cycles(fsm: GaitFSM, limit: int = 20, max_len: int = 12,
           budget_s: float = 2.0) -> list[list[int]]:
    """Simple cycles of the controller, most probable first (each a list of states).

    Enumeration (networkx ``simple_cycles``, length ≤ ``max_len``) stops after
    ``budget_s`` seconds or 20,000 cycles, so a controller with very many stochastic
    outcomes is still listed quickly; the most-likely-outcome cycle is always included.
    """
    import time

    g = fsm.graph()
    found: dict[tuple[int, ...], float] = {}
    ml = most_likely_cycle(fsm)
    if ml:
        found[tuple(ml)] = cycle_probability(fsm, ml)
    t0 = time.perf_counter()
    for n, cyc in enumerate(nx.simple_cycles(g, length_bound=max_len)):
        p = 1.0
        for i, s in enumerate(cyc):
            p *= g.edges[s, cyc[(i + 1) % len(cyc)]]["prob"]
        k = cyc.index(min(cyc))
        found[tuple(cyc[k:] + cyc[:k])] = p
        if n >= 20_000 or time.perf_counter() - t0 > budget_s:
            break
    order = sorted(found.items(), key=lambda x: (-x[1], len(x[0]), x[0]))
    return [list(c) for c, _ in order[:limit]]


def cycle_probability(fsm: GaitFSM, cyc: list[int]) -> float:
    g = fsm.graph()
    p = 1.0
    for i, s in enumerate(cyc):
        p *= g.edges[s, cyc[(i + 1) % len(cyc)]]["prob"]
    return p


def _esc(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def fsm_dot(fsm: GaitFSM, state_label: dict[int, str], action_label: dict[int, str],
            title: str = "gait", highlight: list[int] | None = None) -> str:
    """DOT text of the controller; the edges of ``highlight`` (a cycle) drawn bold."""
    hl: set[tuple[int, int]] = set()
    if highlight:
        hl = {(s, highlight[(i + 1) % len(highlight)]) for i, s in enumerate(highlight)}
    lines = [f'digraph "{_esc(title)}" {{', "  rankdir=LR;",
             '  node [shape=box, style=rounded, fontname="Helvetica", fontsize=10];',
             '  edge [fontname="Helvetica", fontsize=9];',
             '  __start [shape=point];', f"  __start -> s{fsm.start};"]
    for s in fsm.states:
        lines.append(f'  s{s} [label="{_esc(state_label.get(s, str(s)))}"];')
    if any(e.dst == FALL for e in fsm.edges):
        lines.append('  fall [label="FALL", shape=octagon, color=red];')
    for e in fsm.edges:
        dst = "fall" if e.dst == FALL else f"s{e.dst}"
        lab = _esc(action_label.get(e.action, str(e.action))) + "\\n" + f"{e.prob:.2f}"
        style = ", penwidth=2.5, color=blue" if (e.src, e.dst) in hl else ""
        lines.append(f'  s{e.src} -> {dst} [label="{lab}"{style}];')
    lines.append("}")
    return "\n".join(lines) + "\n"


def cycle_text(fsm: GaitFSM, cyc: list[int], state_label: dict[int, str],
               action_label: dict[int, str]) -> str:
    """``stance --action--> stance --action--> …`` back to the first stance."""
    parts = []
    for s in cyc:
        parts.append(f"{state_label.get(s, str(s))} --{action_label.get(fsm.policy[s], '?')}-->")
    parts.append(state_label.get(cyc[0], str(cyc[0])))
    return " ".join(parts)
