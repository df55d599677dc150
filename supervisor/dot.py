"""Graphviz DOT text for supervisors: small pure functions, no rendering here.

Nodes are labelled by their true predicates; all actions between the same pair
of states are merged into one edge (listed when few, counted when many);
initial states have a double border and an entry arrow; a legend explains it.
"""

from __future__ import annotations

from collections import defaultdict

from .automaton import Supervisor
from .errors import DedsError

DEFAULT_MAX_STATES = 400


class DotSizeError(DedsError, ValueError):
    """The automaton is too large to draw readably."""


def quote(text: str) -> str:
    """A DOT double-quoted ID."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def html_escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def node_id(state: int) -> str:
    return f"s{state}"


def state_label(true: tuple[str, ...]) -> str:
    return "{" + ", ".join(true) + "}" if true else "{}"


def edge_label(names: list[str], max_listed: int) -> str:
    if len(names) <= max_listed:
        return "\n".join(names)
    return f"{len(names)} actions"


def legend(sup: Supervisor, max_listed: int) -> list[str]:
    rows = [
        f"<TR><TD COLSPAN=\"2\"><B>{html_escape(sup.spec.name)}</B></TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">states</TD><TD>{sup.n_states}</TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">allowed pairs</TD><TD>{sup.n_allowed}</TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">removed legal states</TD><TD>{len(sup.removed)}</TD></TR>",
        "<TR><TD ALIGN=\"LEFT\">node</TD><TD>true predicates</TD></TR>",
        "<TR><TD ALIGN=\"LEFT\">double border, →</TD><TD>initial state</TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">edge</TD><TD>allowed actions with that outcome "
        f"(listed up to {max_listed}, else counted)</TD></TR>",
    ]
    return [
        "  subgraph cluster_legend {",
        "    label=\"legend\"; style=dashed; color=grey60; fontsize=10;",
        "    legend [shape=plaintext, fontsize=10, label=<<TABLE BORDER=\"0\" "
        "CELLBORDER=\"1\" CELLSPACING=\"0\">" + "".join(rows) + "</TABLE>>];",
        "  }",
    ]


def supervisor_dot(
    sup: Supervisor,
    *,
    max_states: int = DEFAULT_MAX_STATES,
    max_listed: int = 3,
    rankdir: str = "LR",
    show_legend: bool = True,
) -> str:
    """DOT text for ``sup``; raises :class:`DotSizeError` above ``max_states`` states."""
    if sup.n_states > max_states:
        raise DotSizeError(
            f"the supervisor has {sup.n_states} states, more than the drawing limit of "
            f"{max_states}; raise it with --max-states N (the picture will be hard to read) "
            "or draw a smaller spec")
    spec = sup.spec
    init = set(sup.initial)
    lines = [
        f"digraph {quote(spec.name)} {{",
        f"  graph [rankdir={rankdir}, fontname=\"Helvetica\", fontsize=11, "
        f"label={quote(f'supervisor of {spec.name}')}, labelloc=t];",
        "  node [shape=box, style=\"rounded\", fontname=\"Helvetica\", fontsize=10];",
        "  edge [fontname=\"Helvetica\", fontsize=8, color=grey30];",
    ]
    for s in sup.states:
        attrs = [f"label={quote(state_label(spec.true_in(s)))}"]
        if s in init:
            attrs.append("peripheries=2")
            attrs.append("penwidth=1.6")
        lines.append(f"  {node_id(s)} [{', '.join(attrs)}];")
    for k, s in enumerate(sorted(init)):
        lines.append(f"  init{k} [shape=point, width=0.08];")
        lines.append(f"  init{k} -> {node_id(s)};")
    for s, edges in zip(sup.states, sup.edges, strict=True):
        by_target: dict[int, list[str]] = defaultdict(list)
        for a, succ in edges:
            for t in succ:
                by_target[t].append(spec.actions[a].name)
        for t in sorted(by_target):
            names = by_target[t]
            attrs = [f"label={quote(edge_label(names, max_listed))}"]
            if len(names) > max_listed:
                attrs.append(f"tooltip={quote(', '.join(names))}")
            lines.append(f"  {node_id(s)} -> {node_id(t)} [{', '.join(attrs)}];")
    if show_legend:
        lines += legend(sup, max_listed)
    lines.append("}")
    return "\n".join(lines) + "\n"
