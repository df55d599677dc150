"""The radial family's domain BDD: its size and build time in the derived variable order and
with CUDD's dynamic reordering, the part of symbolic synthesis that limits the radial robots.

Each case runs in a fresh subprocess with a time limit (peak RSS is that case's); the spec
is generated in the child (``radial_toml``), loaded, and its domain constraints conjoined
by ``Manager.all_of`` as the symbolic engine does. "sifted" is CUDD's sifting run once more
on the finished BDD of the reordered case.

    nice -n 10 python -m benchmarks.bench_domain              # radial5-8, 300 s per case
    python -m benchmarks.bench_domain --quick                 # radial5-6
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, time
from supervisor.spec.loader import loads_spec
from supervisor.spec.radial import radial_toml
from supervisor.engine.bdd import Manager
legs, reorder = {legs}, {reorder}
spec = loads_spec(radial_toml(legs))
m = Manager(spec, prefer="dd.cudd", reorder=reorder)
t = time.perf_counter()
d = m.all_of(c.expr for c in spec.domain)
build = time.perf_counter() - t
out = dict(n=spec.n, valuations=m.count(d), nodes=d.dag_size, seconds=build)
if reorder:
    import dd.cudd
    dd.cudd.reorder(m.bdd)
    out["sifted"] = d.dag_size
out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


@dataclass
class Row:
    robot: str
    order: str
    n: int | None = None
    valuations: int | None = None
    nodes: int | None = None
    sifted: int | None = None
    seconds: float | None = None
    rss_mb: float | None = None
    note: str = ""


def measure(legs: int, reorder: bool, timeout: float) -> Row:
    row = Row(f"radial{legs}", "dynamic reordering" if reorder else "derived")
    code = CHILD.format(legs=legs, reorder=reorder)
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=timeout, cwd=ROOT, check=False)
    except subprocess.TimeoutExpired:
        row.note = f"> {timeout:g} s"
        return row
    if done.returncode != 0:
        row.note = (done.stderr.strip().splitlines() or ["failed"])[-1]
        return row
    for key, value in json.loads(done.stdout.strip().splitlines()[-1]).items():
        setattr(row, key, value)
    return row


def table(rows: list[Row]) -> str:
    lines = ["| robot | predicates | domain valuations | order | BDD nodes | after one more "
             "sifting | build s | peak RSS MB |",
             "|---|---:|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        if r.note:
            lines.append(f"| {r.robot} | | | {r.order} | {r.note} | | | |")
            continue
        lines.append(
            f"| {r.robot} | {r.n} | {r.valuations:,} | {r.order} | {r.nodes:,} | "
            f"{'' if r.sifted is None else f'{r.sifted:,}'} | {r.seconds:.2f} | "
            f"{r.rss_mb:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="radial5 and radial6 only")
    parser.add_argument("--legs", type=int, nargs="*", help="robots to build (default 5-8)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per case")
    parser.add_argument("--json", help="also write the rows as JSON to this file")
    args = parser.parse_args()
    legs = args.legs or ([5, 6] if args.quick else [5, 6, 7, 8])
    rows = [measure(n, reorder, args.timeout) for n in legs for reorder in (False, True)]
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))


if __name__ == "__main__":
    main()
