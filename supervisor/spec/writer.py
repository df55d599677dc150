"""A :class:`~supervisor.ir.Spec` back to spec TOML text (:func:`dump_spec`).
"""

from __future__ import annotations

import json

from supervisor.ir import Spec
from supervisor.spec.syntax import to_text


# -- writing ------------------------------------------------------------------------------
def _q(text: str) -> str:
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _is_bare(key: str) -> bool:
    return bool(key) and all(c.isascii() and (c.isalnum() or c in "_-") for c in key)


def dump_spec(spec: Spec) -> str:
    """TOML text for ``spec`` in the core format (control-basis layers are written expanded).

    ``loads_spec(dump_spec(s)) == s`` for every valid spec.
    """
    lines = [f"name = {_q(spec.name)}"]
    if spec.doc:
        lines.append(f"doc = {_q(spec.doc)}")
    for key, cons in (("domain", spec.domain), ("safety", spec.safety)):
        items = []
        for c in cons:
            text = to_text(c.expr)
            if c.label == text and not c.doc:
                items.append(f"  {_q(text)},")
            else:
                extra = f", doc = {_q(c.doc)}" if c.doc else ""
                items.append(f"  {{ expr = {_q(text)}, name = {_q(c.label)}{extra} }},")
        lines.append(f"{key} = [" + ("\n" + "\n".join(items) + "\n" if items else "") + "]")
    if spec.initial is not None:
        lines.append(f"initial = {_q(to_text(spec.initial))}")
    if spec.marked is not None:
        lines.append(f"marked = {_q(to_text(spec.marked))}")
    lines += ["", "[predicates]"]
    for p in spec.predicates:
        if p.controller is None and not p.inputs:
            lines.append(f"{p.name} = {_q(p.doc)}")
        else:
            parts = [f"doc = {_q(p.doc)}"]
            if p.controller is not None:
                parts.append(f"controller = {_q(p.controller)}")
            parts.append("inputs = [" + ", ".join(_q(x) for x in p.inputs) + "]")
            lines.append(f"{p.name} = {{ {', '.join(parts)} }}")
    for a in spec.actions:
        lines += ["", "[[actions]]", f"name = {_q(a.name)}"]
        if a.alias is not None:
            lines.append(f"alias = {_q(a.alias)}")
        if a.doc:
            lines.append(f"doc = {_q(a.doc)}")
        lines.append(f"pre = {_q(to_text(a.pre))}")
        lines.append(f"during = {_q(to_text(a.during))}")
        lines.append(f"effect = {_q(to_text(a.effect))}")
        lines.append("modifies = [" + ", ".join(_q(m) for m in sorted(a.modifies)) + "]")
        if a.bindings:
            lines.append("bindings = [" + ", ".join(
                f"{{ controller = {_q(b.controller)}, symbol = {_q(b.symbol)}, inputs = ["
                + ", ".join(_q(x) for x in b.inputs) + "], outputs = ["
                + ", ".join(_q(x) for x in b.outputs) + "] }" for b in a.bindings) + "]")
    return "\n".join(lines) + "\n"
