"""``deds plot | gait | replay | audit | learn-speed``: what a run (or the robot) shows."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from sim.cli import goal_of, progress_bar
from sim.errors import ReportArgsError
from sim.reports import gait_report, greedy_actions, plot_run
from sim.runs import env_config, resolve_spec, robot_env
from sim.spec import check_robot_spec
from supervisor import compile_spec, load_spec
from supervisor.fileio import atomic_write_text, refuse_overwriting_inputs

if TYPE_CHECKING:
    from sim.control_params import ControlParams
    from sim.controllers import Goals
    from sim.predicates import Thresholds
    from supervisor.ir import Spec

EXIT_OK, EXIT_FAIL = 0, 1



def _out(text: str) -> None:
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


def cmd_plot(args: argparse.Namespace) -> int:
    for p in plot_run(args.run, args.window):
        _out(str(p))
    return EXIT_OK


def _run_files(run: str) -> list[Path]:
    d = Path(run)
    return [p for p in d.iterdir() if p.is_file()] if d.is_dir() else []


def cmd_gait(args: argparse.Namespace) -> int:
    refuse_overwriting_inputs(args.output, *_run_files(args.run))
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


def cmd_replay(args: argparse.Namespace) -> int:
    from sim.gif import render_gif

    refuse_overwriting_inputs(args.gif, *_run_files(args.run), flag="--gif")
    cfg, spec, actions = greedy_actions(args.run, args.steps)
    renv = robot_env(env_config(cfg), spec)
    try:
        res = render_gif(actions, args.gif, env=renv, seed=cfg.seed, every=args.every)
    finally:
        renv.close()
    _out(f"{args.gif}: {res.frames} frames of {len(actions)} greedy activations")
    return EXIT_OK


def _robot_spec(args: argparse.Namespace, command: str) -> Spec:
    """The spec ``args.spec``, checked to be one the robot can run."""
    spec = load_spec(resolve_spec(args.spec))
    try:
        check_robot_spec(spec)
    except ValueError as exc:
        raise ReportArgsError(
            f"{args.spec}: the robot cannot {command} this spec: {exc}. It runs specs "
            "whose predicates and actions are bound to the quadruped's control basis "
            "(contact and posture controllers on legs 0-3, body x, y and phi), as "
            "specs/quadruped.toml is") from None
    return spec


def _robot_settings(
        args: argparse.Namespace) -> tuple[Goals | None, Thresholds | None, ControlParams | None]:
    """The controller goals, predicate thresholds and motion options (each None: the
    defaults) that ``audit``'s and ``enumerate``'s robot flags ask for."""
    goals: Goals | None = None
    stride, margin = goal_of(args.stride), goal_of(args.shift_margin)
    follow = goal_of(args.follow)
    if (stride is not None or margin is not None or args.shift_from != "body"
            or follow is not None):
        from sim.controllers import Goals

        try:
            goals = Goals(stride=stride, shift_margin=margin, shift_from=args.shift_from,
                          follow=follow)
        except ValueError as exc:
            raise ReportArgsError(str(exc)) from None
    thresholds: Thresholds | None = None
    lift = goal_of(args.lift_margin)
    if lift is not None or args.stride_tol is not None:
        from sim.predicates import Thresholds

        if args.stride_tol is not None and (
                goals is None or (goals.stride is None and goals.follow is None)):
            raise ReportArgsError(f"--stride-tol {args.stride_tol} needs stride or follow "
                                  "goals (--stride FRONT,REAR or --follow L): it is their "
                                  "predicates' tolerance")
        th: dict[str, float] = {}
        if lift is not None:
            th["contact_margin_lift"] = lift
        if args.stride_tol is not None:
            th["stride_tol"] = args.stride_tol
        try:
            thresholds = Thresholds(**th)
        except ValueError as exc:
            raise ReportArgsError(str(exc)) from None
    control: ControlParams | None = None
    if args.shift_guard:
        if goals is None or goals.shift_from != "stance":
            raise ReportArgsError("--shift-guard needs shifts to goals that the feet fix "
                                  f"(--shift-from stance), not --shift-from {args.shift_from}")
        from sim.control_params import ControlParams, MotionOptions

        control = ControlParams(options=MotionOptions(shift_guard=True))
    return goals, thresholds, control


def cmd_audit(args: argparse.Namespace) -> int:
    from sim.audit import run_audit

    if not 0.0 <= args.stick < 1.0:
        raise ReportArgsError(f"--stick must be in [0, 1), not {args.stick}")
    spec = _robot_spec(args, "audit")
    goals, thresholds, control = _robot_settings(args)
    sup = compile_spec(spec)
    bar = progress_bar(args, args.steps, f"audit {spec.name}")
    try:
        rep = run_audit(spec, sup, args.steps, args.seed, stick=args.stick, goals=goals,
                        thresholds=thresholds, control=control,
                        progress=None if bar is None else lambda i, n: bar.update(1))
    finally:
        if bar is not None:
            bar.close()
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


def cmd_enumerate(args: argparse.Namespace) -> int:
    from sim.env import QuadrupedDedsEnv
    from sim.reachable import enumerate_reachable
    from sim.tasks import task, task_weights
    from supervisor.learning.tasks import measures

    spec = _robot_spec(args, "enumerate")
    goals, thresholds, control = _robot_settings(args)
    sup = compile_spec(spec)
    env = QuadrupedDedsEnv(spec, goals=goals, thresholds=thresholds, control=control,
                           task=args.task, backend="kinematic")
    learner = task(args.task, task_weights(args.task).to_dict())
    try:
        r = enumerate_reachable(env, sup, limit=args.limit, decimals=args.decimals,
                                reward=lambda info: learner.reward(measures(info)))
    finally:
        env.close()

    def names(s: int) -> str:
        return "{" + ", ".join(env.true_names(s)) + "}"

    if args.json:
        _out(json.dumps({"spec": spec.name, **r.to_dict(names, env.action_name)},
                        ensure_ascii=False, indent=2))
    else:
        verdict = ("deterministic: each (state, action) has one successor state"
                   if r.deterministic else
                   f"not complete: more than {r.limit} configurations" if not r.complete else
                   f"not deterministic: {len(r.nondeterministic)} (state, action) pairs "
                   "have several successor states")
        _out(f"enumerate {spec.name} (ideal robot): {r.configurations} configurations"
             f"{'' if r.complete else ' (limit reached)'}, {len(r.states)} states, "
             f"{len(r.transitions)} (state, action) pairs, {r.activations} activations; "
             f"falls {r.falls}, outside the supervisor {r.unsupervised}, "
             f"at a limit {r.at_limit}")
        _out(f"  {verdict}")
        _out(f"  {len(r.transitions) - len(r.reward_varies)} of {len(r.transitions)} pairs "
             f"have one reward ({args.task})")
        for t in r.nondeterministic[:args.show]:
            _out(f"  {names(t.state)} --{env.action_name(t.action)}--> "
                 f"{' or '.join(names(x) for x in t.successors)}")
    ok = r.deterministic and r.falls == 0 and r.unsupervised == 0
    return EXIT_OK if ok else EXIT_FAIL


def cmd_learn_speed(args: argparse.Namespace) -> int:
    from supervisor.learning.model_score import learning_speed

    res = learning_speed(list(args.runs), horizon=args.horizon)
    if args.json:
        _out(json.dumps([r.to_dict() for r in res], indent=2))
        return EXIT_OK
    _out("model estimate on the runs' pooled learned model (scored by execution: "
         "deds sweep-report)")
    for r in res:
        _out(f"{r.run}: method {r.method} seed {r.seed} final score {r.final:.4f} "
             f"reward/step, activations to 90% of own final {r.activations_to_90}, "
             f"of the best final {r.activations_to_90_of_best}")
    return EXIT_OK
