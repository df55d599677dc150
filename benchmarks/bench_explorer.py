"""The explorer page: build time and size, and how fast it answers in headless Chromium.

For each supervisor: the time to build the page data and HTML in process (after
compiling), with and without CTL formulas, the page size, then in a real headless
Chromium (when selenium, Chromium and chromedriver are installed): navigation start until
the graph is drawn, and the time from an action (select a state, open an allowed action,
project on p1..p5 / on the first six predicates, draw every state again) until two animation
frames later (so layout and paint are included).

    python benchmarks/bench_explorer.py [--quick] [--json FILE]
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.common import table_main
from supervisor import compile_spec, load_spec, loads_spec
from supervisor.automaton import Supervisor
from supervisor.export.explorer import build_explorer

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Row:
    case: str
    states: int
    allowed_pairs: int
    build_s: float
    build_ctl_s: float
    page_mb: float
    load_ms: float | None
    select_ms: float | None
    action_ms: float | None
    project_ms: float | None
    full_ms: float | None


def flip_spec(n: int) -> Supervisor:
    """2^n states, every predicate flippable: the size where the page opens on a projection."""
    names = [f"a{i}" for i in range(n)]
    text = "[predicates]\n" + "".join(f'{x} = "bit {x}"\n' for x in names)
    text += "".join(f'[[actions]]\nname = "flip_{x}"\nmodifies = ["{x}"]\n' for x in names)
    return compile_spec(loads_spec(text))


_FRAME = """const done = arguments[arguments.length - 1];
const t = performance.now();
(%s)();
requestAnimationFrame(() => requestAnimationFrame(() => done(performance.now() - t)));"""


def _browser_times(page: Path, sup: Supervisor, project: list[str],
                   repeats: int) -> tuple[float, ...] | None:
    try:
        from tests.supervisor.export.test_explorer_browser import _missing, start_chromium
    except ImportError:
        return None
    if _missing() is not None:
        return None
    d: Any = start_chromium()
    try:
        loads, sel, act, proj, full = [], [], [], [], []
        states = list(sup.states)
        for k in range(repeats):
            d.get(page.resolve().as_uri())
            loads.append(float(d.execute_script("return window.dedsExplorer.readyMs")))
            if sup.n_states > 400:  # it opened on a projection: draw every state first
                full.append(float(d.execute_async_script(
                    _FRAME % "() => window.dedsExplorer.project([])")))
            s = states[(k * 37) % len(states)]
            sel.append(float(d.execute_async_script(
                _FRAME % f"() => window.dedsExplorer.select({s})")))
            act.append(float(d.execute_async_script(_FRAME % (
                "() => document.querySelector('#allowed > li .name').click()"))))
            proj.append(float(d.execute_async_script(
                _FRAME % f"() => window.dedsExplorer.project({project!r})")))
            if sup.n_states <= 400:
                full.append(float(d.execute_async_script(
                    _FRAME % "() => window.dedsExplorer.project([])")))
    finally:
        d.quit()
    return tuple(statistics.median(x) for x in (loads, sel, act, proj, full))


def _case(name: str, sup: Supervisor, ctl: list[str], project: list[str],
          repeats: int) -> Row:
    t0 = time.perf_counter()
    build_explorer(sup)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    page_text = build_explorer(sup, ctl=ctl)
    build_ctl = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "explorer.html"
        page.write_text(page_text, encoding="utf-8")
        times = _browser_times(page, sup, project, repeats)
    t = times or (None,) * 5
    return Row(name, sup.n_states, sup.n_allowed, build, build_ctl,
               len(page_text.encode()) / 1e6, *t)


def run(quick: bool) -> list[Row]:
    repeats = 2 if quick else 5
    stance = ["p1", "p2", "p3", "p4", "p5"]
    rows = [
        _case("specs/quadruped_small.toml", compile_spec(load_spec(
            ROOT / "specs" / "quadruped_small.toml")), ["EF p4"], stance, repeats),
        _case("specs/quadruped.toml", compile_spec(load_spec(ROOT / "specs" / "quadruped.toml")),
              ["EF p4", "AF p4"], stance, repeats),
        _case("10 free predicates (flip_i)", flip_spec(10), ["EF a9"],
              [f"a{i}" for i in range(6)], repeats),
    ]
    if not quick:
        for n in (12, 14):
            rows.append(_case(f"{n} free predicates (flip_i)", flip_spec(n), [f"EF a{n - 1}"],
                              [f"a{i}" for i in range(6)], repeats))
    return rows


def _ms(x: float | None) -> str:
    return "–" if x is None else f"{x:.0f}"


def table(rows: list[Row]) -> str:
    head = ("| supervisor | states | allowed pairs | build s | build + CTL s | page MB | "
            "load ms | select state ms | open action ms | project ms | draw all ms |")
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        lines.append(f"| {r.case} | {r.states:,} | {r.allowed_pairs:,} | {r.build_s:.2f} | "
                     f"{r.build_ctl_s:.2f} | {r.page_mb:.2f} | {_ms(r.load_ms)} | "
                     f"{_ms(r.select_ms)} | {_ms(r.action_ms)} | {_ms(r.project_ms)} | "
                     f"{_ms(r.full_ms)} |")
    return "\n".join(lines)


if __name__ == "__main__":
    table_main(__doc__, run, table)
