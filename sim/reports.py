"""What a finished run shows: the paper's figures, the learned gait as a controller, a GIF.

Library functions behind ``deds plot``, ``deds gait`` and ``deds replay``; each reads a run
directory (:mod:`supervisor.learning.runner`) and rebuilds what it needs with
:mod:`sim.runs`.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from sim.features import feature
from sim.runs import env_config, robot_env, run_spec, run_task
from supervisor import Spec
from supervisor.fileio import atomic_write_bytes
from supervisor.learning import LearnConfig, RunError, read_config, read_log
from supervisor.learning.fsm import (
    GaitFSM,
    build_fsm,
    cycle_probability,
    cycle_text,
    cycles,
    fsm_dot,
)
from supervisor.learning.memory import deds_state, feature_of, remembered, step_key
from supervisor.learning.rundir import load_checkpoint_arrays
from supervisor.learning.tasks import logged_measures
from supervisor.learning.transitions import TransitionModel


def _smooth(x: Any, w: int) -> Any:
    x = np.asarray(x, dtype=float)
    if w <= 1 or x.size < w:
        return x
    c = np.cumsum(np.insert(x, 0, 0.0))
    return (c[w:] - c[:-w]) / w


def plot_run(run: str, window: int | None = None) -> list[Path]:
    """The paper's Fig. 4 (turning) or Fig. 5 (walking) for a run: ``learning.png``/``.svg``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = read_config(run)
    rows = read_log(run)
    if not rows:
        raise RunError(f"{run}: the log is empty")
    task = run_task(cfg)
    pe = np.array([task.progress_and_error(logged_measures(r)) for r in rows])
    t = np.array([r["t"] for r in rows])
    w = window or max(1, min(500, len(rows) // 30))
    if cfg.task == "turn":
        titles = ("rotational progress [rad / step]", "translation error [m / step]")
        fig_name = "Fig. 4 (turning)"
    else:
        titles = ("forward progress [m / step]", "rotation [rad / step]")
        fig_name = "Fig. 5 (walking)"
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for k, ax in enumerate(axes):
        y = _smooth(pe[:, k], w)
        ax.plot(t[: len(y)] + (w - 1), y, lw=1.2)
        ax.set_xlabel("control step (activation)")
        ax.set_title(titles[k], fontsize=10)
        if 0 < cfg.explore_until < t[-1]:
            ax.axvline(cfg.explore_until, color="red", ls="--", lw=1)
            ax.text(cfg.explore_until, ax.get_ylim()[1], " exploration off", color="red",
                    va="top", fontsize=8)
        ax.grid(alpha=0.3)
    sup = "supervised" if cfg.supervised else "no supervisor"
    fig.suptitle(f"{fig_name}: task {cfg.task}, method {cfg.method}, {sup}, seed {cfg.seed} "
                 f"(moving average over {w} steps)", fontsize=10)
    fig.tight_layout()
    paths = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=120)
        paths.append(atomic_write_bytes(Path(run) / f"learning.{ext}", buf.getvalue()))
    plt.close(fig)
    return paths


def load_gait(run: str, min_prob: float) -> tuple[LearnConfig, Spec, GaitFSM, dict[int, int]]:
    """A run's config, spec, greedy-policy FSM (outcomes below ``min_prob`` dropped), policy."""
    cfg = read_config(run)
    ck = load_checkpoint_arrays(run)
    spec = run_spec(env_config(cfg))
    states = [int(s) for s in ck["row_states"]]
    final = ck["snaps"][-1]
    policy = {s: int(a) for s, a in zip(states, final, strict=False) if a >= 0}
    model = TransitionModel.from_arrays(ck)
    rows = read_log(run)
    # the controller is drawn from the robot's last state (on the executed gait); the
    # initial stance may only have been visited once, at step 0, with its greedy action untried
    start = states[0]
    if rows:
        start = int(rows[-1]["s"])
        if len(rows) > 1 and not rows[-2]["reset"]:
            start = step_key(cfg.memory, int(rows[-2]["s"]), int(rows[-2]["a"]), start,
                             int(rows[-2].get("f", 0)))
    return cfg, spec, build_fsm(policy, model, start, min_prob), policy


def key_label(spec: Spec, key: int, memory: str, feature_name: str = "none") -> str:
    """A learner state as text: the DEDS state, with a memory what came before it, with a
    feature its value."""
    text = str(spec.format_state(deds_state(key)))
    if feature_name != "none":
        text = f"{text} [{feature(feature_name).describe(feature_of(key))}]"
    prev = remembered(key)
    if prev < 0 or memory == "none":
        return text
    if memory == "action":
        return f"{text} after {spec.actions[prev].name}"
    return f"{text} from {spec.format_state(prev)}"


def gait_report(run: str, min_prob: float = 0.05, limit: int = 10, max_states: int = 40
                ) -> tuple[str, list[dict[str, Any]]]:
    """The learned gait as DOT (cycles named in comments) and its most probable cycles."""
    cfg, spec, fsm, _ = load_gait(run, min_prob)
    slabel = {s: key_label(spec, s, cfg.memory, cfg.feature) for s in fsm.states}
    alabel = {a: spec.actions[a].name for a in set(fsm.policy.values())}
    cyc = cycles(fsm, limit=limit)
    named = [{"name": f"C{i + 1}", "length": len(c), "probability": cycle_probability(fsm, c),
              "states": [slabel[s] for s in c], "actions": [alabel[fsm.policy[s]] for s in c],
              "text": cycle_text(fsm, c, slabel, alabel)} for i, c in enumerate(cyc)]
    drawn = fsm
    if len(fsm.states) > max_states:  # draw only the start and the listed cycles
        keep = {fsm.start} | {s for c in cyc for s in c}
        drawn = GaitFSM(fsm.start, tuple(s for s in fsm.states if s in keep),
                        tuple(e for e in fsm.edges if e.src in keep and e.dst in keep),
                        {s: a for s, a in fsm.policy.items() if s in keep})
    dot = fsm_dot(drawn, slabel, alabel, title=f"learned {cfg.task} gait",
                  highlight=cyc[0] if cyc else None)
    if drawn is not fsm:
        dot = (f"// {len(fsm.states)} reachable states; drawn: the start and the states of "
               f"the {len(cyc)} listed cycles\n") + dot
    comment = "".join(f"// {c['name']} (p={c['probability']:.3f}): {c['text']}\n"
                      for c in named)
    return comment + dot, named


def greedy_actions(run: str, steps: int) -> tuple[LearnConfig, Spec, list[int]]:
    """The actions the run's final greedy policy takes from its start, on its own robot."""
    cfg, spec, _, policy = load_gait(run, 0.0)
    feat = feature(cfg.feature)
    env = robot_env(env_config(cfg), spec)
    obs, info = env.reset(seed=cfg.seed)
    actions: list[int] = []
    from supervisor.learning.memory import learner_key

    d = int(obs["state"])
    s = learner_key(d, -1, cfg.memory, feat.value(info))
    try:
        for _ in range(steps):
            a = policy.get(s, -1)
            if a < 0:
                break
            actions.append(a)
            obs, _, term, _, info = env.step(a)
            s = step_key(cfg.memory, d, a, int(obs["state"]), feat.value(info))
            d = int(obs["state"])
            if term:
                break
    finally:
        env.close()
    return cfg, spec, actions
