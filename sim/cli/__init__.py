"""The robot's ``deds`` commands: ``learn``, ``plot``, ``gait``, ``replay``, ``audit``,
``enumerate``, ``learn-speed``.

They reach ``deds`` through the ``deds.commands`` entry-point group (see pyproject.toml):
each ``add_*`` function adds one subcommand. Parsers only need argparse; a handler imports
the physics, gymnasium, matplotlib or tqdm when it runs, after checking that the ``sim``
extra is installed (one line and exit 2 when it is not).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable
from typing import Any

from sim.env_kinds import ENV_KINDS
from supervisor.cli.argtypes import nonnegative_int as _nonnegative_int
from supervisor.cli.argtypes import number as _number
from supervisor.cli.argtypes import positive as _positive
from supervisor.cli.argtypes import positive_int as _positive_int
from supervisor.cli.argtypes import unit as _unit
from supervisor.errors import MissingDependencyError

Handler = Callable[[argparse.Namespace], int]

#: what each command imports from the ``sim`` extra
_NEEDS: dict[str, tuple[str, ...]] = {
    "learn": ("pybullet", "gymnasium"),
    "plot": ("matplotlib",),
    "gait": (),
    "replay": ("pybullet", "gymnasium", "PIL"),
    "audit": ("pybullet", "gymnasium"),
    "enumerate": ("pybullet", "gymnasium"),
    "learn-speed": (),
}
_PACKAGE = {"PIL": "pillow"}
_ACTION_SETS = ("paper", "gait", "walk", "straight", "restricted", "shift-reset", "crawl")
#: sim.controllers.SHIFT_FROM, without importing it (a test keeps the two equal)
_SHIFT_FROM = ("body", "stance")
_FEATURES = ("none", "moved", "feet", "feet+moved")


def stride_pair(text: str) -> tuple[float, float]:
    """``--stride``: two comma-separated offsets >= 0 (m), front and rear, e.g. ``0.04,0.08``."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers FRONT,REAR (m)")
    front, rear = (_number(x.strip()) for x in parts)
    if front < 0 or rear < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the offsets must be >= 0 (m)")
    return front, rear


#: ``deds learn --stride none`` / ``--shift-margin none``: the paper's objectives, not the
#: task's default goals
NO_GOAL = "none"


def stride_or_none(text: str) -> tuple[float, float] | str:
    """``deds learn --stride``: FRONT,REAR (m), or ``none`` for the paper's posture goal."""
    return NO_GOAL if text.strip().lower() == NO_GOAL else stride_pair(text)


def margin_or_none(text: str) -> float | str:
    """``deds learn --shift-margin`` / ``--lift-margin``: a margin (m) > 0, or ``none`` (the
    centroid / off)."""
    return NO_GOAL if text.strip().lower() == NO_GOAL else _positive(text)


def goal_of(value: Any) -> Any:
    """A parsed ``--stride`` / ``--shift-margin``, with ``none`` as None (no goal)."""
    return None if value == NO_GOAL else value


def _importable(module: str) -> bool:
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def require_extra(command: str, modules: tuple[str, ...]) -> None:
    """Raise :class:`MissingDependencyError` (exit 2) naming the missing packages and the extra."""
    missing = [_PACKAGE.get(m, m) for m in modules if not _importable(m)]
    if missing:
        raise MissingDependencyError(
            f"deds {command} needs the 'sim' extra (missing: {', '.join(missing)}); "
            "install it with: pip install 'deds-supervisor[sim]'")


def _lazy(command: str, target: str, extra: tuple[str, ...] | None = None) -> Handler:
    """A handler that checks the extra, then imports ``module:function`` and runs it."""
    def run(args: argparse.Namespace) -> int:
        needs = _NEEDS[command] if extra is None else extra
        if command == "learn" and getattr(args, "env", None) == "abstract":
            needs = ()
        if command in ("learn", "audit") and not getattr(args, "no_progress", True):
            needs = (*needs, "tqdm")
        require_extra(command, needs)
        module, _, func = target.partition(":")
        handler: Handler = getattr(importlib.import_module(module), func)
        return handler(args)
    return run


def progress_bar(args: argparse.Namespace, total: int, desc: str) -> Any:
    """A tqdm bar on stderr, or None with ``--no-progress`` or when stderr is not a terminal."""
    if getattr(args, "no_progress", False) or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="act", desc=desc, dynamic_ncols=True)


class _Given(argparse._StoreAction):
    """Stores the value and records that the option was given (``args.given``)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        namespace.given = {*getattr(namespace, "given", set()), self.dest}
        super().__call__(parser, namespace, values, option_string)


class _GivenTrue(argparse._StoreTrueAction):
    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        namespace.given = {*getattr(namespace, "given", set()), self.dest}
        super().__call__(parser, namespace, values, option_string)


class _GivenAppend(argparse._AppendAction):
    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        namespace.given = {*getattr(namespace, "given", set()), self.dest}
        super().__call__(parser, namespace, values, option_string)


#: what ``deds learn --resume`` takes besides ``--out``: everything else is the run's config
RESUME_FLAGS = ("steps", "no_progress")


class _Defaults(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default where it has a value (not for flags and unset options)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default in (None, False) or action.help is None:
            return action.help
        return super()._get_help_string(action)


RUN_HELP = "a run directory written by 'deds learn --out' (config.json, log.jsonl, checkpoint.npz)"


def add_learn(sub: Any) -> None:
    p = sub.add_parser(
        "learn", help="supervised Q-learning of a gait on the quadruped",
        formatter_class=_Defaults,
        description="One learning trial on the quadruped (PyBullet by default), gated by "
                    "the supervisor compiled from the spec. With --resume, only --steps (to "
                    "extend the run) and --no-progress may be given besides --out: the rest "
                    "is the run's config.json.")
    p.add_argument("--task", action=_Given, choices=("turn", "walk"),
                   help="what to learn (required)")
    p.add_argument("--steps", action=_Given, type=_positive_int,
                   help="activations in the trial (default: --explore-until + 5000)")
    p.add_argument("--explore-until", action=_Given, type=_nonnegative_int,
                   help="switch exploration off at this step (default: 20000 turn, 40000 walk)")
    p.add_argument("--method", action=_Given, choices=("q", "dyna", "random"), default="q",
                   help="q: plain Q-learning (the paper's learner); dyna: + value iteration "
                        "on the learned model; random: uniform allowed actions (baseline)")
    p.add_argument("--no-supervisor", action=_GivenTrue,
                   help="ablation: every action allowed; reset after a fall")
    p.add_argument("--no-lift-guard", action=_GivenTrue,
                   help="ablation: the swing controllers lift a foot even when the other "
                        "feet cannot carry the robot (sim.activation.MotionOptions)")
    p.add_argument("--swing-speed", action=_Given, type=_positive, metavar="M/S",
                   help="planar speed of a swinging foot (ControlParams.foot_speed, 0.9 when "
                        "not given); 0.3: quasi-static swings, under which PyBullet's stance "
                        "feet do not slip")
    p.add_argument("--servo-gain", action=_Given, type=_unit, metavar="GAIN",
                   help="stiffness of the joint servos (PhysicsParams.position_gain, 0.15 "
                        "when not given; PyBullet only); 0.3: the stiff servos of earlier "
                        "revisions, which drag the stance feet on fast swings")
    p.add_argument("--hold-yaw", action=_GivenTrue,
                   help="servo the body's measured yaw in activations that do not turn it "
                        "(MotionOptions.yaw_servo_gain = sim.activation.HOLD_YAW_GAIN), "
                        "so it does not rock on PyBullet's compliant stance")
    p.add_argument("--stride", action=_Given, type=stride_or_none, metavar="FRONT,REAR",
                   help="controller goals (sim.controllers.Goals): a single leg's posture "
                        "controller places its foot this far (m) forward of its neutral "
                        "place, front and rear legs, and its predicate means the foot is "
                        "there; 'none': the neutral place; giving it drops the default "
                        "--follow (default: none; docs/results.md, 'A crawl of the predicate "
                        "state')")
    p.add_argument("--follow", action=_Given, type=margin_or_none, metavar="L",
                   help="controller goals, instead of --stride: a single leg's posture "
                        "controller places its foot relative to the foot placed before it "
                        "in the crawl (legs 3, 0, 2, 1), at their offset in the neutral "
                        "stance, leg 3 this far (m) further forward, so the feet fix every "
                        "foothold; its predicate means the two feet stand at that offset; "
                        "'none': off; giving it drops the default --stride (default: 0.06 "
                        "walk, none turn; docs/results.md, 'Footholds that follow')")
    p.add_argument("--shift-margin", action=_Given, type=margin_or_none, metavar="M",
                   help="controller goals: a body shift onto three legs converges once the "
                        "COM is inside them with this margin (m); 'none': at their "
                        "centroid, the paper's objective (default: 0.02 walk, none turn)")
    p.add_argument("--shift-from", action=_Given, choices=_SHIFT_FROM,
                   help="controller goals: where a shift with a margin stops, the first "
                        "point that far inside on the way from the body ('body') or from "
                        "the centre of the four feet ('stance', a goal the feet alone fix) "
                        "towards the triangle's centroid (default: stance walk)")
    p.add_argument("--lift-margin", action=_Given, type=margin_or_none, metavar="M",
                   help="predicates (sim.predicates.Thresholds.contact_margin_lift): a "
                        "three-leg stance that an activation drives stays true at its end "
                        "only with this margin (m), the one at which its free leg's swing "
                        "may start, so a stable stance always lets its free leg be lifted; "
                        "'none': off (default: 0.016 walk, none turn)")
    p.add_argument("--stride-tol", action=_Given, type=_positive, metavar="M",
                   help="predicates (sim.predicates.Thresholds.stride_tol): with stride "
                        "or follow goals, a single leg's posture predicate becomes true once "
                        "its foot stands within this distance (m) of its foothold, and holds up to "
                        "1.5 times it; at least the swing's 0.005, below which a foot is not "
                        "lifted (default: 0.01)")
    p.add_argument("--shift-guard", action=_Given, choices=("on", "off"),
                   help="a body shift onto a stance starts only where the same shift, run "
                        "first on the model, brings the COM its goal's margin inside the "
                        "stance, so it makes the stance or does not move, instead of "
                        "stopping short at a foot's reach limit (MotionOptions.shift_guard; "
                        "needs --shift-from stance; default: off)")
    p.add_argument("--seed", action=_Given, type=_nonnegative_int, default=0,
                   help="seeds the learner's exploration and the environment")
    p.add_argument("--out", required=True, help="run directory to write (e.g. runs/NAME)")
    p.add_argument("--resume", action=_GivenTrue, help="continue a killed run in --out")
    p.add_argument("--spec", action=_Given,
                   help="control-basis spec of the robot: a file, or a shipped spec's name "
                        "(quadruped: the full basis, specs/quadruped.toml; quadruped_crawl: "
                        "the walking basis, specs/quadruped_crawl.toml; quadruped_walk: the "
                        "walking basis with reach predicates, specs/quadruped_walk.toml; "
                        "quadruped_limit: with limit predicates, specs/quadruped_limit.toml; "
                        "quadruped_follow: the walking basis whose footholds follow, "
                        "specs/quadruped_follow.toml). Default: quadruped_follow for walk, "
                        "quadruped for turn")
    p.add_argument("--env", action=_Given, choices=ENV_KINDS, default="pybullet",
                   help="pybullet (physics), kinematic (ideal robot) or abstract (no robot)")
    p.add_argument("--alpha", action=_Given, type=_unit, default=0.1, help="learning rate")
    p.add_argument("--gamma", action=_Given, type=_unit, default=0.9, help="discount factor")
    p.add_argument("--sweeps", action=_Given, type=_positive_int, default=3,
                   help="dyna: value-iteration sweeps per real step")
    p.add_argument("--tau0", action=_Given, type=_positive, default=1.0,
                   help="Boltzmann temperature at the start of exploration")
    p.add_argument("--tau-min", action=_Given, type=_positive, default=0.05,
                   help="temperature reached at --explore-until")
    p.add_argument("--q0", action=_Given, type=_number,
                   help="initial Q-value of every (state, action) pair: > 0 is optimistic, "
                        "so untried actions get explored; 0: textbook (default: 20 walk, "
                        "2 turn)")
    p.add_argument("--memory", action=_Given, choices=("none", "state", "action"),
                   default="none",
                   help="a one-step memory in the learner's state, so a gait may pass one "
                        "predicate state twice per cycle with different actions: 'state' "
                        "(the previous DEDS state) or 'action' (the previous action); "
                        "'none' (the paper): the DEDS state alone")
    p.add_argument("--actions", action=_Given, choices=_ACTION_SETS, default="paper",
                   help="the learner's actions: 'paper' (all the spec's) or a subset of the "
                        "quadruped's (sim.action_sets; the supervisor is compiled for it): "
                        "'gait' = the kinds of action the hand walking gait uses")
    p.add_argument("--weight", action=_GivenAppend, metavar="NAME=VALUE",
                   help="override a task weight (sim.tasks.TaskWeights), e.g. "
                        "walk_rotation=3; repeatable. Walk's defaults reward the stance's "
                        "progress (walk_forward=0, walk_stance=100; sim.tasks.TASK_DEFAULTS)")
    p.add_argument("--feature", action=_Given, choices=_FEATURES, default="none",
                   help="what else the learner's state holds, read after each activation: "
                        "'moved' (whether the body moved), 'feet' (each foot's fore-aft band "
                        "relative to the body, sim.observations.FOOT_BANDS), 'feet+moved'; 'none': "
                        "nothing")
    p.add_argument("--checkpoint-every", action=_Given, type=_positive_int, default=500,
                   help="write checkpoint.npz every N activations")
    p.add_argument("--snapshot-every", action=_Given, type=_positive_int, default=100,
                   help="record the greedy policy every N activations (for learning speed)")
    p.add_argument("--eval-every", action=_Given, type=_nonnegative_int, default=0,
                   help="score the run by execution: every N activations fork the simulator, "
                        "execute the greedy policy for --eval-steps activations, restore "
                        "(evals.jsonl; the trial itself is unchanged); 0: never")
    p.add_argument("--eval-steps", action=_Given, type=_positive_int, default=100,
                   help="activations each evaluation executes")
    p.add_argument("--world-seed", type=int, default=1234, help=argparse.SUPPRESS)
    p.add_argument("--throttle", type=float, default=0.0, help=argparse.SUPPRESS)
    p.add_argument("--no-progress", action=_GivenTrue,
                   help="no progress bar (there is none when stderr is not a terminal); "
                        "may be given with --resume")
    p.set_defaults(func=_lazy("learn", "sim.cli.learn:cmd_learn"))


def add_plot(sub: Any) -> None:
    p = sub.add_parser("plot", help="the paper's Fig. 4 / Fig. 5 for a run (PNG + SVG)")
    p.add_argument("run", help=RUN_HELP)
    p.add_argument("--window", type=_positive_int, help="moving-average window (steps)")
    p.set_defaults(func=_lazy("plot", "sim.cli.report:cmd_plot"))


def add_gait(sub: Any) -> None:
    p = sub.add_parser("gait", help="the learned greedy policy as a finite-state controller",
                       formatter_class=_Defaults)
    p.add_argument("run", help=RUN_HELP)
    p.add_argument("-o", "--output", help="DOT file (default: stdout)")
    p.add_argument("--render", choices=("svg", "png", "pdf"), help="render with Graphviz")
    p.add_argument("--min-prob", type=_unit, default=0.05,
                   help="drop outcomes observed with lower probability")
    p.add_argument("--limit", type=_positive_int, default=10, help="cycles to list")
    p.add_argument("--max-states", type=_positive_int, default=40,
                   help="draw only the start and the listed cycles beyond this many states")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_lazy("gait", "sim.cli.report:cmd_gait"))


def add_replay(sub: Any) -> None:
    p = sub.add_parser("replay", help="render the learned gait as an animated GIF",
                       formatter_class=_Defaults)
    p.add_argument("run", help=RUN_HELP)
    p.add_argument("--gif", required=True, help="GIF file to write")
    p.add_argument("--steps", type=_positive_int, default=24, help="greedy activations")
    p.add_argument("--every", type=_positive_int, default=6, help="a frame every N ticks")
    p.set_defaults(func=_lazy("replay", "sim.cli.report:cmd_replay"))


def add_audit(sub: Any) -> None:
    p = sub.add_parser("audit", help="random supervised activations vs the supervisor's model",
                       formatter_class=_Defaults)
    p.add_argument("spec", help="the quadruped's control-basis spec (e.g. specs/quadruped.toml)")
    p.add_argument("--steps", type=_positive_int, default=300, help="activations")
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="seeds the action choice")
    p.add_argument("--stick", type=_number, default=0.0,
                   help="repeat the previous action with this probability (in [0, 1)) while "
                        "it is allowed (a converging learner's habit; 0: uniform)")
    _robot_options(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal)")
    p.set_defaults(func=_lazy("audit", "sim.cli.report:cmd_audit"))


def add_enumerate(sub: Any) -> None:
    p = sub.add_parser(
        "enumerate", formatter_class=_Defaults,
        help="every configuration the ideal robot reaches under the supervisor, and whether "
             "each (state, action) has one outcome (an exact, Markov abstraction)")
    p.add_argument("spec", help="the quadruped's control-basis spec (e.g. "
                                "specs/quadruped_follow.toml)")
    _robot_options(p)
    p.add_argument("--task", choices=("walk", "turn"), default="walk",
                   help="the reward whose values are compared per (state, action): "
                        "deds learn --task's, with its default weights")
    p.add_argument("--limit", type=_positive_int, default=20_000,
                   help="configurations searched before giving up (the check then fails)")
    p.add_argument("--decimals", type=_positive_int, default=6,
                   help="configurations are told apart to this many digits of a metre")
    p.add_argument("--show", type=_nonnegative_int, default=10,
                   help="list this many (state, action) pairs with several outcomes")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_lazy("enumerate", "sim.cli.report:cmd_enumerate"))


def _robot_options(p: argparse.ArgumentParser) -> None:
    """The controller goals, predicates and motion options of ``audit`` and ``enumerate``."""
    p.add_argument("--stride", type=stride_or_none, default=None, metavar="FRONT,REAR",
                   help="controller goals, as deds learn --stride (default: none, the "
                        "paper's neutral place)")
    p.add_argument("--follow", type=margin_or_none, default=None, metavar="L",
                   help="controller goals, as deds learn --follow (default: none)")
    p.add_argument("--shift-margin", type=margin_or_none, default=None, metavar="M",
                   help="controller goals, as deds learn --shift-margin (default: none, "
                        "the centroid)")
    p.add_argument("--shift-from", choices=_SHIFT_FROM, default="body",
                   help="controller goals, as deds learn --shift-from")
    p.add_argument("--lift-margin", type=margin_or_none, default=None, metavar="M",
                   help="predicates, as deds learn --lift-margin (default: none, off)")
    p.add_argument("--stride-tol", type=_positive, default=None, metavar="M",
                   help="predicates, as deds learn --stride-tol (default: 0.01)")
    p.add_argument("--shift-guard", action="store_true",
                   help="motion, as deds learn --shift-guard on (needs --shift-from stance)")


def add_learn_speed(sub: Any) -> None:
    p = sub.add_parser("learn-speed",
                       help="model estimate: activations until the greedy policy reaches 90%% "
                            "of its final return, scored on the runs' pooled learned model",
                       formatter_class=_Defaults)
    p.add_argument("runs", nargs="+", help="run directories written by 'deds learn --out'")
    p.add_argument("--horizon", type=_positive_int, default=200,
                   help="activations each snapshot policy is scored over")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_lazy("learn-speed", "sim.cli.report:cmd_learn_speed"))
