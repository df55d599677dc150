"""The shared command line of the table-printing benchmarks."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any


def table_main(doc: str, run: Callable[[bool], Sequence[Any]],
               table: Callable[[Any], str]) -> None:
    """``--quick`` and ``--json FILE`` for a benchmark made of ``run`` and ``table``."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    parser.add_argument("--json", help="also write the rows as JSON to this file")
    args = parser.parse_args()
    rows = list(run(args.quick))
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))
