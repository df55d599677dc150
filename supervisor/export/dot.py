"""Graphviz DOT text for supervisors: small pure functions, no rendering here.

Nodes are labelled by their true predicates; all actions between the same pair
of states are merged into one edge (listed when few, counted when many);
initial states have a double border and an entry arrow; a legend explains it.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

from supervisor.automaton import Supervisor
from supervisor.errors import DotSizeError

DEFAULT_MAX_STATES = 400
DEFAULT_MAX_EDGES = 1500



def visible_text(text: str) -> str:
    """Control and non-characters (which DOT and XML reject) as visible ``\\xNN`` text."""
    out = []
    for c in text:
        o = ord(c)
        if (o < 32 and c != "\n") or o == 0x7F or o in (0xFFFE, 0xFFFF) or 0xD800 <= o <= 0xDFFF:
            out.append(f"\\x{o:02x}" if o < 256 else f"\\u{o:04x}")
        else:
            out.append(c)
    return "".join(out)


def quote(text: str) -> str:
    """A DOT double-quoted ID (control characters shown as ``\\xNN``)."""
    safe = visible_text(text).replace("\\", "\\\\").replace('"', '\\"')
    return '"' + safe.replace("\n", "\\n") + '"'


def html_escape(text: str) -> str:
    """Text for an HTML-like Graphviz label (valid XML: no control characters). Brackets are
    character references: Graphviz 2.43's lexer rejects a ``]`` right after a tag."""
    safe = visible_text(text).replace("\n", " ")
    safe = safe.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return safe.replace("[", "&#91;").replace("]", "&#93;")


def node_id(state: int) -> str:
    return f"s{state}"


def state_label(true: tuple[str, ...]) -> str:
    return "{" + ", ".join(true) + "}" if true else "{}"


def edge_label(names: list[str], max_listed: int) -> str:
    if len(names) <= max_listed:
        return "\n".join(names)
    return f"{len(names)} actions"


def legend(sup: Supervisor, max_listed: int, project: Sequence[str] | None = None,
           removed: int | None = None) -> list[str]:
    node_text = ("true predicates" if project is None else
                 "true predicates among " + ", ".join(project) + " (merged states)")
    rows = [
        f"<TR><TD COLSPAN=\"2\"><B>{html_escape(sup.spec.name)}</B></TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">states</TD><TD>{sup.n_states}</TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">allowed pairs</TD><TD>{sup.n_allowed}</TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">removed legal states</TD>"
        f"<TD>{len(sup.removed) if removed is None else removed}</TD></TR>",
        f"<TR><TD ALIGN=\"LEFT\">node</TD><TD>{html_escape(node_text)}</TD></TR>",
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


@dataclass(frozen=True)
class View:
    """What a picture shows: nodes (id, label, initial, member count) and merged edges."""

    nodes: tuple[tuple[int, str, bool, int], ...]
    edges: tuple[tuple[int, int, tuple[str, ...]], ...]


def full_view(sup: Supervisor) -> View:
    spec = sup.spec
    init = set(sup.initial)
    nodes = tuple((s, state_label(spec.true_in(s)), s in init, 1) for s in sup.states)
    merged: dict[tuple[int, int], list[str]] = defaultdict(list)
    for s, a, t in sup.transitions():
        merged[s, t].append(spec.actions[a].name)
    return View(nodes, tuple((s, t, tuple(n)) for (s, t), n in sorted(merged.items())))


def projected_view(sup: Supervisor, keep: Sequence[str]) -> View:
    """The quotient of the automaton by the valuation of the ``keep`` predicates only.

    States that agree on ``keep`` become one node; an edge joins two nodes when some
    allowed action leads from a member of one to a member of the other.
    """
    spec = sup.spec
    mask = spec.mask(keep)
    init = {s & mask for s in sup.initial}
    members: dict[int, int] = defaultdict(int)
    for s in sup.states:
        members[s & mask] += 1
    merged: dict[tuple[int, int], set[str]] = defaultdict(set)
    for s, a, t in sup.transitions():
        merged[s & mask, t & mask].add(spec.actions[a].name)
    nodes = tuple((q, state_label(spec.true_in(q)), q in init, members[q])
                  for q in sorted(members))
    edges = tuple((s, t, tuple(sorted(n, key=lambda x: (len(x), x))))
                  for (s, t), n in sorted(merged.items()))
    return View(nodes, edges)


def supervisor_dot(
    sup: Supervisor,
    *,
    project: Sequence[str] | None = None,
    max_states: int = DEFAULT_MAX_STATES,
    max_edges: int = DEFAULT_MAX_EDGES,
    max_listed: int = 3,
    rankdir: str = "LR",
    show_legend: bool = True,
    view: View | None = None,
    removed: int | None = None,
) -> str:
    """DOT text for ``sup`` (or its projection on ``project``).

    ``view`` (with ``removed``, the number of removed states) is a view computed elsewhere,
    e.g. symbolically by :func:`supervisor.export.dot_symbolic.projected_view_symbolic`.
    Raises :class:`DotSizeError` above ``max_states`` nodes or ``max_edges`` edges.
    """
    if view is None:
        view = full_view(sup) if project is None else projected_view(sup, project)
    hint = ("; draw a projection on fewer predicates with --project p1,p2,... "
            "or raise the limit (the picture will be hard to read)")
    if len(view.nodes) > max_states:
        raise DotSizeError(
            f"the picture would have {len(view.nodes)} nodes, more than the limit of "
            f"{max_states} (--max-states){hint}")
    if len(view.edges) > max_edges:
        raise DotSizeError(
            f"the picture would have {len(view.edges)} edges, more than the limit of "
            f"{max_edges} (--max-edges){hint}")
    spec = sup.spec
    title = f"supervisor of {spec.name}"
    if project is not None:
        title += " projected on " + ", ".join(project)
    lines = [
        f"digraph {quote(spec.name)} {{",
        f"  graph [rankdir={rankdir}, fontname=\"Helvetica\", fontsize=11, "
        f"label={quote(title)}, labelloc=t];",
        "  node [shape=box, style=\"rounded\", fontname=\"Helvetica\", fontsize=10];",
        "  edge [fontname=\"Helvetica\", fontsize=8, color=grey30];",
    ]
    k = 0
    for q, label, initial, count in view.nodes:
        text = label if project is None else f"{label}\n{count} state{'s' * (count != 1)}"
        attrs = [f"label={quote(text)}"]
        if initial:
            attrs += ["peripheries=2", "penwidth=1.6"]
        lines.append(f"  {node_id(q)} [{', '.join(attrs)}];")
        if initial:
            lines.append(f"  init{k} [shape=point, width=0.08];")
            lines.append(f"  init{k} -> {node_id(q)};")
            k += 1
    for s, t, names in view.edges:
        attrs = [f"label={quote(edge_label(list(names), max_listed))}"]
        if len(names) > max_listed:
            attrs.append(f"tooltip={quote(', '.join(names))}")
        lines.append(f"  {node_id(s)} -> {node_id(t)} [{', '.join(attrs)}];")
    if show_legend:
        lines += legend(sup, max_listed, project, removed)
    lines.append("}")
    return "\n".join(lines) + "\n"
