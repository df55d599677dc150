"""``deds learn``: one supervised learning trial on the quadruped (new, or resumed)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sim.cli import NO_GOAL, RESUME_FLAGS, goal_of, progress_bar
from sim.env_config import EnvConfig
from sim.errors import LearnArgsError
from sim.runs import load_run, make_env, resolve_spec, run_feature, run_task
from sim.tasks import DEFAULT_WEIGHTS, PAPER_EXPLORE_UNTIL, TASK_DEFAULTS, TaskWeights, task_weights
from supervisor.learning import LearnConfig, read_config, run_trial
from supervisor.learning.gate import Gate

EXIT_OK = 0
#: report a stalled robot after this many trailing activations that changed nothing
STALL_REPORT = 100



def _out(text: str) -> None:
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


def _note(message: str) -> None:
    sys.stderr.write(f"deds: note: {message}\n")


def weights_with(pairs: list[str] | None, task: str | None = None) -> dict[str, float]:
    """The task weights with ``--weight NAME=VALUE`` overrides (names of ``TaskWeights``),
    on top of ``task``'s defaults (:data:`sim.tasks.TASK_DEFAULTS`)."""
    w = (task_weights(task) if task is not None else DEFAULT_WEIGHTS).to_dict()
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        key = key.strip()
        if not sep:
            raise LearnArgsError(f"--weight {pair!r}: expected NAME=VALUE, e.g. walk_rotation=3")
        try:
            w[key] = float(value)
        except ValueError:
            raise LearnArgsError(f"--weight {pair!r}: {value!r} is not a number") from None
        try:
            TaskWeights.from_dict(w)
        except ValueError as exc:
            raise LearnArgsError(f"--weight {pair!r}: {exc}") from None
    return w


def _footholds(args: argparse.Namespace) -> tuple[Any, float | None]:
    """``--stride`` and ``--follow``, or the task's defaults where not given (``none``:
    off). They are two kinds of foothold: giving one drops the other's default, giving
    both is an error."""
    d = TASK_DEFAULTS[args.task]
    stride, follow = goal_of(args.stride), goal_of(args.follow)
    if stride is not None and follow is not None:
        raise LearnArgsError(f"--stride and --follow are two kinds of foothold: give one "
                             f"(--stride {','.join(map(str, stride))}, --follow {follow})")
    if args.stride is None and args.follow is None:
        stride, follow = d.stride, d.follow
    return stride, None if follow is None else float(follow)


def _shifts(args: argparse.Namespace) -> tuple[Any, str | None]:
    """``--shift-margin`` and ``--shift-from``, or the task's defaults where not given
    (``none``: the paper's objective, None). A default ``shift_from`` is dropped where there
    is no margin (it means nothing then); a given one is an error."""
    d = TASK_DEFAULTS[args.task]
    margin = goal_of(d.shift_margin if args.shift_margin is None else args.shift_margin)
    shift_from = d.shift_from if args.shift_from is None else args.shift_from
    if margin is None:
        if args.shift_from not in (None, "body"):
            raise LearnArgsError(f"--shift-from {args.shift_from} needs a shift margin: "
                                 "without one (--shift-margin none) a shift goes to the "
                                 "triangle's centroid, which the feet fix already")
        shift_from = None
    if shift_from == "body":
        shift_from = None  # the env config's default: runs made before the option had it
    return margin, shift_from


def _lift_margin(args: argparse.Namespace) -> float | None:
    """``--lift-margin``, or the task's default where not given (``none``: off)."""
    d = TASK_DEFAULTS[args.task]
    lift = goal_of(d.lift_margin if args.lift_margin is None else args.lift_margin)
    return None if lift is None else float(lift)


def env_config_of(args: argparse.Namespace) -> EnvConfig:
    """The env config the flags ask for (validated: motion options need a robot); the
    spec and the controller goals default to the task's (:data:`sim.tasks.TASK_DEFAULTS`)."""
    robot_only = {"--no-lift-guard": args.no_lift_guard, "--swing-speed": args.swing_speed,
                  "--hold-yaw": args.hold_yaw, "--servo-gain": args.servo_gain,
                  "--stride": args.stride not in (None, NO_GOAL),
                  "--follow": args.follow not in (None, NO_GOAL),
                  "--shift-margin": args.shift_margin not in (None, NO_GOAL),
                  "--shift-from": args.shift_from,
                  "--lift-margin": args.lift_margin not in (None, NO_GOAL),
                  "--stride-tol": args.stride_tol,
                  "--shift-guard": args.shift_guard == "on"}
    if args.env == "abstract":
        given = [k for k, v in robot_only.items() if v not in (None, False)]
        if given:
            raise LearnArgsError(f"{', '.join(given)} needs a robot (--env pybullet or "
                                 "kinematic)")
        stride, margin, shift_from = None, None, None  # the abstract env has no controllers
        follow = None
        lift = tol = None
        guard = None
    else:
        stride, follow = _footholds(args)
        margin, shift_from = _shifts(args)
        lift = _lift_margin(args)
        tol = args.stride_tol  # no task sets it: None is the threshold's default
        if tol is not None and stride is None and follow is None:
            raise LearnArgsError(f"--stride-tol {tol} needs stride or follow goals (--stride "
                                 "FRONT,REAR or --follow L): it is their predicates' "
                                 "tolerance")
        guard = True if args.shift_guard == "on" else None  # off: not written
    kw: dict[str, Any] = {"kind": args.env, "spec": resolve_spec(args.spec, args.task)}
    if args.no_lift_guard:
        kw["lift_guard"] = False
    if args.swing_speed is not None:
        kw["swing_speed"] = args.swing_speed
    if stride is not None:
        kw["stride"] = tuple(stride)
    if follow is not None:
        kw["follow"] = follow
    if margin is not None:
        kw["shift_margin"] = margin
    if shift_from is not None:
        kw["shift_from"] = shift_from
    if lift is not None:
        kw["lift_margin"] = lift
    if tol is not None:
        kw["stride_tol"] = tol
    if guard is not None:
        kw["shift_guard"] = guard
    if args.servo_gain is not None:
        if args.env != "pybullet":
            raise LearnArgsError(f"--servo-gain is the PyBullet joint servos' stiffness: it "
                                 f"needs --env pybullet, not --env {args.env}")
        if not args.servo_gain > 0.0:
            raise LearnArgsError(f"--servo-gain {args.servo_gain}: the stiffness must be in "
                                 "(0, 1]")
        kw["servo_gain"] = args.servo_gain
    if args.hold_yaw:
        from sim.control_params import HOLD_YAW_GAIN

        kw["yaw_servo_gain"] = HOLD_YAW_GAIN
    if args.env == "abstract":
        kw["world_seed"] = args.world_seed
        kw["delay"] = args.throttle
    if args.actions != "paper":
        from sim.action_sets import action_subset
        from supervisor.spec.loader import load_spec

        try:
            sub = action_subset(load_spec(kw["spec"]), args.actions)
        except ValueError as exc:
            raise LearnArgsError(str(exc)) from None
        kw["actions"] = args.actions
        kw["action_names"] = tuple(a.name for a in sub.actions)
    try:
        return EnvConfig(**kw)
    except ValueError as exc:
        raise LearnArgsError(str(exc)) from None


def config_of(args: argparse.Namespace) -> LearnConfig:
    """The configuration of a new run from the flags."""
    if args.task is None:
        raise LearnArgsError("--task is required (turn or walk)")
    explore = (args.explore_until if args.explore_until is not None
               else PAPER_EXPLORE_UNTIL[args.task])
    steps = args.steps if args.steps is not None else explore + 5000
    if steps <= explore:
        sys.stderr.write(f"deds: warning: --steps {steps} ends before exploration is switched "
                         f"off (--explore-until {explore}): the run has no greedy phase "
                         "(its summary's greedy steps: 0); give --explore-until below "
                         "--steps to see the learned gait\n")
    env_cfg = env_config_of(args)
    if args.feature in ("feet", "feet+moved") and args.env == "abstract":
        raise LearnArgsError(f"--feature {args.feature} needs a robot (--env pybullet or "
                             "kinematic): the abstract env reports no feet")
    try:
        cfg = LearnConfig(
            task=args.task, steps=steps, explore_until=explore, method=args.method,
            supervised=not args.no_supervisor, seed=args.seed, alpha=args.alpha,
            gamma=args.gamma, sweeps=args.sweeps, tau0=args.tau0, tau_min=args.tau_min,
            q0=TASK_DEFAULTS[args.task].q0 if args.q0 is None else args.q0,
            memory=args.memory, feature=args.feature,
            checkpoint_every=args.checkpoint_every, snapshot_every=args.snapshot_every,
            eval_every=args.eval_every, eval_steps=args.eval_steps,
            env=env_cfg.to_dict(), weights=weights_with(args.weight, args.task))
        _ = cfg.schedule, cfg.params
    except ValueError as exc:
        raise LearnArgsError(str(exc)) from None
    return cfg


def cmd_learn(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise LearnArgsError(f"--out {args.out}: a file is there; --out names a run "
                             "directory (new, or with --resume the run's)")
    if args.resume:
        extra = sorted(set(getattr(args, "given", set())) - {"resume", *RESUME_FLAGS})
        if extra:
            flags = ", ".join("--" + e.replace("_", "-") for e in extra)
            raise LearnArgsError(f"--resume continues the run in {args.out} with its own "
                                 f"config.json; {flags} cannot be given with it (only --steps "
                                 "and --no-progress can)")
        cfg = read_config(out)
        if args.steps is not None:
            cfg = LearnConfig.from_dict({**cfg.to_dict(), "steps": args.steps})
    else:
        cfg = config_of(args)
        done = out / "summary.json"
        if (done.is_file() and (out / "config.json").is_file()
                and read_config(out).to_dict() == cfg.to_dict()):  # idempotent (demo.sh)
            _out(f"run {out} is already complete with this configuration "
                 "(summary.json); nothing to do")
            return EXIT_OK
    env_cfg = EnvConfig.from_dict(cfg.env)
    spec, sup = load_run(env_cfg)
    gate = Gate(sup, len(spec.actions)) if cfg.supervised else Gate.ungated(len(spec.actions))
    env = make_env(env_cfg, spec, sup, cfg.supervised)
    bar: Any = progress_bar(args, cfg.steps, f"{cfg.task}/{cfg.method}")
    progress = None
    replaying = None
    if bar is not None:

        def replaying(i: int, n: int) -> None:
            if i == 1:
                bar.set_description(f"replaying {n} logged activations")
            bar.update(1)
            if i == n:
                bar.set_description(f"{cfg.task}/{cfg.method}")

        def progress(t: int, st: dict[str, float]) -> None:
            if bar.n < t - 1:  # a resumed run without a replay shown: catch up
                bar.update(t - 1 - bar.n)
            bar.update(1)
            if t % 10 == 0:
                bar.set_postfix(reward=f"{st['reward']:.3f}", tau=f"{st['tau']:.3f}",
                                falls=int(st["falls"]), refresh=False)
    try:
        summary = run_trial(out, cfg, gate, env, task=run_task(cfg), feature=run_feature(cfg),
                            resume=args.resume, progress=progress, replaying=replaying,
                            notify=_note)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    if summary.get("resumed") == "complete":
        _out(f"run {out} is complete: {summary['steps']} of {cfg.steps} activations; "
             "nothing to do (give a larger --steps to extend it)")
        return EXIT_OK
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
