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
* ``cli``     — a mutated spec run through ``deds check`` in-process (exit 0 or 2).

Prints a JSON report (counts per kind and outcome, unexpected exceptions with a
reproducer, hangs, elapsed time) and exits 1 when anything unexpected happened.
Failing inputs are written to ``--crashes DIR``.
"""

from __future__ import annotations

import argparse
import contextlib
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
KINDS = (("bytes", 15), ("text", 20), ("mutated", 63), ("cli", 2))
CORPUS: list[str] = []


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


def make_input(rng: random.Random) -> tuple[str, str | bytes]:
    kind = rng.choices([k for k, _ in KINDS], [w for _, w in KINDS])[0]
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
