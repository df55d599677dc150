"""Model audit: does the physics do what the supervisor's model predicts?

:func:`run_audit` executes N supervised activations with random allowed actions and checks
every observed transition ``(state, action, outcome)`` against ``supervisor.successors``.
It also records the *empirical semantics* of every action (which predicates change, which
are false at some time during the activation, which hold on completion), aggregated per
action *kind* with predicates named by their role relative to the action.

:func:`explore` does the same without a spec-derived supervisor, using
:class:`HeuristicSupervisor` (the paper's safety rule applied directly: lift a leg only when
the other three legs hold a stable stance) — the input the spec writers need.
"""

from __future__ import annotations

import math
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np
import sympy

from sim.audit_report import (
    ALL_LEGS,
    ActionSemantics,
    AuditReport,
    KindSemantics,
    RoleStats,
    SemanticsReport,
    Transition,
    action_kind,
    predicate_role,
)
from sim.controllers import CONTACT, Controller, controllers_of
from sim.env import QuadrupedDedsEnv, StepRecord, SupervisorLike
from sim.kinematics import Measurement
from sim.predicates import PredicateRule
from sim.robot import RobotParams
from supervisor.ir import Spec


# ---- the heuristic supervisor (the paper's safety rule, no spec needed) ---------------------
class HeuristicSupervisor:
    """Allows an action when, judged from the current predicates alone,

    * at most one leg is moved, and then the stance of the other three legs holds
      (so the paper's ``p1|p2|p3|p4|p5`` holds while the foot is in the air);
    * a body translation while a leg is lifted only heads for that support triangle;
    * without a moved leg, some stance holds.

    ``successors`` is unknown: every state. Used by :func:`explore`.
    """

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.rules = tuple(PredicateRule.from_predicate(p) for p in spec.predicates)
        self.ctrls = tuple(controllers_of(a) for a in spec.actions)
        self._contact_bits = [i for i, r in enumerate(self.rules) if r.controller == CONTACT]
        self._support_bit: dict[int, int] = {}
        self._allowed: dict[int, tuple[int, ...]] = {}
        for i, r in enumerate(self.rules):
            if r.controller == CONTACT and len(r.legs) == 3:
                (missing,) = set(ALL_LEGS) - set(r.legs)
                self._support_bit[missing] = i

    def _ok(self, state: int, ctrls: Sequence[Controller]) -> bool:
        legs = [c.output.leg for c in ctrls if c.output.kind == "leg"]
        if len(legs) > 1:
            return False
        if not legs:
            return any(state >> b & 1 for b in self._contact_bits)
        bit = self._support_bit.get(legs[0])
        if bit is None or not state >> bit & 1:
            return False
        support = set(ALL_LEGS) - {legs[0]}
        return all(not (c.output.kind == "xy" and set(c.legs) != support) for c in ctrls)

    def allowed(self, state: int) -> tuple[int, ...]:
        out = self._allowed.get(state)
        if out is None:  # a function of the state alone: computed once per state
            out = self._allowed[state] = tuple(
                a for a, c in enumerate(self.ctrls) if self._ok(state, c)
            )
        return out

    def successors(self, state: int, action: int) -> tuple[int, ...]:
        return tuple(range(1 << self.spec.n))

    def is_supervised(self, state: int) -> bool:
        return any(state >> b & 1 for b in self._contact_bits)


# ---- running -----------------------------------------------------------------------------
class SafetyChecker:
    """Evaluates a spec's safety constraints on states (cached per state)."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self._cache: dict[int, bool] = {}

    def ok(self, state: int) -> bool:
        v = self._cache.get(state)
        if v is None:
            val = self.spec.valuation(state)
            env = {
                sym: sympy.true if val[str(sym)] else sympy.false
                for c in self.spec.safety
                for sym in c.expr.free_symbols
            }
            v = all(bool(c.expr.subs(env)) for c in self.spec.safety)
            self._cache[state] = v
        return v


class _Collector:
    def __init__(self, env: QuadrupedDedsEnv) -> None:
        self.env = env
        self.records: dict[int, list[StepRecord]] = defaultdict(list)

    def add(self, rec: StepRecord) -> None:
        self.records[rec.action].append(rec)

    def report(self) -> SemanticsReport:
        env = self.env
        names = env.evaluator.names
        n = len(names)
        acts: list[ActionSemantics] = []
        kind_recs: dict[str, list[tuple[Sequence[Controller], StepRecord]]] = defaultdict(list)
        for a in sorted(self.records):
            recs = self.records[a]
            ctrls = env.controllers[a]
            changed = held_all = false_any = end_all = 0
            held_all = end_all = (1 << n) - 1
            end_count = Counter[int]()
            for r in recs:
                changed |= r.state ^ r.outcome
                false_any |= ((1 << n) - 1) & ~r.held_throughout
                held_all &= r.held_throughout
                end_all &= r.outcome
                for i in range(n):
                    if r.outcome >> i & 1:
                        end_count[i] += 1
                kind_recs[action_kind(ctrls)].append((ctrls, r))

            def nm(mask: int) -> tuple[str, ...]:
                return tuple(names[i] for i in range(n) if mask >> i & 1)

            acts.append(
                ActionSemantics(
                    action=env.spec_.actions[a].name,
                    kind=action_kind(ctrls),
                    runs=len(recs),
                    changed=nm(changed),
                    false_during=nm(false_any),
                    held_throughout=nm(held_all),
                    hold_on_completion=nm(end_all),
                    completion_rate={names[i]: end_count[i] / len(recs) for i in range(n)},
                    timeouts=sum(r.result.timed_out for r in recs),
                    falls=sum(r.result.fell for r in recs),
                    at_limit=sum(r.result.at_limit for r in recs),
                    no_motion=sum(not r.result.lifted and r.result.ticks <= 6 for r in recs),
                )
            )
        kinds: list[KindSemantics] = []
        rules = env.evaluator.rules
        for kind in sorted(kind_recs):
            items = kind_recs[kind]
            tot: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0, 0, 0, 0])
            for kctrls, r in items:
                for i, rule in enumerate(rules):
                    role = predicate_role(rule, kctrls)
                    t = tot[role]
                    t[0] += 1
                    t[1] += r.state >> i & 1
                    t[2] += (r.state ^ r.outcome) >> i & 1
                    t[3] += 1 - (r.held_throughout >> i & 1)
                    t[4] += r.outcome >> i & 1
                    t[5] += (r.state >> i & 1) & (1 - (r.held_throughout >> i & 1))
            roles = {
                role: RoleStats(
                    t[1] / t[0], t[2] / t[0], t[3] / t[0], t[4] / t[0], t[5] / max(1, t[1])
                )
                for role, t in sorted(tot.items())
            }
            kinds.append(
                KindSemantics(
                    kind=kind,
                    runs=len(items),
                    actions=len({r.action for _, r in items}),
                    roles=roles,
                    timeouts=sum(r.result.timed_out for _, r in items),
                    falls=sum(r.result.fell for _, r in items),
                    no_motion=sum(not r.result.lifted and r.result.ticks <= 6 for _, r in items),
                    mean_physics_steps=float(np.mean([r.result.physics_steps for _, r in items])),
                )
            )
        return SemanticsReport(tuple(acts), tuple(kinds))


def run_audit(
    spec: Spec,
    supervisor: SupervisorLike,
    steps: int,
    seed: int = 0,
    *,
    env: QuadrupedDedsEnv | None = None,
    max_episode_steps: int | None = None,
    progress: Any = None,
    stick: float = 0.0,
    **env_kwargs: Any,
) -> AuditReport:
    """Run ``steps`` supervised activations choosing uniformly among allowed actions.

    ``stick`` > 0 repeats the previous action with that probability while it is allowed -
    the way a converging learner acts, which drives the robot into poses uniform choice
    rarely reaches (the stress test of long runs).

    A fall or a state without allowed actions ends the episode (counted) and the robot is
    reset. ``max_episode_steps`` optionally resets every so many activations.
    ``progress(i, steps)`` is called after each activation when given.
    """
    own = env is None
    if env is None:
        env = QuadrupedDedsEnv(spec, **env_kwargs)
    rng = np.random.default_rng(seed)
    collector = _Collector(env)
    checker = SafetyChecker(spec)
    violations: Counter[tuple[int, int, int]] = Counter()
    counts: Counter[tuple[int, int, int]] = Counter()
    predicted = falls = timeouts = resets = dead_ends = unsup = 0
    fall_details: list[tuple[str, str, str]] = []
    sim_errors: list[tuple[str, str, str]] = []
    phys = 0
    sim_t = 0.0
    ep = 0
    t0 = time.perf_counter()
    env.reset(seed=seed)
    if not supervisor.is_supervised(env.state):
        unsup += 1
    done = 0
    last_a = -1
    reach = 0.0
    while done < steps:
        s = env.state
        allowed = tuple(supervisor.allowed(s)) if supervisor.is_supervised(s) else ()
        if not allowed:
            dead_ends += 1
            resets += 1
            ep += 1
            env.reset(seed=seed + ep)
            if not supervisor.is_supervised(env.state):
                unsup += 1
                if not tuple(supervisor.allowed(env.state)):
                    break
            continue
        if stick > 0.0 and last_a in allowed and rng.random() < stick:
            a = last_a
        else:
            a = int(allowed[int(rng.integers(len(allowed)))])
        last_a = a
        try:
            _, _, terminated, _, info = env.step(a)
        except Exception as exc:  # a simulator failure: reported, the robot is reset
            sim_errors.append((spec.format_state(s), spec.actions[a].name,
                               f"{type(exc).__name__}: {exc}"))
            resets += 1
            ep += 1
            env.reset(seed=seed + ep)
            continue
        rec = env.last_record
        assert rec is not None
        collector.add(rec)
        reach = max(reach, foot_reach(env.robot, env.measurement))
        done += 1
        phys += info["physics_steps"]
        sim_t += info["sim_time"]
        counts[(s, a, rec.outcome)] += 1
        for v in rec.visited:
            if not checker.ok(v):
                violations[(s, a, v)] += 1
                break
        if rec.outcome in tuple(supervisor.successors(s, a)):
            predicted += 1
        timeouts += bool(info["timed_out"])
        if progress is not None:
            progress(done, steps)
        if terminated or (max_episode_steps and env._steps >= max_episode_steps):
            if info["fall"]:
                falls += 1
                fall_details.append(
                    (spec.format_state(s), spec.actions[a].name, str(info["safety"]["reason"]))
                )
            resets += 1
            ep += 1
            env.reset(seed=seed + ep)
            if not supervisor.is_supervised(env.state):
                unsup += 1
    wall = time.perf_counter() - t0
    unpred = tuple(
        Transition(s, a, o, spec.true_in(s), spec.actions[a].name, spec.true_in(o), c)
        for (s, a, o), c in sorted(counts.items())
        if o not in tuple(supervisor.successors(s, a))
    )
    report = AuditReport(
        spec=spec.name,
        steps=steps,
        seed=seed,
        transitions_observed=done,
        distinct_transitions=len(counts),
        predicted=predicted,
        unpredicted=unpred,
        falls=falls,
        timeouts=timeouts,
        resets=resets,
        dead_ends=dead_ends,
        unsupervised_starts=unsup,
        fall_details=tuple(fall_details),
        safety_violations=tuple(
            Transition(s, a, v, spec.true_in(s), spec.actions[a].name, spec.true_in(v), c)
            for (s, a, v), c in sorted(violations.items())
        ),
        activations_per_second=done / wall if wall > 0 else 0.0,
        physics_steps_per_second=phys / wall if wall > 0 else 0.0,
        wall_time=wall,
        sim_time=sim_t,
        semantics=collector.report(),
        sim_errors=tuple(sim_errors),
        stick=stick,
        max_foot_reach=reach,
    )
    if own:
        env.close()
    return report


def foot_reach(params: RobotParams, m: Measurement) -> float:
    """The largest horizontal hip-to-foot distance of a measured pose (m): how close a leg
    is to its full stretch (the controllers' reach region ends at ``Reach.r_max``)."""
    c, s = math.cos(m.yaw), math.sin(m.yaw)
    out = 0.0
    for leg, f in enumerate(m.feet):
        dx, dy = f[0] - m.body[0], f[1] - m.body[1]
        hx, hy = params.hip_position(leg)
        out = max(out, math.hypot(c * dx + s * dy - hx, -s * dx + c * dy - hy))
    return out


def explore(spec: Spec, steps: int, seed: int = 0, **kwargs: Any) -> AuditReport:
    """Empirical semantics without a spec-derived supervisor (see :class:`HeuristicSupervisor`)."""
    return run_audit(spec, HeuristicSupervisor(spec), steps, seed, **kwargs)
