"""Fuzz the spec loader: ``python -m tests.fuzz --inputs 100000 [--jobs 2] [--seed 0]``.

Every input must either load or raise a :class:`supervisor.errors.DedsError` subclass,
within ``--time-limit`` seconds. Inputs are, by weight:

* ``bytes``   — random bytes written to a file and read by ``load_spec`` (so undecodable
  UTF-8 is covered);
* ``text``    — random text built from TOML/expression tokens and arbitrary characters,
  fed to ``loads_spec``;
* ``mutated`` — grammar-aware: a valid spec (the shipped example or one drawn by
  :func:`supervisor.testing.strategies.specs`) with 1–8 mutations from
  ``tests/fuzz/mutators.py`` (expressions replaced by malformed, huge or deeply nested
  ones, values of the wrong type, unknown/duplicate keys, spliced or truncated text);
* ``cli``     — a mutated spec run through ``deds check`` in-process (exit 0 or 2);
* ``ctl``     — CTL formula text (operators, predicates, parentheses, deep nesting, stray
  characters) parsed and checked on specs/quadruped_small.toml's supervisor;
* ``json``    — that supervisor's compiled JSON with 1–4 fields tampered (a value replaced
  by another type, a number out of range, a key deleted, a list entry duplicated or
  dropped), loaded and verified.

Prints a JSON report (counts per kind and outcome, unexpected exceptions with a
reproducer, hangs, elapsed time) and exits 1 when anything unexpected happened.
Failing inputs are written to ``--crashes DIR``.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import multiprocessing as mp
import os
import random
import signal
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

from supervisor.errors import DedsError
from supervisor.spec.loader import dump_spec, load_spec, loads_spec
from tests.fuzz.mutators import TOKENS, mutate

ROOT = Path(__file__).resolve().parents[2]
KINDS = (("bytes", 13), ("text", 18), ("mutated", 55), ("cli", 2), ("ctl", 6), ("json", 6))
CORPUS: list[str] = []
#: the compiled small example, for the ``ctl`` and ``json`` kinds (built before the workers fork)
SUPERVISOR: dict[str, Any] = {}
CTL_TOKENS = ("EX", "AX", "EF", "AF", "EG", "AG", "E", "A", "U", "[", "]", "(", ")", "~", "&",
              "|", "^", "->", "<->", "true", "false", "p1", "p2", "p5", "p10", "q", " ", "  ")
ODD_VALUES: tuple[Any, ...] = (None, -1, 0, 99999, 2**70, 1.5, "x", "", [], {}, True, [1, 2])


class Hang(BaseException):
    """Raised by the per-input alarm (a BaseException: the code under test cannot catch it)."""


def _alarm(signum: int, frame: object) -> None:
    raise Hang


def build_corpus(n: int, seed: int) -> list[str]:
    """The shipped example specs plus ``n`` valid specs drawn by the shipped strategy."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hypothesis_seed

    from supervisor.testing.strategies import specs

    out = [p.read_text(encoding="utf-8") for p in sorted((ROOT / "specs").rglob("*.toml"))]

    @hypothesis_seed(seed)
    @settings(max_examples=n, database=None, phases=[Phase.generate], deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(specs(max_predicates=6, max_actions=5, marked=None, metadata=True))
    def collect(spec: Any) -> None:
        out.append(dump_spec(spec))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        collect()
    return out


def _tamper(data: Any, rng: random.Random) -> None:
    """One random change somewhere in a JSON document, in place."""
    node, path = data, []
    while isinstance(node, (dict, list)) and node and rng.random() < 0.8:
        key = rng.choice(list(node)) if isinstance(node, dict) else rng.randrange(len(node))
        if not isinstance(node[key], (dict, list)) or rng.random() < 0.2:
            break
        path.append(key)
        node = node[key]
    if isinstance(node, dict) and node:
        key = rng.choice(list(node))
        if rng.random() < 0.25:
            del node[key]
        else:
            node[key] = copy.deepcopy(rng.choice(ODD_VALUES))
    elif isinstance(node, list) and node:
        i = rng.randrange(len(node))
        r = rng.random()
        if r < 0.3:
            node.append(copy.deepcopy(node[i]))
        elif r < 0.6:
            del node[i]
        else:
            node[i] = copy.deepcopy(rng.choice(ODD_VALUES))


def _formula(rng: random.Random, size: int) -> str:
    """A random well-formed CTL formula over the small example's predicates."""
    if size <= 1:
        return rng.choice(("p1", "p2", "p5", "p10", "true", "false"))
    r = rng.random()
    if r < 0.4:
        op = rng.choice(("~", "EX ", "AX ", "EF ", "AF ", "EG ", "AG "))
        return f"{op}({_formula(rng, size - 1)})"
    if r < 0.55:
        q = rng.choice("EA")
        return f"{q}[{_formula(rng, size // 2)} U {_formula(rng, size // 2)}]"
    op = rng.choice(("&", "|", "^", "->", "<->"))
    return f"({_formula(rng, size // 2)} {op} {_formula(rng, size // 2)})"


def make_input(rng: random.Random) -> tuple[str, str | bytes]:
    kind = rng.choices([k for k, _ in KINDS], [w for _, w in KINDS])[0]
    if kind == "ctl":
        if rng.random() < 0.5:  # a well-formed formula, possibly deep, possibly mistyped
            text = _formula(rng, rng.choice((2, 4, 8)))
            depth = rng.choice((0, 0, 0, 20, 200))
            text = rng.choice(("~", "AG ", "EF ", "EX ")) * depth + text
            if rng.random() < 0.2:
                i = rng.randrange(len(text) + 1)
                text = text[:i] + rng.choice(CTL_TOKENS) + text[i:]
            return kind, text
        depth = rng.choice((1, 1, 1, 5, 50, 500))
        parts = [rng.choice(CTL_TOKENS) for _ in range(rng.randrange(1, 30))]
        if depth > 1:
            parts = [rng.choice(("~", "AG ", "EF ", "(")) * depth, *parts]
        return kind, "".join(parts)
    if kind == "json":
        doc = json.loads(json.dumps(SUPERVISOR))
        for _ in range(rng.randrange(1, 5)):
            _tamper(doc, rng)
        return kind, json.dumps(doc)
    if kind == "bytes":
        if rng.random() < 0.5:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 400)))
        else:  # bytes of a valid spec, a few flipped
            buf = bytearray(rng.choice(CORPUS).encode("utf-8"))
            for _ in range(rng.randrange(1, 6)):
                if buf:
                    buf[rng.randrange(len(buf))] = rng.randrange(256)
            data = bytes(buf)
        return kind, data
    if kind == "text":
        parts = []
        for _ in range(rng.randrange(0, 40)):
            if rng.random() < 0.6:
                parts.append(rng.choice(TOKENS))
            else:
                parts.append("".join(chr(rng.choice((rng.randrange(32, 127),
                                                    rng.randrange(0, 0x2FFF))))
                                     for _ in range(rng.randrange(1, 8))))
        return kind, "".join(parts)
    return kind, mutate(rng.choice(CORPUS), rng.getrandbits(64), rng.randrange(1, 9))


def run_one(kind: str, data: str | bytes, tmp: Path) -> str:
    """The outcome name: ``ok``, a DedsError subclass name, or raises the unexpected."""
    try:
        if kind == "bytes":
            assert isinstance(data, bytes)
            tmp.write_bytes(data)
            load_spec(tmp)
        elif kind == "ctl":
            from supervisor.analysis.ctl import ModelChecker
            from supervisor.analysis.ctl_syntax import parse_ctl
            from supervisor.export.serialize import supervisor_from_dict

            assert isinstance(data, str)
            sup = _small()
            ModelChecker(sup).check(parse_ctl(data, sup.spec.predicate_names))
        elif kind == "json":
            from supervisor.analysis.verify import verify
            from supervisor.export.serialize import supervisor_from_dict

            assert isinstance(data, str)
            verify(supervisor_from_dict(json.loads(data), "fuzz.json"))
        elif kind == "cli":
            from supervisor.cli import main

            assert isinstance(data, str)
            tmp.write_text(data, encoding="utf-8", errors="surrogatepass")
            with contextlib.redirect_stdout(io.StringIO()), \
                    contextlib.redirect_stderr(io.StringIO()):
                code = main(["check", str(tmp)])
            if code not in (0, 2):
                raise AssertionError(f"deds check exited {code}")
            return f"cli-exit-{code}"
        else:
            assert isinstance(data, str)
            loads_spec(data)
    except DedsError as exc:
        return type(exc).__name__
    return "ok"


_SMALL: list[Any] = []


def _small() -> Any:
    """The example's supervisor, loaded once per worker from :data:`SUPERVISOR`."""
    if not _SMALL:
        from supervisor.export.serialize import supervisor_from_dict

        _SMALL.append(supervisor_from_dict(SUPERVISOR, "small"))
    return _SMALL[0]


def worker(args: tuple[int, int, int, float]) -> dict[str, Any]:
    start, stop, seed, limit = args
    sys.setrecursionlimit(1000)
    signal.signal(signal.SIGALRM, _alarm)
    outcomes: Counter[str] = Counter()
    kinds: Counter[str] = Counter()
    bad: list[dict[str, Any]] = []
    slowest = (0.0, -1)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d) / "spec.toml"
        for i in range(start, stop):
            rng = random.Random(seed * 1_000_003 + i)
            kind, data = make_input(rng)
            kinds[kind] += 1
            t0 = time.perf_counter()
            signal.setitimer(signal.ITIMER_REAL, limit)
            try:
                outcome = run_one(kind, data, tmp)
            except Hang:
                outcome = "HANG"
            except BaseException as exc:  # what we are looking for
                outcome = "UNEXPECTED " + type(exc).__name__
                if len(bad) < 50:
                    bad.append({"index": i, "kind": kind, "exception": type(exc).__name__,
                                "message": str(exc)[:300],
                                "where": traceback.format_exc().strip().splitlines()[-3:],
                                "input": data if isinstance(data, str) else data.hex()})
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            dt = time.perf_counter() - t0
            slowest = max(slowest, (dt, i))
            if outcome == "HANG" and len(bad) < 50:
                bad.append({"index": i, "kind": kind, "exception": "HANG",
                            "input": data if isinstance(data, str) else data.hex()})
            outcomes[outcome] += 1
    return {"outcomes": outcomes, "kinds": kinds, "bad": bad, "slowest": slowest}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.fuzz", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--inputs", type=int, default=100_000)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=10.0,
                        help="seconds allowed per input (default 10)")
    parser.add_argument("--corpus", type=int, default=200,
                        help="valid specs drawn for the grammar-aware mutations")
    parser.add_argument("--crashes", default="fuzz-crashes",
                        help="directory for failing inputs (default ./fuzz-crashes)")
    args = parser.parse_args(argv)

    if os.environ.get("DEDS_MUTANT"):  # the mutation check (tests/mutation)
        from tests.mutation.mutants import apply

        apply(os.environ["DEDS_MUTANT"])
    t0 = time.perf_counter()
    CORPUS[:] = build_corpus(args.corpus, args.seed)
    from supervisor import compile_spec
    from supervisor.export.serialize import supervisor_to_dict

    SUPERVISOR.update(supervisor_to_dict(
        compile_spec(load_spec(ROOT / "specs" / "quadruped_small.toml")), successors=True))
    chunks = max(args.jobs * 8, 1)
    step = -(-args.inputs // chunks)
    tasks = [(a, min(a + step, args.inputs), args.seed, args.time_limit)
             for a in range(0, args.inputs, step)]
    outcomes: Counter[str] = Counter()
    kinds: Counter[str] = Counter()
    bad: list[dict[str, Any]] = []
    slowest = (0.0, -1)
    done = 0
    with mp.get_context("fork").Pool(args.jobs) as pool:
        for res in pool.imap_unordered(worker, tasks):
            outcomes.update(res["outcomes"])
            kinds.update(res["kinds"])
            bad += res["bad"]
            slowest = max(slowest, tuple(res["slowest"]))
            done += sum(res["kinds"].values())
            print(f"  {done}/{args.inputs} inputs, {len(bad)} unexpected "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    elapsed = time.perf_counter() - t0
    unexpected = {k: v for k, v in outcomes.items() if k.startswith(("UNEXPECTED", "HANG"))}
    report = {
        "inputs": sum(kinds.values()), "seed": args.seed, "jobs": args.jobs,
        "time_limit_s": args.time_limit, "corpus_specs": len(CORPUS),
        "elapsed_s": round(elapsed, 1), "kinds": dict(sorted(kinds.items())),
        "outcomes": dict(sorted(outcomes.items())), "unexpected": unexpected,
        "slowest_input_s": round(slowest[0], 3), "slowest_input_index": slowest[1],
    }
    if bad:
        out = Path(args.crashes)
        out.mkdir(parents=True, exist_ok=True)
        for b in bad:
            (out / f"{b['kind']}-{b['index']}.json").write_text(
                json.dumps(b, ensure_ascii=False, indent=1), encoding="utf-8")
        report["crash_dir"] = str(out)
        report["first_unexpected"] = [{k: v for k, v in b.items() if k != "input"}
                                      for b in bad[:5]]
    print(json.dumps(report, indent=1, ensure_ascii=False))
    return 1 if unexpected else 0


if __name__ == "__main__":
    sys.exit(main())
