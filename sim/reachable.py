"""Every configuration the ideal robot reaches under a supervisor, and whether the predicate
state determines what each action does there.

:func:`enumerate_reachable` runs a breadth-first search over the configurations of the
ideal (kinematic) robot from its reset: from each one it executes every action the
supervisor allows (``QuadrupedDedsEnv.save_state`` / ``restore_state``), and a successor
whose configuration it has not seen is searched in turn. A configuration is the predicate
state and the command the next activation starts from, taken relative to the body (the
ideal robot's motion does not depend on where on the flat ground it stands or which way it
faces), rounded to ``decimals`` digits of a metre.

If the search ends before ``limit`` configurations, the set it found is every configuration
the supervised robot can reach, and the table it built holds every (state, action) the
supervisor can meet with every outcome it can have. The abstraction is then *deterministic*
when each (state, action) has a single successor state, so the predicate state is an exact
(Markov) model of the robot: no history can change what an action does. With rewards too,
each (state, action) also has a single reward.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from sim.env import QuadrupedDedsEnv, SupervisorLike

#: configurations searched before the search gives up (a set this large is not a finite
#: abstraction the predicates could name)
DEFAULT_LIMIT = 20_000
#: the configuration's rounding, in digits of a metre (a micrometre)
DEFAULT_DECIMALS = 6


@dataclass(frozen=True)
class Transition:
    """What one (state, action) did from every configuration in which it was taken."""

    state: int
    action: int
    successors: tuple[int, ...]  # sorted
    rewards: tuple[float, ...]  # sorted, rounded to REWARD_DECIMALS
    configurations: int  # how many configurations took it


#: a reward's rounding (the rewards are of order 1: a micro-unit)
REWARD_DECIMALS = 6


@dataclass(frozen=True)
class Reachability:
    """The result of :func:`enumerate_reachable`."""

    configurations: int
    complete: bool  # the search ended before its limit: every reachable one was found
    transitions: tuple[Transition, ...]  # by (state, action)
    activations: int
    falls: int
    unsupervised: int  # successors outside the supervisor's states
    at_limit: int  # activations that stopped at a limit
    limit: int
    decimals: int

    @property
    def states(self) -> tuple[int, ...]:
        """The predicate states reached (sorted)."""
        return tuple(sorted({t.state for t in self.transitions}))

    @property
    def nondeterministic(self) -> tuple[Transition, ...]:
        """The (state, action) pairs with more than one successor state."""
        return tuple(t for t in self.transitions if len(t.successors) > 1)

    @property
    def reward_varies(self) -> tuple[Transition, ...]:
        """The (state, action) pairs with more than one reward."""
        return tuple(t for t in self.transitions if len(t.rewards) > 1)

    @property
    def deterministic(self) -> bool:
        """Every reachable configuration was found and each (state, action) has one
        successor state."""
        return self.complete and not self.nondeterministic

    def to_dict(self, names: Callable[[int], str] | None = None,
                actions: Callable[[int], str] | None = None) -> dict[str, Any]:
        def st(s: int) -> Any:
            return s if names is None else names(s)

        def ac(a: int) -> Any:
            return a if actions is None else actions(a)

        return {
            "configurations": self.configurations, "complete": self.complete,
            "deterministic": self.deterministic, "states": len(self.states),
            "pairs": len(self.transitions), "activations": self.activations,
            "falls": self.falls, "unsupervised": self.unsupervised,
            "at_limit": self.at_limit, "limit": self.limit, "decimals": self.decimals,
            "nondeterministic": [
                {"state": st(t.state), "action": ac(t.action),
                 "successors": [st(s) for s in t.successors]}
                for t in self.nondeterministic],
            "reward_varies": [
                {"state": st(t.state), "action": ac(t.action), "rewards": list(t.rewards)}
                for t in self.reward_varies],
        }


def configuration(env: QuadrupedDedsEnv, decimals: int = DEFAULT_DECIMALS) -> tuple[Any, ...]:
    """The env's configuration as :func:`enumerate_reachable` tells configurations apart:
    its predicate state and the next activation's command (each foot in the body frame,
    the body's height), rounded."""
    ref = env.start_reference()
    c, s = math.cos(ref.phi), math.sin(ref.phi)
    out: list[Any] = [env.state, round(ref.z, decimals)]
    for f in ref.feet:
        dx, dy = f[0] - ref.x, f[1] - ref.y
        out += [round(c * dx + s * dy, decimals), round(-s * dx + c * dy, decimals),
                round(f[2], decimals)]
    return tuple(out)


def enumerate_reachable(
    env: QuadrupedDedsEnv, supervisor: SupervisorLike, *, limit: int = DEFAULT_LIMIT,
    decimals: int = DEFAULT_DECIMALS, seed: int = 0,
    reward: Callable[[Mapping[str, Any]], float] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Reachability:
    """Search every configuration ``env`` (the ideal robot) reaches from its reset under
    ``supervisor`` (module doc). ``reward(info)`` is the reward compared per (state,
    action), from a step's info (None: the one ``env.step`` returns).
    ``progress(found, queued)`` is called after each configuration is expanded."""
    if env.backend_kind != "kinematic":
        raise ValueError("the enumeration needs the ideal robot (backend 'kinematic'): "
                         "PyBullet's configurations are not exactly repeatable")
    if limit < 1:
        raise ValueError(f"limit must be >= 1, not {limit}")
    env.reset(seed=seed)
    start = configuration(env, decimals)
    saved = {start: env.save_state()}
    queue = deque([start])
    table: dict[tuple[int, int], tuple[set[int], set[float], list[int]]] = {}
    activations = falls = unsupervised = at_limit = 0
    complete = True
    while queue:
        key = queue.popleft()
        here = saved[key]
        env.restore_state(here)
        state = env.state
        if not supervisor.is_supervised(state):
            continue
        for action in supervisor.allowed(state):
            env.restore_state(here)
            falls0 = env.falls
            _obs, r, _term, _trunc, info = env.step(action)
            if reward is not None:
                r = reward(info)
            activations += 1
            if env.falls > falls0:
                falls += 1
            if info.get("at_limit"):
                at_limit += 1
            outcome = env.state
            if not supervisor.is_supervised(outcome):
                unsupervised += 1
            succ, rewards, count = table.setdefault((state, action), (set(), set(), [0]))
            succ.add(outcome)
            rewards.add(round(float(r), REWARD_DECIMALS))
            count[0] += 1
            nxt = configuration(env, decimals)
            if nxt not in saved:
                if len(saved) >= limit:
                    complete = False
                    continue
                saved[nxt] = env.save_state()
                queue.append(nxt)
        if progress is not None:
            progress(len(saved), len(queue))
    transitions = tuple(
        Transition(s, a, tuple(sorted(succ)), tuple(sorted(rw)), n[0])
        for (s, a), (succ, rw, n) in sorted(table.items()))
    return Reachability(len(saved), complete, transitions, activations, falls,
                        unsupervised, at_limit, limit, decimals)


def transition_table(r: Reachability) -> Mapping[tuple[int, int], Transition]:
    """``r``'s transitions by (state, action)."""
    return {(t.state, t.action): t for t in r.transitions}
