"""Action names of the control basis: ``b_k ◁ … ◁ b_1`` (``<`` in ASCII) and their variants
``NAME @ p4``, and decoding a name back into its bindings.
"""

from __future__ import annotations

from supervisor.errors import SpecError, did_you_mean
from supervisor.ir import Binding
from supervisor.spec.controlbasis.basis import (
    SUB_ASCII,
    SUB_SYMBOL,
    VARIANT_ASCII,
    Basis,
    Resources,
)


# -- reading names back ---------------------------------------------------------------------
def parse_action_name(basis: Basis, text: str) -> tuple[Binding, ...]:
    """The bindings (dominant first) named by ``text``, in the Unicode or the ASCII form.

    A variant suffix (``@ p4``) is ignored: every variant has the same bindings.
    """
    body = text.split(VARIANT_ASCII, 1)[0].strip()
    sep = SUB_SYMBOL.strip() if SUB_SYMBOL.strip() in body else SUB_ASCII
    parts = [s.strip() for s in body.split(sep)]
    out: list[Binding] = []
    for part in reversed(parts):
        if not part.endswith("]") or "[" not in part or "|" not in part:
            raise SpecError(f"cannot read binding {part!r}: expected SYMBOL[OUTPUTS|INPUTS]")
        sym, rest = part[:-1].split("[", 1)
        outs, ins = rest.split("|", 1)
        ctrl = next((c for c in basis.controllers if sym in (c.symbol, c.ascii)), None)
        if ctrl is None:
            raise SpecError(f"unknown controller symbol {sym!r}" + did_you_mean(
                sym, [s for c in basis.controllers for s in (c.symbol, c.ascii)]))
        ascii = sym == ctrl.ascii and sym != ctrl.symbol
        out.append(Binding(ctrl.name, ctrl.symbol, _decode(basis, ins, ascii),
                           _decode(basis, outs, ascii)))
    return tuple(out)


def _decode(basis: Basis, text: str, ascii: bool) -> Resources:
    words = {(r if ascii else basis.display.get(r, r)): r for r in basis.resources}
    if not ascii:
        words.update({r: r for r in basis.resources if r not in words})
    out: list[str] = []
    i = 0
    while i < len(text):
        hit = next((w for w in sorted(words, key=len, reverse=True) if text.startswith(w, i)),
                   None)
        if hit is None:
            raise SpecError(f"cannot read resources {text!r} at {text[i:]!r}")
        out.append(words[hit])
        i += len(hit)
    return basis.canonical(out)
