"""The control-basis layer: resources, controllers and bindings generate the core IR.

A spec declares a *control basis* (Huber & Grupen 1998) instead of writing composite
actions by hand: named resource groups, controllers with their input bindings,
admissible output bindings and objective dependencies, predicates bound to
(controller, input binding), and a composition rule. This package turns that into
core :class:`~supervisor.ir.Predicate` and :class:`~supervisor.ir.Action` values;
the loader calls :func:`generate` whenever one of :data:`TOP_LEVEL_KEYS` is present.

The TOML keys and every derivation rule are documented, with a worked example and
the argument why each encoding is exact under the core semantics, in
``docs/control-basis.md``. The package: :mod:`.basis` (the parsed values), :mod:`.schema`
(the TOML keys), :mod:`.derive` (the rules), :mod:`.names` (action names).

In short, for an action ``b_k ◁ … ◁ b_1`` (``b_1`` the dominant, bindings in priority
order) that moves the resources ``R`` (the union of the bindings' outputs):

* **pre**: the conjunction of the controllers' ``pre`` guards.
* **effect**: the dominant's predicate holds on completion - unless the binding is
  declared ``effect = "attempted"`` (the controller may stop short, e.g. at a reach
  limit): then the predicate is only modified, and whether it holds is the outcome's.
* **modifies**: every bound predicate whose objective depends on a resource in ``R``.
* **lift**: a predicate of a controller that declares ``falsified_by_moving = G`` is
  false during the action when one of its inputs is in ``R ∩ G``.
* **keep**: the predicates the dominant ``preserves`` (``self``: its own predicate;
  ``supersets``: every predicate of its controller on a superset of its inputs) stay
  true throughout *if they are true at the start* - unless the lift rule falsifies
  them (a lifted leg supports nothing, whatever the controllers do).
* **free**: every other modified predicate may take any value during the action.

``during`` is one formula over the transient valuation and cannot mention the start
state, so the conditional keep rule is compiled by cases (see :func:`derive`):
a kept predicate true in every legal start is an unconditional conjunct; one that
cannot influence transient safety, or an action whose transients are safe anyway,
needs no conjunct; otherwise the action is split into variants whose ``pre`` fixes
the start value of the kept predicates, named ``NAME @ p4`` / ``NAME @ ~p4``.
"""

from __future__ import annotations

from supervisor.spec.controlbasis.basis import TOP_LEVEL_KEYS, Basis, Controller, Primitive
from supervisor.spec.controlbasis.derive import (
    Derivation,
    Expansion,
    Logic,
    compatible,
    composites,
    derive,
    expand,
    falsified_by,
    generate,
    modified_by,
    moved_by,
    preserved_by,
    primitives,
)
from supervisor.spec.controlbasis.names import parse_action_name
from supervisor.spec.controlbasis.schema import parse_basis

__all__ = [
    "TOP_LEVEL_KEYS",
    "Basis",
    "Controller",
    "Derivation",
    "Expansion",
    "Logic",
    "Primitive",
    "compatible",
    "composites",
    "derive",
    "expand",
    "falsified_by",
    "generate",
    "modified_by",
    "moved_by",
    "parse_action_name",
    "parse_basis",
    "preserved_by",
    "primitives",
]
