"""Mutation check: ``python -m tests.mutation [--jobs 2] [--only NAME ...] [--suite FILE]``.

Runs the property suite (tests/supervisor/test_properties.py, ci example counts, no
shrinking) once per mutant of :mod:`tests.mutation.mutants` and prints which
properties caught each one. Exit 1 when a mutant survives every property.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tests.mutation.mutants import MUTANTS

ROOT = Path(__file__).resolve().parents[2]
SUITE = "tests/supervisor/test_properties.py"


def run(name: str, suite: str = SUITE) -> tuple[str, list[str], float, str]:
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "junit.xml"
        env = {**os.environ, "DEDS_MUTANT": name, "CI": "true", "PYTHONPATH": str(ROOT)}
        env.pop("HYPOTHESIS_PROFILE", None)
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", suite, "-q", "-p", "tests.mutation.plugin",
             "-p", "no:cacheprovider", f"--junitxml={xml}", "-W", "ignore"],
            cwd=ROOT, env=env, capture_output=True, text=True, timeout=3600, check=False)
        dt = time.perf_counter() - t0
        if not xml.exists():
            return name, [], dt, proc.stdout[-2000:] + proc.stderr[-2000:]
        failed, messages = [], []
        for case in ET.parse(xml).getroot().iter("testcase"):
            bad = case.find("failure")
            bad = case.find("error") if bad is None else bad
            if bad is not None:
                name_ = case.get("name", "?")
                if name_ == "runTest":  # a stateful machine: its TestCase's name
                    name_ = case.get("classname", "?").rsplit(".", 1)[-1]
                failed.append(name_)
                messages.append(f"{name_}: {(bad.get('message') or '')[:300]}")
        if os.environ.get("DEDS_MUTATION_LOG"):
            with open(os.environ["DEDS_MUTATION_LOG"], "a", encoding="utf-8") as log:
                log.write(f"## {name}\n" + "\n".join(messages) + "\n")
        return name, failed, dt, ""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.mutation")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("--suite", default=SUITE,
                        help=f"the test file to run against each mutant (default {SUITE})")
    args = parser.parse_args(argv)
    names = args.only or list(MUTANTS)
    survived = []
    print("| mutant | what it breaks | caught by | failing tests | time |")
    print("|---|---|---|---|---|")
    with ThreadPoolExecutor(args.jobs) as pool:
        for name, failed, dt, err in pool.map(lambda n: run(n, args.suite), names):
            props = sorted({int(m.group(1)) for f in failed
                            if (m := re.match(r"test_p(\d+)_", f))})
            caught = ", ".join(f"P{p}" for p in props) or ("ERROR" if err else "—")
            if not props:
                survived.append(name)
            print(f"| {name} | {MUTANTS[name][0]} | {caught} | {len(failed)}: "
                  f"{', '.join(failed)} | {dt:.0f} s |", flush=True)
            if err:
                print(f"<!-- {name}: {err!r} -->", flush=True)
    if survived:
        print(f"\nsurvived: {', '.join(survived)}")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
