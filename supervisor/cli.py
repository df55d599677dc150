"""The ``deds`` command line (also ``python -m supervisor``).

Exit status: 0 success, 1 a check is false or the spec is unrealizable, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .automaton import Supervisor
from .errors import DedsError, SpecError
from .fileio import atomic_write_text
from .ir import Spec

EXIT_OK, EXIT_FAIL, EXIT_BAD = 0, 1, 2

Handler = Callable[[argparse.Namespace], int]


def _out(text: str) -> None:
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


def _json(data: Any) -> None:
    _out(json.dumps(data, ensure_ascii=False, indent=2))


def load_spec_arg(path: str) -> Spec:
    from .loader import load_spec

    return load_spec(path)


def load_supervisor_arg(path: str, engine: str = "explicit") -> Supervisor:
    """A compiled supervisor from a ``.json`` file, or compiled now from a spec.

    The symbolic engine's supervisor is converted to the explicit value (bounded: a clear
    size error past the limit); commands with a symbolic path use :func:`load_any`.
    """
    from .engine.symbolic_supervisor import as_explicit

    return as_explicit(load_any(path, engine))


def load_any(path: str, engine: str = "explicit") -> Any:
    """Like :func:`load_supervisor_arg`, but a symbolic supervisor stays symbolic."""
    if path.endswith(".json"):
        from .serialize import load_supervisor

        return load_supervisor(path)
    from . import compile_spec

    return compile_spec(load_spec_arg(path), engine)


def _is_symbolic(sup: object) -> bool:
    from .engine.symbolic_supervisor import SymbolicSupervisor

    return isinstance(sup, SymbolicSupervisor)


def table(rows: Sequence[tuple[str, object]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


# -- subcommands ----------------------------------------------------------------------------
def cmd_check(args: argparse.Namespace) -> int:
    spec = load_spec_arg(args.spec)
    info = {
        "spec": spec.name, "file": args.spec, "predicates": spec.n,
        "actions": len(spec.actions), "domain_constraints": len(spec.domain),
        "safety_constraints": len(spec.safety),
        "initial": "every legal state" if spec.initial is None else "formula",
        "marked": spec.marked is not None,
    }
    if args.json:
        _json({"ok": True, **info})
    else:
        _out(f"{args.spec}: OK")
        _out(table([(k.replace("_", " "), v) for k, v in info.items() if k != "file"]))
    return EXIT_OK


def cmd_compile(args: argparse.Namespace) -> int:
    from . import compile_spec
    from .explain import explain_unrealizable
    from .serialize import dumps, spec_to_dict, supervisor_to_dict

    spec = load_spec_arg(args.spec)
    if args.ir:
        text = dumps(spec_to_dict(spec))
        if args.output:
            atomic_write_text(args.output, text)
            _out(f"wrote IR of {spec.name} to {args.output}")
        else:
            _out(text)
        return EXIT_OK
    from .engine.symbolic_supervisor import as_explicit

    t0 = time.perf_counter()
    sup: Any = compile_spec(spec, args.engine)
    elapsed = time.perf_counter() - t0
    summary = {**sup.summary(), "compile_seconds": round(elapsed, 6)}
    if args.output:  # a symbolic supervisor is enumerated (with a clear size limit)
        atomic_write_text(args.output, dumps(supervisor_to_dict(as_explicit(sup),
                                                                args.successors),
                                             compact=args.successors))
    if args.json:
        _json(summary if not args.output else {**summary, "output": args.output})
    else:
        _out(f"compiled {spec.name} ({args.spec})")
        _out(table([
            ("predicates", spec.n),
            ("valuations", summary["valuations"]),
            ("legal states", sup.legal_count),
            ("safe states", sup.safe_count),
            ("supervisor states", sup.n_states),
            ("initial states", summary["initial_states"]),
            ("actions", len(spec.actions)),
            ("allowed pairs", sup.n_allowed),
            ("removed states", summary["removed_states"]),
            *((("engine", f"symbolic ({summary['bdd_backend']}, {summary['bdd_nodes']} "
                          "BDD nodes)"),) if _is_symbolic(sup) else ()),
            ("time", f"{elapsed * 1000:.1f} ms"),
        ]))
        if args.output:
            _out(f"wrote {args.output}")
    if not sup.realizable:
        if not sup.initial and not sup.unrealizable:
            sys.stderr.write("deds: no initial state\n")
        if _is_symbolic(sup) and spec.n > 20:  # explanations enumerate valuations
            for s in sup.manager.first_states(sup.unrealizable_bdd, args.max_explain):
                sys.stderr.write(f"unrealizable from {spec.format_state(s)}\n")
            return EXIT_FAIL
        for exp in explain_unrealizable(as_explicit(sup))[:args.max_explain]:
            sys.stderr.write(f"unrealizable from {exp.label}: {exp.text}\n")
        return EXIT_FAIL
    return EXIT_OK


def cmd_verify(args: argparse.Namespace) -> int:
    from .verify import verify

    sup = load_any(args.target, args.engine)
    if _is_symbolic(sup):  # an independent method: see supervisor/symbolic_verify.py
        from .symbolic_verify import verify_symbolic

        report = verify_symbolic(sup)
    else:
        report = verify(sup)
    if args.json:
        _json(report.to_dict())
    else:
        _out(report.text())
    return EXIT_OK if report.ok else EXIT_FAIL


def cmd_explain(args: argparse.Namespace) -> int:
    from .explain import explain_action, explain_state

    sup = load_any(args.target, args.engine)
    if _is_symbolic(sup):  # the same answers without truth tables over 2**n valuations
        from .symbolic_explain import explain_action_symbolic, explain_state_symbolic

        explain_action, explain_state = explain_action_symbolic, explain_state_symbolic  # type: ignore[assignment]
    spec = sup.spec
    state = spec.parse_state(args.state)
    if args.action:
        reason = explain_action(sup, state, spec.action_index(args.action))
        if args.json:
            _json({"state": list(spec.true_in(state)), **reason.to_dict()})
        else:
            status = explain_state(sup, state)
            _out(f"state {spec.format_state(state)}: {status.status}")
            _out(reason.text)
        return EXIT_OK
    exp = explain_state(sup, state)
    if args.json:
        _json(exp.to_dict())
    else:
        _out(exp.text)
        if exp.status == "supervised" and args.verbose:
            for r in exp.actions:
                _out(f"  - {r.text}")
    return EXIT_OK


def cmd_ctl(args: argparse.Namespace) -> int:
    from .ctl import ModelChecker, parse_ctl

    sup = load_any(args.target, args.engine)
    mc: Any
    if _is_symbolic(sup):  # fixpoints over BDDs, used automatically
        from .symbolic_ctl import SymbolicModelChecker

        mc = SymbolicModelChecker(sup)
    else:
        mc = ModelChecker(sup)
    results = [mc.check(parse_ctl(f, sup.spec.predicate_names)) for f in args.formula]
    if args.json:
        _json([r.to_dict(sup) for r in results])
    else:
        for r in results:
            _out(r.text(sup))
    return EXIT_OK if all(r.holds for r in results) else EXIT_FAIL


def cmd_dot(args: argparse.Namespace) -> int:
    from .dot import supervisor_dot

    sup = load_any(args.target, args.engine)
    project = None
    if args.project:
        project = [x for x in args.project.replace(",", " ").split() if x]
        sup.spec.mask(project)  # unknown names are bad input, with a suggestion
    if _is_symbolic(sup):  # the projection on BDDs, a full picture enumerated (bounded)
        from .symbolic_dot import symbolic_dot

        text = symbolic_dot(sup, project=project, max_states=args.max_states,
                            max_edges=args.max_edges, rankdir=args.rankdir)
    else:
        text = supervisor_dot(sup, project=project, max_states=args.max_states,
                              max_edges=args.max_edges, rankdir=args.rankdir)
    if args.render:
        from .render import render_file

        if not args.output:
            raise SpecError("--render needs -o FILE (the image, or a .dot file beside which "
                            "the image is written)")
        out = Path(args.output)
        if out.suffix == ".dot":
            atomic_write_text(out, text)
            image = out.with_suffix("." + args.render)
            render_file(text, image, args.render)
            _out(f"wrote {out} and {image}")
        else:
            render_file(text, out, args.render)
            _out(f"wrote {out}")
        return EXIT_OK
    if args.output:
        atomic_write_text(args.output, text)
        _out(f"wrote {args.output} ({sup.n_states} states)")
    else:
        sys.stdout.write(text)
    return EXIT_OK


# -- parser ---------------------------------------------------------------------------------
def _engine_opt(p: argparse.ArgumentParser) -> None:
    p.add_argument("--engine", default="explicit", choices=("explicit", "symbolic"),
                   help="synthesis engine (default: explicit; symbolic: BDDs, needs the "
                        "'symbolic' extra; see docs/engines.md)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="deds",
        description="Compile boolean DEDS specs into verified supervisors, check and draw them.",
        epilog="exit status: 0 success, 1 a check failed or the spec is unrealizable, "
               "2 bad input",
    )
    parser.add_argument("--version", action="version", version=f"deds {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("check", help="parse and validate a spec, print a summary")
    p.add_argument("spec", help="spec TOML file")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("compile", help="synthesise the supervisor and print its size")
    p.add_argument("spec", help="spec TOML file")
    p.add_argument("-o", "--output", help="write the supervisor (or with --ir, the IR) as JSON")
    p.add_argument("--ir", action="store_true", help="write the core IR instead of compiling")
    p.add_argument("--successors", action="store_true",
                   help="with -o: also list every successor set S(s, a) (large; compact JSON)")
    p.add_argument("--json", action="store_true", help="machine-readable summary")
    p.add_argument("--max-explain", type=int, default=5, metavar="N",
                   help="explain at most N unrealizable initial states (default 5)")
    _engine_opt(p)
    p.set_defaults(func=cmd_compile)

    p = sub.add_parser("verify", help="independently check a supervisor against its spec")
    p.add_argument("target", help="spec TOML file (compiled now) or compiled .json")
    p.add_argument("--json", action="store_true", help="machine-readable report")
    _engine_opt(p)
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("explain", help="why a state is (not) supervised, or an action "
                                       "(not) allowed")
    p.add_argument("target", help="spec TOML file or compiled .json")
    p.add_argument("--state", required=True, help='true predicates, e.g. "p1 p5" or "{}"')
    p.add_argument("--action", help="explain only this action (name or alias)")
    p.add_argument("-v", "--verbose", action="store_true", help="every action's reason")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    _engine_opt(p)
    p.set_defaults(func=cmd_explain)

    p = sub.add_parser("ctl", help="model-check CTL formulas on the supervised automaton")
    p.add_argument("target", help="spec TOML file or compiled .json")
    p.add_argument("formula", nargs="+", help='CTL formula, e.g. "AG (p1 | p5)"')
    p.add_argument("--json", action="store_true", help="machine-readable output")
    _engine_opt(p)
    p.set_defaults(func=cmd_ctl)

    p = sub.add_parser("dot", help="draw the supervisor as Graphviz DOT (optionally render)")
    p.add_argument("target", help="spec TOML file or compiled .json")
    p.add_argument("-o", "--output", help="output file (default: DOT on stdout)")
    p.add_argument("--render", choices=("svg", "png", "pdf"), help="render with Graphviz")
    p.add_argument("--max-states", type=int, default=400, metavar="N",
                   help="refuse to draw more than N nodes (default 400)")
    p.add_argument("--max-edges", type=int, default=1500, metavar="N",
                   help="refuse to draw more than N edges (default 1500)")
    p.add_argument("--project", metavar="P1,P2,...",
                   help="merge states that agree on these predicates (a readable overview)")
    p.add_argument("--rankdir", default="LR", choices=("LR", "TB", "RL", "BT"))
    _engine_opt(p)
    p.set_defaults(func=cmd_dot)

    for module in ("cli_controlbasis", "cli_sim"):
        try:
            mod = __import__(f"supervisor.{module}", fromlist=["add_parsers"])
        except ImportError:
            continue
        mod.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Handler = args.func
    try:
        return func(args)
    except DedsError as exc:
        sys.stderr.write(f"deds: error: {exc}\n")
        return EXIT_BAD
    except KeyboardInterrupt:
        sys.stderr.write("deds: interrupted\n")
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
