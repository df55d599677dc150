"""Model audit and empirical semantics (short runs; the long ones are marked slow)."""

from __future__ import annotations

import itertools
import json
from typing import Any

import pytest

from sim.audit import HeuristicSupervisor, explore, run_audit
from sim.audit_report import action_kind, format_semantics, predicate_role
from sim.controllers import controllers_of
from sim.predicates import PredicateRule
from sim.spec import catalogue

SPEC = catalogue()


class Everything(HeuristicSupervisor):
    """Heuristic safety, and every outcome predicted."""


class Nothing(HeuristicSupervisor):
    def successors(self, state: int, action: int) -> tuple[int, ...]:
        return ()


def test_audit_counts_predicted_transitions() -> None:
    rep = run_audit(SPEC, Everything(SPEC), steps=12, seed=1)
    assert rep.transitions_observed == 12 == rep.predicted
    assert rep.unpredicted == () and rep.falls == 0 and rep.ok
    assert rep.activations_per_second > 0
    d = rep.to_dict()
    json.dumps(d)
    assert d["semantics"]["actions"] and d["semantics"]["kinds"]


def test_audit_lists_unpredicted_transitions() -> None:
    rep = run_audit(SPEC, Nothing(SPEC), steps=6, seed=2)
    assert rep.predicted == 0
    assert sum(t.count for t in rep.unpredicted) == 6
    t = rep.unpredicted[0]
    assert t.action_name == SPEC.actions[t.action].name
    assert set(t.state_names) == set(SPEC.true_in(t.state))
    assert not rep.ok


def test_roles_and_kinds() -> None:
    a = SPEC.actions[SPEC.action_index("phi2[phi|0123]<phi1[0|012]")]
    ctrls = controllers_of(a)
    assert action_kind(ctrls) == "Φ2[φ|4] ◁ Φ1[leg∈S|3]"
    rules = [PredicateRule.from_predicate(p) for p in SPEC.predicates]
    roles = [predicate_role(r, ctrls) for r in rules]
    assert roles[3] == "contact(input)"  # p4 = contact{0,1,2}
    assert roles[0] == "contact(support: others of moved leg)"  # p1 = contact{1,2,3}
    assert roles[4] == "contact(all four)"
    assert roles[5] == "posture(moved leg)" and roles[9] == "posture(input)"


def test_heuristic_supervisor_applies_the_paper_safety_rule() -> None:
    h = HeuristicSupervisor(SPEC)
    start = SPEC.mask(["p5", "p6", "p7", "p8", "p9", "p10"])
    names = {SPEC.actions[a].name for a in h.allowed(start)}
    assert "Φ1[xy|123]" in names
    assert not any("Φ1[0|" in n or "Φ2[0|0]" in n for n in names)  # no leg may be lifted
    p1 = SPEC.mask(["p1", "p5"])
    names = {SPEC.actions[a].name for a in h.allowed(p1)}
    assert "Φ2[φ|0123] ◁ Φ1[0|012]" in names and "Φ2[1|1]" not in names


@pytest.mark.slow
def test_heuristic_exploration_never_falls() -> None:
    rep = explore(SPEC, steps=600, seed=3)
    assert rep.falls == 0
    assert format_semantics(rep.semantics)


def test_sticky_audit_repeats_actions_and_reports_the_reach() -> None:
    import math

    from sim.audit import foot_reach
    from sim.env import QuadrupedDedsEnv

    env = QuadrupedDedsEnv(SPEC)
    picked: list[int] = []
    real_step = env.step

    def step(a: int) -> Any:
        picked.append(a)
        return real_step(a)

    env.step = step  # type: ignore[method-assign,assignment]
    rep = run_audit(SPEC, Everything(SPEC), steps=40, seed=3, env=env, stick=0.9)
    repeats = sum(a == b for a, b in itertools.pairwise(picked))
    assert repeats >= 20 and rep.stick == 0.9  # uniform choice among ~30 would repeat ~1
    # the reach figure against a direct computation on the neutral stance
    env.reset(seed=0)
    m = env.measurement
    p = env.robot
    want = max(math.hypot(m.feet[i][0] - m.body[0] - p.hip_position(i)[0],
                          m.feet[i][1] - m.body[1] - p.hip_position(i)[1]) for i in range(4))
    assert foot_reach(p, m) == pytest.approx(want, abs=1e-6)  # yaw 0 at reset
    assert 0.1 < rep.max_foot_reach < 0.3
    env.close()
