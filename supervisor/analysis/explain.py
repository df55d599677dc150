"""Why a state is (not) supervised and why an action is (not) allowed: as data and as text."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from supervisor.analysis.semantics import Semantics, semantics_of
from supervisor.automaton import Supervisor
from supervisor.spec.syntax import to_text

ReasonCode = Literal["allowed", "pre", "transient", "no_outcome", "leaves"]
StateStatus = Literal["supervised", "unreachable", "removed", "unsafe", "impossible"]


@dataclass(frozen=True)
class ActionReason:
    """Whether one action is allowed at one state with respect to the safe set, and why not.

    ``witness`` is the offending transient (``transient``) or successor (``leaves``);
    ``constraint`` the safety formula it violates, if any; ``witness_rank`` the fixpoint
    round in which a leaving successor was removed (0 when it is not legal at all).
    """

    state: int
    action: int
    name: str
    code: ReasonCode
    witness: int | None = None
    constraint: str | None = None
    witness_rank: int | None = None
    text: str = ""

    @property
    def allowed(self) -> bool:
        return self.code == "allowed"

    def to_dict(self) -> dict[str, object]:
        return {"action": self.name, "code": self.code, "witness": self.witness,
                "constraint": self.constraint, "witness_rank": self.witness_rank,
                "text": self.text}


@dataclass(frozen=True)
class StateExplanation:
    """The status of one state and the reason for every action at it."""

    state: int
    label: str
    status: StateStatus
    rank: int | None
    kind: str | None
    violated: tuple[str, ...]
    actions: tuple[ActionReason, ...]
    text: str

    def to_dict(self) -> dict[str, object]:
        return {"state": self.state, "true": self.label, "status": self.status,
                "rank": self.rank, "kind": self.kind, "violated": list(self.violated),
                "actions": [a.to_dict() for a in self.actions], "text": self.text}


def _in_safe_set(sup: Supervisor, sem: Semantics, state: int) -> bool:
    return sem.is_legal(state) and sup.removal(state) is None


def explain_action(sup: Supervisor, state: int, action: int) -> ActionReason:
    """Check the definition of *allowed* clause by clause and report the first that fails."""
    spec = sup.spec
    sem = semantics_of(spec)
    a = spec.actions[action]
    fmt = spec.format_state
    if not sem.holds(a.pre, state):
        return ActionReason(state, action, a.name, "pre",
                            text=f"{a.name}: its precondition {to_text(a.pre)} is false at "
                                 f"{fmt(state)}")
    for t in sem.transients(state, action):
        bad = sem.violated(spec.safety, t)
        if bad:
            return ActionReason(
                state, action, a.name, "transient", witness=t, constraint=bad[0].label,
                text=f"{a.name}: while it runs the system can pass through {fmt(t)}, "
                     f"which violates safety {bad[0].label!r}")
    outs = sem.outcomes(state, action)
    if not outs:
        return ActionReason(state, action, a.name, "no_outcome",
                            text=f"{a.name}: no valuation allowed by the domain satisfies its "
                                 f"effect {to_text(a.effect)} within its frame at {fmt(state)}")
    leaving = [t for t in outs if not _in_safe_set(sup, sem, t)]
    if leaving:
        def rank(t: int) -> int:
            r = sup.removal(t)
            return 0 if r is None else r.rank

        t = min(leaving, key=lambda u: (rank(u), u))
        r = sup.removal(t)
        if r is None:
            bad = sem.violated(spec.safety, t)
            label = bad[0].label if bad else None
            why = f"violates safety {label!r}"
            return ActionReason(state, action, a.name, "leaves", witness=t, constraint=label,
                                witness_rank=0,
                                text=f"{a.name}: it can end in {fmt(t)}, which {why}")
        return ActionReason(
            state, action, a.name, "leaves", witness=t, witness_rank=r.rank,
            text=f"{a.name}: it can end in {fmt(t)}, which was removed in fixpoint round "
                 f"{r.rank} ({_kind_text(r.kind)})")
    return ActionReason(state, action, a.name, "allowed",
                        text=f"{a.name}: allowed; possible outcomes "
                             + ", ".join(fmt(t) for t in outs))


def _kind_text(kind: str) -> str:
    return ("no allowed action was left there" if kind == "deadlock"
            else "no marked state stayed reachable from it")


def explain_state(sup: Supervisor, state: int) -> StateExplanation:
    """Status of ``state`` and the reason for every action there."""
    spec = sup.spec
    sem = semantics_of(spec)
    label = spec.format_state(state)
    reasons = tuple(explain_action(sup, state, i) for i in range(len(spec.actions)))
    removal = sup.removal(state)
    violated: tuple[str, ...] = ()
    rank = kind = None
    if not sem.in_domain(state):
        status: StateStatus = "impossible"
        violated = tuple(c.label for c in sem.violated(spec.domain, state))
        text = (f"{label} never occurs: it violates the domain constraint(s) "
                + ", ".join(repr(v) for v in violated))
    elif not sem.is_safe(state):
        status = "unsafe"
        violated = tuple(c.label for c in sem.violated(spec.safety, state))
        text = f"{label} is unsafe: it violates " + ", ".join(repr(v) for v in violated)
    elif removal is not None:
        status = "removed"
        rank, kind = removal.rank, removal.kind
        text = (f"{label} is legal but was removed in fixpoint round {removal.rank}: "
                f"{_kind_text(removal.kind)}.")
        lines = [f"  - {r.text}" for r in reasons]
        text += "\n" + "\n".join(lines)
    elif sup.is_supervised(state):
        status = "supervised"
        allowed = [r.name for r in reasons if r.allowed]
        text = f"{label} is supervised; allowed: " + ", ".join(allowed)
    else:
        status = "unreachable"
        text = (f"{label} is safe, but not reachable from the initial states under the "
                "allowed actions")
    return StateExplanation(state, label, status, rank, kind, violated, reasons, text)


def explain_unrealizable(sup: Supervisor) -> list[StateExplanation]:
    """An explanation for every initial state from which no supervisor exists."""
    return [explain_state(sup, s) for s in sup.unrealizable]
