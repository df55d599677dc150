"""The kinds of environment a learning run can use (``deds learn --env``).

A module of its own so that the robot's command-line parsers, built for every
``deds --help``, do not import :mod:`sim.env_config` and its dataclasses.
"""

from __future__ import annotations

from typing import Literal, get_args

EnvKind = Literal["pybullet", "kinematic", "abstract"]
ENV_KINDS: tuple[EnvKind, ...] = get_args(EnvKind)
