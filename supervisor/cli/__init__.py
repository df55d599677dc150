"""The ``deds`` command line (also ``python -m supervisor``).

Exit status: 0 success, 1 a check is false or the spec is unrealizable, 2 bad input.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import supervisor
from supervisor.cli.argtypes import size
from supervisor.cli.plugins import Commands
from supervisor.engine import (
    ENGINE_NAMES,
    default_memory_budget,
    format_bytes,
    is_out_of_memory,
)
from supervisor.errors import DedsError, SpecError
from supervisor.fileio import atomic_write_text, refuse_overwriting_inputs

if TYPE_CHECKING:
    from supervisor.automaton import Supervisor
    from supervisor.ir import Spec

EXIT_OK, EXIT_FAIL, EXIT_BAD = 0, 1, 2

Handler = Callable[[argparse.Namespace], int]


def _out(text: str) -> None:
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


def _json(data: Any) -> None:
    import json

    _out(json.dumps(data, ensure_ascii=False, indent=2))


def load_spec_arg(path: str) -> Spec:
    from supervisor.spec.loader import load_spec

    return load_spec(path)


def engine_arg(args: argparse.Namespace) -> Any:
    """The engine the command's ``--engine``, ``--max-memory`` and ``--no-progress`` ask
    for."""
    if getattr(args, "engine", "explicit") != "symbolic":
        return getattr(args, "engine", "explicit")
    from supervisor.engine.symbolic import SymbolicEngine

    budget = args.max_memory if hasattr(args, "max_memory") else default_memory_budget()
    return SymbolicEngine(max_memory=budget, progress=progress_arg(args))


def progress_arg(args: argparse.Namespace) -> Any:
    """The command's stage progress on the terminal (one per command)."""
    p = getattr(args, "_progress", None)
    if p is None:
        from supervisor.cli.progress import StageProgress

        p = StageProgress(not getattr(args, "no_progress", True) and sys.stderr.isatty())
        args._progress = p
    return p


def load_supervisor_arg(path: str, engine: Any = "explicit") -> Supervisor:
    """A compiled supervisor from a ``.json`` file, or compiled now from a spec.

    The symbolic engine's supervisor is converted to the explicit value (bounded: a clear
    size error past the limit); commands with a symbolic path use :func:`load_any`.
    """
    from supervisor.engine.symbolic_supervisor import as_explicit

    return as_explicit(load_any(path, engine))


def load_any(path: str, engine: Any = "explicit") -> Any:
    """Like :func:`load_supervisor_arg`, but a symbolic supervisor stays symbolic."""
    if path.endswith(".json"):
        from supervisor.export.serialize import load_supervisor

        return load_supervisor(path)
    from supervisor import compile_spec

    sup = compile_spec(load_spec_arg(path), engine)
    close = getattr(getattr(engine, "progress", None), "close", None)
    if close is not None:  # the synthesis' last bar, before the command prints its answer
        close()
    return sup


def _is_symbolic(sup: object) -> bool:
    from supervisor.engine.symbolic_supervisor import SymbolicSupervisor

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
    from supervisor.engine import engines_for

    engines = engines_for(spec)
    if args.json:
        _json({"ok": True, **info, "engines": {n: {"can_compile": ok, "note": why}
                                               for n, ok, why in engines}})
    else:
        _out(f"{args.spec}: OK")
        _out(table([(k.replace("_", " "), v) for k, v in info.items() if k != "file"]
                   + [(f"engine {n}", ("can compile it" if ok else "cannot") + f" ({why})")
                      for n, ok, why in engines]))
        if not any(ok for _, ok, _ in engines):
            _out("no engine can compile this spec")
    return EXIT_OK


def cmd_compile(args: argparse.Namespace) -> int:
    from supervisor import compile_spec
    from supervisor.export.serialize import dumps, spec_to_dict, supervisor_json

    refuse_overwriting_inputs(args.output, args.spec)
    spec = load_spec_arg(args.spec)
    if args.ir:
        text = dumps(spec_to_dict(spec))
        if args.output:
            atomic_write_text(args.output, text)
            _out(f"wrote IR of {spec.name} to {args.output}")
        else:
            _out(text)
        return EXIT_OK
    from supervisor.engine.symbolic_supervisor import as_explicit

    t0 = time.perf_counter()
    sup: Any = compile_spec(spec, engine_arg(args))
    elapsed = time.perf_counter() - t0
    if _is_symbolic(sup):
        sup.count_allowed(progress_arg(args))
        progress_arg(args).close()
    summary = {**sup.summary(), "compile_seconds": round(elapsed, 6)}
    if args.output:  # a symbolic supervisor is enumerated (with a clear size limit)
        atomic_write_text(args.output, supervisor_json(as_explicit(sup), args.successors))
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
        from supervisor.analysis.explain import explain_unrealizable

        for exp in explain_unrealizable(as_explicit(sup))[:args.max_explain]:
            sys.stderr.write(f"unrealizable from {exp.label}: {exp.text}\n")
        return EXIT_FAIL
    return EXIT_OK


def cmd_verify(args: argparse.Namespace) -> int:
    from supervisor.analysis.verify import verify

    sup = load_any(args.target, engine_arg(args))
    if _is_symbolic(sup):  # an independent method: see supervisor/symbolic_verify.py
        from supervisor.analysis.verify_symbolic import verify_symbolic

        sup.count_allowed(progress_arg(args))
        report = verify_symbolic(sup, progress=progress_arg(args))
        progress_arg(args).close()
    else:
        report = verify(sup)
    if args.json:
        _json(report.to_dict())
    else:
        _out(report.text())
    return EXIT_OK if report.ok else EXIT_FAIL


def cmd_explain(args: argparse.Namespace) -> int:
    from supervisor.analysis.explain import explain_action, explain_state

    sup = load_any(args.target, engine_arg(args))
    if _is_symbolic(sup):  # the same answers without truth tables over 2**n valuations
        from supervisor.analysis.explain_symbolic import (
            explain_action_symbolic,
            explain_state_symbolic,
        )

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
    from supervisor.analysis.ctl import ModelChecker
    from supervisor.analysis.ctl_syntax import parse_ctl

    sup = load_any(args.target, engine_arg(args))
    formulas = [parse_ctl(f, sup.spec.predicate_names) for f in args.formula]
    if not sup.n_states:
        sys.stderr.write(f"deds: {sup.spec.name}: the supervisor is empty (the spec is "
                         "unrealizable: no initial state can be supervised), so there is no "
                         "state to check a formula in; 'deds compile' says why\n")
        return EXIT_FAIL
    mc: Any
    if _is_symbolic(sup):  # fixpoints over BDDs, used automatically
        from supervisor.analysis.ctl_symbolic import SymbolicModelChecker

        mc = SymbolicModelChecker(sup, progress_arg(args))
    else:
        mc = ModelChecker(sup)
    results = [mc.check(f) for f in formulas]
    progress_arg(args).close()
    if args.json:
        _json([r.to_dict(sup) for r in results])
    else:
        for r in results:
            _out(r.text(sup))
    return EXIT_OK if all(r.holds for r in results) else EXIT_FAIL


def cmd_dot(args: argparse.Namespace) -> int:
    from supervisor.export.dot import supervisor_dot

    refuse_overwriting_inputs(args.output, args.target)
    if args.output and args.render:
        refuse_overwriting_inputs(Path(args.output).with_suffix("." + args.render), args.target)
    if args.project is not None and not args.project.replace(",", " ").split():
        raise DedsError("--project needs at least one predicate (e.g. --project p1,p2)")
    sup = load_any(args.target, engine_arg(args))
    project = None
    if args.project:
        project = [x for x in args.project.replace(",", " ").split() if x]
        sup.spec.mask(project)  # unknown names are bad input, with a suggestion
    if _is_symbolic(sup):  # the projection on BDDs, a full picture enumerated (bounded)
        from supervisor.export.dot_symbolic import symbolic_dot

        text = symbolic_dot(sup, project=project, max_states=args.max_states,
                            max_edges=args.max_edges, rankdir=args.rankdir)
    else:
        text = supervisor_dot(sup, project=project, max_states=args.max_states,
                              max_edges=args.max_edges, rankdir=args.rankdir)
    if args.render:
        from supervisor.export.render import render_file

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
    p.add_argument("--engine", default="explicit", choices=ENGINE_NAMES,
                   help="synthesis engine (default: explicit; symbolic: BDDs, needs the "
                        "'symbolic' extra; see docs/engines.md)")
    budget = default_memory_budget()
    p.add_argument("--no-progress", action="store_true",
                   help="symbolic engine: no progress of its long stages on the terminal "
                        "(there is none when stderr is not a terminal)")
    p.add_argument("--max-memory", type=size, default=budget, metavar="SIZE",
                   help="symbolic engine: the memory budget of its BDDs (CUDD), e.g. 4G or "
                        "500M; past it the command stops with an error naming the stage it "
                        "reached, exit 2 (default: half this machine's memory"
                        + (f", {format_bytes(budget)})" if budget else ")"))


#: what every command that reads a spec imports (see :func:`_preload`)
SPEC_MODULES = ("supervisor.spec.loader",)

#: each built-in command's line in ``deds --help`` (declared before its parser is built)
HELP = {
    "check": "parse and validate a spec, print a summary",
    "compile": "synthesise the supervisor and print its size",
    "verify": "independently check a supervisor against its spec",
    "explain": "why a state is (not) supervised, or an action (not) allowed",
    "ctl": "model-check CTL formulas on the supervised automaton",
    "dot": "draw the supervisor as Graphviz DOT (optionally render)",
}


def _add_core_parsers(sub: Commands) -> None:
    """The library's own commands (declared in :data:`HELP`)."""
    p = sub.add_parser("check", help=HELP["check"])
    p.add_argument("spec", help="spec TOML file")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_check, preload=SPEC_MODULES)

    p = sub.add_parser("compile", help=HELP["compile"])
    p.add_argument("spec", help="spec TOML file")
    p.add_argument("-o", "--output", help="write the supervisor (or with --ir, the IR) as JSON")
    p.add_argument("--ir", action="store_true", help="write the core IR instead of compiling")
    p.add_argument("--successors", action="store_true",
                   help="with -o: also list every successor set S(s, a) (large; compact JSON)")
    p.add_argument("--json", action="store_true", help="machine-readable summary")
    p.add_argument("--max-explain", type=int, default=5, metavar="N",
                   help="explain at most N unrealizable initial states (default 5)")
    _engine_opt(p)
    p.set_defaults(func=cmd_compile, preload=(*SPEC_MODULES, "supervisor.engine.explicit",
                                              "supervisor.export.serialize"))

    p = sub.add_parser("verify", help=HELP["verify"])
    p.add_argument("target", help="spec TOML file (compiled now) or compiled .json")
    p.add_argument("--json", action="store_true", help="machine-readable report")
    _engine_opt(p)
    p.set_defaults(func=cmd_verify, preload=SPEC_MODULES)

    p = sub.add_parser("explain", help=HELP["explain"])
    p.add_argument("target", help="spec TOML file or compiled .json")
    p.add_argument("--state", required=True, help='true predicates, e.g. "p1 p5" or "{}"')
    p.add_argument("--action", help="explain only this action (name or alias)")
    p.add_argument("-v", "--verbose", action="store_true", help="every action's reason")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    _engine_opt(p)
    p.set_defaults(func=cmd_explain, preload=SPEC_MODULES)

    p = sub.add_parser("ctl", help=HELP["ctl"])
    p.add_argument("target", help="spec TOML file or compiled .json")
    p.add_argument("formula", nargs="+", help='CTL formula, e.g. "AG (p1 | p5)"')
    p.add_argument("--json", action="store_true", help="machine-readable output")
    _engine_opt(p)
    p.set_defaults(func=cmd_ctl, preload=SPEC_MODULES)

    p = sub.add_parser("dot", help=HELP["dot"])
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
    p.set_defaults(func=cmd_dot, preload=SPEC_MODULES)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="deds",
        description="Compile boolean DEDS specs into verified supervisors, check and draw them.",
        epilog="exit status: 0 success, 1 a check failed or the spec is unrealizable, "
               "2 bad input",
    )
    parser.add_argument("--version", action="version", version=f"deds {supervisor.__version__}",
                        help="show the program's version number and exit")
    sub = cast("Commands", parser.add_subparsers(dest="command", metavar="COMMAND",
                                                 required=True, action=Commands))

    sub.declare(HELP, _add_core_parsers)
    from supervisor.cli import controlbasis, explore, export, markov, sweep

    for module in (controlbasis, explore, export, sweep, markov):
        sub.declare(module.HELP, module.add_parsers)
    sub.add_plugins_on_demand()
    return parser


def main(argv: Sequence[str] | None = None, *, program: bool = False) -> int:
    """Run one ``deds`` command; ``program`` when this process exists only to run it
    (:func:`entry`), which lets the start-up take the garbage collector's shortcut."""
    if program:
        gc.disable()  # while the command's modules load: see _preload
    try:
        args = build_parser().parse_args(argv)
        if program:
            _preload(args)
    except SystemExit as exc:  # bad usage (2) or --help/--version (0), also when called in-process
        return exc.code if isinstance(exc.code, int) else EXIT_BAD
    finally:
        if program:
            gc.freeze()
            gc.enable()
    func: Handler = args.func
    try:
        return func(args)
    except DedsError as exc:
        sys.stderr.write(f"deds: error: {exc}\n")
        return EXIT_BAD
    except KeyboardInterrupt:
        sys.stderr.write("deds: interrupted\n")
        return 130
    except ValueError as exc:  # a BDD operation outside the stages that report their own
        if not is_out_of_memory(exc):
            raise
        budget = getattr(args, "max_memory", None)
        sys.stderr.write("deds: error: the symbolic engine's BDDs outgrew "
                         + (f"the memory budget of {format_bytes(budget)} (--max-memory)"
                            if budget else "the machine's memory") + "\n")
        return EXIT_BAD
    except BrokenPipeError:
        return EXIT_OK


def _preload(args: argparse.Namespace) -> None:
    """Import the modules the command declared it needs (``preload``) while the collector
    is off; :func:`main` then freezes them into its permanent generation and turns it on.

    Importing sympy creates a few hundred thousand objects that live until exit; with the
    collector on, every full collection while they load, every later one and the one at
    exit traverse them all (about a quarter of ``deds compile``'s start-up: see
    docs/benchmarks.md). Frozen, they are never traversed; the command's own garbage is
    collected as usual.
    """
    for module in getattr(args, "preload", ()):
        try:
            importlib.import_module(module)
        except ImportError:  # a missing extra: the command itself says what to install
            return


def entry() -> int:
    """``deds`` as a program: the console script and ``python -m supervisor``."""
    return main(program=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(entry())
