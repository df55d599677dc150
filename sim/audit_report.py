"""What an audit found: transitions against the supervisor's predictions, and the observed
semantics of every kind of action (which predicates it makes, keeps or breaks).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from sim.controllers import CONTACT, LIMIT, POSTURE, REACH, Controller
from sim.predicates import PredicateRule

ALL_LEGS = (0, 1, 2, 3)


# ---- roles and kinds ---------------------------------------------------------------------
def action_kind(ctrls: Sequence[Controller]) -> str:
    """Structural class of an action, e.g. ``Φ2[φ|4] ◁ Φ1[leg∈S|3]`` (``|n`` = number of
    input legs; ``leg∈S`` a leg of the stance, ``leg∉S`` another one)."""

    def one(c: Controller) -> str:
        o = c.output
        out = o.label if o.kind != "leg" else ("leg∈S" if o.leg in c.legs else "leg∉S")
        return f"{c.symbol}[{out}|{len(c.legs)}]"

    return " ◁ ".join(one(c) for c in reversed(ctrls))


def predicate_role(rule: PredicateRule, ctrls: Sequence[Controller]) -> str:
    """Name of a predicate relative to an action (same role ⇒ same expected behaviour)."""
    lifted = [c.output.leg for c in ctrls if c.output.kind == "leg"]
    legs = set(rule.legs)
    if rule.controller == CONTACT:
        for k, c in enumerate(ctrls):
            if c.controller == CONTACT and set(c.legs) == legs:
                return "contact(input)" if k == 0 else "contact(sub input)"
        if len(lifted) == 1 and legs == set(ALL_LEGS) - {lifted[0]}:
            return "contact(support: others of moved leg)"
        if legs == set(ALL_LEGS):
            return "contact(all four)"
        if any(i in legs for i in lifted):
            return "contact(other, with moved leg)"
        return "contact(other)"
    if rule.controller == LIMIT:
        for c in ctrls:
            if c.controller == CONTACT and c.output.kind == "xy" and set(c.legs) == legs:
                return "limit(its shift)"
        return "limit(moved leg)" if legs & set(lifted) else "limit(other)"
    if rule.controller == REACH:
        if next(iter(legs)) in lifted:
            return "reach(moved leg)"
        return "reach(body moved)" if any(c.output.kind == "xy" for c in ctrls) \
            else "reach(other)"
    for c in ctrls:
        if c.controller == POSTURE and set(c.legs) == legs:
            return "posture(input)"
    if len(legs) == 1 and next(iter(legs)) in lifted:
        return "posture(moved leg)"
    if legs == set(ALL_LEGS):
        return "posture(all)"
    return "posture(other)"


# ---- report values -----------------------------------------------------------------------
@dataclass(frozen=True)
class Transition:
    """An observed transition (with how often it was seen)."""

    state: int
    action: int
    outcome: int
    state_names: tuple[str, ...]
    action_name: str
    outcome_names: tuple[str, ...]
    count: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "state": self.state,
            "state_names": list(self.state_names),
            "action": self.action,
            "action_name": self.action_name,
            "outcome": self.outcome,
            "outcome_names": list(self.outcome_names),
            "count": self.count,
        }


@dataclass(frozen=True)
class ActionSemantics:
    """What one action was seen to do over ``runs`` activations."""

    action: str
    kind: str
    runs: int
    changed: tuple[str, ...]
    false_during: tuple[str, ...]
    held_throughout: tuple[str, ...]
    hold_on_completion: tuple[str, ...]
    completion_rate: dict[str, float]
    timeouts: int
    falls: int
    at_limit: int
    no_motion: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "action": self.action,
            "kind": self.kind,
            "runs": self.runs,
            "changed": list(self.changed),
            "false_during": list(self.false_during),
            "held_throughout": list(self.held_throughout),
            "hold_on_completion": list(self.hold_on_completion),
            "completion_rate": dict(self.completion_rate),
            "timeouts": self.timeouts,
            "falls": self.falls,
            "at_limit": self.at_limit,
            "no_motion": self.no_motion,
        }


@dataclass(frozen=True)
class RoleStats:
    """Per role: fraction of runs in which it held at the start / changed / was false at some
    tick / held at the end; ``broke_during``: of the runs where it held at the start, the
    fraction in which it was false at some tick (a violated ``during``)."""

    start_true: float
    changed: float
    false_during: float
    true_at_end: float
    broke_during: float = 0.0

    def to_dict(self) -> dict[str, float]:
        return {
            "start_true": self.start_true,
            "changed": self.changed,
            "false_during": self.false_during,
            "true_at_end": self.true_at_end,
            "broke_during": self.broke_during,
        }


@dataclass(frozen=True)
class KindSemantics:
    kind: str
    runs: int
    actions: int
    roles: dict[str, RoleStats]
    timeouts: int
    falls: int
    no_motion: int
    mean_physics_steps: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "runs": self.runs,
            "actions": self.actions,
            "roles": {k: v.to_dict() for k, v in self.roles.items()},
            "timeouts": self.timeouts,
            "falls": self.falls,
            "no_motion": self.no_motion,
            "mean_physics_steps": self.mean_physics_steps,
        }


@dataclass(frozen=True)
class SemanticsReport:
    actions: tuple[ActionSemantics, ...]
    kinds: tuple[KindSemantics, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "actions": [a.to_dict() for a in self.actions],
            "kinds": [k.to_dict() for k in self.kinds],
        }


@dataclass(frozen=True)
class AuditReport:
    """Result of :func:`run_audit`. ``predicted + len(unpredicted transitions' counts) ==
    transitions_observed``."""

    spec: str
    steps: int
    seed: int
    transitions_observed: int
    distinct_transitions: int
    predicted: int
    unpredicted: tuple[Transition, ...]
    falls: int
    timeouts: int
    resets: int
    dead_ends: int
    unsupervised_starts: int
    safety_violations: tuple[Transition, ...]
    fall_details: tuple[tuple[str, str, str], ...]  # (state, action, monitor's reason)
    activations_per_second: float
    physics_steps_per_second: float
    wall_time: float
    sim_time: float
    semantics: SemanticsReport = field(repr=False)
    sim_errors: tuple[tuple[str, str, str], ...] = ()  # (state, action, exception) - then reset
    stick: float = 0.0
    max_foot_reach: float = 0.0  # m, the largest measured hip-to-foot distance at rest

    @property
    def ok(self) -> bool:
        return (not self.unpredicted and self.falls == 0 and not self.safety_violations
                and not self.sim_errors)

    def to_dict(self) -> dict[str, Any]:
        return {
            "spec": self.spec,
            "steps": self.steps,
            "seed": self.seed,
            "ok": self.ok,
            "transitions_observed": self.transitions_observed,
            "distinct_transitions": self.distinct_transitions,
            "predicted": self.predicted,
            "unpredicted": [t.to_dict() for t in self.unpredicted],
            "falls": self.falls,
            "timeouts": self.timeouts,
            "resets": self.resets,
            "dead_ends": self.dead_ends,
            "unsupervised_starts": self.unsupervised_starts,
            "safety_violations": [t.to_dict() for t in self.safety_violations],
            "fall_details": [list(f) for f in self.fall_details],
            "sim_errors": [list(e) for e in self.sim_errors],
            "stick": self.stick,
            "max_foot_reach": self.max_foot_reach,
            "activations_per_second": self.activations_per_second,
            "physics_steps_per_second": self.physics_steps_per_second,
            "wall_time": self.wall_time,
            "sim_time": self.sim_time,
            "semantics": self.semantics.to_dict(),
        }


def format_semantics(report: SemanticsReport, min_runs: int = 1) -> str:
    """A plain-text table of the per-kind role statistics (percentages)."""
    lines: list[str] = []
    for k in report.kinds:
        if k.runs < min_runs:
            continue
        lines.append(
            f"{k.kind}   runs={k.runs} actions={k.actions} timeouts={k.timeouts} falls={k.falls} "
            f"no-motion={k.no_motion} steps/act={k.mean_physics_steps:.0f}"
        )
        lines.append(
            f"    {'role':40s} {'start':>6s} {'changed':>8s} {'false-during':>13s} {'end':>6s}"
            f" {'broke':>6s}"
        )
        for role, st in k.roles.items():
            lines.append(
                f"    {role:40s} {100 * st.start_true:5.0f}% {100 * st.changed:7.0f}% "
                f"{100 * st.false_during:12.0f}% {100 * st.true_at_end:5.0f}% "
                f"{100 * st.broke_during:5.0f}%"
            )
    return "\n".join(lines)
