"""``deds learn | plot | gait | replay | audit | learn-speed``: the learning loop on the robot.

Only this module (imported by :mod:`supervisor.cli` when present) touches the physics,
gymnasium, matplotlib and tqdm, and only inside the handlers, so ``import supervisor``
stays light.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from supervisor.errors import DedsError
from supervisor.fileio import atomic_write_text

if TYPE_CHECKING:
    from sim.activation import ControlParams

EXIT_OK, EXIT_FAIL, EXIT_BAD = 0, 1, 2
ENV_KINDS = ("pybullet", "kinematic", "abstract")
DEFAULT_SPEC = "specs/quadruped.toml"
#: report a stalled robot after this many trailing activations that changed nothing
STALL_REPORT = 100


class SimCliError(DedsError, ValueError):
    """Bad input to a learning subcommand."""


def _out(text: str) -> None:
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


def _resolve_spec(path: str) -> str:
    p = Path(path)
    if p.is_file():
        return str(p.resolve())
    alt = Path(__file__).resolve().parent.parent / path
    if alt.is_file():
        return str(alt)
    raise SimCliError(f"spec file not found: {path}")


def _load(spec_path: str) -> tuple[Any, Any]:
    from supervisor import compile_spec
    from supervisor.spec.loader import load_spec

    spec = load_spec(spec_path)
    return spec, compile_spec(spec)


def run_spec(env_cfg: dict[str, Any]) -> Any:
    """The spec a run used: its spec file, restricted to ``env_cfg["action_names"]`` when a
    run gated a subset of the spec's actions (the order of the spec is kept)."""
    import dataclasses

    from supervisor.spec.loader import load_spec

    spec = load_spec(env_cfg["spec"])
    names = env_cfg.get("action_names")
    if names is None:
        return spec
    wanted = set(names)
    missing = sorted(wanted - {a.name for a in spec.actions})
    if missing:
        raise SimCliError(f"{env_cfg['spec']}: the run's actions {missing[:3]} are not in "
                          "the spec (was it changed since the run?)")
    return dataclasses.replace(spec, actions=tuple(a for a in spec.actions if a.name in wanted))


def _load_run(env_cfg: dict[str, Any]) -> tuple[Any, Any]:
    from supervisor import compile_spec

    spec = run_spec(env_cfg)
    return spec, compile_spec(spec)


def control_params(env_cfg: Mapping[str, Any]) -> ControlParams | None:
    """The ``sim.activation.ControlParams`` a run's ``env`` config asks for, or None for the
    defaults: ``lift_guard`` (false: the ablation), ``swing_speed`` (m/s, ``foot_speed``),
    ``placement_reach`` (the r_max of the region a swing may place a foot in; the body's
    reach region stays the default) and ``viable_margin``."""
    keys = ("lift_guard", "swing_speed", "yaw_servo_gain", "placement_reach", "viable_margin")
    if not any(env_cfg.get(k) is not None for k in keys):
        return None
    from sim.activation import ControlParams
    from sim.kinematics import Reach

    kw: dict[str, Any] = {}
    if env_cfg.get("lift_guard") is not None:
        kw["lift_guard"] = bool(env_cfg["lift_guard"])
    if env_cfg.get("swing_speed") is not None:
        kw["foot_speed"] = float(env_cfg["swing_speed"])
    if env_cfg.get("yaw_servo_gain") is not None:
        kw["yaw_servo_gain"] = float(env_cfg["yaw_servo_gain"])
    if env_cfg.get("placement_reach") is not None:
        kw["placement_reach"] = Reach(r_max=float(env_cfg["placement_reach"]))
    if env_cfg.get("viable_margin") is not None:
        kw["viable_margin"] = float(env_cfg["viable_margin"])
    return ControlParams(**kw)


def make_env(env_cfg: dict[str, Any], spec: Any, sup: Any, supervised: bool) -> Any:
    """The environment a run's ``config.json`` describes."""
    kind = env_cfg.get("kind", "pybullet")
    if kind == "abstract":
        from supervisor.learning.abstract_env import AbstractDedsEnv

        return AbstractDedsEnv(sup, len(spec.actions), sup.initial[0],
                               world_seed=int(env_cfg.get("world_seed", 1234)),
                               delay=float(env_cfg.get("delay", 0.0)))
    from sim.env import QuadrupedDedsEnv, SupervisedEnv

    control = control_params(env_cfg)
    kwargs: dict[str, Any] = {} if control is None else {"control": control}
    env = QuadrupedDedsEnv(spec=spec, backend=kind, **kwargs)
    return SupervisedEnv(env, sup) if supervised else env


# -- learn ----------------------------------------------------------------------------------
def _weights(pairs: list[str] | None) -> dict[str, float]:
    """The task weights with ``--weight NAME=VALUE`` overrides (names of ``TaskWeights``)."""
    import difflib

    from sim.tasks import DEFAULT_WEIGHTS

    w = DEFAULT_WEIGHTS.to_dict()
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        key = key.strip()
        if not sep:
            raise SimCliError(f"--weight {pair!r}: expected NAME=VALUE, e.g. walk_rotation=3")
        if key not in w:
            close = difflib.get_close_matches(key, list(w), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SimCliError(f"--weight {pair!r}: unknown weight {key!r}{hint}; the weights "
                              f"are {', '.join(w)}")
        try:
            w[key] = float(value)
        except ValueError:
            raise SimCliError(f"--weight {pair!r}: {value!r} is not a number") from None
    return w


def cmd_learn(args: argparse.Namespace) -> int:
    from supervisor.learning import PAPER_EXPLORE_UNTIL, LearnConfig, read_config, run_trial
    from supervisor.learning.gate import Gate

    out = Path(args.out)
    if args.resume:
        cfg = read_config(out)
        if args.steps is not None:
            cfg = LearnConfig.from_dict({**cfg.to_dict(), "steps": args.steps})
        resume_cfg = cfg
    else:
        if args.task is None:
            raise SimCliError("--task is required (turn or walk)")
        explore = (args.explore_until if args.explore_until is not None
                   else PAPER_EXPLORE_UNTIL[args.task])
        steps = args.steps if args.steps is not None else explore + 5000
        if steps <= 0 or explore < 0:
            raise SimCliError("--steps must be > 0 and --explore-until >= 0")
        env_cfg: dict[str, Any] = {"kind": args.env, "spec": _resolve_spec(args.spec)}
        if args.no_lift_guard:
            if args.env == "abstract":
                raise SimCliError("--no-lift-guard needs a robot (--env pybullet or kinematic)")
            env_cfg["lift_guard"] = False
        if args.swing_speed is not None:
            if args.env == "abstract":
                raise SimCliError("--swing-speed needs a robot (--env pybullet or kinematic)")
            env_cfg["swing_speed"] = args.swing_speed
            try:  # ControlParams holds the rule for a valid speed
                control_params(env_cfg)
            except ValueError as exc:
                raise SimCliError(f"--swing-speed {args.swing_speed!r}: {exc}") from None
        if args.hold_yaw:
            if args.env == "abstract":
                raise SimCliError("--hold-yaw needs a robot (--env pybullet or kinematic)")
            from sim.activation import HOLD_YAW_GAIN

            env_cfg["yaw_servo_gain"] = HOLD_YAW_GAIN
        if args.env == "abstract":
            env_cfg["world_seed"] = args.world_seed
            if args.throttle:
                env_cfg["delay"] = args.throttle
        if args.actions != "paper":
            from sim.action_sets import action_subset
            from supervisor.spec.loader import load_spec

            try:
                sub = action_subset(load_spec(env_cfg["spec"]), args.actions)
            except ValueError as exc:
                raise SimCliError(str(exc)) from None
            env_cfg["actions"] = args.actions
            env_cfg["action_names"] = [a.name for a in sub.actions]
        weights = _weights(args.weight)
        try:
            cfg = LearnConfig(
                task=args.task, steps=steps, explore_until=explore, method=args.method,
                supervised=not args.no_supervisor, seed=args.seed, alpha=args.alpha,
                gamma=args.gamma, sweeps=args.sweeps, tau0=args.tau0, tau_min=args.tau_min,
                q0=args.q0, memory=args.memory, feature=args.feature,
                checkpoint_every=args.checkpoint_every, snapshot_every=args.snapshot_every,
                env=env_cfg, weights=weights)
            _ = cfg.schedule, cfg.params
            from supervisor.learning.memory import check_feature, check_memory

            check_memory(cfg.memory)
            check_feature(cfg.feature)
            if cfg.feature in ("feet", "feet+moved") and args.env == "abstract":
                raise SimCliError(f"--feature {cfg.feature} needs a robot (--env pybullet or "
                                  "kinematic): the abstract env reports no feet")
        except ValueError as exc:
            raise SimCliError(str(exc)) from None
        resume_cfg = cfg
        done = out / "summary.json"
        if (done.is_file() and (out / "config.json").is_file()
                and read_config(out).to_dict() == cfg.to_dict()):  # idempotent (demo.sh)
            _out(f"run {out} is already complete with this configuration "
                 "(summary.json); nothing to do")
            return EXIT_OK
    spec, sup = _load_run(cfg.env)
    gate = Gate(sup, len(spec.actions)) if cfg.supervised else Gate.ungated(len(spec.actions))
    env = make_env(cfg.env, spec, sup, cfg.supervised)
    bar: Any = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.steps, unit="act", desc=f"{cfg.task}/{cfg.method}",
                   dynamic_ncols=True)

        def progress(t: int, st: dict[str, float]) -> None:
            if bar.n == 0 and t > 1:
                bar.update(t - 1)
            bar.update(1)
            if t % 10 == 0:
                bar.set_postfix(reward=f"{st['reward']:.3f}", tau=f"{st['tau']:.3f}",
                                falls=int(st["falls"]), refresh=False)
    try:
        summary = run_trial(out, resume_cfg, gate, env, resume=args.resume, progress=progress)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    g = summary["greedy"]
    _out(f"run {out}: {summary['steps']} activations, falls {summary['falls']}, "
         f"unpredicted {summary['unpredicted_transitions']}, "
         f"{summary['activations_per_second']} act/s")
    if g.get("steps"):
        _out(f"greedy phase ({g['steps']} steps): progress/step {g['progress']:.5f}, "
             f"error/step {g['error']:.5f}, reward/step {g['reward']:.4f}")
    still = int(summary.get("still_at_end", 0))
    if still >= STALL_REPORT:
        _out(f"stalled: the last {still} activations changed nothing (same state, no body "
             "motion); see docs/learning.md, 'Stalls'")
    return EXIT_OK


# -- plot -----------------------------------------------------------------------------------
def _smooth(x: Any, w: int) -> Any:
    import numpy as np

    x = np.asarray(x, dtype=float)
    if w <= 1 or x.size < w:
        return x
    c = np.cumsum(np.insert(x, 0, 0.0))
    return (c[w:] - c[:-w]) / w


def plot_run(run: str, window: int | None = None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from sim.tasks import measures, progress_and_error
    from supervisor.fileio import atomic_write_bytes
    from supervisor.learning import read_config, read_log

    cfg = read_config(run)
    rows = read_log(run)
    if not rows:
        raise SimCliError(f"{run}: the log is empty")
    pe = np.array([progress_and_error(cfg.task, measures(
        {"rotation": r["rot"], "translation_body": (r["fwd"], r["lat"])})) for r in rows])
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
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=120)
        paths.append(atomic_write_bytes(Path(run) / f"learning.{ext}", buf.getvalue()))
    plt.close(fig)
    return paths


def cmd_plot(args: argparse.Namespace) -> int:
    for p in plot_run(args.run, args.window):
        _out(str(p))
    return EXIT_OK


# -- gait -----------------------------------------------------------------------------------
def load_gait(run: str, min_prob: float) -> tuple[Any, Any, Any, dict[int, int]]:
    from supervisor.learning import read_config
    from supervisor.learning.fsm import build_fsm
    from supervisor.learning.memory import step_key
    from supervisor.learning.runner import load_checkpoint_arrays, read_log
    from supervisor.learning.transitions import TransitionModel

    cfg = read_config(run)
    ck = load_checkpoint_arrays(run)
    spec = run_spec(cfg.env)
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


def key_label(spec: Any, key: int, memory: str, feature: str = "none") -> str:
    """A learner state as text: the DEDS state, with a memory what came before it, with a
    feature its value."""
    from supervisor.learning.memory import deds_state, describe_feature, feature_of, remembered

    text = str(spec.format_state(deds_state(key)))
    if feature != "none":
        text = f"{text} [{describe_feature(feature, feature_of(key))}]"
    prev = remembered(key)
    if prev < 0 or memory == "none":
        return text
    if memory == "action":
        return f"{text} after {spec.actions[prev].name}"
    return f"{text} from {spec.format_state(prev)}"


def gait_report(run: str, min_prob: float = 0.05, limit: int = 10, max_states: int = 40
                ) -> tuple[str, list[dict[str, Any]]]:
    from supervisor.learning.fsm import cycle_probability, cycle_text, cycles, fsm_dot

    cfg, spec, fsm, _ = load_gait(run, min_prob)
    slabel = {s: key_label(spec, s, cfg.memory, cfg.feature) for s in fsm.states}
    alabel = {a: spec.actions[a].name for a in set(fsm.policy.values())}
    cyc = cycles(fsm, limit=limit)
    named = [{"name": f"C{i + 1}", "length": len(c), "probability": cycle_probability(fsm, c),
              "states": [slabel[s] for s in c], "actions": [alabel[fsm.policy[s]] for s in c],
              "text": cycle_text(fsm, c, slabel, alabel)} for i, c in enumerate(cyc)]
    drawn = fsm
    if len(fsm.states) > max_states:  # draw only the start and the listed cycles
        from supervisor.learning.fsm import GaitFSM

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


def cmd_gait(args: argparse.Namespace) -> int:
    dot, named = gait_report(args.run, args.min_prob, args.limit, args.max_states)
    if args.output:
        atomic_write_text(args.output, dot)
        if args.render:
            from supervisor.export.render import render_file

            target = Path(args.output).with_suffix("." + args.render)
            render_file(dot, target, args.render)
            _out(f"rendered {target}")
    elif not args.json:
        _out(dot)
    if args.json:
        _out(json.dumps(named, ensure_ascii=False, indent=2))
    else:
        _out(f"{len(named)} cycle(s) (most probable first):")
        for c in named:
            _out(f"  {c['name']} len {c['length']} p={c['probability']:.3f}: {c['text']}")
    return EXIT_OK


# -- replay ---------------------------------------------------------------------------------
def cmd_replay(args: argparse.Namespace) -> int:
    from sim.env import QuadrupedDedsEnv
    from sim.gif import render_gif
    from supervisor.learning.memory import feature_value, learner_key, step_key

    cfg, spec, _, policy = load_gait(args.run, 0.0)
    control = control_params(cfg.env)  # the run's motion (swing speed, yaw servo)
    env = QuadrupedDedsEnv(spec=spec, control=control)
    obs, info = env.reset(seed=cfg.seed)
    actions: list[int] = []
    d = int(obs["state"])
    s = learner_key(d, -1, cfg.memory, feature_value(cfg.feature, info))
    for _ in range(args.steps):
        a = policy.get(s, -1)
        if a < 0:
            break
        actions.append(a)
        obs, _, term, _, info = env.step(a)
        s = step_key(cfg.memory, d, a, int(obs["state"]), feature_value(cfg.feature, info))
        d = int(obs["state"])
        if term:
            break
    env.close()
    renv = QuadrupedDedsEnv(spec=spec, control=control)
    res = render_gif(actions, args.gif, env=renv, seed=cfg.seed, every=args.every)
    renv.close()
    _out(f"{args.gif}: {res.frames} frames of {len(actions)} greedy activations")
    return EXIT_OK


# -- audit ----------------------------------------------------------------------------------
def cmd_audit(args: argparse.Namespace) -> int:
    from sim.audit import run_audit

    spec, sup = _load(_resolve_spec(args.spec))
    if not 0.0 <= args.stick < 1.0:
        raise SimCliError(f"--stick must be in [0, 1), not {args.stick}")
    rep = run_audit(spec, sup, args.steps, args.seed, stick=args.stick)
    d = rep.to_dict()
    if args.json:
        _out(json.dumps(d, ensure_ascii=False, indent=2, default=str))
    else:
        _out(f"audit {spec.name}: {rep.transitions_observed} transitions "
             f"({rep.distinct_transitions} distinct), predicted {rep.predicted}, "
             f"unpredicted {len(rep.unpredicted)} distinct, falls {rep.falls}, "
             f"transient safety violations {len(rep.safety_violations)}, "
             f"simulator errors {len(rep.sim_errors)}, "
             f"max foot reach {rep.max_foot_reach * 1000:.1f} mm, "
             f"{rep.activations_per_second:.1f} act/s")
        for err in rep.sim_errors[:5]:
            _out(f"  simulator error: {err[0]} --{err[1]}--> {err[2]}")
        for tr in rep.unpredicted[:20]:
            _out(f"  unpredicted: {{{', '.join(tr.state_names)}}} --{tr.action_name}--> "
                 f"{{{', '.join(tr.outcome_names)}}} x{tr.count}")
    return EXIT_OK if rep.ok else EXIT_FAIL


# -- learn-speed ----------------------------------------------------------------------------
def cmd_learn_speed(args: argparse.Namespace) -> int:
    from supervisor.learning.model_score import learning_speed

    res = learning_speed(list(args.runs), horizon=args.horizon)
    if args.json:
        _out(json.dumps([r.to_dict() for r in res], indent=2))
        return EXIT_OK
    for r in res:
        _out(f"{r.run}: method {r.method} seed {r.seed} final score {r.final:.4f} "
             f"reward/step, activations to 90% of own final {r.activations_to_90}, "
             f"of the best final {r.activations_to_90_of_best}")
    return EXIT_OK


def add_parsers(sub: Any) -> None:
    p = sub.add_parser("learn", help="supervised Q-learning of a gait on the quadruped")
    p.add_argument("--task", choices=("turn", "walk"))
    p.add_argument("--steps", type=int, help="activations in the trial (default explore+5000)")
    p.add_argument("--explore-until", type=int,
                   help="switch exploration off at this step (default 20000 turn, 40000 walk)")
    p.add_argument("--method", choices=("q", "dyna", "random"), default="dyna",
                   help="q: plain Q-learning; dyna: + value iteration on the learned model; "
                        "random: uniform allowed actions (baseline)")
    p.add_argument("--no-supervisor", action="store_true",
                   help="ablation: every action allowed; reset after a fall")
    p.add_argument("--no-lift-guard", action="store_true",
                   help="ablation: the swing controllers lift a foot even when the other "
                        "feet cannot carry the robot (sim.activation.ControlParams)")
    p.add_argument("--swing-speed", type=float, metavar="M/S",
                   help="planar speed of a swinging foot (sim.activation.ControlParams."
                        "foot_speed, default 0.9); 0.3: quasi-static swings, under which "
                        "PyBullet's stance feet do not slip")
    p.add_argument("--hold-yaw", action="store_true",
                   help="servo the body's measured yaw in activations that do not turn it "
                        "(ControlParams.yaw_servo_gain = sim.activation.HOLD_YAW_GAIN), "
                        "so it does not rock on PyBullet's compliant stance")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="run directory (runs/NAME)")
    p.add_argument("--resume", action="store_true", help="continue a killed run in --out")
    p.add_argument("--spec", default=DEFAULT_SPEC)
    p.add_argument("--env", choices=ENV_KINDS, default="pybullet",
                   help="pybullet (default), kinematic (ideal robot) or abstract (no physics)")
    p.add_argument("--alpha", type=float, default=0.1)
    p.add_argument("--gamma", type=float, default=0.9)
    p.add_argument("--sweeps", type=int, default=3, help="dyna: VI sweeps per real step")
    p.add_argument("--tau0", type=float, default=1.0)
    p.add_argument("--tau-min", type=float, default=0.05)
    p.add_argument("--q0", type=float, default=2.0,
                   help="initial Q-value of every (state, action) pair (default 2: "
                        "optimistic, so untried actions get explored; 0: textbook)")
    p.add_argument("--memory", choices=("none", "state", "action"), default="none",
                   help="a one-step memory in the learner's state, so a gait may pass one "
                        "predicate state twice per cycle with different actions: 'state' "
                        "(the previous DEDS state) or 'action' (the previous action); "
                        "'none' (default, the paper): the DEDS state alone")
    p.add_argument("--actions", choices=("paper", "gait", "walk", "straight", "restricted",
                                          "shift-reset"), default="paper",
                   help="the learner's actions: 'paper' (all the spec's, default) or a subset "
                        "of the quadruped's (sim.action_sets; the supervisor is compiled for "
                        "it): 'gait' = the kinds of action the hand walking gait uses")
    p.add_argument("--weight", action="append", metavar="NAME=VALUE",
                   help="override a task weight (sim.tasks.TaskWeights), "
                        "e.g. walk_rotation=3; repeatable")
    p.add_argument("--feature", choices=("none", "moved", "feet", "feet+moved"), default="none",
                   help="what else the learner's state holds, read after each activation: "
                        "'moved' (whether the body moved), 'feet' (each foot's fore-aft band "
                        "relative to the body, sim.env.FOOT_BANDS), 'feet+moved'; 'none' "
                        "(default): nothing")
    p.add_argument("--checkpoint-every", type=int, default=500)
    p.add_argument("--snapshot-every", type=int, default=100)
    p.add_argument("--world-seed", type=int, default=1234, help=argparse.SUPPRESS)
    p.add_argument("--throttle", type=float, default=0.0, help=argparse.SUPPRESS)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_learn)

    p = sub.add_parser("plot", help="the paper's Fig. 4 / Fig. 5 for a run (PNG + SVG)")
    p.add_argument("run")
    p.add_argument("--window", type=int, help="moving-average window (steps)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("gait", help="the learned greedy policy as a finite-state controller")
    p.add_argument("run")
    p.add_argument("-o", "--output", help="DOT file (default: stdout)")
    p.add_argument("--render", choices=("svg", "png", "pdf"))
    p.add_argument("--min-prob", type=float, default=0.05,
                   help="drop outcomes observed with lower probability")
    p.add_argument("--limit", type=int, default=10, help="cycles to list")
    p.add_argument("--max-states", type=int, default=40,
                   help="draw only the start and the listed cycles beyond this many states")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_gait)

    p = sub.add_parser("replay", help="render the learned gait as an animated GIF")
    p.add_argument("run")
    p.add_argument("--gif", required=True)
    p.add_argument("--steps", type=int, default=24)
    p.add_argument("--every", type=int, default=6)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("audit", help="random supervised activations vs the supervisor's model")
    p.add_argument("spec")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--stick", type=float, default=0.0,
                   help="repeat the previous action with this probability while it is "
                        "allowed (a converging learner's habit; default 0: uniform)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_audit)

    p = sub.add_parser("learn-speed",
                       help="activations until the greedy policy reaches 90%% of its final "
                            "return (runs scored on their pooled model)")
    p.add_argument("runs", nargs="+")
    p.add_argument("--horizon", type=int, default=200)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_learn_speed)
