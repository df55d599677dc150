"""The quadruped's learner features: where the feet stand relative to the body.

The DEDS state says which stances are stable, not where the feet are; a walking learner may
be shown that too (``deds learn --feature``). ``feet``: each foot's fore-aft band relative
to its neutral position in the body frame (``info["foot_bands"]``, 256 values, see
:func:`sim.observations.foot_bands`); ``feet+moved``: also whether the last activation
moved the body (512 values). ``none`` and ``moved`` are the generic ones of
:mod:`supervisor.learning.memory`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, get_args

from sim.errors import FeatureError
from supervisor.errors import did_you_mean
from supervisor.learning.memory import NO_FEATURE, Feature, MovedFeature, moved

FeatureName = Literal["none", "moved", "feet", "feet+moved"]
FEATURES: tuple[FeatureName, ...] = get_args(FeatureName)



def _bands(name: str, info: Mapping[str, Any]) -> int:
    if "foot_bands" not in info:
        raise FeatureError(f"feature {name!r} needs info['foot_bands'] (the quadruped env's "
                           "foot configuration); this environment does not report it")
    return int(info["foot_bands"])


def _describe_bands(value: int) -> str:
    bands = value & 0xFF
    return "feet " + "".join(str(bands >> (2 * (3 - leg)) & 3) for leg in range(4))


@dataclass(frozen=True)
class FootBands:
    """Each foot's fore-aft band (leg 0 in the highest two bits)."""

    name: str = "feet"

    def value(self, info: Mapping[str, Any]) -> int:
        return _bands(self.name, info)

    def describe(self, value: int) -> str:
        return _describe_bands(value)


@dataclass(frozen=True)
class FootBandsMoved:
    """The foot bands and, in bit 8, whether the last activation moved the body."""

    name: str = "feet+moved"

    def value(self, info: Mapping[str, Any]) -> int:
        return _bands(self.name, info) | moved(info) << 8

    def describe(self, value: int) -> str:
        return f"{_describe_bands(value)}, {'moved' if value >> 8 & 1 else 'still'}"


_BY_NAME: dict[str, Feature] = {
    "none": NO_FEATURE, "moved": MovedFeature(), "feet": FootBands(),
    "feet+moved": FootBandsMoved(),
}


def feature(name: str) -> Feature:
    """The feature called ``name`` (one of :data:`FEATURES`)."""
    if name not in _BY_NAME:
        raise FeatureError(f"unknown feature {name!r}{did_you_mean(name, FEATURES)}; "
                           f"the features are {', '.join(FEATURES)}")
    return _BY_NAME[name]
