"""A learning run as the supervisor explorer shows it (``deds explore --run``).

Registered in the ``deds.run_readers`` entry-point group (pyproject.toml), which
:func:`supervisor.export.explorer.read_run` consults: the page builder stays free of the
robot, and the robot reads its runs with the functions ``deds gait`` and ``deds plot`` use.
"""

from __future__ import annotations

import base64
from collections import defaultdict
from pathlib import Path
from typing import Any

from sim.reports import key_label, load_gait, plot_run
from supervisor.automaton import Supervisor
from supervisor.errors import DedsError, ExplorerError
from supervisor.learning.fsm import cycle_probability, cycle_text, cycles
from supervisor.learning.memory import deds_state
from supervisor.learning.rundir import load_checkpoint_arrays
from supervisor.learning.transitions import FALL, TransitionModel


def run_data(sup: Supervisor, run: str | Path, *, min_prob: float = 0.05, limit: int = 10,
             curve: bool = True) -> dict[str, Any]:
    """A learning run as the page shows it: its greedy policy and the controller it induces
    (``deds gait``), the controller's cycles, the estimated outcome probabilities P̂(t | s, a)
    per DEDS state, and the learning curve (``deds plot``'s PNG) as a data URI.

    The run must have been learned on the explored spec (same predicates; its actions
    are matched by name, as a run may gate a subset of the spec's actions).
    """
    run = Path(run)
    if not run.is_dir():
        raise ExplorerError(f"--run {run}: not a directory (a run directory written by "
                            "deds learn --out)")
    cfg, rspec, fsm, policy = load_gait(str(run), min_prob)
    spec = sup.spec
    if rspec.predicate_names != spec.predicate_names:
        raise ExplorerError(
            f"--run {run}: the run was learned on {cfg.env.get('spec')} with predicates "
            f"{', '.join(rspec.predicate_names)}; the explored spec {spec.name!r} has "
            f"{', '.join(spec.predicate_names)}")
    names = {a.name: i for i, a in enumerate(spec.actions)}
    missing = [a.name for a in rspec.actions if a.name not in names]
    if missing:
        raise ExplorerError(f"--run {run}: the run's action(s) {missing[:3]} are not actions "
                            f"of the explored spec {spec.name!r} (the run was learned on "
                            f"{cfg.env.get('spec')})")
    amap = {i: names[a.name] for i, a in enumerate(rspec.actions)}

    def label(key: int) -> str:
        return "FALL" if key == FALL else key_label(rspec, key, cfg.memory, cfg.feature)

    def dstate(key: int) -> int:
        return -1 if key == FALL else deds_state(key)

    edges = [{"src": dstate(e.src), "action": amap[e.action], "dst": dstate(e.dst),
              "prob": e.prob, "count": e.count, "key": label(e.src)} for e in fsm.edges]
    found = cycles(fsm, limit=limit)
    alabel = {a: rspec.actions[a].name for a in set(fsm.policy.values())}
    slabel = {s: label(s) for s in fsm.states}
    cyc = [{"name": f"C{i + 1}", "probability": cycle_probability(fsm, c),
            "states": [dstate(s) for s in c], "actions": [amap[fsm.policy[s]] for s in c],
            "labels": [slabel[s] for s in c], "text": cycle_text(fsm, c, slabel, alabel)}
           for i, c in enumerate(found)]
    greedy = sorted({(dstate(k), amap[a]) for k, a in policy.items()})

    arrays = TransitionModel.from_arrays(load_checkpoint_arrays(run)).arrays()
    counts: dict[tuple[int, int], dict[int, int]] = defaultdict(lambda: defaultdict(int))
    ps, pa = arrays["model_pair_s"], arrays["model_pair_a"]
    for p, t, n in zip(arrays["model_tr_pair"].tolist(), arrays["model_tr_s2"].tolist(),
                       arrays["model_tr_n"].tolist(), strict=True):
        s, a = dstate(int(ps[p])), amap[int(pa[p])]
        counts[s, a][dstate(int(t))] += int(n)
    model = [[s, a, sum(c.values()), sorted(c.items())] for (s, a), c in sorted(counts.items())]

    image, note = (None, "left out (--no-curve)")
    if curve:
        image, note = _curve(run)
    return {
        "path": str(run), "task": cfg.task, "method": cfg.method, "seed": cfg.seed,
        "steps": cfg.steps, "explore_until": cfg.explore_until, "memory": cfg.memory,
        "feature": cfg.feature, "supervised": cfg.supervised,
        "env": str(cfg.env.get("kind", "pybullet")), "min_prob": min_prob,
        "start": dstate(fsm.start), "start_label": label(fsm.start),
        "controller_states": len(fsm.states), "policy_edges": edges, "greedy": greedy,
        "cycles": cyc, "model": model, "curve": image, "curve_note": note,
    }


def _curve(run: Path) -> tuple[str | None, str]:
    """``RUN/learning.png`` as a data URI, made with ``deds plot`` when missing or older
    than the run's log."""
    png = run / "learning.png"
    log = run / "log.jsonl"
    note = f"{png}"
    if not png.is_file() or (log.is_file() and png.stat().st_mtime < log.stat().st_mtime):
        try:
            plot_run(str(run))
            note = f"{png} (written now, as deds plot {run} does)"
        except ImportError as exc:
            return None, (f"no learning curve: deds plot needs matplotlib ({exc}); "
                          "pip install 'deds-supervisor[sim]'")
        except DedsError as exc:  # an empty log, a read-only run directory
            if not png.is_file():
                return None, f"no learning curve: {exc}"
            note = f"{png} (older than the log: {exc})"
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    return "data:image/png;base64," + data, note
