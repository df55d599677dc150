"""The quadruped's spec: ``specs/quadruped.toml``, shipped with the package, is the one source
of its predicates, controllers, bindings and action names.

:func:`catalogue` gives the physically distinct actions of a control-basis spec (its
variants ``NAME @ p7`` / ``NAME @ ~p7`` run the same controllers and differ only in their
guard), constraint-free: the set :func:`sim.audit.explore` runs before a spec's constraints
are written.
"""

from __future__ import annotations

import dataclasses
import functools
from importlib import resources
from pathlib import Path

import sympy

from supervisor import Spec, load_spec
from supervisor.errors import did_you_mean
from supervisor.ir import Action
from supervisor.spec.controlbasis.basis import VARIANT_ASCII, VARIANT_SYMBOL

#: the specs shipped with the package (``sim/data``, links to ``specs/``), by name:
#: ``quadruped`` is the paper's full control basis (482 actions), ``quadruped_crawl`` its
#: walking basis (12 actions: body shifts onto a triangle, single legs to their posture),
#: ``quadruped_walk`` the walking basis with reach predicates, ``quadruped_limit`` with limit
#: predicates (both the same 12 actions), ``quadruped_follow`` the walking basis whose
#: footholds follow the foot placed before them (the same predicates and actions; its start
#: says which foothold is not held)
SHIPPED_SPECS: tuple[str, ...] = ("quadruped", "quadruped_crawl", "quadruped_walk",
                                  "quadruped_limit", "quadruped_follow")


def shipped_spec_path(name: str) -> str:
    """The absolute path of the shipped spec ``name`` (one of :data:`SHIPPED_SPECS`)."""
    if name not in SHIPPED_SPECS:
        raise ValueError(f"no shipped spec {name!r}{did_you_mean(name, SHIPPED_SPECS)}; the "
                         f"shipped specs are {', '.join(SHIPPED_SPECS)}")
    return str(Path(str(resources.files("sim") / "data" / f"{name}.toml")).resolve())


def default_spec_path() -> str:
    """The absolute path of the shipped quadruped spec (the full control basis)."""
    return shipped_spec_path("quadruped")


@functools.lru_cache(maxsize=1)
def quadruped_spec() -> Spec:
    """The paper's quadruped (``specs/quadruped.toml``), loaded once."""
    return load_spec(default_spec_path())


def check_robot_spec(spec: Spec) -> None:
    """Raise ValueError unless the robot can run ``spec``: every predicate a contact,
    posture or reach predicate on legs, every action bound to the quadruped's controllers."""
    from sim.controllers import controllers_of
    from sim.predicates import PredicateRule

    for p in spec.predicates:
        PredicateRule.from_predicate(p)
    for a in spec.actions:
        controllers_of(a)


def catalogue(spec: Spec | None = None, composites: bool = True) -> Spec:
    """``spec``'s distinct controller compositions as actions with ``pre``, ``during`` and
    ``effect`` true, in the spec's order, and no constraints (default: the quadruped).
    ``composites=False``: the primitives only."""
    spec = quadruped_spec() if spec is None else spec
    seen: set[tuple[object, ...]] = set()
    out: list[Action] = []
    for a in spec.actions:
        if not a.bindings or a.bindings in seen or (not composites and len(a.bindings) > 1):
            continue
        seen.add(a.bindings)
        name = a.name.split(VARIANT_SYMBOL)[0]
        alias = a.alias.split(VARIANT_ASCII)[0] if a.alias else None
        out.append(Action(name=name, alias=alias, doc=a.doc, pre=sympy.true,
                          during=sympy.true, effect=sympy.true, bindings=a.bindings))
    return dataclasses.replace(
        spec, name=f"{spec.name}-catalogue", actions=tuple(out), domain=(), safety=(),
        initial=None, marked=None,
        doc=f"the distinct controller compositions of {spec.name}, constraint-free")
