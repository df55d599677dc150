"""The named action subsets against a second implementation that reads the action names."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sim.action_sets import ACTION_SETS, NAMES, action_subset
from sim.gaits import TURN_GAIT, WALK_GAIT
from supervisor import compile_spec, load_spec

SPEC = Path(__file__).resolve().parents[2] / "specs" / "quadruped.toml"

# -- the oracle: the same sets, chosen by parsing the printed names ------------------------
ROTATION_SUB = "Φ2[φ|0123]"


def keeps_restricted(name: str) -> bool:
    """The restricted set: every primitive, and composites with ``Φ2[φ|0123]`` subordinate
    to a contact (Φ1) controller."""
    base = name.split("@", maxsplit=1)[0].strip()
    if "◁" not in base:
        return True
    sub, dom = (x.strip() for x in base.split("◁"))
    return sub == ROTATION_SUB and dom.startswith("Φ1")


def keeps_shift_reset(name: str) -> bool:
    """The shift-reset set: no foot placements by Φ1; the body shifts onto a stance (Φ1 on
    xy, alone or with ``Φ2[φ|0123]`` subordinate) and a leg returns to its neutral posture
    (``Φ2[l|l]``), or the body turns to balance all legs (``Φ2[φ|0123]``)."""
    base = name.split("@", maxsplit=1)[0].strip()
    if "◁" in base:
        sub, dom = (x.strip() for x in base.split("◁"))
        return sub == ROTATION_SUB and dom.startswith("Φ1[xy|")
    if base.startswith("Φ1["):
        return base.startswith("Φ1[xy|")
    out, legs = base[3:-1].split("|")
    return out == legs or (out == "φ" and legs == "0123")


def keeps_gait(name: str) -> bool:
    """The gait set: only the kinds of action ``WALK_GAIT`` uses - a body shift onto a
    triangle with the rotation subordinate (``Φ2[φ|0123] ◁ Φ1[xy|S]``), a foot placement
    on a triangle (``Φ1[l|S]``) and a leg's return to its neutral posture (``Φ2[l|l]``)."""
    base = name.split("@", maxsplit=1)[0].strip()
    if "◁" in base:
        sub, dom = (x.strip() for x in base.split("◁"))
        return sub == ROTATION_SUB and dom.startswith("Φ1[xy|") and len(dom) == 10
    if base.startswith("Φ1["):
        return not base.startswith("Φ1[xy|") and len(base) == 9
    out, legs = base[3:-1].split("|")
    return base.startswith("Φ2[") and out == legs


def keeps_walk(name: str) -> bool:
    """The walk set: the gait set and the plain body shifts onto a triangle (``Φ1[xy|S]``,
    which do not turn the body), so a learner may walk with or without turning."""
    base = name.split("@", maxsplit=1)[0].strip()
    return keeps_gait(name) or (base.startswith("Φ1[xy|") and len(base) == 10)


def keeps_straight(name: str) -> bool:
    """The straight set: the gait set with plain body shifts (``Φ1[xy|S]``) instead of the
    shifts with the rotation subordinate - nothing in it turns the body on purpose."""
    base = name.split("@", maxsplit=1)[0].strip()
    return ((keeps_gait(name) and "◁" not in base)
            or (base.startswith("Φ1[xy|") and len(base) == 10))


def keeps_crawl(name: str) -> bool:
    """The crawl set: plain shifts onto a triangle and the single legs' posture controllers
    on their own leg, nothing else."""
    base = name.split("@", maxsplit=1)[0].strip()
    return ((base.startswith("Φ1[xy|") and len(base) == 10)
            or re.fullmatch(r"Φ2\[(\d)\|\1\]", base) is not None)


BY_NAME = {"restricted": keeps_restricted, "shift-reset": keeps_shift_reset, "gait": keeps_gait,
           "walk": keeps_walk, "straight": keeps_straight, "crawl": keeps_crawl}




@pytest.fixture(scope="module")
def spec():  # type: ignore[no-untyped-def]
    return load_spec(SPEC)


@pytest.mark.parametrize("name", sorted(ACTION_SETS))
def test_each_set_keeps_what_the_names_say(spec, name: str) -> None:  # type: ignore[no-untyped-def]
    sub = action_subset(spec, name)
    assert [a.name for a in sub.actions] == [a.name for a in spec.actions if BY_NAME[name](a.name)]
    assert sub.name == f"{spec.name}-{name}"
    compile_spec(sub)  # a valid spec: the supervisor can be compiled for it


def test_the_gait_set_holds_the_hand_gait_and_the_sizes(spec) -> None:  # type: ignore[no-untyped-def]
    sizes = {n: len(action_subset(spec, n).actions) for n in ACTION_SETS}
    assert sizes == {"gait": 24, "walk": 32, "straight": 24, "restricted": 64, "shift-reset": 24,
                     "crawl": 12}
    gait = action_subset(spec, "gait")
    for nm in WALK_GAIT.cycle:
        assert gait.action_variants(nm), nm
    # the turning gait places feet with the rotation subordinate: not in the gait set
    with pytest.raises(KeyError, match="unknown action"):
        for nm in (*TURN_GAIT.prelude, *TURN_GAIT.cycle):
            gait.action_variants(nm)
    assert action_subset(spec, "paper") is spec


def test_an_unknown_set_is_refused_with_a_suggestion(spec) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="did you mean 'gait'") as e:
        action_subset(spec, "gaitt")
    assert all(n in str(e.value) for n in NAMES)
