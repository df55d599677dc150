"""Walking trials on a restricted action set, where a stalled walking run is stuck, and
whether the learner keeps a demonstrated gait.

``run``: a supervised walking trial (the library's ``run_trial``, as ``deds learn --task
walk``; ``--backend kinematic`` on the ideal rigid robot) on the paper's spec, on a
*shift-reset* set (``keeps_shift_reset``: no Φ1 foot placements), or on a *restricted*
set - the primitives plus the composites ``Φ2[φ|0123] ◁ Φ1[…]`` (rotation subordinate
to a contact controller), the actions the hand-written gaits use: 64 of 482 actions, 24
allowed per state (median; 15..33) instead of 81 (35..127). The supervisor is compiled
for the action set it gates.

``trap``: replays a run's log to the start of its final stretch without motion (or to
``--at T``), prints the robot's configuration there (feet in the body frame, stance
margins), and tries every allowed action from that configuration
(``QuadrupedDedsEnv.save_state`` / ``restore_state``): which of them move the robot, and
what each costs in reward.

    python -m benchmarks.experiments.walk_trials run --out out/walk/r-dyna-state-s0 \
        --actions restricted --method dyna --memory state
    python -m benchmarks.experiments.walk_trials trap out/walk/r-dyna-state-s0
    python -m benchmarks.experiments.walk_trials demo --memory state  # the hand gait, shown

``feet``: where a run's feet stood over its trial. It replays the run's log on its robot
and prints, every ``--every`` activations up to ``--until``, each foot's forward position in
the body frame and the fraction of the activations since the last line that stopped at a
reach limit (a trial stuck with a foot left behind shows both).

    python -m benchmarks.experiments.walk_trials feet sweeps/paper-walk-body/seed-200

``lift``: does a stance that holds let its free leg be lifted? Uniform supervised
exploration; every single-leg placement that starts with its leg's triangle stable is
binned by that triangle's margin at the start (refused: the foot did not reach its posture
goal), and every swing is measured for how far its triangle's margin fell while the foot
was in the air and from start to end. ``--guard M`` sets the swing's start margin
(``ControlParams.support_margin``), ``--lift-margin M`` the stances' (``EnvConfig``).

    python -m benchmarks.experiments.walk_trials lift --spec specs/quadruped_crawl.toml \
        --stride 0.02,0.04 --shift-margin 0.02 --shift-from stance --backend kinematic

``cycle``: what a hand-written cycle of actions does per cycle (forward, lateral, rotation)
- whether an action set can walk at all.

``demo``: is the hand gait a stable point of the learner at all? The learner is seeded
with demonstrated cycles of ``sim.gaits.WALK_GAIT``, then acts greedily (still learning).

``policy``: is a learned gait a controller over the DEDS state alone? The most frequent
action in each DEDS state of a run's greedy phase (whatever else its learner state held) is
a policy of the predicate state; ``--write FILE`` saves it as JSON (state → action name),
``--fsc FILE`` executes a saved one. It is executed on the paper's spec from a reset, with
the default motion (``--servo-gain``, ``--backend kinematic`` to vary it); a state the
policy does not know, or whose action the supervisor does not allow there, gets a seeded
uniform choice among the allowed actions (counted).

    python -m benchmarks.experiments.walk_trials policy sweeps/best-walk/seed-2 --write P.json
    python -m benchmarks.experiments.walk_trials policy \
        --fsc docs/results/walk-predicate-policy.json

``noops``: the fraction of a run's activations that changed nothing (the same DEDS state,
the body moved < 0.1 mm and turned < 1 mrad), while exploring and in the greedy phase.

``coverage``: how much of the supervised DEDS a run's exploration tried - the states it
visited and the (state, action) pairs it took, of those the supervisor allows - and, with
``--fsc FILE``, how often it visited each state of a policy and took the policy's action
there (whether the exploration ever tried the gait).

    python -m benchmarks.experiments.walk_trials coverage sweeps/full-basis-walk/seed-* \
        --fsc docs/results/walk-predicate-policy.json

``search``: does an action set contain a walking gait at all? A beam search over
activations from a reset (``save_state`` / ``restore_state``): the ``--width`` best
configurations by forward displacement (rotation punished by ``--rotation-weight`` per rad)
are expanded by every allowed action, ``--depth`` times; it prints the best displacement
per depth and the best sequence. With ``--memoryless`` each configuration carries a policy
of the predicate state alone: a state it has been in before must repeat that state's action,
so what it finds is a gait the paper's learner can represent (one action per DEDS state);
it prints the policy too.

    python -m benchmarks.experiments.walk_trials search --actions shift-reset --depth 32 \
        --width 80 --backend kinematic
    python -m benchmarks.experiments.walk_trials search --actions walk --depth 64 \
        --width 40 --memoryless

``policy-search``: a hill climb over policies of the DEDS state alone, each scored by
executing it from a reset (``--steps`` activations per rollout, one per ``--seeds`` seed,
the second half scored as ``policy`` does; uniform allowed actions where the policy has
none): each sweep tries every other allowed action in the ``--states`` most visited states
and keeps what raises the score. It starts from ``--start FILE`` (``policy --write`` or
``search --memoryless --write``) or from the empty policy, and ``--write`` saves the best.
A local search: it improves a policy that walks, and it says nothing about policies far
from its start.

    python -m benchmarks.experiments.walk_trials policy-search --actions walk \
        --start docs/results/walk-predicate-policy.json --sweeps 1 --states 10

``table``: a markdown row per run directory (``deds learn`` or ``run``): greedy progress
and error per activation (walk: forward, |rotation|; turn: rotation, translation), the
greedy path (net yaw, net displacement: the library's ``runner.body_path``), falls and
unpredicted outcomes - docs/results.md's tables.

    python -m benchmarks.experiments.walk_trials table out/s7/walk-w60-q8-s*
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim.action_sets import ACTION_SETS, action_subset
from sim.cli import stride_pair
from sim.control_params import ControlParams
from sim.controllers import SHIFT_FROM
from sim.env_config import EnvConfig
from sim.runs import control_params, env_config, robot_env, run_task
from sim.spec import default_spec_path
from supervisor import compile_spec, load_spec
from supervisor.ir import Spec


def action_set(spec_path: str, actions: str) -> Spec:
    """The spec at ``spec_path`` with the action set ``actions`` (sim.action_sets)."""
    try:
        return action_subset(load_spec(spec_path), actions)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None


def control_of(env_cfg: Mapping[str, object]) -> ControlParams:
    """The ControlParams a run's ``env`` config asks for (the CLI's reading of it)."""
    return control_params(EnvConfig.from_dict(env_cfg)) or ControlParams()


def cmd_run(args: argparse.Namespace) -> int:
    from sim import QuadrupedDedsEnv
    from sim.features import feature
    from sim.tasks import DEFAULT_WEIGHTS
    from supervisor.learning.config import LearnConfig
    from supervisor.learning.gate import Gate
    from supervisor.learning.runner import run_trial

    spec = action_set(args.spec, args.actions)
    sup = compile_spec(spec)
    allowed = [len(sup.allowed(s)) for s in sup.states]
    print(f"{len(spec.actions)} actions, {len(sup.states)} supervised states, allowed per "
          f"state: median {statistics.median(allowed):g}, {min(allowed)}..{max(allowed)}")
    cfg = LearnConfig(task="walk", steps=args.steps, explore_until=args.explore_until,
                      method=args.method, seed=args.seed, gamma=args.gamma, q0=args.q0,
                      memory=args.memory, feature=args.feature,
                      weights={**DEFAULT_WEIGHTS.to_dict(),
                               **({"walk_rotation": args.rotation_weight}
                                  if args.rotation_weight is not None else {})},
                      env={"kind": args.backend, "spec": args.spec, "actions": args.actions,
                           **({"action_names": [a.name for a in spec.actions]}
                              if args.actions != "paper" else {}),
                           **({"placement_reach": args.placement_reach}
                              if args.placement_reach is not None else {}),
                           **({"viable_margin": args.viable_margin}
                              if args.viable_margin is not None else {})})
    env = QuadrupedDedsEnv(spec, task="walk", backend=args.backend,
                           control=control_of(cfg.env))
    try:
        summary = run_trial(args.out, cfg, Gate(sup, len(spec.actions)), env,
                            task=run_task(cfg), feature=feature(cfg.feature))
    finally:
        env.close()
    g = summary["greedy"]
    print(f"{args.out}: falls {summary['falls']}, unpredicted "
          f"{summary['unpredicted_transitions']}, {summary['activations_per_second']} act/s; "
          f"greedy forward {1000 * g.get('progress', 0.0):.2f} mm/act, |rotation| "
          f"{g.get('error', 0.0):.4f} rad/act")
    return 0


def _run_robot(cfg: Any) -> tuple[Spec, Any]:
    """A run's spec (its action set) and its robot, reset with the run's seed: where a
    replay of its log starts."""
    spec = action_set(cfg.env.get("spec", "specs/quadruped.toml"),
                      cfg.env.get("actions", "paper"))
    env_cfg = EnvConfig.from_dict(cfg.env)
    env = robot_env(env_cfg, spec, backend=env_cfg.kind, task="walk")
    env.reset(seed=cfg.seed)
    return spec, env


def cmd_trap(args: argparse.Namespace) -> int:
    from sim.geometry import stability_margin
    from sim.tasks import reward
    from supervisor.learning.rundir import read_config, read_log
    from supervisor.learning.summary import still_tail
    from supervisor.learning.tasks import measures

    cfg = read_config(args.run)
    rows = read_log(args.run)
    at = args.at
    if at is None:
        at = len(rows) - still_tail(rows, translation=1e-4, rotation=math.inf)
        print(f"the last {len(rows) - at} of {len(rows)} activations did not move the robot")
    spec, env = _run_robot(cfg)
    sup = compile_spec(spec)
    for row in rows[:at]:
        if row["reset"]:
            raise SystemExit("the log has a reset before that step: not replayable here")
        env.step(int(row["a"]))
    if at < len(rows) and env.state != rows[at]["s"]:
        raise SystemExit(f"replay diverged: state {env.state}, log {rows[at]['s']}")
    m = env.measurement
    c, s = math.cos(m.yaw), math.sin(m.yaw)
    print(f"after {at} activations: state {{{', '.join(env.true_names(env.state))}}}")
    for i, f in enumerate(m.feet):
        dx, dy = f[0] - m.body[0], f[1] - m.body[1]
        print(f"  foot {i}: ({1000 * (c * dx + s * dy):+.1f}, {1000 * (-s * dx + c * dy):+.1f})"
              " mm in the body frame")
    for legs in (*itertools.combinations(range(4), 3), (0, 1, 2, 3)):
        v = stability_margin(m.com_xy, m.feet_xy(legs))
        print(f"  stance {''.join(map(str, legs))}: margin {1000 * v:+.1f} mm")
    saved = env.save_state()
    moved = 0
    for a in sup.allowed(env.state):
        env.restore_state(saved)
        _, _, _, _, info = env.step(a)
        ms = measures(info)
        r = reward("walk", ms)
        moves = env.state != saved.state or math.hypot(ms.forward, ms.lateral) > 1e-4
        moved += moves
        print(f"  {spec.actions[a].name:44s} -> {{{', '.join(env.true_names(env.state))}}} "
              f"forward {1000 * ms.forward:+6.1f} mm, reward {r:+.3f}"
              f"{'' if moves else '  (no motion)'}{'  at limit' if info['at_limit'] else ''}")
    env.discard_state(saved)
    env.close()
    print(f"{moved} of {len(sup.allowed(saved.state))} allowed actions move the robot")
    return 0


def cmd_feet(args: argparse.Namespace) -> int:
    """Replay a run and print its feet (forward, body frame) and its activations stopped at a
    limit, every ``--every`` activations."""
    from supervisor.learning.rundir import read_config, read_log

    cfg = read_config(args.run)
    rows = read_log(args.run)
    until = len(rows) if args.until is None else min(args.until, len(rows))
    _, env = _run_robot(cfg)
    print("| activation | DEDS state | foot 0 | foot 1 | foot 2 | foot 3 | at a limit since the "
          "last line |")
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    limited = done = 0

    def line(t: int) -> None:
        m = env.measurement
        c, s = math.cos(m.yaw), math.sin(m.yaw)
        xs = " | ".join(f"{1000 * (c * (f[0] - m.body[0]) + s * (f[1] - m.body[1])):+.0f} mm"
                        for f in m.feet)
        frac = f"{limited / done:.2f}" if done else "–"
        print(f"| {t:,} | {{{', '.join(env.true_names(env.state))}}} | {xs} | {frac} |")

    try:
        for t, row in enumerate(rows[:until]):
            if row["reset"]:
                raise SystemExit(f"the log has a reset at activation {t}: not replayable here")
            if env.state != row["s"]:
                raise SystemExit(f"replay diverged at activation {t}: state {env.state}, log "
                                 f"{row['s']}")
            if t % args.every == 0:
                line(t)
                limited = done = 0
            _, _, _, _, info = env.step(int(row["a"]))
            limited += bool(info["at_limit"])
            done += 1
        line(until)
    finally:
        env.close()
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Seed a learner with ``--cycles`` cycles of the hand-written WALK_GAIT (its updates
    applied as if it had chosen them), then let it act greedily (still learning)."""
    import numpy as np

    from sim import QuadrupedDedsEnv
    from sim.gaits import WALK_GAIT
    from sim.tasks import reward
    from supervisor.learning.agent import LearnerParams, QLearner
    from supervisor.learning.gate import Gate
    from supervisor.learning.memory import deds_state, learner_gate, learner_key, step_key
    from supervisor.learning.tasks import measures

    spec = action_set(args.spec, args.actions)
    sup = compile_spec(spec)
    gate = learner_gate(Gate(sup, len(spec.actions)), args.memory)
    learner = QLearner(gate, LearnerParams(method=args.method, q0=args.q0))
    env = QuadrupedDedsEnv(spec, task="walk")
    env.reset(seed=args.seed)
    key = learner_key(env.state, -1, args.memory)
    fwd: list[float] = []

    def act(a: int) -> None:
        nonlocal key
        _, _, _, _, info = env.step(a)
        ms = measures(info)
        nxt = step_key(args.memory, deds_state(key), a, env.state)
        learner.learn(key, a, reward("walk", ms), nxt, gate.predicted(key, a))
        if args.method == "dyna":
            learner.plan(3)
        key = nxt
        fwd.append(ms.forward)

    for _ in range(args.cycles):
        for name in WALK_GAIT.cycle:
            act(next(v for v in spec.action_variants(name) if gate.is_allowed(key, v)))
    fwd.clear()
    for _ in range(args.greedy):
        act(learner.greedy(key))
    env.close()
    per = np.asarray(fwd) * 1000.0
    blocks = " ".join(f"{per[i:i + 100].mean():.2f}" for i in range(0, len(per), 100))
    print(f"{args.method}, memory {args.memory}, {args.cycles} demonstrated cycles, then "
          f"greedy: forward mm/act per 100 activations: {blocks}")
    return 0


def cmd_cycle(args: argparse.Namespace) -> int:
    """Run a hand-written cycle of actions (names as in ``sim.gaits``) and print what each
    cycle does: can an action set walk at all?"""
    from sim.gaits import Gait, run_gait

    gait = Gait("cycle", prelude=(), cycle=tuple(n.strip() for n in args.actions.split(",")))
    env = _robot(load_spec(args.spec), args.spec, args.backend,
                 placement_reach=args.placement_reach, stride=args.stride,
                 shift_margin=args.shift_margin, shift_from=args.shift_from,
                 lift_margin=args.lift_margin, follow=args.follow)
    rep = run_gait(gait, args.cycles, env=env, seed=args.seed)
    env.close()
    for k, c in enumerate(rep.cycles, start=1):
        print(f"cycle {k}: forward {1000 * c.forward:+7.1f} mm, lateral {1000 * c.lateral:+7.1f} "
              f"mm, rotation {math.degrees(c.rotation):+6.1f} deg, |rotation| per activation "
              f"{c.abs_rotation / max(1, c.activations):.4f} rad")
    print(f"falls {rep.falls}, actions the paper's safety rule forbids {rep.disallowed}")
    return 0


@dataclass(frozen=True)
class Beam:
    """A beam search's best sequence of actions from a reset, and its best per depth."""

    actions: tuple[int, ...]  # the best sequence (indices into the searched spec)
    forward: float  # its forward displacement, m (sum of the activations' body-frame x)
    rotation: float  # its summed |rotation|, rad
    best_per_depth: tuple[float, ...]  # forward displacement of the best at each depth, m
    activations: int  # activations simulated
    #: memoryless search: the best sequence's policy, (DEDS state, action) in first-visit
    #: order; empty otherwise
    policy: tuple[tuple[int, int], ...] = ()


def beam_search(spec: Spec, depth: int, width: int, *, backend: str = "kinematic",
                rotation_weight: float = 0.05, seed: int = 0,
                memoryless: bool = False) -> Beam:
    """The ``width`` best configurations (forward displacement − ``rotation_weight`` ×
    |rotation|), each expanded by every action the supervisor allows, ``depth`` times; one
    configuration is kept per (DEDS state, displacement rounded to 0.1 mm).

    ``memoryless``: a configuration in a DEDS state its sequence has been in before is
    expanded only by the action taken there then, so every sequence found is the path of a
    deterministic policy of the predicate state alone (the paper's learner's policies)."""
    from sim import QuadrupedDedsEnv
    from sim.env import EnvState

    if depth < 1 or width < 1:
        raise ValueError("depth and width must be at least 1")
    sup = compile_spec(spec)
    env = QuadrupedDedsEnv(spec=spec, backend=backend, task="walk")
    env.reset(seed=seed)
    Config = tuple[float, float, tuple[int, ...], dict[int, int], EnvState]
    beam: list[Config] = [(0.0, 0.0, (), {}, env.save_state())]
    best: list[float] = []
    n = 0
    try:
        for _ in range(depth):
            found: list[tuple[float, float, tuple[int, ...], dict[int, int], int,
                              EnvState]] = []
            for fwd, rot, seq, policy, saved in beam:
                env.restore_state(saved)
                s = env.state
                fixed = policy.get(s) if memoryless else None
                for a in sup.allowed(s) if fixed is None else (fixed,):
                    env.restore_state(saved)
                    _, _, terminated, _, info = env.step(int(a))
                    n += 1
                    if terminated or env.falls:
                        continue
                    found.append((fwd + info["translation_body"][0],
                                  rot + abs(info["rotation"]), (*seq, int(a)),
                                  policy if not memoryless or fixed is not None
                                  else {**policy, s: int(a)},
                                  env.state, env.save_state()))
            if not found:
                break
            found.sort(key=lambda c: -(c[0] - rotation_weight * c[1]))
            seen: set[tuple[int, float]] = set()
            beam = []
            for f, r, seq, policy, state, saved in found:
                key = (state, round(f, 4))
                if key not in seen:
                    seen.add(key)
                    beam.append((f, r, seq, policy, saved))
                    if len(beam) == width:
                        break
            best.append(beam[0][0])
    finally:
        env.close()
    f, r, seq, policy, _ = beam[0]
    return Beam(seq, f, r, tuple(best), n, tuple(policy.items()))


def cmd_search(args: argparse.Namespace) -> int:
    if args.write is not None and not args.memoryless:
        raise SystemExit("--write saves the policy of a --memoryless search")
    spec = action_set(args.spec, args.actions)
    res = beam_search(spec, args.depth, args.width, backend=args.backend,
                      rotation_weight=args.rotation_weight, seed=args.seed,
                      memoryless=args.memoryless)
    kind = "memoryless policies" if args.memoryless else "sequences"
    print(f"{spec.name}: {len(spec.actions)} actions, beam width {args.width} over {kind}, "
          f"{res.activations:,} activations simulated ({args.backend})")
    for k, f in enumerate(res.best_per_depth, start=1):
        print(f"depth {k:3d}: best {1000 * f:8.1f} mm forward ({1000 * f / k:6.2f} mm per "
              "activation)")
    print("best sequence: " + " ; ".join(spec.actions[a].name for a in res.actions))
    if args.memoryless:
        print(f"its policy ({len(res.policy)} states, in the order first visited):")
        report_policy(spec, res.policy, args.write)
    return 0


def report_policy(spec: Spec, policy: tuple[tuple[int, int], ...],
                  write: str | None) -> None:
    """Print a policy of (DEDS state, action) pairs a line each; save it to ``write``."""
    for s, a in policy:
        print(f"  {spec.format_state(s)} -> {spec.actions[a].name}")
    if write is not None:
        write_policy({spec.format_state(s): spec.actions[a].name for s, a in policy}, write)
        print(f"wrote {write}")


def write_policy(policy: Mapping[str, str], path: str | Path) -> None:
    """Save a policy (state as text → action name) as JSON, atomically."""
    import json

    tmp = Path(str(path) + ".tmp")
    tmp.write_text(json.dumps(dict(policy), indent=1, ensure_ascii=False) + "\n")
    tmp.replace(path)


def greedy_policy(run: str) -> dict[str, str]:
    """The most frequent action (by name) in each DEDS state (as text) of ``run``'s greedy
    phase: the run's gait as a policy of the predicate state alone."""
    import collections

    from supervisor.learning.rundir import read_config, read_log

    cfg = read_config(run)
    spec = action_set(cfg.env.get("spec", default_spec_path()), cfg.env.get("actions", "paper"))
    counts: dict[int, collections.Counter[int]] = collections.defaultdict(collections.Counter)
    for row in read_log(run)[cfg.explore_until:]:
        counts[int(row["s"])][int(row["a"])] += 1
    return {spec.format_state(s): spec.actions[c.most_common(1)[0][0]].name
            for s, c in sorted(counts.items())}


def policy_table(spec: Spec, policy: Mapping[str, str], where: str) -> dict[int, int]:
    """``policy`` (state as text → action name) as DEDS state → action index of ``spec``;
    ValueError naming the actions ``where`` (the spec's file or name) does not have."""
    index = {a.name: i for i, a in enumerate(spec.actions)}
    unknown = sorted(set(policy.values()) - set(index))
    if unknown:
        raise ValueError(f"actions not in {where}: {', '.join(unknown)}")
    return {spec.parse_state(k): index[v] for k, v in policy.items()}


@dataclass(frozen=True)
class PolicyRun:
    """What a policy of the DEDS state did (means over the second half of the run)."""

    forward: float  # m per activation, in the body frame
    rotation: float  # |rad| per activation
    activations: int
    fallbacks: int  # activations where the policy had no allowed action
    falls: int
    actions: tuple[int, ...]  # every executed action, from the reset
    fsm_dot: str  # the policy as a finite-state controller (DOT), outcomes as observed
    #: the feet's fore-aft offsets (m) from their posture goals in the body frame after an
    #: activation of the second half: the smallest and the largest over the four feet
    foot_range: tuple[float, float] = (0.0, 0.0)


def execute_policy(policy: Mapping[str, str], spec_path: str, *, backend: str = "pybullet",
                   steps: int = 600, seed: int = 0, servo_gain: float | None = None,
                   stride: tuple[float, float] | None = None,
                   shift_margin: float | None = None, shift_from: str | None = None,
                   lift_margin: float | None = None,
                   stride_tol: float | None = None, shift_guard: bool | None = None,
                   epsilon: float = 0.0, follow: float | None = None) -> PolicyRun:
    """Execute ``policy`` (state as text → action name) on the robot from a reset; a state
    it does not know, or whose action is not allowed there, gets a seeded uniform choice,
    and so does every activation with probability ``epsilon`` (a perturbation: does the
    policy find its gait again?). ``stride``, ``follow``, ``shift_margin``, ``shift_from``:
    the goals (:class:`sim.controllers.Goals`); ``lift_margin``: the stances' and
    ``shift_guard`` the shifts' (``EnvConfig``). ``fallbacks`` counts the uniform choices
    of both kinds."""
    import numpy as np

    from supervisor.learning.fsm import build_fsm, fsm_dot, most_likely_cycle
    from supervisor.learning.transitions import TransitionModel

    spec = load_spec(spec_path)
    sup = compile_spec(spec)
    pi = policy_table(spec, policy, spec_path)
    env_cfg = EnvConfig(kind="kinematic" if backend == "kinematic" else "pybullet",
                        spec=spec_path, servo_gain=servo_gain, stride=stride,
                        shift_margin=shift_margin, shift_from=shift_from,
                        lift_margin=lift_margin, stride_tol=stride_tol, shift_guard=shift_guard,
                        follow=follow)
    env = robot_env(env_cfg, spec, backend=backend, task="walk")
    goals = env_cfg.goals()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    fwd: list[float] = []
    rot: list[float] = []
    done: list[int] = []
    offsets: list[tuple[float, ...]] = []
    model = TransitionModel()
    fallback = 0
    try:
        for _ in range(steps):
            s = env.state
            allowed = tuple(sup.allowed(s))
            a = pi.get(s)
            if a is None or a not in allowed or (epsilon > 0.0 and rng.random() < epsilon):
                a = int(allowed[int(rng.integers(len(allowed)))])
                fallback += 1
            _, _, terminated, _, info = env.step(a)
            done.append(a)
            model.observe(s, a, env.state, 0.0)
            fwd.append(info["translation_body"][0])
            rot.append(abs(info["rotation"]))
            offsets.append(_goal_offsets(env, goals))
            if terminated:
                break
    finally:
        falls = env.falls
        env.close()
    half = len(fwd) // 2
    late = [x for row in offsets[half:] for x in row] or [0.0]
    on = {k: v for k, v in pi.items() if model.count(k, v)}
    start = next((k for k in on), spec.parse_state("{p5}"))
    fsm = build_fsm(on, model, start)
    dot = fsm_dot(fsm, {k: spec.format_state(k) for k in fsm.states},
                  {i: spec.actions[i].name for i in set(on.values())},
                  title="walking policy of the predicate state", highlight=most_likely_cycle(fsm))
    return PolicyRun(statistics.fmean(fwd[half:]), statistics.fmean(rot[half:]), len(fwd),
                     fallback, falls, tuple(done), dot, (min(late), max(late)))


def _goal_offsets(env: Any, goals: Any) -> tuple[float, ...]:
    """Each foot's fore-aft offset (m) from its posture goal in the body frame (the stride
    foothold, the foothold its lead foot fixes with follow goals, or its neutral place
    without either)."""
    from sim.predicates import follow_offset, goal_offset

    if goals is not None and goals.follow is not None:
        return tuple(follow_offset(env.measurement, leg, goals.follow_of(leg, env.robot))[0]
                     for leg in range(4))
    return tuple(goal_offset(env.robot, env.measurement, leg,
                             (goals.stride_of(leg) if goals is not None else None) or 0.0)[0]
                 for leg in range(4))


@dataclass(frozen=True)
class PolicySearch:
    """A hill climb's best policy of the DEDS state and how it was found."""

    policy: tuple[tuple[int, int], ...]  # (DEDS state, action), most visited state first
    score: float  # mean over the seeds of forward − rotation_weight × |rotation|, m / act.
    forward: float  # mean over the seeds, m per activation (second half of each rollout)
    rotation: float  # mean over the seeds, |rad| per activation (second half)
    history: tuple[float, ...]  # the score after each accepted change, from the start
    evaluations: int  # rollouts run
    activations: int  # activations simulated


def policy_search(spec_path: str, actions: str = "paper", *, steps: int = 400,
                  seeds: tuple[int, ...] = (0,), sweeps: int = 2, states: int = 24,
                  backend: str = "kinematic", rotation_weight: float = 0.05,
                  start: Mapping[int, int] | None = None) -> PolicySearch:
    """A hill climb over deterministic policies of the DEDS state alone, scored by executing
    them: each rollout runs ``steps`` activations from a reset with seed ``s`` for every
    ``s`` in ``seeds``, taking the policy's action where it has one that is allowed and a
    uniform allowed action (from ``numpy.random.default_rng(s)``) elsewhere, as
    ``execute_policy`` does; the score is the mean over the seeds of the second half's
    forward progress minus ``rotation_weight`` × |rotation| per activation. Each sweep tries,
    in the ``states`` states the current best policy visits most, every other allowed action,
    and keeps a change that raises the score; it stops after ``sweeps`` sweeps or a sweep
    without a change. A local optimum: what it finds bounds from below what a policy of the
    predicate state can walk."""
    import collections

    import numpy as np

    if steps < 2 or sweeps < 0 or states < 1 or not seeds:
        raise ValueError("need steps >= 2, sweeps >= 0, states >= 1 and at least one seed")
    spec = action_set(spec_path, actions)
    sup = compile_spec(spec)
    allowed_of: dict[int, tuple[int, ...]] = {}
    env_cfg = EnvConfig(kind="kinematic" if backend == "kinematic" else "pybullet",
                        spec=spec_path)
    env = robot_env(env_cfg, spec, backend=backend, task="walk")
    n_rollouts = n_acts = 0

    def evaluate(pi: Mapping[int, int]) -> tuple[float, float, float, collections.Counter[int]]:
        nonlocal n_rollouts, n_acts
        visits: collections.Counter[int] = collections.Counter()
        fwds, rots = [], []
        for seed in seeds:
            rng = np.random.default_rng(seed)
            env.reset(seed=seed)
            fwd: list[float] = []
            rot: list[float] = []
            for _ in range(steps):
                st = env.state
                allowed = allowed_of.get(st)
                if allowed is None:
                    allowed = allowed_of[st] = tuple(int(a) for a in sup.allowed(st))
                a = pi.get(st)
                if a is None or a not in allowed:
                    a = int(allowed[int(rng.integers(len(allowed)))])
                visits[st] += 1
                _, _, terminated, _, info = env.step(a)
                fwd.append(info["translation_body"][0])
                rot.append(abs(info["rotation"]))
                if terminated:
                    break
            n_rollouts += 1
            n_acts += len(fwd)
            half = len(fwd) // 2
            fwds.append(statistics.fmean(fwd[half:]))
            rots.append(statistics.fmean(rot[half:]))
        f, r = statistics.fmean(fwds), statistics.fmean(rots)
        return f - rotation_weight * r, f, r, visits

    try:
        pi: dict[int, int] = dict(start or {})
        score, fwd, rot, visits = evaluate(pi)
        history = [score]
        for _ in range(sweeps):
            changed = False
            for st, _count in visits.most_common(states):
                for a in allowed_of[st]:
                    if pi.get(st) == a:
                        continue
                    cand = {**pi, st: a}
                    sc, f, r, v = evaluate(cand)
                    if sc > score + 1e-12:
                        pi, score, fwd, rot = cand, sc, f, r
                        history.append(score)
                        changed = True
                        new_visits = v
                if changed:
                    visits = new_visits
            if not changed:
                break
    finally:
        env.close()
    order = {st: k for k, (st, _c) in enumerate(visits.most_common())}
    ranked = sorted(pi.items(), key=lambda kv: order.get(kv[0], len(order)))
    return PolicySearch(tuple(ranked), score, fwd, rot, tuple(history), n_rollouts, n_acts)


@dataclass(frozen=True)
class RadiusRow:
    """The model of one perturbation level and what its optimal policy does."""

    epsilon: float  # the data: the policy, a uniform allowed action with this probability
    min_count: int  # the model's pairs: those tried at least this often
    states: int  # DEDS states of the model-optimal policy
    agree: int  # of the policy's states, those where the model's optimum picks its action
    forward: float  # m per activation, the model-optimal policy executed from a reset
    rotation: float  # |rad| per activation
    #: the execution's activations as (state, action, next state, forward m, known: the
    #: model's optimum has the state, else a uniform choice)
    trace: tuple[tuple[int, int, int, float, bool], ...] = ()


def walk_reward(weights: Mapping[str, float] | None = None) -> Any:
    """The learner's reward of an activation's ``info``: the walking task with ``weights``
    over ``deds learn --task walk``'s (:func:`sim.tasks.task_weights`)."""
    from sim.tasks import task, task_weights
    from supervisor.learning.tasks import measures

    learner = task("walk", task_weights("walk", weights).to_dict())
    return lambda info: learner.reward(measures(info))


def perturbed_action(state: int, sup: Any, table: Mapping[int, int], eps: float,
                     rng: Any) -> int:
    """``table``'s action in ``state``; a uniform allowed one where it has none or does
    not allow it, and with probability ``eps``."""
    allowed = tuple(sup.allowed(state))
    a = table.get(state)
    if a is None or a not in allowed or (eps > 0.0 and rng.random() < eps):
        a = int(allowed[int(rng.integers(len(allowed)))])
    return a


def perturbed_model(env: Any, sup: Any, table: Mapping[int, int], eps: float, steps: int,
                    seed: int, reward: Any) -> Any:
    """The transition model of ``steps`` activations of ``table`` perturbed with ``eps``
    (:func:`perturbed_action`) from ``env.reset(seed=seed)``, each scored by
    ``reward(info)``; a terminated episode is reset with the same seed."""
    import numpy as np

    from supervisor.learning.transitions import TransitionModel

    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    model = TransitionModel()
    for _ in range(steps):
        s = env.state
        a = perturbed_action(s, sup, table, eps, rng)
        _, _, terminated, _, info = env.step(a)
        model.observe(s, a, env.state, float(reward(info)))
        if terminated:
            env.reset(seed=seed)
    return model


def model_radius(policy: Mapping[str, str], spec_path: str, *, actions: str = "paper",
                 epsilons: tuple[float, ...] = (0.0, 0.1, 0.3, 1.0), steps: int = 4000,
                 eval_steps: int = 600, seed: int = 0, backend: str = "kinematic",
                 stride: tuple[float, float] | None = None, shift_margin: float | None = None,
                 shift_from: str | None = None, lift_margin: float | None = None,
                 stride_tol: float | None = None,
                 shift_guard: bool | None = None, gamma: float = 0.95,
                 min_counts: Sequence[int] = (5,),
                 weights: Mapping[str, float] | None = None,
                 follow: float | None = None) -> list[RadiusRow]:
    """How far from a walking policy's own distribution the predicate model still says walk.

    Per ``epsilon``: ``steps`` activations of ``policy`` from a reset, each replaced by a
    uniform allowed action with probability ``epsilon``; the transition model of those
    activations (counts and walking rewards); value iteration on it (``gamma``, pairs
    tried at least ``min_count`` times, one row per entry of ``min_counts``, all from the
    same data); that policy executed from a reset for ``eval_steps`` activations (second
    half measured). A Markov abstraction gives the same answer at every
    ``epsilon``; the learner's exploration is the large-``epsilon`` end. The model's reward
    is the learner's: the walking task with ``weights`` over ``deds learn --task walk``'s
    (:func:`sim.tasks.task_weights`)."""
    import numpy as np

    from supervisor.learning.model_score import model_optimal_policy

    spec = action_set(spec_path, actions)
    sup = compile_spec(spec)
    pi = policy_table(spec, policy, spec.name)
    reward = walk_reward(weights)
    env_cfg = EnvConfig(kind="kinematic" if backend == "kinematic" else "pybullet",
                        spec=spec_path, stride=stride, shift_margin=shift_margin,
                        shift_from=shift_from, lift_margin=lift_margin, stride_tol=stride_tol,
                        shift_guard=shift_guard, follow=follow)
    env = robot_env(env_cfg, spec, backend=backend, task="walk")

    rows: list[RadiusRow] = []
    try:
        for eps in epsilons:
            model = perturbed_model(env, sup, pi, eps, steps, seed, reward)
            for min_count in min_counts:
                best = model_optimal_policy(model, gamma, min_count)
                rng = np.random.default_rng(seed)
                env.reset(seed=seed)
                fwd: list[float] = []
                rot: list[float] = []
                trace: list[tuple[int, int, int, float, bool]] = []
                for _ in range(eval_steps):
                    s = env.state
                    a = perturbed_action(s, sup, best, 0.0, rng)
                    _, _, terminated, _, info = env.step(a)
                    fwd.append(info["translation_body"][0])
                    rot.append(abs(info["rotation"]))
                    trace.append((s, a, env.state, fwd[-1], best.get(s) == a))
                    if terminated:
                        break
                half = len(fwd) // 2
                rows.append(RadiusRow(eps, min_count, len(best),
                                      sum(best.get(k) == v for k, v in pi.items()),
                                      statistics.fmean(fwd[half:]),
                                      statistics.fmean(rot[half:]), tuple(trace)))
    finally:
        env.close()
    return rows


def cmd_radius(args: argparse.Namespace) -> int:
    """Print :func:`model_radius` as a markdown table."""
    import json

    try:
        policy = {str(k): str(v) for k, v in json.loads(Path(args.fsc).read_text()).items()}
        eps = tuple(float(x) for x in args.epsilons.split(","))
    except (OSError, ValueError, AttributeError) as exc:
        raise SystemExit(f"{args.fsc}: {exc}") from None
    if not all(0.0 <= e <= 1.0 for e in eps):
        raise SystemExit(f"--epsilons must be in [0, 1], not {args.epsilons}")
    try:
        counts = tuple(int(x) for x in args.min_count.split(","))
    except ValueError:
        counts = ()
    if not counts or min(counts) < 1:
        raise SystemExit(f"--min-count must be positive integers (N or N,N,...), "
                         f"not {args.min_count!r}")
    from sim.cli.learn import weights_with
    from sim.errors import LearnArgsError

    try:
        weights = weights_with(args.weight, "walk")
    except LearnArgsError as exc:
        raise SystemExit(str(exc)) from None
    try:
        rows = model_radius(policy, args.spec, actions=args.actions, epsilons=eps,
                            steps=args.steps, eval_steps=args.eval_steps, seed=args.seed,
                            backend=args.backend, stride=args.stride,
                            shift_margin=args.shift_margin, shift_from=args.shift_from,
                            lift_margin=args.lift_margin,
                            stride_tol=args.stride_tol, shift_guard=args.shift_guard,
                            gamma=args.gamma, min_counts=counts,
                            weights=weights, follow=args.follow)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    print(f"| data: the policy, uniform with probability | pairs tried at least | "
          f"model-optimal policy: states | agrees with the policy (of {len(policy)}) | "
          f"its forward (mm/act.) | its \\|rotation\\| (rad/act.) |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r.epsilon:g} | {r.min_count} | {r.states} | {r.agree} | "
              f"{1000 * r.forward:.2f} | {r.rotation:.4f} |")
    if args.trace > 0:
        spec = action_set(args.spec, args.actions)
        for r in rows:
            print(f"\nthe model-optimal policy of epsilon {r.epsilon:g}, pairs tried at least "
                  f"{r.min_count} times, executed from a reset:")
            for i, (s, a, s2, fwd, known) in enumerate(r.trace[:args.trace]):
                print(f"  {i:4d} {spec.format_state(s)}  {spec.actions[a].name}  -> "
                      f"{spec.format_state(s2)}  {1000 * fwd:+.1f} mm"
                      f"{'' if known else '  (uniform: not in the model)'}")
    return 0


def cmd_policy_search(args: argparse.Namespace) -> int:
    """Hill-climb a policy of the DEDS state by executing it (``policy_search``)."""
    import json

    spec = action_set(args.spec, args.actions)
    start: dict[int, int] | None = None
    if args.start is not None:
        index = {a.name: i for i, a in enumerate(spec.actions)}
        try:
            text = json.loads(Path(args.start).read_text())
        except (OSError, ValueError) as exc:
            raise SystemExit(f"{args.start}: not a policy file: {exc}") from None
        if not isinstance(text, dict):
            raise SystemExit(f"{args.start}: a policy is a JSON object (state -> action)")
        unknown = sorted(set(map(str, text.values())) - set(index))
        if unknown:
            raise SystemExit(f"{args.start}: actions not in the searched spec: "
                             f"{', '.join(unknown)}")
        try:
            start = {spec.parse_state(str(k)): index[str(v)] for k, v in text.items()}
        except (KeyError, ValueError) as exc:
            raise SystemExit(f"{args.start}: {exc}") from None
    res = policy_search(args.spec, args.actions, steps=args.steps,
                        seeds=tuple(args.seeds), sweeps=args.sweeps, states=args.states,
                        backend=args.backend, rotation_weight=args.rotation_weight,
                        start=start)
    print(f"{spec.name}: {len(spec.actions)} actions; {res.evaluations:,} rollouts of "
          f"{args.steps} activations from reset seeds {', '.join(map(str, args.seeds))} "
          f"({res.activations:,} activations, {args.backend})")
    print("score per accepted change (mm per activation): "
          + " → ".join(f"{1000 * h:.2f}" for h in res.history))
    print(f"best: forward {1000 * res.forward:.2f} mm, |rotation| {res.rotation:.4f} rad per "
          f"activation (second halves), a policy of {len(res.policy)} states:")
    report_policy(spec, res.policy, args.write)
    return 0


def cmd_policy(args: argparse.Namespace) -> int:
    """Execute a policy of the DEDS state alone (from a run's greedy phase or a file)."""
    import json

    if (args.run is None) == (args.fsc is None):
        raise SystemExit("give a run directory or --fsc FILE (one of them)")
    if args.fsc is not None:
        policy = {str(k): str(v) for k, v in json.loads(Path(args.fsc).read_text()).items()}
    else:
        policy = greedy_policy(args.run)
        from supervisor.learning.rundir import read_config

        # the run's robot where not given: its spec and its controller goals
        env = env_config(read_config(Path(args.run)))
        args.spec = env.spec if args.spec is None else args.spec
        if args.stride is None and args.follow is None:
            args.stride, args.follow = env.stride, env.follow
        args.shift_margin = env.shift_margin if args.shift_margin is None else args.shift_margin
        args.shift_from = env.shift_from if args.shift_from is None else args.shift_from
        args.lift_margin = env.lift_margin if args.lift_margin is None else args.lift_margin
        args.stride_tol = env.stride_tol if args.stride_tol is None else args.stride_tol
        args.shift_guard = env.shift_guard if args.shift_guard is None else args.shift_guard
    if args.spec is None:
        args.spec = default_spec_path()
    if args.write is not None:
        write_policy(policy, args.write)
    if not 0.0 <= args.epsilon <= 1.0:
        raise SystemExit(f"--epsilon must be in [0, 1], not {args.epsilon}")
    try:
        r = execute_policy(policy, args.spec, backend=args.backend, steps=args.steps,
                           seed=args.seed, servo_gain=args.servo_gain, stride=args.stride,
                           shift_margin=args.shift_margin, shift_from=args.shift_from,
                           lift_margin=args.lift_margin,
                           stride_tol=args.stride_tol, shift_guard=args.shift_guard,
                           epsilon=args.epsilon, follow=args.follow)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    print(f"a policy of {len(policy)} DEDS states on {args.backend} ({r.activations} "
          f"activations, seed {args.seed}): second half forward {1000 * r.forward:.2f} mm per "
          f"activation, |rotation| {r.rotation:.4f} rad; {r.fallbacks} uniform choices, "
          f"{r.falls} falls; the feet {1000 * r.foot_range[0]:+.1f} to "
          f"{1000 * r.foot_range[1]:+.1f} mm forward of their posture goals")
    if args.dot is not None:
        if Path(args.dot).suffix.lower() == ".dot":  # the DOT text itself
            from supervisor.fileio import atomic_write_text

            atomic_write_text(args.dot, r.fsm_dot)
        else:
            from supervisor.export.render import render_file

            render_file(r.fsm_dot, args.dot)
        print(f"wrote {args.dot}")
    if args.gif is not None:
        from sim.gif import render_gif

        env = _robot(load_spec(args.spec), args.spec, "pybullet", task="none",
                     servo_gain=args.servo_gain, stride=args.stride,
                     shift_margin=args.shift_margin, shift_from=args.shift_from,
                     lift_margin=args.lift_margin,
                     stride_tol=args.stride_tol, shift_guard=args.shift_guard,
                     follow=args.follow)
        try:
            render_gif(r.actions[:args.gif_steps], args.gif, env=env, seed=args.seed, every=10)
        finally:
            env.close()
        print(f"wrote {args.gif} ({min(args.gif_steps, len(r.actions))} activations)")
    return 0


def _robot(spec: Spec, spec_path: str, backend: str, *, task: str = "walk",
           placement_reach: float | None = None, servo_gain: float | None = None,
           stride: tuple[float, float] | None = None,
           shift_margin: float | None = None, shift_from: str | None = None,
           lift_margin: float | None = None,
           stride_tol: float | None = None, shift_guard: bool | None = None,
           follow: float | None = None) -> Any:
    """The robot a run's env config with these options rebuilds; a bad option exits with
    its message."""
    try:
        cfg = EnvConfig(kind="kinematic" if backend == "kinematic" else "pybullet",
                        spec=spec_path, placement_reach=placement_reach,
                        servo_gain=servo_gain, stride=stride, shift_margin=shift_margin,
                        shift_from=shift_from, lift_margin=lift_margin, stride_tol=stride_tol,
                        shift_guard=shift_guard, follow=follow)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    return robot_env(cfg, spec, backend=backend, task=task)


def _goal_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--stride", type=stride_pair, default=None, metavar="FRONT,REAR",
                   help="single-leg posture goals this far (m) forward of neutral "
                        "(sim.controllers.Goals)")
    p.add_argument("--follow", type=float, default=None, metavar="L",
                   help="instead of --stride: a leg's foothold is fixed by the foot placed "
                        "before it in the crawl, the stride L (m) per cycle "
                        "(sim.controllers.Goals.follow)")
    p.add_argument("--shift-margin", type=float, default=None, metavar="M",
                   help="body shifts onto three legs converge at this stability margin (m)")
    p.add_argument("--shift-from", choices=SHIFT_FROM, default=None,
                   help="where a shift with a margin stops: the first point that far inside "
                        "on the way from the body or from the four feet's centre")
    p.add_argument("--lift-margin", type=float, default=None, metavar="M",
                   help="a stance an activation drives holds at its end only with this "
                        "margin (m), the one its free leg's swing needs (EnvConfig)")
    p.add_argument("--stride-tol", type=float, default=None, metavar="M",
                   help="a single leg's posture predicate holds within this distance (m) of "
                        "its stride foothold (EnvConfig.stride_tol; default 0.01)")
    p.add_argument("--shift-guard", action="store_const", const=True, default=None,
                   help="a body shift onto a stance starts only where it makes the stance "
                        "(EnvConfig.shift_guard; needs --shift-from stance)")


@dataclass(frozen=True)
class LiftProbe:
    """What :func:`lift_probe` measured."""

    #: per 2-mm bin of the start margin (m, its lower edge): (refused, reached)
    placements: tuple[tuple[float, int, int], ...]
    swings: int
    #: the largest fall (m, > 0) of the triangle's margin while the foot was up, and from
    #: the start to the end of the swing
    max_dip: float
    max_end_drop: float
    #: swings whose triangle fell below the stance's hold threshold while the foot was up
    below_hold: int
    unpredicted: int
    falls: int


def lift_probe(spec_path: str, *, steps: int = 3000, seed: int = 0,
               backend: str = "kinematic", stride: tuple[float, float] | None = None,
               shift_margin: float | None = None, shift_from: str | None = None,
               lift_margin: float | None = None,
               stride_tol: float | None = None, shift_guard: bool | None = None,
               guard: float | None = None) -> LiftProbe:
    """Uniform supervised exploration, measuring each single-leg placement (module doc)."""
    import collections
    import dataclasses

    import numpy as np

    from sim.controllers import POSTURE, controllers_of
    from sim.geometry import stability_margin

    spec = load_spec(spec_path)
    sup = compile_spec(spec)
    env = _robot(spec, spec_path, backend, stride=stride, shift_margin=shift_margin,
                 shift_from=shift_from, lift_margin=lift_margin,
                 stride_tol=stride_tol, shift_guard=shift_guard)
    if guard is not None:
        env.control = dataclasses.replace(env.control, support_margin=guard)
    # per action: (leg, its posture bit, its triangle's contact bit) of a lone placement
    placement: dict[int, tuple[int, int, int]] = {}
    for a, act in enumerate(spec.actions):
        ctrls = controllers_of(act)
        if len(ctrls) == 1 and ctrls[0].controller == POSTURE and ctrls[0].output.kind == "leg":
            leg = ctrls[0].output.leg
            tri = tuple(i for i in range(4) if i != leg)
            pbit = next(i for i, r in enumerate(env.evaluator.rules)
                        if r.controller == POSTURE and r.legs == (leg,))
            cbit = next(i for i, r in enumerate(env.evaluator.rules)
                        if r.controller == "contact" and r.legs == tri)
            placement[a] = (leg, pbit, cbit)
    hold = env.thresholds.contact_margin_hold
    bins: dict[float, list[int]] = collections.defaultdict(lambda: [0, 0])
    swings = below = unpredicted = falls = 0
    max_dip = max_drop = 0.0
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    try:
        for _ in range(steps):
            s = env.state
            allowed = tuple(sup.allowed(s))
            a = int(allowed[int(rng.integers(len(allowed)))])
            if a not in placement:
                _, _, terminated, _, info = env.step(a)
            else:
                leg, pbit, cbit = placement[a]
                tri = tuple(i for i in range(4) if i != leg)
                m0 = env.measurement
                start = stability_margin(m0.com_xy, m0.feet_xy(tri))
                up: list[float] = []

                def watch(m: Any, tri: tuple[int, ...] = tri, leg: int = leg,
                          up: list[float] = up) -> None:
                    if not m.contacts[leg]:
                        up.append(stability_margin(m.com_xy, m.feet_xy(tri)))

                with env.watching_ticks(watch):
                    _, _, terminated, _, info = env.step(a)
                if s >> cbit & 1 and not s >> pbit & 1:
                    b = math.floor(start * 500.0) / 500.0
                    bins[b][bool(env.state >> pbit & 1)] += 1
                if up:
                    swings += 1
                    m1 = env.measurement
                    end = stability_margin(m1.com_xy, m1.feet_xy(tri))
                    max_dip = max(max_dip, start - min(up))
                    max_drop = max(max_drop, start - end)
                    below += min(up) < hold
            unpredicted += env.state not in tuple(sup.successors(s, a))
            if info["fall"]:
                falls += 1
            if terminated:
                env.reset(seed=seed)
    finally:
        env.close()
    rows = tuple((b, v[0], v[1]) for b, v in sorted(bins.items()))
    return LiftProbe(rows, swings, max_dip, max_drop, below, unpredicted, falls)


def cmd_lift(args: argparse.Namespace) -> int:
    """Print :func:`lift_probe` as a markdown table and a summary line."""
    if args.follow is not None:
        raise SystemExit("lift: --follow is not supported (it measures placements against "
                         "stride goals)")
    r = lift_probe(args.spec, steps=args.steps, seed=args.seed, backend=args.backend,
                   stride=args.stride, shift_margin=args.shift_margin,
                   shift_from=args.shift_from, lift_margin=args.lift_margin,
                   stride_tol=args.stride_tol,
                   shift_guard=args.shift_guard, guard=args.guard)
    print("| triangle's margin at the start | placements refused | reached |")
    print("| --- | ---: | ---: |")
    for b, refused, reached in r.placements:
        print(f"| {1000 * b:.0f}–{1000 * b + 2:.0f} mm | {refused} | {reached} |")
    print(f"{r.swings} swings: the triangle's margin fell by up to {1000 * r.max_dip:.2f} mm "
          f"while the foot was up and by up to {1000 * r.max_end_drop:.2f} mm from start to "
          f"end; {r.below_hold} swings took it below the hold threshold; "
          f"{r.unpredicted} unpredicted outcomes, {r.falls} falls")
    return 0


def noop_fractions(run: str) -> tuple[float, float]:
    """The fraction of ``run``'s activations that changed nothing, while exploring and in
    the greedy phase."""
    from supervisor.learning.rundir import read_config, read_log

    cfg = read_config(run)
    rows = read_log(run)

    def frac(part: list[dict[str, object]]) -> float:
        still = [r for r in part if r["s"] == r["s2"] and abs(float(r["fwd"])) < 1e-4  # type: ignore[arg-type]
                 and abs(float(r["lat"])) < 1e-4 and abs(float(r["rot"])) < 1e-3]  # type: ignore[arg-type]
        return len(still) / len(part) if part else math.nan

    return frac(rows[:cfg.explore_until]), frac(rows[cfg.explore_until:])


def cmd_noops(args: argparse.Namespace) -> int:
    print("| run | activations that changed nothing, exploring | greedy |")
    print("| --- | ---: | ---: |")
    for run in args.runs:
        explore, greedy = noop_fractions(run)
        print(f"| {run} | {100 * explore:.0f} % | {100 * greedy:.0f} % |")
    return 0


@dataclass(frozen=True)
class Coverage:
    """What a run's exploring phase tried of the supervised DEDS (and of one policy)."""

    activations: int
    states: int  # distinct DEDS states it was in
    supervised_states: int
    pairs: int  # distinct allowed (state, action) pairs it took
    allowed_pairs: int
    policy_states: int  # states of the policy it was in (0 without a policy)
    policy_pairs: int  # the policy's (state, action) pairs it took
    policy_size: int
    per_state: tuple[tuple[str, int, int], ...]  # policy state, its visits, the action's


def exploration_coverage(run: str, policy: Mapping[str, str] | None = None) -> Coverage:
    """Count, from ``run``'s log, what its exploring phase (the activations before the
    cut-off) tried of the supervisor of its spec and action set."""
    import collections

    from supervisor.learning.rundir import read_config, read_log

    cfg = read_config(run)
    spec = action_set(cfg.env.get("spec", default_spec_path()), cfg.env.get("actions", "paper"))
    sup = compile_spec(spec)
    rows = read_log(run)[:cfg.explore_until]
    visits = collections.Counter(int(r["s"]) for r in rows)
    taken = collections.Counter((int(r["s"]), int(r["a"])) for r in rows)
    index = {a.name: i for i, a in enumerate(spec.actions)}
    per: list[tuple[str, int, int]] = []
    for label, name in (policy or {}).items():
        if name not in index:
            raise ValueError(f"action {name!r} of the policy is not in the run's action set")
        st = spec.parse_state(label)
        per.append((label, visits[st], taken[(st, index[name])]))
    return Coverage(
        len(rows), len(visits), len(sup.states), len(taken),
        sum(len(sup.allowed(st)) for st in sup.states),
        sum(1 for _, v, _ in per if v), sum(1 for _, _, n in per if n), len(per), tuple(per))


def cmd_coverage(args: argparse.Namespace) -> int:
    import json

    policy = None
    if args.fsc is not None:
        policy = {str(k): str(v) for k, v in json.loads(Path(args.fsc).read_text()).items()}
    print("| run | exploring activations | states visited | (state, action) pairs taken "
          "| policy states visited | policy actions taken |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    covs = []
    for run in args.runs:
        try:
            c = exploration_coverage(run, policy)
        except ValueError as exc:
            raise SystemExit(f"{run}: {exc}") from None
        covs.append((run, c))
        pol = (f"{c.policy_states} of {c.policy_size}", f"{c.policy_pairs} of {c.policy_size}") \
            if policy else ("—", "—")
        print(f"| {run} | {c.activations:,} | {c.states} of {c.supervised_states} "
              f"| {c.pairs:,} of {c.allowed_pairs:,} ({100 * c.pairs / c.allowed_pairs:.1f} %) "
              f"| {pol[0]} | {pol[1]} |")
    if policy:
        print()
        print("| policy state | action | " + " | ".join(
            f"{'/'.join(Path(r).parts[-2:])}: visits, action taken" for r, _ in covs) + " |")
        print("| --- | --- |" + " ---: |" * len(covs))
        for k, (label, name) in enumerate(policy.items()):
            cells = " | ".join(f"{c.per_state[k][1]:,}, {c.per_state[k][2]:,}" for _, c in covs)
            print(f"| {label} | {name.replace('|', chr(92) + '|')} | {cells} |")
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    """Print a markdown table of walking runs' greedy-phase measures, from their logs."""
    from supervisor.learning import read_log
    from supervisor.learning.rundir import read_config
    from supervisor.learning.summary import phase_means

    print("| run | steps | greedy progress / act. (walk: forward; turn: rotation) | greedy error "
          "/ act. (walk: \\|rotation\\|; turn: translation) | greedy path: net yaw (rad), net "
          "displacement (m) | falls | unpredicted |")
    print("| --- | ---: | ---: | ---: | --- | ---: | ---: |")
    for run in args.runs:
        d = Path(run)
        cfg = read_config(d)
        rows = read_log(d)
        lo = cfg.explore_until if len(rows) > cfg.explore_until else 0
        g = phase_means(run_task(cfg), rows, lo, len(rows))
        if g["steps"] == 0:
            print(f"| {d.name} | {len(rows)} | — | — | — | — | — |")
            continue
        falls = sum(bool(r["fall"]) for r in rows)
        unpred = sum(not r["pred"] for r in rows)
        phase = "" if lo else " (all activations)"
        if cfg.task == "walk":
            prog, err = f"{1000 * g['progress']:.2f} mm", f"{g['error']:.4f} rad"
        else:
            prog, err = f"{g['progress']:.4f} rad", f"{1000 * g['error']:.2f} mm"
        print(f"| {d.name}{phase} | {len(rows)} | {prog} | {err} "
              f"| {g['net_rotation']:+.2f}, {g['net_displacement']:.2f} | {falls} | {unpred} |")
    return 0


def _learner_options(p: argparse.ArgumentParser, actions: str, method: str) -> None:
    """The spec, action set and learner options ``run`` and ``demo`` share."""
    p.add_argument("--spec", default=default_spec_path())
    p.add_argument("--actions", default=actions, choices=("paper", *ACTION_SETS))
    p.add_argument("--method", default=method, choices=("q", "dyna"))
    p.add_argument("--memory", default="state", choices=("none", "state", "action"))
    p.add_argument("--q0", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="a supervised walking trial")
    r.add_argument("--out", required=True)
    _learner_options(r, actions="restricted", method="dyna")
    r.add_argument("--gamma", type=float, default=0.9)
    r.add_argument("--feature", default="none", choices=("none", "moved", "feet", "feet+moved"),
                   help="what else the learner's state holds (LearnConfig.feature)")
    r.add_argument("--rotation-weight", type=float, default=None, metavar="W",
                   help="the walk task's rotation weight (default: TaskWeights().walk_rotation)")
    r.add_argument("--steps", type=int, default=45_000)
    r.add_argument("--explore-until", type=int, default=40_000)
    r.add_argument("--backend", default="pybullet", choices=("pybullet", "kinematic"),
                   help="kinematic: the ideal rigid robot (no physics), ~3x faster")
    r.add_argument("--placement-reach", type=float, default=None, metavar="M",
                   help="swings place a foot at most M from its hip (default: the body's "
                   "reach region, r_max 0.235)")
    r.add_argument("--viable-margin", type=float, default=None, metavar="M",
                   help="a swing stops before leaving no triangle the body could be moved "
                   "into with margin M (sim.activation.viable; default: no such check)")
    t = sub.add_parser("trap", help="where a stalled run is stuck, and what each action does")
    t.add_argument("run")
    t.add_argument("--at", type=int, default=None, help="activation index (default: the "
                   "start of the final stretch without motion)")
    fe = sub.add_parser("feet", help="where a run's feet stood, replayed from its log")
    fe.add_argument("run")
    fe.add_argument("--every", type=int, default=5000, help="activations between two lines")
    fe.add_argument("--until", type=int, default=None,
                    help="replay this many activations (default: all)")
    d = sub.add_parser("demo", help="seed a learner with the hand gait, then act greedily")
    _learner_options(d, actions="paper", method="q")
    d.add_argument("--cycles", type=int, default=30)
    d.add_argument("--greedy", type=int, default=600)
    c = sub.add_parser("cycle", help="what a hand-written cycle of actions does")
    c.add_argument("actions", help="comma-separated action names, e.g. "
                   "'phi2[phi|0123]<phi1[xy|012],phi2[3|3]'")
    c.add_argument("--spec", default="specs/quadruped.toml")
    c.add_argument("--cycles", type=int, default=6)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--backend", default="pybullet", choices=("pybullet", "kinematic"))
    c.add_argument("--placement-reach", type=float, default=None, metavar="M")
    _goal_options(c)
    po = sub.add_parser("policy", help="execute a run's gait as a policy of the DEDS state")
    po.add_argument("run", nargs="?", default=None, help="a run directory (its greedy phase)")
    po.add_argument("--fsc", default=None, help="a policy saved with --write (JSON)")
    po.add_argument("--write", default=None, help="save the run's policy here (JSON)")
    po.add_argument("--spec", default=None,
                    help="the spec (default: the run's, or specs/quadruped.toml with --fsc)")
    po.add_argument("--backend", default="pybullet", choices=("pybullet", "kinematic"))
    po.add_argument("--servo-gain", type=float, default=None, metavar="G")
    po.add_argument("--steps", type=int, default=600)
    po.add_argument("--seed", type=int, default=0)
    po.add_argument("--dot", default=None, metavar="FILE",
                    help="draw the policy as a finite-state controller (.dot, .svg, .png)")
    po.add_argument("--gif", default=None, metavar="FILE",
                    help="render the first --gif-steps executed activations (PyBullet)")
    po.add_argument("--gif-steps", type=int, default=48)
    po.add_argument("--epsilon", type=float, default=0.0, metavar="P",
                    help="take a uniform allowed action with this probability instead (a "
                         "perturbation the policy must recover from)")
    _goal_options(po)
    ra = sub.add_parser("radius", help="how far from a walking policy's own distribution "
                        "the predicate model still has walking as its optimum")
    ra.add_argument("--fsc", required=True, help="the policy (JSON, as policy --write saves)")
    ra.add_argument("--spec", default=default_spec_path())
    ra.add_argument("--actions", default="paper", choices=("paper", *ACTION_SETS))
    ra.add_argument("--epsilons", default="0,0.1,0.3,1", metavar="E,E,...")
    ra.add_argument("--steps", type=int, default=4000, help="activations of data per epsilon")
    ra.add_argument("--eval-steps", type=int, default=600)
    ra.add_argument("--seed", type=int, default=0)
    ra.add_argument("--backend", default="kinematic", choices=("pybullet", "kinematic"))
    ra.add_argument("--gamma", type=float, default=0.95)
    ra.add_argument("--min-count", default="5", metavar="N[,N...]",
                    help="the model's pairs: those tried at least N times; several: one row "
                         "each, from the same data (default: 5)")
    ra.add_argument("--trace", type=int, default=0, metavar="K",
                    help="also print the first K activations of each model-optimal policy's "
                         "execution (state, action, next state, forward)")
    ra.add_argument("--weight", action="append", default=[], metavar="NAME=VALUE",
                    help="the model's reward: a weight of the walking task over deds learn "
                         "--task walk's (e.g. walk_stance=0 --weight walk_forward=1: the "
                         "body's progress)")
    _goal_options(ra)
    li = sub.add_parser("lift", help="does a stance that holds let its free leg be lifted?")
    li.add_argument("--spec", default=default_spec_path())
    li.add_argument("--steps", type=int, default=3000)
    li.add_argument("--seed", type=int, default=0)
    li.add_argument("--backend", default="kinematic", choices=("pybullet", "kinematic"))
    li.add_argument("--guard", type=float, default=None, metavar="M",
                    help="the margin (m) at which a swing may start "
                         "(ControlParams.support_margin; default its 0.016)")
    _goal_options(li)
    no = sub.add_parser("noops", help="how many of a run's activations changed nothing")
    no.add_argument("runs", nargs="+")
    cv = sub.add_parser("coverage", help="what a run's exploration tried of the supervised "
                        "DEDS (and of a policy)")
    cv.add_argument("runs", nargs="+")
    cv.add_argument("--fsc", default=None, help="a policy saved with policy --write (JSON)")
    se = sub.add_parser("search", help="beam search: does an action set contain a gait?")
    se.add_argument("--spec", default=default_spec_path())
    se.add_argument("--actions", default="paper", choices=("paper", *ACTION_SETS))
    se.add_argument("--depth", type=int, default=16, help="activations (default 16)")
    se.add_argument("--width", type=int, default=30, help="configurations kept (default 30)")
    se.add_argument("--rotation-weight", type=float, default=0.05, metavar="W",
                    help="metres of forward displacement one radian of |rotation| costs")
    se.add_argument("--backend", default="kinematic", choices=("pybullet", "kinematic"))
    se.add_argument("--seed", type=int, default=0)
    se.add_argument("--memoryless", action="store_true",
                    help="search deterministic policies of the DEDS state alone: a state "
                    "visited before repeats its action")
    se.add_argument("--write", default=None, metavar="FILE",
                    help="save the --memoryless search's policy (JSON, as policy --write "
                    "does; policy-search --start reads it)")
    ps = sub.add_parser("policy-search", help="hill-climb a policy of the DEDS state by "
                        "executing it")
    ps.add_argument("--spec", default=default_spec_path())
    ps.add_argument("--actions", default="paper", choices=("paper", *ACTION_SETS))
    ps.add_argument("--steps", type=int, default=400, help="activations per rollout "
                    "(default 400; scored on the second half)")
    ps.add_argument("--seeds", type=int, nargs="+", default=[0], metavar="S",
                    help="reset seeds of the rollouts (default 0); the score is their mean")
    ps.add_argument("--sweeps", type=int, default=2, help="sweeps (default 2)")
    ps.add_argument("--states", type=int, default=24,
                    help="states tried per sweep, the most visited first (default 24)")
    ps.add_argument("--rotation-weight", type=float, default=0.05, metavar="W",
                    help="metres of forward progress one radian of |rotation| costs")
    ps.add_argument("--backend", default="kinematic", choices=("pybullet", "kinematic"))
    ps.add_argument("--start", default=None, metavar="FILE",
                    help="start from a policy saved with policy --write (JSON)")
    ps.add_argument("--write", default=None, metavar="FILE",
                    help="save the best policy (JSON, as policy --write does)")
    tb = sub.add_parser("table", help="a markdown row of greedy measures per run directory")
    tb.add_argument("runs", nargs="+")
    args = ap.parse_args(argv)
    return {"run": cmd_run, "trap": cmd_trap, "feet": cmd_feet, "demo": cmd_demo,
            "cycle": cmd_cycle, "radius": cmd_radius,
            "policy": cmd_policy, "noops": cmd_noops, "coverage": cmd_coverage,
            "lift": cmd_lift,
            "search": cmd_search, "policy-search": cmd_policy_search,
            "table": cmd_table}[args.cmd](args)


if __name__ == "__main__":
    raise SystemExit(main())
