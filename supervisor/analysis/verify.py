"""An independent checker of compiled supervisors.

It never calls a synthesis engine: it re-evaluates the definitions literally
(:mod:`supervisor.analysis.semantics`: truth tables as Python-integer bitsets, one frame class
at a time) against the automaton it is given, which may come from a JSON file, and
proves:

* soundness — every state and every transient of every allowed action is legal/safe;
* closure — every successor is a supervised state, and the listed successors are
  exactly S(s, a);
* no deadlock — every state has an allowed action;
* initial coverage — every initial state is supervised or reported unrealizable, and
  every state is reachable from the initial ones;
* maximality — every action that is allowed with respect to the safe set is listed,
  and every removed state's removal is justified by the states removed before it;
* nonblocking (with ``marked``) — a marked state is reachable from every state.
"""

from __future__ import annotations

from collections import defaultdict, deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from sympy.logic.boolalg import Boolean

from supervisor.analysis.semantics import Semantics
from supervisor.automaton import Supervisor
from supervisor.logic.bits import members as _members


@dataclass(frozen=True)
class Finding:
    check: str
    state: int | None
    action: str | None
    message: str


@dataclass(frozen=True)
class VerifyReport:
    """The result of :func:`verify`: ``ok`` when no check failed."""

    spec: str
    checks: tuple[tuple[str, int], ...]
    findings: tuple[Finding, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not self.findings

    def to_dict(self) -> dict[str, object]:
        return {"spec": self.spec, "ok": self.ok,
                "checks": dict(self.checks),
                "findings": [f.__dict__ for f in self.findings]}

    def text(self, limit: int = 20) -> str:
        lines = [f"verify {self.spec}: {'OK' if self.ok else 'FAILED'}"]
        for name, count in self.checks:
            bad = sum(1 for f in self.findings if f.check == name)
            lines.append(f"  {'✗' if bad else '✓'} {name:<14} {count:>8} checked"
                         + (f", {bad} failed" if bad else ""))
        for f in self.findings[:limit]:
            lines.append(f"  - [{f.check}] {f.message}")
        if len(self.findings) > limit:
            lines.append(f"  … {len(self.findings) - limit} more findings")
        return "\n".join(lines)


def verify(sup: Supervisor, *, max_findings: int = 1000) -> VerifyReport:
    """Check ``sup`` against its spec's definitions; see the module docstring."""
    spec = sup.spec
    sem = Semantics(spec)
    fmt = spec.format_state
    findings: list[Finding] = []
    counts: dict[str, int] = defaultdict(int)

    def fail(check: str, state: int | None, action: int | None, message: str) -> None:
        if len(findings) < max_findings:
            name = None if action is None else spec.actions[action].name
            findings.append(Finding(check, state, name, message))

    supervised = set(sup.states)
    removed = {r.state: r for r in sup.removed}

    def in_x(t: int) -> bool:
        return sem.is_legal(t) and t not in removed

    sup_bits = _bits(sup.states)
    x_bits = sem.legal_bits & ~_bits(removed)
    unsafe = sem.full ^ sem.safe_bits
    n_actions = len(spec.actions)
    listed = [0] * n_actions  # per action: the supervised states that list it
    for s in sup.states:
        counts["soundness"] += 1
        if not sem.is_legal(s):
            fail("soundness", s, None, f"supervised state {fmt(s)} is not legal")
        if s in removed:
            fail("soundness", s, None, f"supervised state {fmt(s)} is also listed as removed")
        counts["deadlock"] += 1
        acts = sup.allowed(s)
        if not acts:
            fail("deadlock", s, None, f"no action is allowed at {fmt(s)}")
        for a in acts:
            listed[a] |= 1 << s

    # per action and frame class: transients safe, outcomes non-empty and inside the
    # supervised states (closure) / the safe set (maximality); S(s, a) and the transient
    # verdict are the same for every start of a class, only ``pre`` is per start
    succ_bits: dict[tuple[int, int], int] = {}
    for a, action in enumerate(spec.actions):
        during, effect = sem.table(action.during), sem.table(action.effect)
        pre = sem.table(action.pre)
        ok_sup = ok_x = 0
        for base in sem.classes(a):
            frame = sem.frame_bits(base, a)
            outs = frame & sem.domain_bits & effect
            succ_bits[base, a] = outs
            if not outs or frame & sem.domain_bits & during & unsafe:
                continue
            if not outs & ~sup_bits:
                ok_sup |= frame
            if not outs & ~x_bits:
                ok_x |= frame
        mine = listed[a]
        k = mine.bit_count()
        counts["transients"] += k
        counts["closure"] += k
        counts["maximality"] += (sup_bits & ~mine).bit_count()
        for s in _members(mine & ~(ok_sup & pre)):
            _pair_findings(sem, sup, s, a, supervised, fail)
        for s in _members(ok_x & pre & sup_bits & ~mine):
            fail("maximality", s, a, f"allowed at {fmt(s)} with respect to the safe set "
                                     "but not listed")
        for base in sem.classes(a):  # the automaton's successor sets against S(s, a)
            here = mine & sem.frame_bits(base, a)  # the class's states that list a
            if not here:
                continue
            s = (here & -here).bit_length() - 1  # S(s, a) is the same for the whole class
            got = tuple(sup.successors(s, a))
            want = succ_bits[base, a]
            if _bits(got) != want or len(got) != want.bit_count():
                fail("closure", s, a, f"listed successors at {fmt(s)} differ from S(s,a): "
                                      f"{len(got)} listed, {want.bit_count()} by definition")

    # removed states: legal, and removal forced by the states removed before them
    by_rank: dict[int, list[int]] = defaultdict(list)
    for r in sup.removed:
        by_rank[r.rank].append(r.state)
    for r in sup.removed:
        counts["maximality"] += 1
        if not sem.is_legal(r.state):
            fail("maximality", r.state, None, f"removed state {fmt(r.state)} is not legal")
            continue

        def before(t: int, rank: int = r.rank) -> bool:
            rt = removed.get(t)
            return sem.is_legal(t) and (rt is None or rt.rank >= rank)

        if r.kind == "deadlock":
            for a in range(len(spec.actions)):
                if _allowed_wrt(sem, r.state, a, before):
                    fail("maximality", r.state, a,
                         f"{fmt(r.state)} was removed in round {r.rank} although this action "
                         "was still allowed")
                    break
    for rank, states in by_rank.items():
        blocking = [s for s in states if removed[s].kind == "blocking"]
        if blocking and spec.marked is not None:
            def alive(t: int, rank: int = rank) -> bool:
                rt = removed.get(t)
                return sem.is_legal(t) and (rt is None or rt.rank >= rank)

            can = _coreach(sem, spec.marked, alive, len(spec.actions))
            for s in blocking:
                if s in can:
                    fail("maximality", s, None, f"{fmt(s)} was removed as blocking in round "
                                                f"{rank} although a marked state is reachable")

    # initial coverage and reachability
    counts["initial"] += 1
    initial = set(sup.initial)
    unreal = set(sup.unrealizable)
    for s in initial:
        if s not in supervised:
            fail("initial", s, None, f"initial state {fmt(s)} is not in the state set")
        if not sem.is_initial(s):
            fail("initial", s, None, f"{fmt(s)} is listed as initial but is not")
    for s in unreal:
        if in_x(s):
            fail("initial", s, None, f"{fmt(s)} is reported unrealizable but is in the safe set")
    for s in range(1 << spec.n) if spec.n <= 20 else ():
        if sem.is_initial(s) and s not in initial and s not in unreal:
            counts["initial"] += 1
            fail("initial", s, None, f"initial state {fmt(s)} is neither supervised nor "
                                     "reported unrealizable")
    # reachability and nonblocking over bitsets: reach[s] = the union of S(s, a) over the
    # actions allowed at s (from the definitional successor sets above)
    reach: dict[int, int] = {}
    for s in sup.states:
        union = 0
        for a in sup.allowed(s):
            union |= succ_bits[s & ~sem.mask_of(a), a]
        reach[s] = union
    seen_bits = frontier = _bits(initial)
    while frontier:
        nxt = 0
        for s in _members(frontier):
            nxt |= reach.get(s, 0)
        frontier = nxt & ~seen_bits
        seen_bits |= frontier
    counts["reachability"] += len(supervised)
    for s in sorted(supervised):
        if not seen_bits >> s & 1:
            fail("reachability", s, None, f"{fmt(s)} is not reachable from an initial state")

    # nonblocking
    if spec.marked is not None:
        co = _bits(s for s in sup.states if sem.holds(spec.marked, s))
        grew = True
        while grew:  # add every state with a successor that can reach a marked state
            grew = False
            for s, union in reach.items():
                if union & co and not co >> s & 1:
                    co |= 1 << s
                    grew = True
        counts["nonblocking"] += len(supervised)
        for s in sorted(supervised):
            if not co >> s & 1:
                fail("nonblocking", s, None, f"no marked state is reachable from {fmt(s)}")

    # the counts the supervisor reports: legal states, and the greatest safe set (legal
    # states less the removed ones)
    counts["counts"] += 2
    legal_n = sem.legal_bits.bit_count()
    if sup.legal_count != legal_n:
        fail("counts", None, None, f"{sup.legal_count} legal states are reported; the "
             f"constraints admit {legal_n}")
    if sup.safe_count != legal_n - len(sup.removed):
        fail("counts", None, None, f"{sup.safe_count} safe states are reported; the legal "
             f"states less the removed ones are {legal_n - len(sup.removed)}")

    order = ("soundness", "transients", "closure", "deadlock", "maximality", "initial",
             "reachability", "nonblocking", "counts")
    checks = tuple((k, counts[k]) for k in order if k in counts)
    return VerifyReport(spec.name, checks, tuple(findings))


def _bits(states: Iterable[int]) -> int:
    out = 0
    for s in states:
        out |= 1 << s
    return out


def _pair_findings(sem: Semantics, sup: Supervisor, s: int, a: int, supervised: set[int],
                   fail: Callable[[str, int | None, int | None, str], None]) -> None:
    """The detailed findings of one listed (state, action) pair that is not allowed."""
    fmt = sem.spec.format_state
    if not sem.holds(sem.spec.actions[a].pre, s):
        fail("transients", s, a, f"allowed at {fmt(s)} although its pre is false")
    if not sem.transients_safe(s, a):
        t = next(t for t in sem.transients(s, a) if not sem.is_safe(t))
        fail("transients", s, a, f"transient {fmt(t)} of an allowed action at {fmt(s)} "
                                 "is unsafe")
    expected = sem.outcomes(s, a)
    if not expected:
        fail("closure", s, a, f"allowed at {fmt(s)} with no possible outcome")
    outside = [t for t in expected if t not in supervised]
    if outside:
        fail("closure", s, a, f"outcome {fmt(outside[0])} at {fmt(s)} is not supervised")


def _allowed_wrt(sem: Semantics, s: int, a: int, member: Callable[[int], bool]) -> bool:
    """The definition of *allowed* at ``s`` with respect to the set ``member`` (a predicate)."""
    action = sem.spec.actions[a]
    if not sem.holds(action.pre, s):
        return False
    if not sem.transients_safe(s, a):
        return False
    outs = sem.outcomes(s, a)
    return bool(outs) and all(member(t) for t in outs)


def _coreach(sem: Semantics, marked: Boolean, alive: Callable[[int], bool],
             n_actions: int) -> set[int]:
    """States in ``alive`` that reach a marked ``alive`` state via allowed actions."""
    states = [s for s in range(1 << sem.spec.n) if alive(s)]
    pred: dict[int, set[int]] = defaultdict(set)
    for s in states:
        for a in range(n_actions):
            if _allowed_wrt(sem, s, a, alive):
                for t in sem.outcomes(s, a):
                    pred[t].add(s)
    co = {s for s in states if sem.holds(marked, s)}
    queue = deque(co)
    while queue:
        t = queue.popleft()
        for s in pred[t]:
            if s not in co:
                co.add(s)
                queue.append(s)
    return co
