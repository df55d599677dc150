"""``deds expand`` and ``deds generate radial``: the control-basis layer on the command line.

:func:`add_parsers` registers both on the ``deds`` subparsers object; every handler
returns the exit status (0 ok, 2 bad input, raised as :class:`~supervisor.errors.DedsError`).

``deds expand SPEC --json`` prints one JSON object (format ``deds-expand/1``)::

    {"format": "deds-expand/1", "spec": NAME, "source": PATH,
     "counts": {"predicates": n, "primitives": n, "composites": n, "actions": n,
                "split_composites": n},
     "predicates": [{"name", "doc", "controller", "inputs"}],        # declaration order
     "actions": [{"name", "alias", "doc", "pre", "during", "effect",  # spec language text
                  "modifies": [names, in declaration order],
                  "bindings": [{"controller", "symbol", "inputs", "outputs"}],  # dominant first
                  "moves": [resources], "derivation": {"falsified", "kept", "forced", "automatic",
                  "dropped": {name: reason}, "split", "framed"}}]}

``derivation`` is present for generated actions only (explicit ``[[actions]]`` have none).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from supervisor.errors import DedsError, SpecError

if TYPE_CHECKING:
    from supervisor.ir import Action, Spec

EXIT_OK = 0
EXIT_BAD = 2
EXPAND_FORMAT = "deds-expand/1"


#: each command's line in ``deds --help`` (declared before its parser is built)
HELP = {
    "expand": "print the IR a control-basis spec generates",
    "generate": "generate a family of specs",
}


def add_parsers(subparsers: Any) -> None:
    """Register ``expand`` and ``generate`` on an argparse subparsers object."""
    p = subparsers.add_parser("expand", help=HELP["expand"])
    p.add_argument("spec", help="spec TOML file")
    p.add_argument("--json", action="store_true", help=f"machine-readable ({EXPAND_FORMAT})")
    p.add_argument("-o", "--output", help="write to this file (atomically) instead of stdout")
    p.set_defaults(func=cmd_expand)

    g = subparsers.add_parser("generate", help=HELP["generate"])
    gsub = g.add_subparsers(dest="family", metavar="FAMILY", required=True)
    r = gsub.add_parser("radial", help="a radial robot with N legs (control-basis TOML)")
    r.add_argument("--legs", type=int, required=True, metavar="N", help="number of legs (3-10)")
    r.add_argument("-o", "--output", help="write to this file (atomically) instead of stdout")
    r.add_argument("--containment", choices=("closed", "strict"), default="closed",
                   help="may the body centre lie on a stance's edge (closed, the default)?")
    r.add_argument("--sizes", metavar="K,K,...",
                   help="keep only stances of these sizes (the full stance is always kept)")
    r.set_defaults(func=cmd_generate_radial)


# -- expand ----------------------------------------------------------------------------------
def expansion_of(path: str) -> tuple[Spec, Any]:
    """The validated spec of ``path`` and its control-basis expansion (or None)."""
    import tomllib

    from supervisor.spec import controlbasis
    from supervisor.spec.loader import loads_spec
    from supervisor.spec.sections import read_predicates
    from supervisor.spec.source import SourceContext, read_spec_text

    text = read_spec_text(path)
    spec = loads_spec(text, filename=path, default_name=Path(path).stem)
    data = tomllib.loads(text)
    if not any(k in data for k in controlbasis.TOP_LEVEL_KEYS):
        return spec, None
    ctx = SourceContext(text, path)
    exp = controlbasis.expand(data, read_predicates(ctx, data.get("predicates", {})), ctx)
    return spec, exp


def _action_json(a: Action, exp: Any, order: tuple[str, ...]) -> dict[str, Any]:
    from supervisor.spec.syntax import to_text

    out: dict[str, Any] = {
        "name": a.name, "alias": a.alias, "doc": a.doc, "pre": to_text(a.pre),
        "during": to_text(a.during), "effect": to_text(a.effect),
        "modifies": [p for p in order if p in a.modifies],
        "bindings": [{"controller": b.controller, "symbol": b.symbol, "inputs": list(b.inputs),
                      "outputs": list(b.outputs)} for b in a.bindings],
    }
    d = exp.derivation_of(a.name) if exp is not None else None
    if d is not None:
        out["moves"] = list(d.moved)
        out["derivation"] = {"falsified": list(d.falsified), "kept": list(d.kept),
                             "forced": list(d.forced), "automatic": list(d.automatic),
                             "dropped": dict(d.dropped), "split": list(d.split),
                             "framed": list(d.framed)}
    return out


def expand_json(spec: Spec, exp: Any, source: str | None = None) -> dict[str, Any]:
    derivs = exp.derivations if exp is not None else ()
    return {
        "format": EXPAND_FORMAT,
        "spec": spec.name,
        "source": source,
        "counts": {
            "predicates": spec.n,
            "primitives": len(exp.primitives) if exp is not None else 0,
            "composites": sum(1 for d in derivs if len(d.combo) > 1),
            "actions": len(spec.actions),
            "split_composites": sum(1 for d in derivs if d.split),
        },
        "predicates": [{"name": p.name, "doc": p.doc, "controller": p.controller,
                        "inputs": list(p.inputs)} for p in spec.predicates],
        "actions": [_action_json(a, exp, spec.predicate_names) for a in spec.actions],
    }


def _table(rows: list[list[str]], header: list[str]) -> list[str]:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    fmt = "  ".join("{:<" + str(w) + "}" for w in widths)
    out = [fmt.format(*header).rstrip(), fmt.format(*("-" * w for w in widths)).rstrip()]
    out += [fmt.format(*r).rstrip() for r in rows]
    return out


def expand_text(spec: Spec, exp: Any) -> str:
    data = expand_json(spec, exp)
    c = data["counts"]
    lines = [f"spec {spec.name}: {c['predicates']} predicates, {c['primitives']} primitives, "
             f"{c['composites']} composites, {c['actions']} actions "
             f"({c['split_composites']} composites split into variants)", "", "predicates:"]
    lines += ["  " + s for s in _table(
        [[p["name"], p["controller"] or "-", "{" + ",".join(p["inputs"]) + "}", p["doc"]]
         for p in data["predicates"]], ["name", "controller", "inputs", "doc"])]
    lines += ["", "actions:"]
    rows = [[a["name"], a["alias"] or "", a["pre"], a["during"], a["effect"],
             " ".join(a["modifies"])] for a in data["actions"]]
    lines += ["  " + s for s in _table(rows, ["name", "alias", "pre", "during", "effect",
                                               "modifies"])]
    return "\n".join(lines) + "\n"


def _emit(text: str, output: str | None) -> None:
    if output:
        from supervisor.fileio import atomic_write_text

        atomic_write_text(output, text)
    else:
        sys.stdout.write(text)


def cmd_expand(args: argparse.Namespace) -> int:
    from supervisor.fileio import refuse_overwriting_inputs

    refuse_overwriting_inputs(args.output, args.spec)
    spec, exp = expansion_of(args.spec)
    if args.json:
        import json

        text = json.dumps(expand_json(spec, exp, args.spec), ensure_ascii=False, indent=1) + "\n"
    else:
        text = expand_text(spec, exp)
    _emit(text, args.output)
    return EXIT_OK


# -- generate --------------------------------------------------------------------------------
def _sizes(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        out = [int(t) for t in text.replace(" ", "").split(",") if t]
    except ValueError:
        raise SpecError(f"--sizes must be comma-separated integers, got {text!r}") from None
    if not out:
        raise SpecError("--sizes names no size")
    return out


def cmd_generate_radial(args: argparse.Namespace) -> int:
    from supervisor.spec.radial import radial_toml

    text = radial_toml(args.legs, args.containment, _sizes(args.sizes))
    _emit(text, args.output)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Run ``expand``/``generate`` without the rest of the CLI (for tests and scripts)."""
    parser = argparse.ArgumentParser(prog="deds")
    add_parsers(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
        return code
    except DedsError as exc:
        sys.stderr.write(f"deds: error: {exc}\n")
        return EXIT_BAD


__all__ = ["EXPAND_FORMAT", "add_parsers", "cmd_expand", "cmd_generate_radial", "expand_json",
           "expand_text", "expansion_of"]
