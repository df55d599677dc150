"""Named subsets of the quadruped's actions, chosen by their controller bindings.

A learner may be given fewer actions than the spec generates (482 for
``specs/quadruped.toml``); the supervisor is then compiled for the subset. The sets, by the
kinds of binding they keep (docs/results.md, "Walking"):

* ``paper``: every action of the spec;
* ``gait``: what the hand-written ``WALK_GAIT`` uses - a body shift onto a triangle with the
  rotation of all legs subordinate (``Φ2[φ|0123] ◁ Φ1[xy|S]``), a foot placement on a
  triangle (``Φ1[l|S]``) and a leg's return to its posture (``Φ2[l|l]``);
* ``walk``: ``gait`` and the plain shifts onto a triangle (``Φ1[xy|S]``);
* ``straight``: ``gait`` with the plain shifts instead of the turning ones;
* ``restricted``: every primitive, and every composite with ``Φ2[φ|0123]`` subordinate to a
  contact controller;
* ``shift-reset``: no foot placement - body shifts (plain or with ``Φ2[φ|0123]``
  subordinate), returns to posture and the rotation of all legs;
* ``crawl``: the plain shifts onto a triangle and the single legs' posture controllers
  (``Φ2[l|l]``), the actions of the crawl under stride goals (docs/results.md, "A crawl of
  the predicate state").
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable

from sim.controllers import BODY_PHI, BODY_XY, CONTACT, LEGS, POSTURE
from supervisor.ir import Action, Binding, Spec

ALL_LEGS = tuple(LEGS)


def _shift(b: Binding, triangle: bool = True) -> bool:
    return (b.controller == CONTACT and tuple(b.outputs) == BODY_XY
            and (len(b.inputs) == 3 or not triangle))


def _place(b: Binding) -> bool:
    return (b.controller == CONTACT and len(b.outputs) == 1 and b.outputs[0] in LEGS
            and len(b.inputs) == 3)


def _return(b: Binding) -> bool:
    return b.controller == POSTURE and len(b.inputs) == 1 and tuple(b.outputs) == tuple(b.inputs)


def _turn_all(b: Binding) -> bool:
    return (b.controller == POSTURE and tuple(b.outputs) == BODY_PHI
            and tuple(b.inputs) == ALL_LEGS)


def _turning_shift(a: Action) -> bool:
    return len(a.bindings) == 2 and _shift(a.bindings[0]) and _turn_all(a.bindings[1])


def _one(a: Action, *tests: Callable[[Binding], bool]) -> bool:
    return len(a.bindings) == 1 and any(t(a.bindings[0]) for t in tests)


def keeps_gait(a: Action) -> bool:
    return _turning_shift(a) or _one(a, _place, _return)


def keeps_walk(a: Action) -> bool:
    return keeps_gait(a) or _one(a, _shift)


def keeps_straight(a: Action) -> bool:
    return _one(a, _shift, _place, _return)


def keeps_restricted(a: Action) -> bool:
    if len(a.bindings) == 1:
        return True
    return (len(a.bindings) == 2 and a.bindings[0].controller == CONTACT
            and _turn_all(a.bindings[1]))


def keeps_crawl(a: Action) -> bool:
    return _one(a, _shift, _return)


def keeps_shift_reset(a: Action) -> bool:
    if len(a.bindings) == 2:
        return _shift(a.bindings[0], triangle=False) and _turn_all(a.bindings[1])
    return _one(a, lambda b: _shift(b, triangle=False), _return, _turn_all)


ACTION_SETS: dict[str, Callable[[Action], bool]] = {
    "gait": keeps_gait,
    "walk": keeps_walk,
    "straight": keeps_straight,
    "restricted": keeps_restricted,
    "shift-reset": keeps_shift_reset,
    "crawl": keeps_crawl,
}
NAMES: tuple[str, ...] = ("paper", *ACTION_SETS)


def action_subset(spec: Spec, name: str) -> Spec:
    """``spec`` with only the actions of the set ``name`` (``paper``: all of them)."""
    if name == "paper":
        return spec
    keep = ACTION_SETS.get(name)
    if keep is None:
        close = difflib.get_close_matches(name, NAMES, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown action set {name!r}{hint}; expected one of "
                         f"{', '.join(NAMES)}")
    kept = tuple(a for a in spec.actions if keep(a))
    if not kept:
        raise ValueError(f"the action set {name!r} keeps none of {spec.name}'s actions")
    return dataclasses.replace(spec, actions=kept, name=f"{spec.name}-{name}")
