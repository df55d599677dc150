"""DOT of a symbolic supervisor: the projection computed on BDDs, the rest enumerated.

A full picture enumerates every state (bounded by the DOT size limits anyway), so a
small symbolic supervisor is drawn through its explicit form. A projection on a few
predicates is computed without enumerating states: each node is a cube over the kept
predicates, its member count a BDD model count, and an edge q → q' exists when, for some
allowed action, the image of (allowed ∧ q) meets q'.
"""

from __future__ import annotations

from collections.abc import Sequence

from supervisor.engine.symbolic_supervisor import SymbolicSupervisor
from supervisor.export.dot import DEFAULT_MAX_EDGES, DEFAULT_MAX_STATES, View, state_label


def projected_view_symbolic(sup: SymbolicSupervisor, keep: Sequence[str]) -> View:
    """:func:`supervisor.dot.projected_view` of ``sup``, on BDDs."""
    spec, m = sup.spec, sup.manager
    names = [n for n in spec.predicate_names if n in set(keep)]
    others = [n for n in spec.predicate_names if n not in set(keep)]
    mask = spec.mask(names)
    quotient = m.exist(others, sup.states_bdd)
    qs = m.states(quotient & m.cube(0, others))  # the kept valuations, others false
    init = {s & mask for s in m.states(m.exist(others, sup.initial_bdd) & m.cube(0, others))}
    cubes = {q: m.cube(q, names) for q in qs}
    nodes = tuple((q, state_label(spec.true_in(q)), q in init,
                   m.count(sup.states_bdd & cubes[q])) for q in qs)
    edges: list[tuple[int, int, tuple[str, ...]]] = []
    merged: dict[tuple[int, int], set[str]] = {}
    for g, ok in sup.groups:
        for q in qs:
            src = ok & cubes[q]
            if src == m.false:
                continue
            img = g.outcome & m.exist(g.frame, src)
            targets = [t for t in qs if img & cubes[t] != m.false]
            if not targets:
                continue
            for part in g.actions:
                mine = sup.allowed_bdd(part.index) & cubes[q]
                if mine == m.false:
                    continue
                img_a = g.outcome & m.exist(g.frame, mine)
                for t in targets:
                    if img_a & cubes[t] != m.false:
                        merged.setdefault((q, t), set()).add(spec.actions[part.index].name)
    for (s, t), acts in sorted(merged.items()):
        edges.append((s, t, tuple(sorted(acts, key=lambda x: (len(x), x)))))
    return View(nodes, tuple(edges))


def symbolic_dot(sup: SymbolicSupervisor, *, project: Sequence[str] | None = None,
                 max_states: int = DEFAULT_MAX_STATES, max_edges: int = DEFAULT_MAX_EDGES,
                 rankdir: str = "LR") -> str:
    """DOT text for a symbolic supervisor (projected symbolically when ``project``)."""
    from supervisor.export.dot import supervisor_dot

    if project is None:
        return supervisor_dot(sup.to_explicit(), max_states=max_states, max_edges=max_edges,
                              rankdir=rankdir)
    view = projected_view_symbolic(sup, project)
    return supervisor_dot(sup, project=project, max_states=max_states,  # type: ignore[arg-type]
                          max_edges=max_edges, rankdir=rankdir, view=view,
                          removed=sup.n_removed)


__all__ = ["projected_view_symbolic", "symbolic_dot"]
